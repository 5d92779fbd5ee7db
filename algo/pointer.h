// The gaze (or head) pointer of issue 5: a 3D ray from the head model to a
// point on the screen (algo/screen_geometry.h), corrected by a least-squares
// calibration fitted on fixations of known targets (paper section 7.4),
// smoothed by a One Euro filter, with an optional dead zone, dwell click and
// joystick axes. Pure computation; time comes from FrameResult::t_ns. The
// file format and the procedure are in docs/POINTER.md.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <string_view>

#include "algo/frame_result.h"
#include "algo/one_euro_filter.h"
#include "algo/pointer_result.h"
#include "algo/screen_geometry.h"

namespace gazed::algo {

enum class PointerSource : std::uint8_t {
	Gaze,   // the eyes' ray from the eyeball midpoint
	Head,   // the head's forward axis (-z of the head model) from its origin
};
const char *pointer_source_name(PointerSource source);
bool parse_pointer_source(std::string_view text, PointerSource &source);

// Direction angles as GazeResult has them: yaw = atan2(x, -z), pitch = asin(y).
struct Angles {
	double yaw = 0.0;     // rad
	double pitch = 0.0;   // rad
};
Angles direction_angles(const std::array<double, 3> &unit);
std::array<double, 3> angles_direction(const Angles &angles);

// The calibration's map of measured to true direction angles. Affine
// (paper section 7.4), or bilinear: with a yaw * pitch term, the classic
// interpolation model of gaze mapping, which also takes a head pose that
// turns the less the more the head is tilted (docs/POINTER.md).
enum class CalibrationModel : std::uint8_t { Affine, Bilinear };
const char *calibration_model_name(CalibrationModel model);
bool parse_calibration_model(std::string_view text, CalibrationModel &model);

// The head compensation of a gaze calibration (CalibrationConfig::
// head_sweep_s, docs/POINTER.md "Head compensation"): the error of the
// corrected gaze that moves with the estimated head pose. The landmarks and
// the head pose fitted to them do not carry a head turn exactly, so the
// eyeball centres, and with them the gaze, move by about 0.7 deg per degree
// of head yaw. A head sweep while the user looks at the centre target
// measures that error as a quadratic in the head's turn from where it was
// calibrated, and it is subtracted from then on.
struct HeadCompensation {
	bool valid = false;
	Angles reference;                  // the head's forward axis during the calibration, rad
	Angles low, high;                  // the sweep's range of the turn, rad; a turn beyond is clamped
	// error = c . (dy, dp, dy^2, dp^2, dy dp) with (dy, dp) the turn, rad
	std::array<double, 5> yaw{}, pitch{};
};

// The head's forward axis (-z of the head frame) in the camera frame, from a
// camera_from_head rotation (row-major).
Angles head_angles(const std::array<double, 9> &camera_from_head);
// The error c(turn) of compensation at the head angles head (clamped to its range).
Angles head_compensation_error(const HeadCompensation &compensation, const Angles &head);

// The correction: corrected = A * (1, yaw, pitch, yaw * pitch) in the fit
// frame, which is the head frame for the gaze source (so head rotation after
// the calibration is carried by the 3D model) and the camera frame for the
// head source (the head's own axis does not move in its own frame). An
// affine fit has the last coefficients 0.
struct PointerFit {
	bool valid = false;
	PointerSource source = PointerSource::Gaze;
	CalibrationModel model = CalibrationModel::Affine;
	// c0 + c1 yaw + c2 pitch + c3 yaw pitch (rad)
	std::array<double, 4> yaw{ 0.0, 1.0, 0.0, 0.0 };
	std::array<double, 4> pitch{ 0.0, 0.0, 1.0, 0.0 };
	int targets = 0;                  // fixations it was fitted on
	double fit_rms_deg = 0.0;         // on those fixations
	double validation_deg = -1.0;     // mean on the validation fixations, -1: none
	double validation_px = -1.0;
	HeadCompensation head;            // gaze source only, after a head sweep
	// The fit's own error at the centre target when it was fitted (its
	// output less the target, rad): a drift correction takes out the change
	// since then, not this (one target's residual is about the fit's RMS).
	bool has_centre_residual = false;
	Angles centre_residual;
};

Angles apply_fit(const PointerFit &fit, const Angles &measured);
// apply_fit() less the head compensation's error at the head angles head.
Angles corrected_angles(const PointerFit &fit, const Angles &measured, const Angles &head);

// Least squares of target = A * (1, measured, [yaw pitch]) over n pairs.
// False with error when n is below 3 (affine) or 5 (bilinear, so that one
// degree of freedom is left to judge the fit by), when the measured angles
// are collinear (no 2D spread), or when a bilinear map folds over the
// measured fixations.
bool fit_pointer_map(const Angles *measured, const Angles *target, int n, CalibrationModel model,
		     PointerFit &fit, std::string &error);
// The fewest fixations fit_pointer_map() takes for model.
constexpr int min_fit_targets(CalibrationModel model)
{
	return model == CalibrationModel::Bilinear ? 5 : 3;
}

// Calibration file text (docs/POINTER.md). parse: false with error
// "line N: what" (the caller prefixes the file name).
std::string format_pointer_fit(const PointerFit &fit);
bool parse_pointer_fit(std::string_view text, PointerFit &fit, std::string &error);

// One frame's pointer ray: origin (camera mm), direction, the rotation of
// the fit frame and whether the eyes allow a fixation sample.
struct PointerRay {
	bool valid = false;
	bool fixation_ok = false;          // eyes open, gaze measured (not held), head pose settled
	std::array<double, 3> origin_mm{};
	std::array<double, 3> dir{};       // camera coordinates, unit
	std::array<double, 9> frame{};     // camera_from_fit-frame, row-major
};
PointerRay pointer_ray(const FrameResult &result, PointerSource source);

inline constexpr int kMaxCalibrationTargets = 9;
inline constexpr int kMaxValidationTargets = 4;

struct CalibrationConfig {
	int targets = 5;                   // 5..9: centre, corners, edge middles
	CalibrationModel model = CalibrationModel::Affine;
	int validation_targets = 4;        // 0..4, checked after the fit
	double margin = 0.1;               // target inset, fraction of the screen
	double settle_s = 0.6;             // after the cursor jumps: the saccade
	double collect_s = 0.8;            // fixation samples are taken here
	int min_samples = 8;               // per target, else retried
	int max_retries = 1;               // per target, then it is skipped or the calibration fails
	// Targets (calibration or validation) that may be left out once their
	// retries are used up; the fit takes the rest, if the model has enough.
	// 0: one such target fails the calibration.
	int max_skipped = 1;
	double saccade_deg_s = 120.0;      // frame-to-frame speed above this: no fixation
	double good_deg = 3.0;             // validation error for quality "good"
	// A calibration target whose leave-one-out error (the fit on the other
	// targets, at this one) is more than this many times the others' median
	// and over kOutlierMinDeg is left out of the fit, one at most, when no
	// calibration target was skipped and enough remain for a spare degree of
	// freedom. One target that
	// the gaze misreads (a corner where the eye is foreshortened) otherwise
	// tilts the whole map (docs/POINTER.md, "Outlier targets"). 0: off.
	double outlier_factor = 2.5;
	// Gaze source: after the validation targets the cursor goes back to the
	// centre for settle_s and then this long, while the user keeps looking
	// at it and turns the head slowly left, right, up, down and round; its
	// samples fit the head compensation (HeadCompensation). 0: no sweep.
	double head_sweep_s = 0.0;
};
inline constexpr double kOutlierMinDeg = 1.0;
// A sweep whose head turned less than this (range, deg) in yaw or pitch, or
// that gave fewer samples, fits no head compensation: a quadratic over a
// smaller range would extrapolate its noise.
inline constexpr double kHeadSweepMinYawDeg = 8.0;
inline constexpr double kHeadSweepMinPitchDeg = 4.0;
inline constexpr int kHeadSweepMinSamples = 60;
// The compensation is of a turn from a head kept still for the targets: one
// that moved more than this (deg, a target's mean head pose from the
// targets' mean) between them has its map absorb part of the same error,
// and the two fitted together came out worse than the map alone (with the
// head following the targets on the scenario: validation 109 px, 30
// without the sweep).
inline constexpr double kHeadSweepMaxTargetSpreadDeg = 3.0;
// 30 s at 30 fps; a longer sweep's later samples are not used.
inline constexpr int kMaxHeadSweepSamples = 900;

// Target i of the layout, normalised 0..1 screen position; validation
// targets sit between the calibration targets.
std::array<double, 2> calibration_target(const CalibrationConfig &config, int index);
std::array<double, 2> validation_target(const CalibrationConfig &config, int index);

enum class CalibrationState : std::uint8_t { Idle, Running, Done, Failed };

struct CalibrationStatus {
	CalibrationState state = CalibrationState::Idle;
	int target = -1;                   // current: 0.. calibration, then validation
	int total = 0;                     // calibration + validation targets
	int retries = 0;
	int skipped = 0;                   // targets left out (max_skipped)
	std::uint32_t skipped_targets = 0; // bit i: target i was skipped
	int outlier_target = -1;           // calibration target left out of the fit (outlier_factor)
	double outlier_deg = 0.0;          // its leave-one-out error
	double outlier_median_deg = 0.0;   // the other targets' median leave-one-out error
	int rejected_samples = 0;          // blink, held gaze or saccade
	double fit_rms_deg = 0.0;
	double validation_deg = -1.0;
	double validation_px = -1.0;
	// A drift correction (start_drift()): one target at the screen centre
	// moves the fit in use by the offset found there.
	bool drift = false;
	double drift_deg = 0.0;            // the offset taken out
	// The head sweep (head_sweep_s): running, its samples and range, and
	// whether it gave a compensation; head_note says why not when it did not.
	bool sweeping = false;
	int sweep_samples = 0;
	double sweep_yaw_deg = 0.0, sweep_pitch_deg = 0.0;
	bool head_compensated = false;
	double head_residual_deg = 0.0;    // RMS of the sweep's error after the compensation
	char head_note[160] = {};
	bool good = false;                 // validated and validation_deg <= good_deg
	char reason[120] = {};             // why it failed
};

// The procedure: per target a settle time, then a collection window of
// fixation samples (rejecting closed eyes, held gaze, saccades), retry or
// fail, fit, validate. Fixed capacity: no allocation per frame.
class Calibrator {
public:
	void configure(const CalibrationConfig &config, const ScreenGeometry &screen,
		       PointerSource source);
	void start(std::int64_t t_ns);
	// A drift correction of current (valid, of this source): the user looks
	// at the screen centre for one target's settle and collect time, and the
	// fit's constant terms take the offset between where it maps that
	// fixation and the centre. Posture changes after a calibration move the
	// gaze pointer by about an offset (docs/POINTER.md, "The head moved after the
	// calibration"); this takes it out in one target instead of all of them.
	// Fails at once (status reason) without such a fit.
	void start_drift(std::int64_t t_ns, const PointerFit &current);
	void cancel();
	bool running() const { return status_.state == CalibrationState::Running; }
	// One frame; returns true on the frame the calibration ends (Done or Failed).
	bool update(std::int64_t t_ns, const PointerRay &ray);
	// The screen pixel the user should look at now (valid while running).
	std::array<double, 2> target_px() const;
	const CalibrationStatus &status() const { return status_; }
	const PointerFit &fit() const { return fit_; }

private:
	struct Collected {
		int n = 0;
		Angles measured_sum;
		Angles target_sum;
		Angles head_sum;
		std::array<double, 3> origin_sum{};
		std::array<double, 9> frame{};
	};
	struct SweepSample {
		Angles measured, target, head;
	};
	void begin_target(int index, std::int64_t t_ns);
	// The sweep's compensation for fit (its map without one), or false with
	// status_.head_note.
	bool fit_head_compensation(const PointerFit &fit, const Angles &reference,
				   HeadCompensation &out);
	void fail(const char *why);
	// The calibration target (of n, index into the arrays) whose leave-one-out
	// error marks it an outlier, or -1.
	int outlier(const Angles *measured, const Angles *target, int n);
	bool finish();
	bool finish_drift();
	// Ends the calibration with fit: status Done, its figures; true.
	bool done(const PointerFit &fit);

