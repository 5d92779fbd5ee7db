// The eye stage of one frame (Wang et al. 2016, sections 5-6), after head
// pose: for each eye the eye-close detector, the observation (eye region,
// iris classifier, mean shift, edges), the MAP gaze (algo/gaze_tracker.h) on
// the eyeball (algo/eyeball.h), then failure handling (section 6.4):
//   - an eye whose P(open) is below closed_threshold is closed: it keeps its
//     previous state, flagged held. P(open) is the eye-close forest's fused
//     with the eyelid landmarks' eye aspect ratio against this person's
//     open-eye baseline and its iris area against the other eye's
//     (algo/eye_aspect.h). Both eyes are observed in every frame with a
//     face, also one the forest and the lids call closed: the other eye's
//     decision needs its iris area (the cost is that of two open eyes);
//   - an eye whose observation gives no estimate keeps its previous state;
//   - when both eyes were estimated and their joint state is an outlier of
//     the two-eye k-means prior (algo/binocular_prior.h, >= 0.2 rad from
//     every centre), the eye whose previous state makes the pair an inlier
//     again is held (the other estimate stands); if neither does, both are
//     held. Held eyes are flagged outlier and held. An outlier eye with no
//     previous state (the first frame, a single image) keeps this frame's
//     estimate, flagged outlier but not held, and starts the next frame
//     afresh.
// Until the iris radius is calibrated (IrisCalibrator, the first 20 frames
// that give a measurement of an open, non-outlier eye) the population radius
// is used, so a single image already gives a gaze, flagged uncalibrated.
//
// Results: FrameResult::eyes[kEyeRight | kEyeLeft] and ::gaze
// (algo/frame_result.h). eyes[i].pupil is the gaze-refined pupil centre: the
// projection of the estimated pupil (eyeball centre + 12.5 mm along the
// gaze), not the raw mean-shift centre.
//
// For gazed-eval pupils (the observation stage's ablations: centre term only,
// edge term only, both; with and without failure handling): configure an
// EyeStage with configure_core() and the EyeStageConfig you want
// (gaze.use_centre, gaze.use_edge, failure_handling), run your own
// EyeObserver, then call process_observations() with the two observations
// and open probabilities; the refined centres are out.eyes[i].pupil (valid
// when out.eyes[i].valid). For independent single images call reset() before
// each image (no temporal prior carries over).
//
// No allocation after configure(); about 1 MB of scratch (observer maps):
// keep it in a long-lived owner, not on a small stack.
#pragma once

#include <array>
#include <cstdint>
#include <string>

#include "algo/binocular_prior.h"
#include "algo/eye_aspect.h"
#include "algo/eye_close_detector.h"
#include "algo/eye_observation.h"
#include "algo/eye_types.h"
#include "algo/eyeball.h"
#include "algo/frame_result.h"
#include "algo/gaze_tracker.h"
#include "algo/head_pose.h"
#include "algo/tracker.h"

