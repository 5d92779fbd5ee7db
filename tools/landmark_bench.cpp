// gazed-landmark-bench [-n calls] [image]: times dlib's shape_predictor and
// ours on the same grey image and face box, in the same process, and checks
// that the rounded points agree.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include <dlib/image_processing.h>
#include <dlib/image_processing/frontal_face_detector.h>
#include <dlib/opencv.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "algo/shape_predictor.h"
#include "daemon/landmark_model.h"

namespace {

const char *const kDefaultImage = "/usr/share/matplotlib/mpl-data/sample_data/grace_hopper.jpg";
constexpr int kRounds = 5;

// Using the results keeps the timed loops from being optimised away.
volatile long g_sink = 0;

using Clock = std::chrono::steady_clock;

double ms_since(Clock::time_point start)
{
	return std::chrono::duration<double, std::milli>(Clock::now() - start).count();
}

int usage()
{
	std::fprintf(stderr, "usage: gazed-landmark-bench [-n calls] [-m model.dat] [image]\n");
	return 2;
}

} // namespace

int main(int argc, char **argv)
{
	std::string image_path = kDefaultImage;
	std::string model_path = GAZED_DLIB_LANDMARK_MODEL;
	int calls = 200;
	for (int i = 1; i < argc; ++i) {
		if (!std::strcmp(argv[i], "-n") && i + 1 < argc)
			calls = std::max(1, std::atoi(argv[++i]));
		else if (!std::strcmp(argv[i], "-m") && i + 1 < argc)
			model_path = argv[++i];
		else if (argv[i][0] == '-')
			return usage();
		else
			image_path = argv[i];
	}

	const cv::Mat colour = cv::imread(image_path, cv::IMREAD_COLOR);
	if (colour.empty()) {
		std::fprintf(stderr, "gazed-landmark-bench: cannot read image %s\n",
			     image_path.c_str());
		return 1;
	}
	cv::Mat grey;
	cv::cvtColor(colour, grey, cv::COLOR_BGR2GRAY);

	Clock::time_point start = Clock::now();
	gazed::algo::ShapePredictorModel model;
	std::string error;
	if (!gazed::daemon::load_dlib_landmark_model(model_path, model, error)) {
		std::fprintf(stderr, "gazed-landmark-bench: %s\n", error.c_str());
		return 1;
	}
	const double our_load_ms = ms_since(start);
	start = Clock::now();
	dlib::shape_predictor reference;
	try {
		dlib::deserialize(model_path) >> reference;
	} catch (const std::exception &e) {
		std::fprintf(stderr, "gazed-landmark-bench: dlib: %s\n", e.what());
		return 1;
	}
	const double dlib_load_ms = ms_since(start);
	std::printf("model load: ours %.0f ms, dlib %.0f ms\n", our_load_ms, dlib_load_ms);

	gazed::algo::ShapePredictor ours;
	if (!ours.configure(model, error)) {
		std::fprintf(stderr, "gazed-landmark-bench: %s\n", error.c_str());
		return 1;
	}

	const dlib::cv_image<unsigned char> dlib_image(grey);
	dlib::frontal_face_detector detector = dlib::get_frontal_face_detector();
	const std::vector<dlib::rectangle> faces = detector(dlib_image);
	dlib::rectangle face;
	if (faces.empty()) {
		const long side = std::min(grey.cols, grey.rows) / 2;
		face = dlib::rectangle(grey.cols / 2 - side / 2, grey.rows / 2 - side / 2,
				       grey.cols / 2 + side / 2, grey.rows / 2 + side / 2);
		std::printf("no face found: using the centre box\n");
	}
	else {
		face = faces[0];
	}
	const gazed::algo::RectI box{ face.left(), face.top(), face.right(), face.bottom() };
	const gazed::algo::GrayImageView view{ grey.data, grey.cols, grey.rows,
					       static_cast<int>(grey.step[0]) };
	std::printf("image %s %dx%d, box (%ld,%ld)-(%ld,%ld), %d calls x %d rounds\n",
		    image_path.c_str(), grey.cols, grey.rows, box.left, box.top, box.right,
		    box.bottom, calls, kRounds);

	std::vector<gazed::algo::Point2f> points(model.num_landmarks);
	dlib::full_object_detection expected = reference(dlib_image, face);
	ours.predict(view, box, points.data());
	int differing = 0;
	for (int i = 0; i < model.num_landmarks; ++i) {
		if (std::floor(points[i].x + 0.5) != expected.part(i).x() ||
		    std::floor(points[i].y + 0.5) != expected.part(i).y())
			++differing;
	}
	std::printf("rounded points differing from dlib: %d of %d\n", differing,
		    model.num_landmarks);

	// Alternate rounds so both see the same machine load; keep each side's
	// best round (other processes share the cores).
	double best_ours = 1e30;
	double best_dlib = 1e30;
	long checksum = 0;
	for (int round = 0; round < kRounds; ++round) {
		start = Clock::now();
		for (int i = 0; i < calls; ++i) {
			ours.predict(view, box, points.data());
			checksum += static_cast<long>(points[i % model.num_landmarks].x);
		}
		const double ours_ms = ms_since(start) / calls;
		start = Clock::now();
		for (int i = 0; i < calls; ++i) {
			expected = reference(dlib_image, face);
			checksum += expected.part(i % expected.num_parts()).x();
		}
		const double dlib_ms = ms_since(start) / calls;
		std::printf("  round %d: ours %.3f ms/call, dlib %.3f ms/call\n", round, ours_ms,
			    dlib_ms);
		best_ours = std::min(best_ours, ours_ms);
		best_dlib = std::min(best_dlib, dlib_ms);
	}
	std::printf("landmarks: ours %.3f ms/call, dlib %.3f ms/call, ratio %.3f\n", best_ours,
		    best_dlib, best_ours / best_dlib);
	g_sink = checksum;
	return 0;
}