	CalibrationConfig config_;
	ScreenGeometry screen_;
	PointerSource source_ = PointerSource::Gaze;
	CalibrationStatus status_;
	PointerFit fit_;
	PointerFit drift_base_;            // the fit a drift correction moves
	std::int64_t target_start_ns_ = 0;
	int retry_ = 0;
	bool have_last_ = false;
	std::int64_t last_ns_ = 0;
	std::array<double, 3> last_dir_{};
	std::array<Collected, kMaxCalibrationTargets + kMaxValidationTargets> collected_{};
	std::array<SweepSample, kMaxHeadSweepSamples> sweep_{};
	int sweep_n_ = 0;
};

// Fixation stabiliser: while the unsmoothed point stays within radius_px of
// the current fixation's mean, the output is that mean, so the slow wander
// a low-pass cannot take out without lag averages out over the fixation.
// Points outside start a candidate fixation (restarted whenever a point is
// not within radius_px of the candidate's mean); frames consistent ones make
// it the fixation, less the first (a saccade caught in flight). Meanwhile a
// short excursion (an outlier) holds the mean, and after frames outside, or
// with no fixation yet (after reset()), the output is the One Euro point, so
// a head sweep is followed. The first fixation after reset() may have formed
// before the user moved (a head still turning from the last calibration
// target, by less than the radius): while it is young, its last frames
// points sitting off the earlier ones restart it there. Fixed size: no
// allocation.
class FixationStabiliser {
public:
	// radius_px 0: off, update() passes the One Euro point.
	void configure(double radius_px, int frames);
	void reset()
	{
		n_ = 0;
		candidate_n_ = 0;
		outside_ = 0;
		fixations_ = 0;
		clear_recent();
	}
	// x, y: the unsmoothed point; smooth_x, smooth_y: the One Euro's.
	std::array<double, 2> update(double x, double y, double smooth_x, double smooth_y);