namespace gazed::algo {

inline constexpr double kMaxEyeballDepthMm = 8.0;

struct EyeStageConfig {
	EyeObserverConfig observer;     // features: the iris model's
	GazeTrackerConfig gaze;
	IrisCalibrationConfig calibration;
	float closed_threshold = 0.5f;  // P(open) below this: closed
	EyeAspectConfig aspect;         // the forest fused with the eyelid geometry
	double outlier_rad = kDefaultBinocularOutlierRad;
	// The two-eye test compares the eyes after taking out a steady vertical
	// disparity: a running mean of theta_left - theta_right with this time
	// constant in frames, from 0 (0: none, the paper's test). The vergence
	// model has both eyes at the same height, but each eyeball's placement
	// and each eye's lids give it a steady vertical bias of its own (about 6
	// degrees between the eyes with GazeCentre::LimbusHeight on the
	// pointer's recordings), which held whole calibration targets.
	int disparity_frames = 0;
	bool failure_handling = true;   // hold on closed eyes and two-eye outliers
	bool calibrate = true;          // false: population iris radius throughout
	// Our addition (docs/EYE_PIPELINE.md, "The corner-anchored eyeball"):
	// this share (0..1) of the mean image offset between an eye's two
	// observed corner landmarks and the head model's projected corners moves
	// that eyeball's centre, in camera x and y at its depth. The eyeballs
	// move with the head fit's error, and 1 mm across the line of sight is
	// about 4.6 deg of gaze; the corners are seen, so the part of that error
	// which moves them too (translation, scale) is taken out, not a yaw or
	// pitch error, which turns the eyeballs 11 mm behind the corners about
	// them. 0 here (the paper's eyeball, from the head pose alone; callers
	// without landmarks need it); the daemon's [eyes] default is 1.
	double corner_anchor = 0.0;
	// Moves both eyeball centres along the head's depth axis, mm (> 0 into
	// the head) from the model's 12.5 mm behind the eyelids (docs/POINTER.md,
	// "Eyeball depth"). A still head facing the camera hardly shows where
	// along that axis a centre is; a turned one does: with the centre off,
	// the gaze turns with the head.
	double eyeball_depth_mm = 0.0;
};

class EyeStage {
public:
	// The full stage. iris_forest, close_detector (configured) and prior
	// must outlive the stage; close_detector may be null (eyes always open)
	// and prior may be null or empty (no two-eye test). principal point:
	// head's has_principal_point/cx/cy, else the image centre.
	bool configure(const EyeStageConfig &config, const ForestModel &iris_forest,
		       const EyeCloseDetector *close_detector, const BinocularPrior *prior,
		       const HeadPoseConfig &head, int image_width, int image_height,
		       std::string &error);
	// Without observer and detector: for callers that bring their own
	// observations (process_observations()).
	bool configure_core(const EyeStageConfig &config, const BinocularPrior *prior,
			    std::string &error);

	// Reads out.face, out.landmarks and out.head; fills out.eyes and
	// out.gaze. head_pose: the tracker's estimator (its identity places the
	// eyeballs).
	void process(const GrayImageView &image, const HeadPoseEstimator &head_pose,
		     FrameResult &out);

	// The stage after observation. obs: eyes' observations indexed kEyeRight,
	// kEyeLeft; open: P(open) of each. neutral: the identity's neutral face
	// shape (face_synthesize with the identity and no expression); camera:
	// the intrinsics (focal out.head.focal_px). Reads out.face and out.head.
	void process_observations(const std::array<const EyeObservation *, 2> &obs,
				  const std::array<float, 2> &open, const ModelShape &neutral,
				  const CameraIntrinsics &camera, FrameResult &out);

	// Forget the gaze states and the open-eye EAR baselines (the face was
	// lost). Calibration is kept, as the head pose keeps its identity.
	void reset();
	// New user: also restart the iris calibration.
	void reset_calibration();

	bool configured() const { return configured_; }
	const IrisCalibrator &calibrator() const { return calibrator_; }
	// A known iris radius instead of calibrating (tools: the truth of a
	// synthetic subject); reset_calibration() forgets it.
	void set_iris_radius(double radius_mm) { calibrator_.set_radius(radius_mm); }
	const GazeTracker &tracker(int eye) const { return gaze_[eye]; }
	const EyeObservation &observation(int eye) const { return obs_[eye]; }
	// This frame's closed-decision inputs of an eye (process() only).
	const EyeOpenness &openness(int eye) const { return openness_[eye]; }
	const EyeOpennessFusion &fusion(int eye) const { return fusion_[eye]; }
	const EyeStageConfig &config() const { return config_; }

	void set_clock(StageClock *clock) { clock_ = clock; }
	std::int64_t last_ns() const { return last_ns_; }
	std::uint64_t outliers() const { return outliers_; }

private:
	void clear(FrameResult &out) const;

	bool configured_ = false;
	EyeStageConfig config_;
	EyeObserver observer_;
	bool has_observer_ = false;
	const EyeCloseDetector *close_ = nullptr;
	const BinocularPrior *prior_ = nullptr;
	CameraIntrinsics camera_;
	bool has_principal_point_ = false;
	std::array<GazeTracker, 2> gaze_{};
	IrisCalibrator calibrator_;
	std::array<EyeObservation, 2> obs_{};
	std::array<EyeOpennessFusion, 2> fusion_{};
	std::array<EyeOpenness, 2> openness_{};
	StageClock *clock_ = nullptr;
	std::int64_t last_ns_ = 0;
	std::uint64_t outliers_ = 0;
	double vertical_disparity_ = 0.0;  // rad, see EyeStageConfig::disparity_frames
	int disparity_updates_ = 0;        // frames in vertical_disparity_ since the last reset
};

} // namespace gazed::algo
