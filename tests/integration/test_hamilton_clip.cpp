// Replays the real clip ../shared/data/video/short_hamilton_clip.mp4 and
// checks the tracker against dlib's own detector + predictor: wherever dlib
// finds a face, we track one, and our 68 points lie within 5% of the
// interocular distance of dlib's (mean over the points) for the same face.
// Skipped (exit 77) where the clip is absent.
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include <dlib/image_processing.h>
#include <dlib/image_processing/frontal_face_detector.h>
#include <gtest/gtest.h>

#include "algo/dlib_face_detector.h"
#include "algo/tracker.h"
#include "daemon/landmark_model.h"
#include "daemon/frame_store.h"

using namespace gazed;

namespace {

const std::string kClip = GAZED_SHARED_DATA "/video/short_hamilton_clip.mp4";

double eye_distance(const std::vector<algo::Point2f> &p)
{
	double rx = 0, ry = 0, lx = 0, ly = 0;
	for (int i = 0; i < 6; ++i) {
		rx += p[36 + i].x;
		ry += p[36 + i].y;
		lx += p[42 + i].x;
		ly += p[42 + i].y;
	}
	return std::hypot(lx - rx, ly - ry) / 6.0;
}

} // namespace

TEST(HamiltonClip, TrackedWhereverDlibFindsAFaceAndAgreesWithIt)
{
	std::vector<daemon::StoredFrame> frames;
	std::string error;
	ASSERT_TRUE(daemon::load_frames("replay:" + kClip, 10000, frames, error)) << error;
	ASSERT_GT(frames.size(), 200u);

	algo::ShapePredictorModel model;
	ASSERT_TRUE(daemon::load_dlib_landmark_model(GAZED_DLIB_LANDMARK_MODEL, model, error)) << error;
	dlib::shape_predictor dlib_predictor;
	dlib::deserialize(GAZED_DLIB_LANDMARK_MODEL) >> dlib_predictor;
	dlib::frontal_face_detector dlib_detector = dlib::get_frontal_face_detector();

	algo::DlibFaceDetector detector(1);
	algo::Tracker tracker;
	ASSERT_TRUE(tracker.configure(algo::TrackerConfig{}, model, detector, frames[0].width,
				      frames[0].height, error))
		<< error;

	int tracked = 0, dlib_frames = 0, dlib_frames_tracked = 0, agreeing = 0;
	double worst = 0.0, sum_error = 0.0;
	algo::FrameResult result;
	for (std::size_t i = 0; i < frames.size(); ++i) {
		const daemon::StoredFrame &f = frames[i];
		tracker.process(f.view(), i, f.t_ns, f.sequence, result);
		tracked += result.face;

		dlib::array2d<unsigned char> img(f.height, f.width);
		for (int y = 0; y < f.height; ++y)
			std::copy_n(f.pixels.data() + std::size_t(y) * f.width, f.width, &img[y][0]);
		dlib::array2d<unsigned char> up;
		dlib::pyramid_up(img, up, dlib::pyramid_down<2>());
		std::vector<dlib::rectangle> faces = dlib_detector(up);
		if (faces.empty())
			continue;
		++dlib_frames;
		if (!result.face) {
			ADD_FAILURE() << "frame " << i << ": dlib finds " << faces.size()
				      << " face(s), we track none";
			continue;
		}
		++dlib_frames_tracked;

		// The same face: the dlib face whose landmarks are nearest ours.
		double best = 1e9;
		for (dlib::rectangle face : faces) {
			face = dlib::pyramid_down<2>().rect_down(face);
			const dlib::full_object_detection shape = dlib_predictor(img, face);
			std::vector<algo::Point2f> points(68);
			for (int k = 0; k < 68; ++k)
				points[k] = { float(shape.part(k).x()), float(shape.part(k).y()) };
			double mean = 0.0;
			for (int k = 0; k < 68; ++k)
				mean += std::hypot(result.landmarks[k].x - points[k].x,
						   result.landmarks[k].y - points[k].y);
			mean /= 68.0;
			best = std::min(best, mean / eye_distance(points));
		}
		worst = std::max(worst, best);
		sum_error += best;
		if (best <= 0.05)
			++agreeing;
		else
			ADD_FAILURE() << "frame " << i << ": mean landmark distance to dlib's "
				      << best * 100 << "% of the eye distance";
	}
	std::printf("hamilton clip: %zu frames, we track a face in %d; dlib finds one in %d, of "
		    "which we track %d; agreement within 5%% IOD in %d (mean %.2f%%, worst %.2f%%); "
		    "%llu acquisitions, %llu losses\n",
		    frames.size(), tracked, dlib_frames, dlib_frames_tracked, agreeing,
		    dlib_frames ? 100.0 * sum_error / dlib_frames : 0.0, 100.0 * worst,
		    (unsigned long long)tracker.acquisitions(), (unsigned long long)tracker.losses());
	EXPECT_EQ(dlib_frames_tracked, dlib_frames);
	EXPECT_EQ(agreeing, dlib_frames_tracked);
	EXPECT_GE(tracked, dlib_frames);
}

int main(int argc, char **argv)
{
	if (!std::filesystem::exists(kClip)) {
		std::printf("skipped: %s is absent\n", kClip.c_str());
		return 77;
	}
	::testing::InitGoogleTest(&argc, argv);
	return RUN_ALL_TESTS();
}
