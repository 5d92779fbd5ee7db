// The tracker's logic on real frames (the bundled replay): acquisition, then
// tracking without the detector, and what a verification does.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "algo/dlib_face_detector.h"
#include "algo/splitmix.h"
#include "algo/tracker.h"
#include "daemon/frame_store.h"
#include "daemon/landmark_model.h"

using namespace gazed;

namespace {

// The real detector, counting how often the tracker asks it.
class CountingDetector final : public algo::FaceDetector {
public:
	int detect(const algo::GrayImageView &image, algo::RectI *out, int capacity) override
	{
		++calls;
		return inner.detect(image, out, capacity);
	}
	algo::DlibFaceDetector inner{ 1 };
	int calls = 0;
};

class TrackerTest : public ::testing::Test {
protected:
	static void SetUpTestSuite()
	{
		std::string error;
		ASSERT_TRUE(daemon::load_dlib_landmark_model(GAZED_DLIB_LANDMARK_MODEL, model_, error)) << error;
		ASSERT_TRUE(daemon::load_frames(std::string("replay:") + GAZED_BINARY_DIR +
							"/replay/grace_hopper.gzrec",
						40, frames_, error))
			<< error;
		ASSERT_GE(frames_.size(), 40u);
	}

	void SetUp() override
	{
		std::string error;
		ASSERT_TRUE(tracker_.configure(algo::TrackerConfig{}, model_, detector_,
					       frames_[0].width, frames_[0].height, error))
			<< error;
	}

	algo::FrameResult run(std::size_t i)
	{
		algo::FrameResult r;
		tracker_.process(frames_[i].view(), i, frames_[i].t_ns, frames_[i].sequence, r);
		return r;
	}

	static algo::ShapePredictorModel model_;
	static std::vector<daemon::StoredFrame> frames_;
	CountingDetector detector_;
	algo::Tracker tracker_;
};

algo::ShapePredictorModel TrackerTest::model_;
std::vector<daemon::StoredFrame> TrackerTest::frames_;

} // namespace

TEST_F(TrackerTest, AcquiresOnceThenTracksWithoutTheDetector)
{
	const algo::FrameResult first = run(0);
	ASSERT_TRUE(first.face);
	EXPECT_EQ(first.state, algo::TrackState::Acquired);
	EXPECT_EQ(detector_.calls, 1);
	for (std::size_t i = 1; i < 30; ++i) {
		const algo::FrameResult r = run(i);
		ASSERT_TRUE(r.face) << i;
		EXPECT_EQ(r.state, algo::TrackState::Tracked) << i;
		EXPECT_TRUE(r.head.valid) << i;
		EXPECT_GT(r.fit_quality, 0.35f) << i;
	}
	EXPECT_EQ(detector_.calls, 1);
	EXPECT_EQ(tracker_.losses(), 0u);
}

TEST_F(TrackerTest, ConfirmedVerificationKeepsTheFace)
{
	const algo::FrameResult first = run(0);
	ASSERT_TRUE(first.face);
	run(1);
	// The detector's own answer for frame 0.
	algo::RectI faces[4];
	const int n = detector_.inner.detect(frames_[0].view(), faces, 4);
	ASSERT_GE(n, 1);
	tracker_.verify(0, faces, n);
	EXPECT_EQ(tracker_.verifications_confirmed(), 1u);
	const algo::FrameResult r = run(2);
	EXPECT_EQ(r.state, algo::TrackState::Tracked);
}

// The detector's box of a still face flips between framings (on the pointer
// recordings two, 17 % apart in width); with reframe_iou such a flip leaves
// the followed box, and so the landmarks, where they were.
TEST_F(TrackerTest, ReframeIouKeepsTheFramingOfAConfirmingDetection)
{
	auto shrunk = [](const algo::RectI &b, double f) {
		const long dx = std::lround(0.5 * f * double(b.width()));
		const long dy = std::lround(0.5 * f * double(b.height()));
		return algo::RectI{ b.left + dx, b.top + dy, b.right - dx, b.bottom - dy };
	};
	for (const double reframe_iou : { 1.0, 0.6 }) {
		algo::TrackerConfig config;
		config.reframe_iou = reframe_iou;
		std::string error;
		ASSERT_TRUE(tracker_.configure(config, model_, detector_, frames_[0].width,
					       frames_[0].height, error))
			<< error;
		ASSERT_TRUE(run(0).face);
		const algo::FrameResult second = run(1);
		ASSERT_EQ(second.state, algo::TrackState::Tracked);
		const algo::RectI flipped = shrunk(second.face_box, 0.17);
		tracker_.verify(1, &flipped, 1);
		const algo::FrameResult third = run(2);
		ASSERT_EQ(third.state, algo::TrackState::Tracked);
		const long width_change = std::labs(third.face_box.width() - second.face_box.width());
		std::printf("reframe_iou %.1f: box width %ld -> %ld px, reframed %llu\n", reframe_iou,
			    second.face_box.width(), third.face_box.width(),
			    static_cast<unsigned long long>(tracker_.verifications_reframed()));
		if (reframe_iou < 1.0) {
			EXPECT_LE(width_change, 2) << "kept the followed framing";
			EXPECT_EQ(tracker_.verifications_reframed(), 0u);
			// A detection that overlaps less takes the box.
			const algo::RectI far = shrunk(third.face_box, 0.4);
			tracker_.verify(2, &far, 1);
			const algo::FrameResult fourth = run(3);
			EXPECT_LT(fourth.face_box.width(), third.face_box.width() * 0.75);
			EXPECT_EQ(tracker_.verifications_reframed(), 1u);
		} else {
			EXPECT_GE(width_change, long(0.15 * double(second.face_box.width())))
				<< "took the detector's framing";
			EXPECT_EQ(tracker_.verifications_reframed(), 1u);
		}
		EXPECT_EQ(tracker_.losses(), 0u);
		tracker_ = algo::Tracker();
	}
	algo::TrackerConfig bad;
	bad.reframe_iou = 0.2;
	std::string error;
	EXPECT_FALSE(tracker_.configure(bad, model_, detector_, frames_[0].width,
					frames_[0].height, error));
	EXPECT_NE(error.find("reframe_iou"), std::string::npos) << error;
}

