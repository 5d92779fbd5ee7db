// Other people in view (algo/people_count.h) through the frame processor's
// face verifier, with the real dlib detector and landmark model, on a frame
// made of two real photos side by side (../shared/data/pupils-dev, read in
// place; the test is skipped where it is absent): two faces found, the
// tracked one told apart, the other's head pose fitted, and whether it looks
// at the screen follows where the screen is; and the real gazed's attention
// counts on a replay of that frame.
#include <cstdio>
#include <cstdlib>
#include <string>
#include <sys/stat.h>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "daemon/frame_processor.h"
#include "daemon/landmark_model.h"
#include "tests/support/run_command.h"

using namespace gazed;

namespace {

// Two photos, each scaled to 480 rows and centre-cropped to 320 columns.
cv::Mat two_faces(const std::string &a, const std::string &b)
{
	cv::Mat frame(480, 640, CV_8UC1);
	int x = 0;
	for (const std::string &path : { a, b }) {
		cv::Mat photo = cv::imread(path, cv::IMREAD_GRAYSCALE), scaled;
		if (photo.empty())
			return cv::Mat();
		const double s = 480.0 / photo.rows;
		cv::resize(photo, scaled, cv::Size(), s, s, cv::INTER_AREA);
		if (scaled.cols < 320)
			return cv::Mat();
		scaled(cv::Rect((scaled.cols - 320) / 2, 0, 320, 480)).copyTo(frame(cv::Rect(x, 0, 320, 480)));
		x += 320;
	}
	return frame;
}

// The shared data, or exit 77 (ctest: skipped).
std::string pupils_dev()
{
	const std::string data = std::string(GAZED_SHARED_DATA) + "/pupils-dev";
	struct stat st {};
	if (::stat(data.c_str(), &st) != 0) {
		std::printf("skipped: %s is absent\n", data.c_str());
		std::exit(77);
	}
	return data;
}

algo::PeopleCount run(const cv::Mat &frame, const algo::ShapePredictorModel &model, bool count,
		      const algo::ScreenGeometry &screen, int &tracked_frames)
{
	daemon::FrameProcessorConfig config;
	config.verify_interval = 5;
	config.verify_waits = true;
	config.count_people = count;
	config.screen = screen;
	config.people_margin_mm = 50.0;
	daemon::FrameProcessor processor;
	std::string error;
	EXPECT_TRUE(processor.configure(config, model, frame.cols, frame.rows, error)) << error;
	const algo::GrayImageView view{ frame.data, frame.cols, frame.rows, static_cast<int>(frame.step) };
	algo::FrameResult result;
	tracked_frames = 0;
	// Past the head pose's calibration (20 frames), then three passes.
	for (int i = 0; i < 60; ++i) {
		processor.process(view, std::uint64_t(i), std::int64_t(i) * 33333333, std::uint64_t(i), result);
		tracked_frames += result.face;
	}
	return result.people;
}

TEST(PeopleCount, TheOtherFaceInViewIsCountedAndItsHeadTested)
{
	const std::string data = pupils_dev();
	algo::ShapePredictorModel model;
	std::string error;
	ASSERT_TRUE(daemon::load_dlib_landmark_model(GAZED_DLIB_LANDMARK_MODEL, model, error)) << error;
	const cv::Mat frame = two_faces(data + "/0006.jpg", data + "/0036.jpg");
	ASSERT_FALSE(frame.empty());

	// A screen around the camera, facing the people: both heads point at it.
	algo::ScreenGeometry around;
	around.width_mm = 1200.0;
	around.height_mm = 900.0;
	around.centre_mm = { 0.0, 0.0, 0.0 };
	int tracked = 0;
	algo::PeopleCount p = run(frame, model, true, around, tracked);
	std::printf("screen around the camera: %d frames tracked; pass at frame %llu: %d faces, %d others, "
		    "%d fitted, %d looking\n",
		    tracked, (unsigned long long)p.frame, p.faces, p.others, p.others_fitted, p.others_looking);
	EXPECT_EQ(tracked, 60);
	ASSERT_TRUE(p.valid);
	EXPECT_GE(p.frame, 40u);
	EXPECT_EQ(p.faces, 2);
	EXPECT_EQ(p.others, 1);         // the tracked face is not counted twice
	EXPECT_EQ(p.others_fitted, 1);
	EXPECT_EQ(p.others_looking, 1);

	// The same screen 3 m to the side: nobody looks at it.
	algo::ScreenGeometry aside = around;
	aside.centre_mm = { 3000.0, 0.0, 0.0 };
	p = run(frame, model, true, aside, tracked);
	ASSERT_TRUE(p.valid);
	EXPECT_EQ(p.faces, 2);
	EXPECT_EQ(p.others_fitted, 1);
	EXPECT_EQ(p.others_looking, 0);

	// Off: nothing counted.
	p = run(frame, model, false, around, tracked);
	EXPECT_FALSE(p.valid);
	EXPECT_EQ(p.faces, 0);
}

TEST(PeopleCount, GazedsAttentionCountsSayTwoPeopleLooking)
{
	const std::string data = pupils_dev();
	const cv::Mat frame = two_faces(data + "/0006.jpg", data + "/0036.jpg");
	ASSERT_FALSE(frame.empty());
	const std::string dir = test::make_temp_dir();
	ASSERT_TRUE(cv::imwrite(dir + "/two.png", frame));
	const std::string config = "[attention]\nenabled = true\nsource = \"head\"\neyes_open = false\n"
				   "min_look_ms = 100\nperiod_s = 1\nevents = \"" + dir + "/events.jsonl\"\n"
				   "[screen]\nwidth_mm = 1200\nheight_mm = 900\ncentre_mm = [0.0, 0.0, 0.0]\n";
	std::FILE *f = std::fopen((dir + "/gazed.toml").c_str(), "w");
	ASSERT_NE(f, nullptr);
	std::fputs(config.c_str(), f);
	std::fclose(f);
	const test::CommandResult r = test::run_command(std::string(GAZED_BIN) + " --config " + dir +
							"/gazed.toml --camera replay:" + dir +
							"/two.png --loop --frames 100 --no-eyes");
	ASSERT_EQ(r.exit_code, 0) << r.err;
	const std::string events = test::read_file(dir + "/events.jsonl");
	std::printf("%s", events.c_str());
	const std::size_t last = events.rfind("\"type\":\"attention_counts\"");
	ASSERT_NE(last, std::string::npos) << events;
	const std::string counts = events.substr(last);
	EXPECT_NE(counts.find("\"looking\":true"), std::string::npos) << counts;
	EXPECT_NE(counts.find("\"people_looking\":2,\"people_in_view\":2,"
			      "\"people_counted\":\"tracked_face_and_others_head_pose\""),
		  std::string::npos)
		<< counts;
	std::system(("rm -rf " + dir).c_str());
}

} // namespace
