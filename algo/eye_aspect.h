// Eyelid geometry for the eye stage's closed decision (docs/EYE_PIPELINE.md,
// "Closed decision: forest and eyelid geometry"). The eye-close forest alone
// is fragile on real-looking closed lids (trained on synthetic eyes only), so
// its P(open) is fused with the eye aspect ratio of the six eye landmarks
// (EAR, Soukupova & Cech 2016), which falls sharply when the landmark
// tracker follows the lids shut:
//   - ear = (|p1 - p5| + |p2 - p4|) / (2 |p0 - p3|), dlib order (0-based);
//   - ratio = ear / baseline, where the baseline is a high quantile of this
//     person's recent open-eye EARs (fixed-capacity ring; reset when the face
//     is lost or the user changes), because open EARs differ from person to
//     person (0.2..0.35) and with head pose far more than a blink's drop;
//   - P_ear(open) = logistic((ratio - closed_ratio) / kEarRatioScale);
//   - the fused P(open) adds the two log-odds (independent evidence), each
//     probability clamped to [kFusionClamp, 1 - kFusionClamp]: a confident
//     forest still vetoes a geometric closure it does not see (looking down
//     lowers the lid) and confirms a closure the geometry only half sees.
// Until the baseline holds baseline_min_frames EARs the fused P(open) is the
// forest's alone. No allocation, no exceptions.
#pragma once

#include <array>
#include <string>

#include "algo/eye_types.h"
#include "algo/image.h"

namespace gazed::algo {

inline constexpr int kEarBaselineCapacity = 256;
// Width of the geometry's logistic in ratio units: from 0.5 at closed_ratio
// to 0.9 at closed_ratio + 0.18.
inline constexpr float kEarRatioScale = 0.08f;
inline constexpr float kFusionClamp = 0.02f;

struct EyeAspectConfig {
	bool enabled = true;            // false: the forest's P(open) alone
	float closed_ratio = 0.75f;     // ear / baseline where the geometry alone says 0.5
	int baseline_frames = 90;       // open-eye EARs kept (3 s at 30 fps)
	int baseline_min_frames = 10;   // before that, the forest alone
	float baseline_quantile = 0.8f; // of the kept EARs: robust to a few closed ones
};

bool check_eye_aspect_config(const EyeAspectConfig &config, std::string &error);

// The EAR of one eye's six landmarks (dlib order); -1 when the corners
// coincide or a point is not finite.
float eye_aspect_ratio(const std::array<Point2f, kEyeLandmarkCount> &eye_landmarks);

// P(open) of the geometry alone for ratio = ear / baseline.
float ear_open_probability(float ratio, float closed_ratio);

// The log-odds sum of two P(open), each clamped to [kFusionClamp,
// 1 - kFusionClamp].
float fuse_open_probabilities(float forest_open, float ear_open);

// The running open-eye EAR baseline of one eye: the last `capacity` EARs
// added, their `quantile`, valid from `min_frames` on.
class EarBaseline {
public:
	void configure(int capacity, int min_frames, float quantile);
	void reset();
	void add(float ear);
	bool ready() const { return count_ >= min_frames_; }
	float value() const { return value_; }
	int count() const { return count_; }

private:
	std::array<float, kEarBaselineCapacity> ring_{};
	std::array<float, kEarBaselineCapacity> scratch_{};
	int capacity_ = 90;
	int min_frames_ = 10;
	float quantile_ = 0.8f;
	int count_ = 0;
	int next_ = 0;
	float value_ = 0.0f;
};

// One eye's decision inputs and outcome for one frame.
struct EyeOpenness {
	float open = 0.5f;          // fused P(open): what EyeResult::open reports
	float forest_open = 0.5f;   // the eye-close forest's P(open)
	float ear = -1.0f;          // this frame's EAR; -1 none
	float ear_ratio = 0.0f;     // ear / baseline; 0 until the baseline is ready
	bool fused = false;         // the geometry took part
};

// Per eye: keeps the baseline, fuses each frame.
class EyeOpennessFusion {
public:
	void configure(const EyeAspectConfig &config, float closed_threshold);
	// Forget the baseline (face lost, new user).
	void reset() { baseline_.reset(); }

	// forest_open: the forest's P(open); ear: eye_aspect_ratio() (-1 none).
	// An EAR joins the baseline when the frame is judged open: by the fused
	// P(open) once the baseline is ready, by the forest's while it fills (a
	// face found with its eyes shut must not make a closed lid the baseline;
	// the quantile tolerates the few closed frames the forest lets through).
	EyeOpenness update(float forest_open, float ear);

	const EarBaseline &baseline() const { return baseline_; }

private:
	EyeAspectConfig config_;
	float closed_threshold_ = 0.5f;
	EarBaseline baseline_;
};

} // namespace gazed::algo
