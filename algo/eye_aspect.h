// Eyelid geometry and iris visibility for the eye stage's closed decision
// (docs/EYE_PIPELINE.md, "Closed decision"). The eye-close forest alone is
// fragile on real-looking closed lids (trained on synthetic eyes only), so its
// P(open) is fused with two measures of this person's eye against its own
// open-eye baseline:
//   - the eye aspect ratio of the six eye landmarks (EAR, Soukupova & Cech
//     2016), which falls when the landmark tracker follows the lids shut:
//     ear = (|p1 - p5| + |p2 - p4|) / (2 |p0 - p3|), dlib order (0-based);
//   - the iris area: the iris classifier's probability mass inside the
//     eyelid region, per squared eye width. A closed lid shows skin where the
//     iris was, even when the landmarks do not follow one lid closing alone
//     (a wink: the landmark model couples the two eyes). It enters as the
//     eye's iris ratio over the other eye's, because looking down or far to
//     the side shrinks both eyes' iris areas alike and would otherwise add
//     to the lids' drop as if it were independent evidence of a closure. It
//     argues for closed when this eye's iris is much smaller than the
//     other's; two irises alike say nothing about whether both lids are
//     shut. It argues for open only for the open eye of a wink: the other
//     eye's iris gone (its relative below iris_closed_ratio) while this
//     eye's own ratio is near its open baseline (above iris_open_ratio),
//     because the landmarks lower both eyes' lids in a wink and would
//     otherwise close the open eye too;
//   - ratio = measure / baseline, where the baseline is a high quantile of
//     this person's recent open-eye measures (fixed-capacity ring; reset when
//     the face is lost or the user changes), because open-eye values differ
//     from person to person (EAR 0.2..0.35) and with head pose far more than
//     a blink's drop;
//   - P(open) of a measure = logistic((ratio - closed_ratio) / kOpenRatioScale);
//   - the fused P(open) adds the log-odds (independent evidence), each
//     probability clamped to [kFusionClamp, 1 - kFusionClamp]: a confident
//     forest still vetoes a geometric closure it does not see (looking down
//     lowers the lid) and confirms a closure the geometry only half sees.
// Until a baseline holds baseline_min_frames values its measure takes no
// part. No allocation, no exceptions.
#pragma once

#include <array>
#include <string>

#include "algo/eye_types.h"
#include "algo/image.h"

namespace gazed::algo {

inline constexpr int kOpenBaselineCapacity = 256;
// Width of a measure's logistic in ratio units: from 0.5 at closed_ratio to
// 0.9 at closed_ratio + 0.18.
inline constexpr float kOpenRatioScale = 0.08f;
inline constexpr float kFusionClamp = 0.02f;

struct EyeAspectConfig {
	bool enabled = true;            // false: no EAR in the decision
	float closed_ratio = 0.75f;     // ear / baseline where the geometry alone says 0.5
	bool iris_enabled = true;       // false: no iris area in the decision
	float iris_closed_ratio = 0.75f; // iris ratio over the other eye's where it alone says 0.5
	// Own iris ratio (area / baseline) where the open-eye term of a wink's
	// open eye is 0; it grows above. (0, 2]; 2 leaves it out in practice.
	float iris_open_ratio = 0.7f;
	int baseline_frames = 90;       // open-eye values kept per measure (3 s at 30 fps)
	int baseline_min_frames = 10;   // before that, the measure takes no part
	float baseline_quantile = 0.8f; // of the kept values: robust to a few closed ones
};

bool check_eye_aspect_config(const EyeAspectConfig &config, std::string &error);

// The EAR of one eye's six landmarks (dlib order); -1 when the corners
// coincide or a point is not finite.
float eye_aspect_ratio(const std::array<Point2f, kEyeLandmarkCount> &eye_landmarks);

// The iris area of an observation (algo/eye_observation.h) made from these
// six eye landmarks: the iris probability mass inside o_eye per squared eye
// width (the corners' distance); -1 when not valid.
float iris_area(const EyeObservation &observation,
		const std::array<Point2f, kEyeLandmarkCount> &eye_landmarks);

// One eye's iris ratio over the other eye's (EyeOpennessFusion::iris_ratio()
// of each); -1 unless both are known and the other's is above 0.
float iris_relative(float ratio, float other_ratio);

// P(open) of one measure alone for ratio = measure / baseline.
float ratio_open_probability(float ratio, float closed_ratio);

// The running open-eye baseline of one measure of one eye: the last
// `capacity` values added, their `quantile`, valid from `min_frames` on.
class OpenEyeBaseline {
public:
	void configure(int capacity, int min_frames, float quantile);
	void reset();
	void add(float value);
	bool ready() const { return count_ >= min_frames_; }
	float value() const { return value_; }
	int count() const { return count_; }

private:
	std::array<float, kOpenBaselineCapacity> ring_{};
	std::array<float, kOpenBaselineCapacity> scratch_{};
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
	float iris_area = -1.0f;    // this frame's iris area; -1 none (eye not observed)
	float iris_ratio = 0.0f;    // iris area / baseline; 0 until the baseline is ready
	float iris_relative = -1.0f; // iris_ratio over the other eye's; -1 none
	bool fused = false;         // the geometry took part
	bool iris_fused = false;    // the iris area took part
	bool iris_open = false;     // the iris argued open (the open eye of a wink)
};

// Per eye: keeps the baseline, fuses each frame.
class EyeOpennessFusion {
public:
	void configure(const EyeAspectConfig &config, float closed_threshold);
	// Forget the baseline (face lost, new user).
	void reset()
	{
		baseline_.reset();
		iris_baseline_.reset();
	}

	// This frame's decision on the forest and the lids alone, without
	// learning from it (the eye stage no longer needs it since it observes
	// every eye; kept for telling what the iris term changed).
	EyeOpenness preview(float forest_open, float ear) const;

	// iris_area / baseline; -1 while the baseline fills or without an area.
	float iris_ratio(float iris_area) const;

	// forest_open: the forest's P(open); ear: eye_aspect_ratio() (-1 none);
	// iris_area: iris_area() of this frame's observation (-1: not observed);
	// iris_relative: iris_ratio() of this eye over the other eye's (-1: not
	// both known). Each measure joins its baseline when the frame is judged
	// open by the fused P(open) (while the baselines fill: by the forest's;
	// a face found with its eyes shut must not make a closed lid the
	// baseline; the quantile tolerates the few closed frames the forest lets
	// through).
	EyeOpenness update(float forest_open, float ear, float iris_area = -1.0f,
			   float iris_relative = -1.0f);

	const OpenEyeBaseline &baseline() const { return baseline_; }
	const OpenEyeBaseline &iris_baseline() const { return iris_baseline_; }

	// Both eyes' decision of one frame, indexed like `fusion`: the iris
	// areas (-1: that eye not observed) against each other, then each eye's
	// update().
	static std::array<EyeOpenness, 2> update_both(std::array<EyeOpennessFusion, 2> &fusion,
						      const std::array<float, 2> &forest_open,
						      const std::array<float, 2> &ear,
						      const std::array<float, 2> &iris_area);

private:
	EyeOpenness decide(float forest_open, float ear, float iris_area,
			   float iris_relative) const;

	EyeAspectConfig config_;
	float closed_threshold_ = 0.5f;
	OpenEyeBaseline baseline_;
	OpenEyeBaseline iris_baseline_;
};

} // namespace gazed::algo
