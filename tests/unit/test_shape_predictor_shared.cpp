// Our landmark inference against dlib's on real faces from ../shared/data:
// the pupils-dev photos and every 5th frame of the Hamilton clip, at every
// face dlib's detector finds (and a few jittered boxes around each). Skips
// (exit 77) where the data is absent.
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <random>
#include <string>
#include <vector>

#include <dlib/image_processing.h>
#include <dlib/image_processing/frontal_face_detector.h>
#include <dlib/opencv.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "algo/shape_predictor.h"
#include "daemon/landmark_model.h"

namespace {

using gazed::algo::AffineTransform2d;
using gazed::algo::GrayImageView;
using gazed::algo::Point2f;
using gazed::algo::RectI;
using gazed::algo::ShapePredictor;
using gazed::algo::ShapePredictorModel;

const std::string kPhotos = GAZED_SHARED_DATA "/pupils-dev";
const std::string kVideo = GAZED_SHARED_DATA "/video/short_hamilton_clip.mp4";
constexpr int kVideoStep = 5;
constexpr int kJitters = 4;

struct Comparison {
	long faces = 0;
	long points = 0;
	// dlib's point != floor(unnormalised double of our shape + 0.5). Must be 0.
	long exact_mismatches = 0;
	// Our float output rounds to a neighbour of dlib's point only because the
	// nearest float to dlib's double lies across a .5 boundary.
	long float_output_rounding = 0;
	// Any other difference of our float output. Must be 0.
	long output_mismatches = 0;
	std::string first_failure;
};

// Every double that rounds to the float value lies within half an ulp of it;
// dlib's point must be the rounding of one of them.
bool explained_by_float_output(float value, long dlib_value)
{
	const double v = value;
	const double lo = std::floor(v - (v - std::nextafter(value, -INFINITY)) / 2.0 + 0.5);
	const double hi = std::floor(v + (std::nextafter(value, INFINITY) - v) / 2.0 + 0.5);
	return static_cast<double>(dlib_value) == lo || static_cast<double>(dlib_value) == hi;
}

void compare_with_dlib(const dlib::shape_predictor &reference, ShapePredictor &ours,
		       const ShapePredictorModel &model, const cv::Mat &grey, const RectI &box,
		       const std::string &label, Comparison &stats)
{
	const dlib::cv_image<unsigned char> image(grey);
	const dlib::full_object_detection expected =
		reference(image, dlib::rectangle(box.left, box.top, box.right, box.bottom));
	std::vector<Point2f> points(model.num_landmarks);
	const GrayImageView view{ grey.data, grey.cols, grey.rows, static_cast<int>(grey.step[0]) };
	ours.predict(view, box, points.data());
	const float *shape = ours.normalized_shape();
	const AffineTransform2d t = gazed::algo::unnormalizing_transform(model, box);
	for (int i = 0; i < model.num_landmarks; ++i) {
		const dlib::point want = expected.part(i);
		double mx = t.m00 * shape[2 * i];
		mx += t.m01 * shape[2 * i + 1];
		double my = t.m10 * shape[2 * i];
		my += t.m11 * shape[2 * i + 1];
		const long exact_x = static_cast<long>(std::floor(mx + t.b0 + 0.5));
		const long exact_y = static_cast<long>(std::floor(my + t.b1 + 0.5));
		const long out_x = static_cast<long>(std::floor(points[i].x + 0.5));
		const long out_y = static_cast<long>(std::floor(points[i].y + 0.5));
		++stats.points;
		char where[256];
		std::snprintf(where, sizeof(where),
			      "%s box (%ld,%ld)-(%ld,%ld) landmark %d: dlib (%ld,%ld), ours "
			      "(%.6f,%.6f)",
			      label.c_str(), box.left, box.top, box.right, box.bottom, i, want.x(),
			      want.y(), points[i].x, points[i].y);
		if (exact_x != want.x() || exact_y != want.y()) {
			++stats.exact_mismatches;
			if (stats.first_failure.empty())
				stats.first_failure = where;
		}
		if (out_x != want.x() || out_y != want.y()) {
			if (explained_by_float_output(points[i].x, want.x()) &&
			    explained_by_float_output(points[i].y, want.y())) {
				++stats.float_output_rounding;
			} else {
				++stats.output_mismatches;
				if (stats.first_failure.empty())
					stats.first_failure = where;
			}
		}
	}
}

// The detector's faces, each also with a few shifted and scaled boxes.
void compare_faces(const dlib::shape_predictor &reference, ShapePredictor &ours,
		   const ShapePredictorModel &model, dlib::frontal_face_detector &detector,
		   const cv::Mat &grey, const std::string &label, std::mt19937 &rng,
		   Comparison &stats)
{
	const std::vector<dlib::rectangle> faces = detector(dlib::cv_image<unsigned char>(grey));
	std::uniform_real_distribution<double> unit(-1.0, 1.0);
	for (const dlib::rectangle &face : faces) {
		++stats.faces;
		const RectI box{ face.left(), face.top(), face.right(), face.bottom() };
		compare_with_dlib(reference, ours, model, grey, box, label, stats);
		for (int j = 0; j < kJitters; ++j) {
			const double w = static_cast<double>(box.width());
			const double half = (1.0 + 0.2 * unit(rng)) * w / 2.0;
			const double cx = (box.left + box.right) / 2.0 + 0.15 * w * unit(rng);
			const double cy = (box.top + box.bottom) / 2.0 + 0.15 * w * unit(rng);
			const RectI jittered{ std::lround(cx - half), std::lround(cy - half),
					      std::lround(cx + half), std::lround(cy + half) };
			compare_with_dlib(reference, ours, model, grey, jittered, label, stats);
		}
	}
}

void report(const char *what, const Comparison &stats)
{
	std::printf("%s: %ld faces, %ld points compared, %ld exact mismatches, %ld 1-px "
		    "differences of the float output explained by float rounding at a .5 "
		    "boundary, %ld other differences\n",
		    what, stats.faces, stats.points, stats.exact_mismatches,
		    stats.float_output_rounding, stats.output_mismatches);
	EXPECT_EQ(stats.exact_mismatches, 0) << stats.first_failure;
	EXPECT_EQ(stats.output_mismatches, 0) << stats.first_failure;
	EXPECT_GT(stats.faces, 0);
}

class SharedDataTest : public ::testing::Test {
protected:
	static void SetUpTestSuite()
	{
		const auto start = std::chrono::steady_clock::now();
		model_ = new ShapePredictorModel;
		std::string error;
		loaded_ = gazed::daemon::load_dlib_landmark_model(GAZED_DLIB_LANDMARK_MODEL,
								  *model_, error);
		load_error_ = error;
		reference_ = new dlib::shape_predictor;
		dlib::deserialize(GAZED_DLIB_LANDMARK_MODEL) >> *reference_;
		std::printf("models loaded in %.2f s\n",
			    std::chrono::duration<double>(std::chrono::steady_clock::now() -
							  start)
				    .count());
	}
	static void TearDownTestSuite()
	{
		delete model_;
		delete reference_;
	}
	void SetUp() override
	{
		ASSERT_TRUE(loaded_) << load_error_;
		ASSERT_TRUE(predictor_.configure(*model_, load_error_)) << load_error_;
	}