	// The mean forgets samples beyond this many (3 s at 30 fps), so a slow
	// drift inside the radius is still followed over a long fixation.
	static constexpr int kMaxSamples = 90;
	// The first fixation's restart: while it has at most kYoungFrames points
	// (0.5 s at 30 fps), its last frames points' mean further than
	// kMoveRadiusShare of the radius from the earlier points' mean. Not
	// later: within a gaze fixation the noise moves such a mean by 100 px
	// (restarts on it took the still-head jitter to 29 px).
	static constexpr int kYoungFrames = 15;
	static constexpr double kMoveRadiusShare = 2.0 / 3.0;
	static constexpr int kMaxFrames = 30;   // PointerConfig::fixation_frames' range

private:
	double radius_px_ = 0.0;
	int frames_ = 4;
	int n_ = 0;
	double sum_x_ = 0.0, sum_y_ = 0.0;
	int candidate_n_ = 0;
	double candidate_x_ = 0.0, candidate_y_ = 0.0;
	double first_x_ = 0.0, first_y_ = 0.0;   // the candidate's first point
	int outside_ = 0;
	int fixations_ = 0;                      // since reset()
	// The fixation's last frames_ points (a ring).
	std::array<std::array<double, 2>, kMaxFrames> recent_{};
	int recent_n_ = 0, recent_next_ = 0;
	double recent_x_ = 0.0, recent_y_ = 0.0;
	void clear_recent()
	{
		recent_n_ = 0;
		recent_x_ = recent_y_ = 0.0;
	}
	// Adds (x, y), already in the mean, to the ring; true when the ring's
	// mean has moved off the earlier points' (the young first fixation's
	// restart).
	bool moved_inside_radius(double x, double y);
};

struct PointerConfig {
	PointerSource source = PointerSource::Gaze;
	OneEuroConfig filter{ 0.8, 0.005, 1.0 };   // over screen px
	// 0: off; else the stabiliser's radius and the frames that start a new
	// fixation (docs/POINTER.md: about three times the pointer's jitter).
	double fixation_radius_px = 0.0;
	int fixation_frames = 4;
	double dead_zone_px = 0.0;         // the output holds until the point leaves this
	double dwell_s = 0.0;              // 0: no dwell click
	double dwell_radius_px = 50.0;
	double click_s = 0.1;              // the dwell click's button pulse
	// Joystick: angle (deg) beyond the dead zone times gain, clamped -1..1;
	// x > 0 is the user's right, y > 0 down.
	PointerSource joystick_source = PointerSource::Head;
	double joystick_gain = 0.05;       // per degree: full scale at 20 deg
	double joystick_dead_zone_deg = 2.0;
};

class Pointer {
public:
	void configure(const PointerConfig &config, const ScreenGeometry &screen);
	void set_fit(const PointerFit &fit) { fit_ = fit; }
	const PointerFit &fit() const { return fit_; }
	// The corrected ray's screen point (unsmoothed); false without a ray.
	bool map(const PointerRay &ray, ScreenPoint &point) const;
	// Fills out from result; while calibrating the caller passes the target.
	void update(const FrameResult &result, const std::array<double, 2> *calibration_px,
		    PointerResult &out);

private:
	PointerConfig config_;
	ScreenGeometry screen_;
	PointerFit fit_;
	OneEuroFilter filter_x_, filter_y_;
	FixationStabiliser stabiliser_;
	bool have_output_ = false;
	double out_x_ = 0.0, out_y_ = 0.0;
	bool dwell_armed_ = false;
	double dwell_x_ = 0.0, dwell_y_ = 0.0;
	std::int64_t dwell_start_ns_ = 0;
	std::int64_t click_end_ns_ = 0;
	bool dwell_clicked_ = false;
};

} // namespace gazed::algo
