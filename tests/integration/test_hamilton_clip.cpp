// Replays the real clip ../shared/data/video/short_hamilton_clip.mp4 and
// checks the tracker against dlib's own detector + predictor: wherever dlib
// finds a face, we track one (every such frame), and our 68 points lie within
// 5% of the interocular distance of dlib's (mean over the points) for the
// same face.
//
// The 5% holds in most frames, not all: dlib's detector box jumps between
// pyramid scales from frame to frame (53 -> 44 -> 53 px on one face), and
// dlib's own landmarks move with it; the tracker keeps a steady box. The test
// measures that floor too (dlib on this frame from the previous frame's box
// against dlib from this frame's box) and asserts the agreement we measured,
// so that a regression fails. Skipped (exit 77) where the clip is absent.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

#include <dlib/image_processing.h>
#include <dlib/image_processing/frontal_face_detector.h>
#include <gtest/gtest.h>

#include "daemon/frame_processor.h"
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

	// The tracker as the daemon runs it, with its defaults.
	daemon::FrameProcessor processor;
	ASSERT_TRUE(processor.configure(daemon::FrameProcessorConfig{}, model, frames[0].width,
					frames[0].height, error))
		<< error;
	const algo::Tracker &tracker = processor.tracker();

	int tracked = 0, dlib_frames = 0, dlib_frames_tracked = 0, agreeing = 0;
	// dlib against itself: this frame's landmarks from the previous frame's
	// detector box versus from this frame's box, the floor any tracker that
	// does not detect in every frame is measured against.
	int self_pairs = 0, self_agreeing = 0;
	double self_sum = 0.0;
	std::vector<dlib::rectangle> previous_faces;
	std::vector<double> errors;
	double worst = 0.0, sum_error = 0.0;
	algo::FrameResult result;
	for (std::size_t i = 0; i < frames.size(); ++i) {
		const daemon::StoredFrame &f = frames[i];
		processor.process(f.view(), i, f.t_ns, f.sequence, result);
		tracked += result.face;

		dlib::array2d<unsigned char> img(f.height, f.width);
		for (int y = 0; y < f.height; ++y)
			std::copy_n(f.pixels.data() + std::size_t(y) * f.width, f.width, &img[y][0]);
		dlib::array2d<unsigned char> up;
		dlib::pyramid_up(img, up, dlib::pyramid_down<2>());
		std::vector<dlib::rectangle> faces = dlib_detector(up);
		for (auto &face : faces)
			face = dlib::pyramid_down<2>().rect_down(face);
		if (faces.size() == 1 && previous_faces.size() == 1) {
			const dlib::full_object_detection now = dlib_predictor(img, faces[0]);
			const dlib::full_object_detection before = dlib_predictor(img, previous_faces[0]);
			std::vector<algo::Point2f> points(68);
			double mean = 0.0;
			for (int k = 0; k < 68; ++k) {
				points[k] = { float(now.part(k).x()), float(now.part(k).y()) };
				mean += std::hypot(double(now.part(k).x() - before.part(k).x()),
						   double(now.part(k).y() - before.part(k).y()));
			}
			const double e = mean / 68.0 / eye_distance(points);
			++self_pairs;
			self_agreeing += e <= 0.05;
			self_sum += e;
		}
		previous_faces = faces;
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
		dlib::rectangle best_face;
		for (const dlib::rectangle &face : faces) {
			const dlib::full_object_detection shape = dlib_predictor(img, face);
			std::vector<algo::Point2f> points(68);
			for (int k = 0; k < 68; ++k)
				points[k] = { float(shape.part(k).x()), float(shape.part(k).y()) };
			double mean = 0.0;
			for (int k = 0; k < 68; ++k)
				mean += std::hypot(result.landmarks[k].x - points[k].x,
						   result.landmarks[k].y - points[k].y);
			mean /= 68.0;
			if (mean / eye_distance(points) < best) {
				best = mean / eye_distance(points);
				best_face = face;
			}
		}
		if (std::getenv("GAZED_DEBUG_HAMILTON"))
			std::printf("debug %zu: err %.1f%% ours [%ld %ld %ld %ld] w %ld dlib [%ld %ld %ld %ld] w %ld faces %zu q %.2f %s\n",
				    i, best * 100, result.face_box.left, result.face_box.top,
				    result.face_box.right, result.face_box.bottom, result.face_box.width(),
				    best_face.left(), best_face.top(), best_face.right(), best_face.bottom(),
				    best_face.width(), faces.size(), result.fit_quality,
				    result.state == algo::TrackState::Acquired ? "acq" : "trk");
		worst = std::max(worst, best);
		sum_error += best;
		errors.push_back(best);
		if (best <= 0.05)
			++agreeing;
	}
	std::printf("hamilton clip: %zu frames, we track a face in %d; dlib finds one in %d, of "
		    "which we track %d; agreement within 5%% IOD in %d (mean %.2f%%, worst %.2f%%); "
		    "%llu acquisitions, %llu losses\n",
		    frames.size(), tracked, dlib_frames, dlib_frames_tracked, agreeing,
		    dlib_frames ? 100.0 * sum_error / dlib_frames : 0.0, 100.0 * worst,
		    (unsigned long long)tracker.acquisitions(), (unsigned long long)tracker.losses());
	std::printf("dlib against itself (previous frame's box): within 5%% IOD in %d of %d frames, "
		    "mean %.2f%%\n", self_agreeing, self_pairs, self_pairs ? 100.0 * self_sum / self_pairs : 0.0);
	std::sort(errors.begin(), errors.end());
	const double median = errors.empty() ? 1.0 : errors[errors.size() / 2];
	std::printf("agreement: median %.2f%% IOD, within 5%% in %d of %d frames (%.0f%%)\n",
		    100.0 * median, agreeing, dlib_frames_tracked,
		    dlib_frames_tracked ? 100.0 * agreeing / dlib_frames_tracked : 0.0);
	EXPECT_EQ(dlib_frames_tracked, dlib_frames);
	EXPECT_GE(tracked, dlib_frames);
	EXPECT_LE(median, 0.05);
	EXPECT_GE(agreeing, dlib_frames_tracked * 60 / 100);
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