TEST_F(TrackerTest, AnotherFaceButNotOursDropsTheFace)
{
	ASSERT_TRUE(run(0).face);
	const algo::FrameResult second = run(1);
	ASSERT_EQ(second.state, algo::TrackState::Tracked);
	// A face far from ours, in the corner.
	const algo::RectI elsewhere{ 0, 0, 60, 60 };
	tracker_.verify(1, &elsewhere, 1);
	EXPECT_EQ(tracker_.verifications_rejected(), 1u);
	EXPECT_EQ(tracker_.losses(), 1u);
	const algo::FrameResult r = run(2);
	EXPECT_EQ(r.state, algo::TrackState::Acquired) << "acquired anew";
	EXPECT_EQ(detector_.calls, 2);
}

TEST_F(TrackerTest, NoFaceTwiceDropsTheFaceButOnceDoesNot)
{
	ASSERT_TRUE(run(0).face);
	run(1);
	run(2);
	tracker_.verify(1, nullptr, 0);
	EXPECT_EQ(run(3).state, algo::TrackState::Tracked) << "one miss is tolerated";
	tracker_.verify(2, nullptr, 0);
	EXPECT_EQ(tracker_.verifications_rejected(), 1u);
	EXPECT_EQ(run(4).state, algo::TrackState::Acquired);
}

TEST_F(TrackerTest, VerificationOfAnOlderTrackIsIgnored)
{
	ASSERT_TRUE(run(0).face);
	run(1);
	tracker_.reset();
	ASSERT_EQ(run(2).state, algo::TrackState::Acquired);
	const algo::RectI elsewhere{ 0, 0, 60, 60 };
	// Frame 1 belonged to the face before the reset.
	tracker_.verify(1, &elsewhere, 1);
	EXPECT_EQ(tracker_.verifications_rejected(), 0u);
	EXPECT_EQ(run(3).state, algo::TrackState::Tracked);
}

TEST_F(TrackerTest, ABlankFrameLosesTheFace)
{
	ASSERT_TRUE(run(0).face);
	run(1);
	std::vector<std::uint8_t> blank(frames_[0].pixels.size(), 110);
	const algo::GrayImageView view{ blank.data(), frames_[0].width, frames_[0].height,
					frames_[0].width };
	algo::FrameResult r;
	tracker_.process(view, 2, 0, 2, r);
	EXPECT_FALSE(r.face);
	EXPECT_EQ(r.state, algo::TrackState::NoFace);
}

TEST_F(TrackerTest, ConfigureRejectsABadSize)
{
	algo::Tracker tracker;
	std::string error;
	EXPECT_FALSE(tracker.configure(algo::TrackerConfig{}, model_, detector_, 0, 480, error));
	EXPECT_FALSE(error.empty());
}

TEST_F(TrackerTest, ConfigureRejectsBadLandmarkInits)
{
	algo::Tracker tracker;
	std::string error;
	algo::TrackerConfig config;
	config.landmark_inits = 10;
	EXPECT_FALSE(tracker.configure(config, model_, detector_, 640, 480, error));
	EXPECT_NE(error.find("landmark_inits"), std::string::npos) << error;
	config.landmark_inits = 5;
	config.landmark_init_spread = 0.5;
	EXPECT_FALSE(tracker.configure(config, model_, detector_, 640, 480, error));
}