	static ShapePredictorModel *model_;
	static dlib::shape_predictor *reference_;
	static bool loaded_;
	static std::string load_error_;
	ShapePredictor predictor_;
	dlib::frontal_face_detector detector_ = dlib::get_frontal_face_detector();
};

ShapePredictorModel *SharedDataTest::model_ = nullptr;
dlib::shape_predictor *SharedDataTest::reference_ = nullptr;
bool SharedDataTest::loaded_ = false;
std::string SharedDataTest::load_error_;

} // namespace

TEST_F(SharedDataTest, PupilsDevPhotos)
{
	std::vector<std::filesystem::path> photos;
	for (const auto &entry : std::filesystem::directory_iterator(kPhotos))
		if (entry.path().extension() == ".jpg")
			photos.push_back(entry.path());
	std::sort(photos.begin(), photos.end());
	ASSERT_FALSE(photos.empty()) << "no .jpg in " << kPhotos;

	Comparison stats;
	std::mt19937 rng(5);
	for (const std::filesystem::path &photo : photos) {
		const cv::Mat colour = cv::imread(photo.string(), cv::IMREAD_COLOR);
		ASSERT_FALSE(colour.empty()) << "cannot read " << photo;
		cv::Mat grey;
		cv::cvtColor(colour, grey, cv::COLOR_BGR2GRAY);
		compare_faces(*reference_, predictor_, *model_, detector_, grey,
			      photo.filename().string(), rng, stats);
	}
	std::printf("%zu photos\n", photos.size());
	report("pupils-dev", stats);
}

TEST_F(SharedDataTest, HamiltonClipFrames)
{
	cv::VideoCapture video(kVideo);
	ASSERT_TRUE(video.isOpened()) << "cannot open " << kVideo;
	Comparison stats;
	std::mt19937 rng(9);
	cv::Mat frame;
	cv::Mat grey;
	int index = 0;
	int used = 0;
	while (video.read(frame)) {
		if (index % kVideoStep == 0) {
			cv::cvtColor(frame, grey, cv::COLOR_BGR2GRAY);
			compare_faces(*reference_, predictor_, *model_, detector_, grey,
				      "frame " + std::to_string(index), rng, stats);
			++used;
		}
		++index;
	}
	std::printf("%d frames read, %d compared\n", index, used);
	ASSERT_GT(used, 0);
	report("short_hamilton_clip", stats);
}

int main(int argc, char **argv)
{
	if (!std::filesystem::is_directory(kPhotos) || !std::filesystem::exists(kVideo)) {
		std::printf("skipped: shared data absent (%s or %s not found)\n", kPhotos.c_str(),
			    kVideo.c_str());
		std::exit(77);
	}
	::testing::InitGoogleTest(&argc, argv);
	return RUN_ALL_TESTS();
}
