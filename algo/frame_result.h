// The typed result of one processed frame. Filled by the Tracker, read by the
// result writers and sinks. Fixed size: no allocation anywhere in its life.
#pragma once

#include <array>
#include <cstdint>

#include "algo/image.h"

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
};

} // namespace gazed::algo
