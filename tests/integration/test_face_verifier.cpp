// The frame processor's face verifier with the real dlib detector on the
// bundled replay's frames: a replay run as fast as possible waits for each
// detection (results that depend on the frames alone), a live loop never
// does and applies a late detection from the tracker's history once it is
// done. verify_interval 1 makes every frame a deadline: the detector
// (upsampled 640x480) takes far longer than one tracked frame.
#include <chrono>
#include <cstdio>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "daemon/frame_processor.h"
#include "daemon/frame_store.h"
#include "daemon/landmark_model.h"

using namespace gazed;

namespace {

struct VerifierRun {
	daemon::VerifyStats stats;
	std::uint64_t confirmed = 0;
	std::uint64_t rejected = 0;
	int frames = 0;
	int tracked = 0;
};

// Processes the frames in a loop until `count` were processed and, when
// wanted, at least min_applied verifications were applied (bounded). A live
// loop gets a frame every 10 ms, as from a camera: unpaced, a static photo
// tracks so fast that a detection would lag more frames than the tracker's
// history keeps (a real camera delivers 30-60 fps).
VerifierRun run_loop(const std::vector<daemon::StoredFrame> &frames, const algo::ShapePredictorModel &model,
		     bool waits, int count, std::uint64_t min_applied)
{
	daemon::FrameProcessorConfig config;
	config.verify_interval = 1;
	config.verify_waits = waits;
	daemon::FrameProcessor processor;
	std::string error;
	VerifierRun out;
	if (!processor.configure(config, model, frames[0].width, frames[0].height, error)) {
		ADD_FAILURE() << error;
		return out;
	}
	algo::FrameResult result;
	for (int i = 0; i < 20000 && (i < count || processor.verify_stats().applied < min_applied); ++i) {
		const daemon::StoredFrame &f = frames[std::size_t(i) % frames.size()];
		processor.process(f.view(), std::uint64_t(i), f.t_ns + i, f.sequence, result);
		++out.frames;
		out.tracked += result.face;
		if (!waits)
			std::this_thread::sleep_for(std::chrono::milliseconds(10));
	}
	out.stats = processor.verify_stats();
	out.confirmed = processor.tracker().verifications_confirmed();
	out.rejected = processor.tracker().verifications_rejected();
	std::printf("verify_waits %d: %d frames, %d with a face; %llu detections, %llu applied, %llu late, "
		    "%llu waited for; %llu confirmed, %llu rejected\n",
		    int(waits), out.frames, out.tracked, (unsigned long long)out.stats.submitted,
		    (unsigned long long)out.stats.applied, (unsigned long long)out.stats.late,
		    (unsigned long long)out.stats.waited, (unsigned long long)out.confirmed,
		    (unsigned long long)out.rejected);
	return out;
}

} // namespace

TEST(FaceVerifier, OnlyAnUnpacedReplayWaitsForTheDetector)
{
	std::vector<daemon::StoredFrame> frames;
	std::string error;
	ASSERT_TRUE(daemon::load_frames(std::string("replay:") + GAZED_BUNDLED_REPLAY, 30, frames, error))
		<< error;
	ASSERT_FALSE(frames.empty());
	algo::ShapePredictorModel model;
	ASSERT_TRUE(daemon::load_dlib_landmark_model(GAZED_DLIB_LANDMARK_MODEL, model, error)) << error;

	const VerifierRun waiting = run_loop(frames, model, true, 20, 0);
	EXPECT_EQ(waiting.tracked, waiting.frames);
	// Every deadline met by waiting: each detection applied the next frame.
	EXPECT_EQ(waiting.stats.late, 0u);
	EXPECT_GE(waiting.stats.applied + 1, waiting.stats.submitted);
	EXPECT_GT(waiting.stats.waited, 0u) << "the detector was never slower than a frame";
	EXPECT_EQ(waiting.confirmed, waiting.stats.applied);

	const VerifierRun live = run_loop(frames, model, false, 20, 2);
	EXPECT_EQ(live.tracked, live.frames);
	EXPECT_EQ(live.stats.waited, 0u) << "a live loop blocked on the detector";
	EXPECT_GE(live.stats.applied, 2u) << "late detections were never applied";
	// Applied from the tracker's history of the detected frame: the same
	// face, confirmed.
	EXPECT_EQ(live.confirmed, live.stats.applied);
	EXPECT_EQ(live.rejected, 0u);
	EXPECT_LT(live.stats.applied, std::uint64_t(live.frames - 1))
		<< "every detection was ready by the next frame: nothing was late";
}
