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
	// Landmarks as the mean of this many predictions (1..9) from boxes
	// shifted by landmark_init_spread box widths: centre, then the four
	// sides, then the corners. The regression trees compare pixel pairs, so
	// sensor noise flips some comparisons and a box shifted by a pixel
	// changes the shape; averaging starts that differ only in the box takes
	// out much of both (docs/POINTER.md: on a still head 1.37 px RMS per
	// landmark with 1, 0.65 with 5, 0.56 with 9). Costs that many
	// predictions a frame.
	int landmark_inits = 1;
	double landmark_init_spread = 0.025;
	// The landmarks start from the same integer box while the followed box
	// stays within this many pixels of it on every edge: the followed box
	// moves with the landmarks' noise, and each rounding flip of an edge
	// changes the landmarks (docs/POINTER.md). 0: the followed box as is.
	int box_hold_px = 0;
	// A verification gives the followed box the detector's framing only when
	// the two overlap (intersection over union) less than this. The
	// detector's box of a still face can flip between framings (on the
	// pointer recordings two, 17 % apart in width), and each flip moves the
	// landmarks (docs/POINTER.md, "Re-framing"). 1: on every verification.
	double reframe_iou = 1.0;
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

	// The detector's faces in an earlier frame (a verification that runs
	// beside the loop, see daemon/frame_processor.h). If the face followed
	// since then is among them, the followed box takes the detector's
	// framing again; if the detector found other faces but not this one, or
	// nothing twice in a row, the face is dropped and acquired anew.
	void verify(std::uint64_t detected_frame, const RectI *faces, int count);
	std::uint64_t verifications_confirmed() const { return confirmed_; }
	std::uint64_t verifications_rejected() const { return rejected_; }
	// Confirmations that moved the followed box to the detector's framing.
	std::uint64_t verifications_reframed() const { return reframed_; }

	void set_clock(StageClock *clock) { clock_ = clock; }
	const StageTimes &last_stage_times() const { return times_; }

	// The head-pose estimator (the eye stage reads its identity).
	const HeadPoseEstimator &head_pose() const { return head_pose_; }

	std::uint64_t acquisitions() const { return acquisitions_; }
	std::uint64_t losses() const { return losses_; }

private:
	static constexpr int kMaxFaces = 16;

	bool acquire(const GrayImageView &image, RectI &box);
	RectI tracking_box();
	float fit_quality(const GrayImageView &image, const RectI &box, const HeadPose &head) const;
	void predict_landmarks(const GrayImageView &image, const RectI &box);
	// Grey levels (standard deviation under the 68 points) below which the
	// landmarks sit on no face.
	static constexpr double kMinLandmarkContrast = 6.0;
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
	std::array<Point2f, kNumLandmarks> one_shape_{};
	std::array<RectI, kMaxFaces> boxes_{};

	// The box the next frame's landmarks start from. Set by the detector at
	// acquisition, then moved and scaled with the landmarks from frame to
	// frame, so it keeps the detector's framing of this face (what the
	// landmark model was trained on) without the detector's jitter.
	struct FollowedBox {
		double cx = 0.0, cy = 0.0, width = 0.0, height = 0.0;
		// The landmarks the box was last moved with.
		double shape_cx = 0.0, shape_cy = 0.0, shape_spread = 0.0;
	} followed_;
	RectI held_box_{};
	bool box_held_ = false;
	static RectI box_of(const FollowedBox &followed);
	void follow_shape(const RectI *detected, std::uint64_t frame);
	// Puts the followed box on a detector's box, shifted and scaled.
	void anchor_followed_box(const RectI &box, double shift_x, double shift_y, double scale);
	void drop_face();

	// Recent followed boxes, so a verification of frame k can be compared
	// with what was followed in frame k.
	struct Snapshot {
		std::uint64_t frame = ~std::uint64_t(0);
		std::uint64_t track = 0;
		FollowedBox followed;
	};
	static constexpr int kHistory = 128;
	std::array<Snapshot, kHistory> history_{};
	std::uint64_t track_ = 0;       // counts acquisitions: which face a snapshot is of
	int verify_misses_ = 0;
	std::uint64_t confirmed_ = 0;
	std::uint64_t rejected_ = 0;
	std::uint64_t reframed_ = 0;

	StageClock *clock_ = nullptr;
	StageTimes times_;
	std::uint64_t acquisitions_ = 0;
	std::uint64_t losses_ = 0;
};

} // namespace gazed::algo
