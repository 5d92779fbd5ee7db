// The typed result of one processed frame. Filled by the Tracker, read by the
// result writers and sinks. Fixed size: no allocation anywhere in its life.
#pragma once

#include <array>
#include <cstdint>

#include "algo/gesture_result.h"
#include "algo/attention_result.h"
#include "algo/image.h"
#include "algo/pointer_result.h"

namespace gazed::algo {

inline constexpr int kNumLandmarks = 68;

// Head pose in camera coordinates: x right, y down, z forward (into the scene).
// rotation maps head-model coordinates into camera coordinates (row-major).
// Angles are of the head relative to facing the camera: yaw > 0 turns the face
// towards the image's right, pitch > 0 tilts the face down, roll > 0 tilts it
// clockwise in the image.
struct HeadPose {
	bool valid = false;
	double yaw_deg = 0.0;
	double pitch_deg = 0.0;
	double roll_deg = 0.0;
	std::array<double, 3> t_mm{};          // model origin in camera coordinates
	std::array<double, 9> rotation{};      // row-major, camera_from_head
	double focal_px = 0.0;                 // focal length in use
	bool identity_fixed = false;           // identity and focal no longer estimated
	double rms_residual_px = 0.0;          // landmark reprojection RMS
};

enum class TrackState : std::uint8_t {
	NoFace,       // nothing found or tracked
	Acquired,     // found by the detector in this frame
	Tracked,      // followed from the previous frame's shape
};

// One eye (paper section 6). Directions in camera coordinates, pointing where
// the person looks: looking into the camera is about (0, 0, -1).
struct EyeResult {
	bool observed = false;                 // the eye stage ran on this eye
	float open = 0.0f;                     // P(open): forest fused with eyelid geometry and iris area
	bool closed = false;                   // open < eyes.closed_threshold
	float forest_open = 0.0f;              // the eye-close forest's own P(open)
	float ear_ratio = 0.0f;                // eye aspect ratio / open baseline; 0 none
	float iris_ratio = 0.0f;               // iris area / open baseline (algo/eye_aspect.h); 0 none
	bool valid = false;                    // gaze and pupil hold a value (measured or held)
	bool held = false;                     // the previous state, kept on a failure
	bool outlier = false;                  // the two-eye constraint rejected this frame's estimate
	Point2f pupil;                         // pupil centre (eyeball centre + 12.5 mm gaze), image px
	// This frame's observed pupil centre (mean shift refined by the limbus
	// fit), image px, before the gaze tracker; not held on failures.
	bool observed_pupil_valid = false;
	Point2f observed_pupil;
	// Iris edge pixels Eq. 9 kept this frame; the gaze tracker's edge term
	// needs GazeTrackerConfig::min_edge_points (15).
	int iris_edges = 0;
	std::array<double, 3> gaze{};          // unit vector, camera coordinates
	double phi = 0.0;                      // rad, head frame (algo/eyeball.h)
	double theta = 0.0;
};

// Both eyes together.
struct GazeResult {
	bool valid = false;                    // both eyes valid
	bool held = false;                     // either eye held
	bool calibrated = false;               // iris radius calibrated (else population value)
	// calibrated, and the two-eye test's running disparity (EyeStageConfig::
	// disparity_frames) past its time constant since the face was found:
	// before, the gaze of the same look reads degrees apart (docs/POINTER.md,
	// "Drift correction").
	bool settled = false;
	double iris_radius_mm = 0.0;
	std::array<double, 3> origin_mm{};     // midpoint of the two eyeball centres, camera mm
	std::array<double, 3> dir{};           // unit: normalised mean of the eyes' gazes
	double yaw_deg = 0.0;                  // > 0 looks towards the image's right: atan2(x, -z)
	double pitch_deg = 0.0;                // > 0 looks down: asin(y)
};

// Index of EyeResult in FrameResult::eyes.
inline constexpr int kEyeRight = 0;            // the subject's right eye (image's left)
inline constexpr int kEyeLeft = 1;

// Faces in view on the face verifier's last detection pass (algo/
// people_count.h): a snapshot every verify_interval frames, for attention's
// people counts. valid false: no pass has counted (off, or none yet).
struct PeopleCount {
	bool valid = false;
	std::uint64_t frame = 0;        // the frame that pass ran on
	int faces = 0;                  // faces found there, the tracked one too
	int others = 0;                 // faces other than the tracked one
	int others_fitted = 0;          // of those, with a head pose (fit within its limit)
	int others_looking = 0;         // of those, whose head points at the screen
};

struct FrameResult {
	std::uint64_t frame = 0;               // index of the processed frame
	std::int64_t t_ns = 0;                 // capture time, monotonic ns
	std::uint64_t sequence = 0;            // the source's sequence number
	bool face = false;
	TrackState state = TrackState::NoFace;
	RectI face_box;                        // box the predictor ran in
	float fit_quality = 0.0f;              // 1 good .. 0 lost; see Tracker
	std::array<Point2f, kNumLandmarks> landmarks{};
	HeadPose head;
	std::array<EyeResult, 2> eyes{};       // kEyeRight, kEyeLeft; eye stage off: all false
	GazeResult gaze;
	PointerResult pointer;                 // [pointer] (algo/pointer.h)
	GestureResult gestures;                 // the blink switch (algo/blink_gestures.h)
	AttentionResult attention;             // [attention] (algo/attention.h); enabled false: off
	PeopleCount people;                    // others in view ([attention] count_others)
};

// The people sums of the attention counts and `gazectl status`: every face
// of the last detection pass (or the tracked one), and the tracked face's
// confirmed look plus the others whose head pointed at the screen.
inline int people_in_view(const FrameResult &r)
{
	return r.people.valid ? r.people.faces : (r.face ? 1 : 0);
}
inline int people_looking(const FrameResult &r)
{
	return (r.attention.active ? 1 : 0) + (r.people.valid ? r.people.others_looking : 0);
}

} // namespace gazed::algo
