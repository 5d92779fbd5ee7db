// The per-frame pipeline: face acquisition or tracking, 68 landmarks, 3D head
// pose. Frame in, FrameResult out. After configure() and once a face is
// tracked, process() performs no heap allocation.
#pragma once

#include <array>
#include <cstdint>
#include <string>

#include "algo/face_detector.h"
#include "algo/frame_result.h"
#include "algo/head_pose.h"
#include "algo/shape_predictor.h"

namespace gazed::algo {

struct TrackerConfig {
	// A tracked face whose fit quality falls below this is dropped and the
	// detector runs again in the same frame.
	float min_fit_quality = 0.35f;
	// Faces smaller than this (box width, px) are ignored.
	int min_face_px = 30;
	HeadPoseConfig head_pose;
};

// Time source for per-stage timing; algo/ makes no OS calls itself.
class StageClock {
public:
	virtual ~StageClock() = default;
	virtual std::int64_t now_ns() = 0;
};

enum class Stage : int { Detect = 0, Landmarks, HeadPose, Count };

struct StageTimes {
	std::array<std::int64_t, static_cast<int>(Stage::Count)> ns{};
};

class Tracker {
public:
	// model and detector must outlive the tracker.
	bool configure(const TrackerConfig &config, const ShapePredictorModel &model,
		       FaceDetector &detector, int image_width, int image_height,
		       std::string &error);

	// Applies thresholds that can change at runtime (SIGHUP reload).
	void update_thresholds(const TrackerConfig &config);

	void process(const GrayImageView &image, std::uint64_t frame, std::int64_t t_ns,
		     std::uint64_t sequence, FrameResult &out);

	// Forget the tracked face (and its temporal state; identity is kept).
	void reset();

	void set_clock(StageClock *clock) { clock_ = clock; }
	const StageTimes &last_stage_times() const { return times_; }

	std::uint64_t acquisitions() const { return acquisitions_; }
	std::uint64_t losses() const { return losses_; }
	const ShapePredictor &predictor() const { return predictor_; }

private:
	static constexpr int kMaxFaces = 16;

	bool acquire(const GrayImageView &image, RectI &box);
	RectI tracking_box() const;
	float fit_quality(const RectI &box, const HeadPose &head) const;
	std::int64_t now() { return clock_ ? clock_->now_ns() : 0; }

	TrackerConfig config_;
	const ShapePredictorModel *model_ = nullptr;
	FaceDetector *detector_ = nullptr;
	ShapePredictor predictor_;
	HeadPoseEstimator head_pose_;
	int width_ = 0;
	int height_ = 0;

	bool tracking_ = false;
	std::array<Point2f, kNumLandmarks> shape_{};
	std::array<RectI, kMaxFaces> boxes_{};

	// How the detector framed this face relative to box_from_shape() of its
	// landmarks (scale and centre offset, in box units), measured at
	// acquisition. Tracking boxes keep the detector's framing, which is what
	// the landmark model was trained on.
	struct BoxFraming {
		double scale_x = 1.0, scale_y = 1.0, offset_x = 0.0, offset_y = 0.0;
	} framing_;

	StageClock *clock_ = nullptr;
	StageTimes times_;
	std::uint64_t acquisitions_ = 0;
	std::uint64_t losses_ = 0;
};

} // namespace gazed::algo