namespace {

// Landmark jitter on a still head: frame 0 of the bundled replay 40 times,
// each with its own uniform noise of +-3 grey levels (sigma 1.7, about a
// webcam's), as gazed-make-sequence adds. RMS distance of each point from
// its mean over the copies, and the mean shape.
// Frame i: the still frame with its own uniform noise of +-3 grey levels.
algo::FrameResult process_noisy(algo::Tracker &tracker, const daemon::StoredFrame &still,
				algo::SplitMix64 &rng, std::uint64_t i, daemon::StoredFrame &noisy)
{
	for (std::size_t p = 0; p < noisy.pixels.size(); ++p)
		noisy.pixels[p] = std::uint8_t(std::clamp(int(still.pixels[p]) + rng.in(-3, 3), 0, 255));
	algo::FrameResult r;
	tracker.process(noisy.view(), i, std::int64_t(i) * 33333333, i, r);
	EXPECT_TRUE(r.face) << i;
	return r;
}

double landmark_jitter(algo::Tracker &tracker, const daemon::StoredFrame &still,
		       std::array<algo::Point2f, algo::kNumLandmarks> &mean)
{
	algo::SplitMix64 rng{ 7 };
	daemon::StoredFrame noisy = still;
	std::vector<std::array<algo::Point2f, algo::kNumLandmarks>> shapes;
	for (std::size_t i = 0; i < 40; ++i) {
		const algo::FrameResult r = process_noisy(tracker, still, rng, i, noisy);
		if (r.face)
			shapes.push_back(r.landmarks);
	}
	mean = {};
	for (const auto &s : shapes)
		for (int j = 0; j < algo::kNumLandmarks; ++j) {
			mean[j].x += s[j].x / float(shapes.size());
			mean[j].y += s[j].y / float(shapes.size());
		}
	double sq = 0.0;
	for (const auto &s : shapes)
		for (int j = 0; j < algo::kNumLandmarks; ++j)
			sq += std::pow(s[j].x - mean[j].x, 2) + std::pow(s[j].y - mean[j].y, 2);
	return std::sqrt(sq / double(shapes.size() * algo::kNumLandmarks));
}

} // namespace

TEST_F(TrackerTest, AveragedLandmarkInitsJitterLessAndStayOnTheFace)
{
	std::array<algo::Point2f, algo::kNumLandmarks> one_mean, nine_mean;
	const double one = landmark_jitter(tracker_, frames_[0], one_mean);
	algo::TrackerConfig config;
	config.landmark_inits = 9;
	algo::Tracker nine_tracker;
	CountingDetector detector;
	std::string error;
	ASSERT_TRUE(nine_tracker.configure(config, model_, detector, frames_[0].width,
					   frames_[0].height, error))
		<< error;
	const double nine = landmark_jitter(nine_tracker, frames_[0], nine_mean);
	double offset = 0.0;
	for (int j = 0; j < algo::kNumLandmarks; ++j)
		offset += std::hypot(nine_mean[j].x - one_mean[j].x, nine_mean[j].y - one_mean[j].y);
	offset /= algo::kNumLandmarks;
	std::printf("landmark jitter on a still frame with sensor noise: %.3f px RMS with 1 init, %.3f with 9; "
		    "mean shapes %.2f px apart\n", one, nine, offset);
	EXPECT_LT(nine, 0.75 * one);
	EXPECT_LT(offset, 2.0);
}

namespace {

// How many times the box the landmarks start from changes over 40 noisy
// copies of a still frame, and the landmarks' jitter.
int box_changes(const algo::TrackerConfig &config, const algo::ShapePredictorModel &model,
		const daemon::StoredFrame &still, double &jitter)
{
	algo::Tracker tracker;
	CountingDetector detector;
	std::string error;
	EXPECT_TRUE(tracker.configure(config, model, detector, still.width, still.height, error))
		<< error;
	std::array<algo::Point2f, algo::kNumLandmarks> mean;
	jitter = landmark_jitter(tracker, still, mean);
	// landmark_jitter ran frames 0..39; run them again and watch the box.
	algo::SplitMix64 rng{ 11 };
	daemon::StoredFrame noisy = still;
	int changes = 0;
	algo::RectI last{};
	for (std::uint64_t i = 40; i < 80; ++i) {
		const algo::FrameResult r = process_noisy(tracker, still, rng, i, noisy);
		if (i > 40 && !(r.face_box.left == last.left && r.face_box.top == last.top &&
				r.face_box.right == last.right && r.face_box.bottom == last.bottom))
			++changes;
		last = r.face_box;
	}
	return changes;
}

} // namespace

TEST_F(TrackerTest, BoxHoldKeepsAStillFaceOnOneBox)
{
	algo::TrackerConfig config;
	double follow_jitter = 0.0, hold_jitter = 0.0;
	const int follow = box_changes(config, model_, frames_[0], follow_jitter);
	config.box_hold_px = 3;
	const int hold = box_changes(config, model_, frames_[0], hold_jitter);
	std::printf("still frame, 39 frames: the box changed %d times following the landmarks, %d "
		    "with box_hold_px 3; landmark jitter %.3f / %.3f px RMS\n",
		    follow, hold, follow_jitter, hold_jitter);
	EXPECT_GT(follow, 0);
	EXPECT_EQ(hold, 0);
	EXPECT_LT(hold_jitter, follow_jitter);

	algo::Tracker tracker;
	std::string error;
	config.box_hold_px = 21;
	EXPECT_FALSE(tracker.configure(config, model_, detector_, 640, 480, error));
	EXPECT_NE(error.find("box_hold_px"), std::string::npos) << error;
}
