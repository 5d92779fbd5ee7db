// The steady-state tracker loop (a tracked face, frame in, result out)
// performs no heap allocation: every malloc of the loop's thread is counted
// while real frames are tracked after warm-up, with the daemon's own frame
// processor (whose face verifier allocates on its own thread, by design).
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "daemon/eye_models.h"
#include "daemon/frame_processor.h"
#include "daemon/landmark_model.h"
#include "daemon/results_json.h"
#include "tests/support/alloc_counter.h"
#include "daemon/frame_store.h"

using namespace gazed;

namespace {

struct LoopCount {
	std::uint64_t tracked_frames = 0;
	std::uint64_t tracked_allocations = 0;
	std::uint64_t other_frames = 0;
	std::uint64_t verifications = 0;
};

LoopCount count_loop(const algo::ShapePredictorModel &model,
		     const std::vector<daemon::StoredFrame> &frames, std::size_t warm_up,
		     const daemon::EyeModels *eyes = nullptr)
{
	daemon::FrameProcessor processor;
	std::string error;
	EXPECT_TRUE(processor.configure(daemon::FrameProcessorConfig{}, model, frames[0].width,
					frames[0].height, error))
		<< error;
	if (eyes) {
		EXPECT_TRUE(processor.configure_eyes(
			daemon::eye_stage_config(daemon::EyesConfig{}, *eyes), *eyes, error))
			<< error;
	}
	std::uint64_t eye_frames = 0;
	algo::FrameResult result;
	char line[daemon::kResultLineCapacity];
	LoopCount count;
	for (std::size_t i = 0; i < frames.size(); ++i) {
		std::uint64_t allocations;
		{
			test::AllocationScope scope;
			processor.process(frames[i].view(), i, frames[i].t_ns, frames[i].sequence, result);
			EXPECT_GT(daemon::format_result_line(result, line, sizeof(line)), 0u);
			allocations = scope.count();
		}
		if (i < warm_up)
			continue;
		if (result.state == algo::TrackState::Tracked) {
			++count.tracked_frames;
			eye_frames += result.eyes[algo::kEyeRight].observed;
			count.tracked_allocations += allocations;
			if (allocations)
				ADD_FAILURE() << "frame " << i << ": " << allocations << " allocations";
		} else {
			++count.other_frames;
		}
	}
	count.verifications = processor.tracker().verifications_confirmed() +
			      processor.tracker().verifications_rejected();
	// With the eye stage, it really ran on the tracked frames.
	if (eyes) {
		EXPECT_EQ(eye_frames, count.tracked_frames);
	}
	return count;
}

const algo::ShapePredictorModel &model()
{
	static algo::ShapePredictorModel m;
	static bool loaded = [] {
		std::string error;
		const bool ok = daemon::load_dlib_landmark_model(GAZED_DLIB_LANDMARK_MODEL, m, error);
		EXPECT_TRUE(ok) << error;
		return ok;
	}();
	(void)loaded;
	return m;
}

} // namespace

TEST(SteadyStateAllocations, BundledReplayTrackedFramesAllocateNothing)
{
	std::vector<daemon::StoredFrame> frames;
	std::string error;
	ASSERT_TRUE(daemon::load_frames(std::string("replay:") + GAZED_BUNDLED_REPLAY, 120, frames, error))
		<< error;
	ASSERT_GE(frames.size(), 60u);
	const LoopCount count = count_loop(model(), frames, 30);
	std::printf("bundled replay: %llu tracked frames after warm-up, %llu allocations\n",
		    (unsigned long long)count.tracked_frames,
		    (unsigned long long)count.tracked_allocations);
	// The test proves something only if the face was really tracked.
	EXPECT_GE(count.tracked_frames, frames.size() - 30 - 2);
	// The verifier ran beside the loop while it was counted.
	EXPECT_GE(count.verifications, 3u);
	EXPECT_EQ(count.tracked_allocations, 0u);
}

TEST(SteadyStateAllocations, RealVideoTrackedFramesAllocateNothing)
{
	const std::string clip = GAZED_SHARED_DATA "/video/short_hamilton_clip.mp4";
	if (!std::filesystem::exists(clip))
		GTEST_SKIP() << clip << " absent";
	std::vector<daemon::StoredFrame> frames;
	std::string error;
	ASSERT_TRUE(daemon::load_frames("replay:" + clip, 1000, frames, error)) << error;
	const LoopCount count = count_loop(model(), frames, 30);
	std::printf("%s: %llu tracked frames after warm-up, %llu allocations, %llu other frames\n",
		    clip.c_str(), (unsigned long long)count.tracked_frames,
		    (unsigned long long)count.tracked_allocations,
		    (unsigned long long)count.other_frames);
	EXPECT_GE(count.tracked_frames, 100u);
	EXPECT_EQ(count.tracked_allocations, 0u);
}

// The same loop with the eye stage (the shipped models in models/) running
// after head pose in every frame.
TEST(SteadyStateAllocations, EyeStageTrackedFramesAllocateNothing)
{
	auto eyes = std::make_unique<daemon::EyeModels>();
	std::string error;
	// GAZED_EYE_MODELS_DIR: models from elsewhere (a trainer's output).
	daemon::EyesConfig paths;
	if (const char *dir = std::getenv("GAZED_EYE_MODELS_DIR")) {
		paths.iris_model = std::string(dir) + "/iris.gzforest";
		paths.eye_close_model = std::string(dir) + "/eye-close.gzforest";
		paths.binocular_model = std::string(dir) + "/binocular.gzkmeans";
	}
	if (!daemon::load_eye_models(paths, *eyes, error))
		GTEST_SKIP() << "eye models not trained: " << error;
	std::vector<daemon::StoredFrame> frames;
	ASSERT_TRUE(daemon::load_frames(std::string("replay:") + GAZED_BUNDLED_REPLAY, 120, frames, error))
		<< error;
	const LoopCount count = count_loop(model(), frames, 30, eyes.get());
	std::printf("bundled replay with the eye stage: %llu tracked frames after warm-up, %llu "
		    "allocations\n",
		    (unsigned long long)count.tracked_frames,
		    (unsigned long long)count.tracked_allocations);
	EXPECT_GE(count.tracked_frames, frames.size() - 30 - 2);
	EXPECT_EQ(count.tracked_allocations, 0u);
}
