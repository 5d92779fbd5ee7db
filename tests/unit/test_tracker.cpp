// The tracker's logic on real frames (the bundled replay): acquisition, then
// tracking without the detector, and what a verification does.
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "algo/dlib_face_detector.h"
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
