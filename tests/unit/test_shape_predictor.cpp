// Our flat, allocation-free landmark inference against dlib's
// shape_predictor on the same pixels, and the model loader's error paths.
// Needs only what Debian installs (libdlib-data, python3-matplotlib's
// sample image), not ../shared.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <new>
#include <random>
#include <string>
#include <unistd.h>
#include <vector>

#include <dlib/image_processing.h>
#include <dlib/image_processing/frontal_face_detector.h>
#include <dlib/opencv.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "algo/shape_predictor.h"
#include "daemon/landmark_model.h"
#include "tests/support/alloc_counter.h"

// operator new is counted on its own as well as through malloc, so that an
// allocation is seen even if a library routes new elsewhere.
namespace {
std::atomic<std::uint64_t> g_news{ 0 };
void *counted_new(std::size_t size)
{
	if (gazed::test::g_count_allocations)
		g_news.fetch_add(1, std::memory_order_relaxed);
	void *p = std::malloc(size ? size : 1);
	if (!p)
		throw std::bad_alloc();
	return p;
}
void *counted_new_aligned(std::size_t size, std::align_val_t alignment)
{
	if (gazed::test::g_count_allocations)
		g_news.fetch_add(1, std::memory_order_relaxed);
	void *p = nullptr;
	if (posix_memalign(&p, static_cast<std::size_t>(alignment), size ? size : 1) != 0)
		throw std::bad_alloc();
	return p;
}
} // namespace

void *operator new(std::size_t size) { return counted_new(size); }
void *operator new[](std::size_t size) { return counted_new(size); }
void *operator new(std::size_t size, const std::nothrow_t &) noexcept
{
	try {
		return counted_new(size);
	} catch (...) {
		return nullptr;
	}
}
void *operator new[](std::size_t size, const std::nothrow_t &) noexcept
{
	try {
		return counted_new(size);
	} catch (...) {
		return nullptr;
	}
}
void *operator new(std::size_t size, std::align_val_t a) { return counted_new_aligned(size, a); }
void *operator new[](std::size_t size, std::align_val_t a) { return counted_new_aligned(size, a); }
void operator delete(void *p) noexcept { std::free(p); }
void operator delete[](void *p) noexcept { std::free(p); }
void operator delete(void *p, std::size_t) noexcept { std::free(p); }
void operator delete[](void *p, std::size_t) noexcept { std::free(p); }
void operator delete(void *p, std::align_val_t) noexcept { std::free(p); }
void operator delete[](void *p, std::align_val_t) noexcept { std::free(p); }
void operator delete(void *p, std::size_t, std::align_val_t) noexcept { std::free(p); }
void operator delete[](void *p, std::size_t, std::align_val_t) noexcept { std::free(p); }

namespace {

using gazed::algo::AffineTransform2d;
using gazed::algo::GrayImageView;
using gazed::algo::Point2f;
using gazed::algo::RectI;
using gazed::algo::ShapePredictor;
using gazed::algo::ShapePredictorModel;

const char *const kModelPath = GAZED_DLIB_LANDMARK_MODEL;
const char *const kGraceHopper = "/usr/share/matplotlib/mpl-data/sample_data/grace_hopper.jpg";

// Per-point outcome of comparing with dlib.
struct Comparison {
	long points = 0;
	// dlib's point != floor(unnormalised double of our shape + 0.5): a real
	// difference in arithmetic. Must stay 0.
	long exact_mismatches = 0;
	// Our float output rounds to a neighbour of dlib's point, and only
	// because the nearest float to dlib's double lies across the .5
	// boundary (dlib rounds the double, we return the float).
	long float_output_rounding = 0;
	// Our float output differs from dlib's point in any other way. Must be 0.
	long output_mismatches = 0;
	std::string first_failure;
};

// Every double that rounds to the float value v lies in [v - ulp/2, v + ulp/2];
// dlib's rounded point must be the rounding of one of them.
bool explained_by_float_output(float value, long dlib_value)
{
	const double v = value;
	const double half_ulp_down = (v - std::nextafter(value, -INFINITY)) / 2.0;
	const double half_ulp_up = (std::nextafter(value, INFINITY) - v) / 2.0;
	const double lo = std::floor(v - half_ulp_down + 0.5);
	const double hi = std::floor(v + half_ulp_up + 0.5);
	return static_cast<double>(dlib_value) == lo || static_cast<double>(dlib_value) == hi;
}

GrayImageView view_of(const cv::Mat &grey)
{
	return { grey.data, grey.cols, grey.rows, static_cast<int>(grey.step[0]) };
}

dlib::rectangle to_dlib(const RectI &box)
{
	return dlib::rectangle(box.left, box.top, box.right, box.bottom);
}

RectI from_dlib(const dlib::rectangle &box)
{
	return { box.left(), box.top(), box.right(), box.bottom() };
}

void compare_with_dlib(const dlib::shape_predictor &reference, ShapePredictor &ours,
		       const ShapePredictorModel &model, const cv::Mat &grey, const RectI &box,
		       const std::string &label, Comparison &stats)
{
	const dlib::cv_image<unsigned char> image(grey);
	const dlib::full_object_detection expected = reference(image, to_dlib(box));

	std::vector<Point2f> points(model.num_landmarks);
	ours.predict(view_of(grey), box, points.data());
	const float *shape = ours.normalized_shape();
	const AffineTransform2d t = gazed::algo::unnormalizing_transform(model, box);

	for (int i = 0; i < model.num_landmarks; ++i) {
		const dlib::point want = expected.part(i);
		// dlib's last step, on our float shape: point_transform_affine then
		// floor(v + 0.5).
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

void report(const char *what, const Comparison &stats)
{
	std::printf("%s: %ld points compared, %ld exact mismatches, %ld 1-px differences of "
		    "the float output explained by float rounding at a .5 boundary, %ld other "
		    "differences\n",
		    what, stats.points, stats.exact_mismatches, stats.float_output_rounding,
		    stats.output_mismatches);
	EXPECT_EQ(stats.exact_mismatches, 0) << stats.first_failure;
	EXPECT_EQ(stats.output_mismatches, 0) << stats.first_failure;
	EXPECT_GT(stats.points, 0);
}

double seconds_since(std::chrono::steady_clock::time_point start)
{
	return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

// The 99 MB model, loaded once per executable: dlib's object and ours.
class ShapePredictorTest : public ::testing::Test {
protected:
	static void SetUpTestSuite()
	{
		auto start = std::chrono::steady_clock::now();
		std::string error;
		model_ = new ShapePredictorModel;
		loaded_ = gazed::daemon::load_dlib_landmark_model(kModelPath, *model_, error);
		load_error_ = error;
		std::printf("load_dlib_landmark_model: %.2f s\n", seconds_since(start));

		start = std::chrono::steady_clock::now();
		reference_ = new dlib::shape_predictor;
		dlib::deserialize(kModelPath) >> *reference_;
		std::printf("dlib::deserialize alone: %.2f s\n", seconds_since(start));
	}
	static void TearDownTestSuite()
	{
		delete model_;
		delete reference_;
		model_ = nullptr;
		reference_ = nullptr;
	}
	void SetUp() override { ASSERT_TRUE(loaded_) << load_error_; }

	static ShapePredictorModel *model_;
	static dlib::shape_predictor *reference_;
	static bool loaded_;
	static std::string load_error_;
};

ShapePredictorModel *ShapePredictorTest::model_ = nullptr;
dlib::shape_predictor *ShapePredictorTest::reference_ = nullptr;
bool ShapePredictorTest::loaded_ = false;
std::string ShapePredictorTest::load_error_;

class TempDir {
public:
	TempDir()
	{
		char pattern[] = "/tmp/gazed-test-sp-XXXXXX";
		path_ = mkdtemp(pattern) ? pattern : "";
	}
	~TempDir()
	{
		std::error_code ignored;
		if (!path_.empty())
			std::filesystem::remove_all(path_, ignored);
	}
	std::string file(const std::string &name) const { return path_ + "/" + name; }
	bool ok() const { return !path_.empty(); }

private:
	std::string path_;
};

bool write_file(const std::string &path, const std::vector<char> &bytes)
{
	std::ofstream out(path, std::ios::binary);
	out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
	return static_cast<bool>(out);
}

std::vector<char> read_prefix(const std::string &path, std::size_t bytes)
{
	std::ifstream in(path, std::ios::binary);
	std::vector<char> data(bytes);
	in.read(data.data(), static_cast<std::streamsize>(bytes));
	data.resize(static_cast<std::size_t>(in.gcount()));
	return data;
}

std::string load_error_for(const std::string &path)
{
	ShapePredictorModel model;
	std::string error;
	EXPECT_FALSE(gazed::daemon::load_dlib_landmark_model(path, model, error)) << path;
	std::printf("  %s\n", error.c_str());
	EXPECT_NE(error.find(path), std::string::npos) << error;
	return error;
}

} // namespace

TEST(LandmarkModelLoad, MissingFile)
{
	const std::string error = load_error_for("/nonexistent/gazed/landmarks.dat");
	EXPECT_NE(error.find("no such file"), std::string::npos) << error;
}

TEST(LandmarkModelLoad, EmptyFile)
{
	TempDir dir;
	ASSERT_TRUE(dir.ok());
	const std::string path = dir.file("empty.dat");
	ASSERT_TRUE(write_file(path, {}));
	const std::string error = load_error_for(path);
	EXPECT_NE(error.find("empty"), std::string::npos) << error;
}

TEST(LandmarkModelLoad, DirectoryAndUnreadableFile)
{
	TempDir dir;
	ASSERT_TRUE(dir.ok());
	const std::string sub = dir.file("model.dat");
	std::filesystem::create_directory(sub);
	std::string error = load_error_for(sub);
	EXPECT_NE(error.find("not a regular file"), std::string::npos) << error;

	if (geteuid() == 0)
		GTEST_SKIP() << "running as root: permissions do not stop reading";
	const std::string locked = dir.file("locked.dat");
	ASSERT_TRUE(write_file(locked, { 'x' }));
	std::filesystem::permissions(locked, std::filesystem::perms::none);
	error = load_error_for(locked);
	EXPECT_NE(error.find("cannot be read"), std::string::npos) << error;
}

TEST(LandmarkModelLoad, TruncatedFile)
{
	TempDir dir;
	ASSERT_TRUE(dir.ok());
	// Cut inside the first trees, and just before the end (inside the
	// feature pixel tables).
	const std::size_t size = std::filesystem::file_size(kModelPath);
	for (std::size_t keep : { std::size_t{ 1 } << 20, size - 1000 }) {
		const std::string path = dir.file("truncated.dat");
		ASSERT_TRUE(write_file(path, read_prefix(kModelPath, keep)));
		const std::string error = load_error_for(path);
		EXPECT_NE(error.find("truncated"), std::string::npos) << error;
	}
}

TEST(LandmarkModelLoad, RandomBytes)
{
	TempDir dir;
	ASSERT_TRUE(dir.ok());
	std::mt19937 rng(7);
	for (int attempt = 0; attempt < 5; ++attempt) {
		std::vector<char> bytes(1 << 16);
		for (char &b : bytes)
			b = static_cast<char>(rng());
		const std::string path = dir.file("random.dat");
		ASSERT_TRUE(write_file(path, bytes));
		const std::string error = load_error_for(path);
		EXPECT_NE(error.find("not a dlib shape predictor"), std::string::npos) << error;
	}
}

TEST(LandmarkModelLoad, NonUniformDepth)
{
	// A tiny valid dlib predictor whose second tree is one level deeper.
	dlib::matrix<float, 0, 1> initial(4);
	initial = 0.2f, 0.3f, 0.8f, 0.7f;
	auto tree = [](int depth) {
		dlib::impl::regression_tree t;
		const int leaves = 1 << depth;
		t.splits.resize(leaves - 1);
		for (auto &s : t.splits) {
			s.idx1 = 0;
			s.idx2 = 1;
			s.thresh = 0.5f;
		}
		t.leaf_values.assign(leaves, dlib::zeros_matrix<float>(4, 1));
		return t;
	};
	std::vector<std::vector<dlib::impl::regression_tree>> forests(1);
	forests[0].push_back(tree(2));
	forests[0].push_back(tree(3));
	std::vector<std::vector<dlib::vector<float, 2>>> pixels(1);
	pixels[0] = { dlib::vector<float, 2>(0.1f, 0.2f), dlib::vector<float, 2>(0.9f, 0.5f) };
	const dlib::shape_predictor odd(initial, forests, pixels);

	TempDir dir;
	ASSERT_TRUE(dir.ok());
	const std::string path = dir.file("odd.dat");
	dlib::serialize(path) << odd;
	const std::string error = load_error_for(path);
	EXPECT_NE(error.find("non-uniform depth"), std::string::npos) << error;

	// The same trees at one depth load, and agree with dlib.
	forests[0][1] = tree(2);
	const dlib::shape_predictor even(initial, forests, pixels);
	ShapePredictorModel model;
	std::string flatten_error;
	ASSERT_TRUE(gazed::daemon::flatten_shape_predictor(even, model, flatten_error))
		<< flatten_error;
	EXPECT_EQ(model.num_landmarks, 2);
	EXPECT_EQ(model.splits_per_tree, 3);
	EXPECT_EQ(model.features_per_cascade, 2);
}

TEST_F(ShapePredictorTest, ModelShapeAndFlattenAgree)
{
	const ShapePredictorModel &m = *model_;
	std::printf("model: %d landmarks, %d cascades x %d trees, %d splits and %d leaves per "
		    "tree, %d feature pixels per cascade, %.1f MB of leaves\n",
		    m.num_landmarks, m.num_cascades, m.trees_per_cascade, m.splits_per_tree,
		    m.leaves_per_tree, m.features_per_cascade,
		    m.leaf_values.size() * sizeof(float) / 1e6);
	EXPECT_EQ(m.num_landmarks, 68);
	EXPECT_EQ(static_cast<unsigned long>(m.num_landmarks), reference_->num_parts());
	EXPECT_EQ(static_cast<unsigned long>(m.num_cascades) * m.trees_per_cascade *
			  m.leaves_per_tree,
		  reference_->num_features());

	ShapePredictorModel flat;
	std::string error;
	ASSERT_TRUE(gazed::daemon::flatten_shape_predictor(*reference_, flat, error)) << error;
	EXPECT_EQ(flat.initial_shape, m.initial_shape);
	EXPECT_EQ(flat.anchor_idx, m.anchor_idx);
	EXPECT_EQ(flat.leaf_values, m.leaf_values);
	ASSERT_EQ(flat.splits.size(), m.splits.size());
	for (std::size_t i = 0; i < flat.splits.size(); ++i) {
		ASSERT_EQ(flat.splits[i].idx1, m.splits[i].idx1);
		ASSERT_EQ(flat.splits[i].idx2, m.splits[i].idx2);
		ASSERT_EQ(flat.splits[i].thresh, m.splits[i].thresh);
	}
}

TEST_F(ShapePredictorTest, ValidateCatchesCorruption)
{
	std::string error;
	ASSERT_TRUE(model_->validate(error)) << error;

	ShapePredictorModel bad = *model_;
	bad.splits[12345].idx2 = static_cast<std::uint16_t>(bad.features_per_cascade);
	EXPECT_FALSE(bad.validate(error));
	std::printf("  %s\n", error.c_str());
	EXPECT_NE(error.find("feature pixel"), std::string::npos) << error;
	ShapePredictor predictor;
	EXPECT_FALSE(predictor.configure(bad, error));
	EXPECT_FALSE(predictor.configured());
	bad.splits[12345] = model_->splits[12345];

	bad.anchor_idx[777] = static_cast<std::uint16_t>(bad.num_landmarks);
	EXPECT_FALSE(bad.validate(error));
	std::printf("  %s\n", error.c_str());
	EXPECT_NE(error.find("landmark"), std::string::npos) << error;
	bad.anchor_idx[777] = model_->anchor_idx[777];

	bad.splits[5].thresh = 300;
	EXPECT_FALSE(bad.validate(error));
	bad.splits[5] = model_->splits[5];

	bad.leaf_values.pop_back();
	EXPECT_FALSE(bad.validate(error));
	std::printf("  %s\n", error.c_str());
	bad.leaf_values.push_back(model_->leaf_values.back());

	bad.leaves_per_tree = 24;
	EXPECT_FALSE(bad.validate(error));
	bad.leaves_per_tree = model_->leaves_per_tree;

	EXPECT_TRUE(bad.validate(error)) << error;
}

TEST_F(ShapePredictorTest, UnnormalizingTransformIsDlibs)
{
	std::mt19937 rng(3);
	for (int i = 0; i < 20000; ++i) {
		const long left = static_cast<long>(rng() % 3000) - 1000;
		const long top = static_cast<long>(rng() % 3000) - 1000;
		const RectI box{ left, top, left + static_cast<long>(rng() % 1500),
				 top + static_cast<long>(rng() % 1500) };
		const AffineTransform2d ours = gazed::algo::unnormalizing_transform(*model_, box);
		const dlib::point_transform_affine theirs =
			dlib::impl::unnormalizing_tform(to_dlib(box));
		ASSERT_EQ(ours.m00, theirs.get_m()(0, 0));
		ASSERT_EQ(ours.m01, theirs.get_m()(0, 1));
		ASSERT_EQ(ours.m10, theirs.get_m()(1, 0));
		ASSERT_EQ(ours.m11, theirs.get_m()(1, 1));
		ASSERT_EQ(ours.b0, theirs.get_b()(0));
		ASSERT_EQ(ours.b1, theirs.get_b()(1));
	}
}

TEST_F(ShapePredictorTest, EqualsDlibOnGraceHopper)
{
	const cv::Mat colour = cv::imread(kGraceHopper, cv::IMREAD_COLOR);
	ASSERT_FALSE(colour.empty()) << "cannot read " << kGraceHopper;
	cv::Mat grey;
	cv::cvtColor(colour, grey, cv::COLOR_BGR2GRAY);

	ShapePredictor ours;
	std::string error;
	ASSERT_TRUE(ours.configure(*model_, error)) << error;
	dlib::frontal_face_detector detector = dlib::get_frontal_face_detector();

	Comparison stats;
	std::mt19937 rng(11);
	std::uniform_real_distribution<double> unit(-1.0, 1.0);
	int images = 0;
	for (double angle : { 0.0, -25.0, -12.0, 7.0, 18.0, 33.0 }) {
		cv::Mat image = grey;
		if (angle != 0.0) {
			const cv::Point2f centre(grey.cols / 2.0f, grey.rows / 2.0f);
			cv::warpAffine(grey, image, cv::getRotationMatrix2D(centre, angle, 1.0),
				       grey.size());
		}
		const std::vector<dlib::rectangle> faces =
			detector(dlib::cv_image<unsigned char>(image));
		std::printf("rotation %.0f deg: %zu faces\n", angle, faces.size());
		RectI face = faces.empty() ? RectI{ 120, 90, 400, 370 } : from_dlib(faces[0]);
		if (angle == 0.0) {
			ASSERT_FALSE(faces.empty()) << "dlib finds no face in " << kGraceHopper;
		}
		++images;
		const std::string label = "rotation " + std::to_string(angle);
		compare_with_dlib(*reference_, ours, *model_, image, face, label, stats);
		const int jitters = angle == 0.0 ? 50 : 10;
		for (int j = 0; j < jitters; ++j) {
			const double w = face.width();
			const double scale = 1.0 + 0.3 * unit(rng);
			const double cx = (face.left + face.right) / 2.0 + 0.25 * w * unit(rng);
			const double cy = (face.top + face.bottom) / 2.0 + 0.25 * w * unit(rng);
			const double half = scale * w / 2.0;
			const double aspect = 1.0 + 0.1 * unit(rng);
			const RectI box{ std::lround(cx - half), std::lround(cy - half * aspect),
					 std::lround(cx + half), std::lround(cy + half * aspect) };
			compare_with_dlib(*reference_, ours, *model_, image, box, label, stats);
		}
	}
	// Boxes reaching over the image border, where pixels read as 0.
	const RectI edges[] = { { -150, -120, 200, 230 },
				{ grey.cols - 200L, grey.rows - 180L, grey.cols + 150L,
				  grey.rows + 170L },
				{ -40, 100, 180, 320 },
				{ 5, 5, 25, 25 },
				{ 0, 0, grey.cols * 3L, grey.rows * 3L } };
	for (const RectI &box : edges)
		compare_with_dlib(*reference_, ours, *model_, grey, box, "edge", stats);
	std::printf("%d images\n", images);
	report("grace_hopper", stats);
}

TEST_F(ShapePredictorTest, PredictDoesNotAllocate)
{
	const cv::Mat colour = cv::imread(kGraceHopper, cv::IMREAD_COLOR);
	ASSERT_FALSE(colour.empty());
	cv::Mat grey;
	cv::cvtColor(colour, grey, cv::COLOR_BGR2GRAY);
	ShapePredictor ours;
	std::string error;
	ASSERT_TRUE(ours.configure(*model_, error)) << error;
	std::vector<Point2f> points(model_->num_landmarks);
	const RectI box{ 130, 100, 390, 360 };
	const GrayImageView view = view_of(grey);

	// Sanity check of the counters themselves.
	{
		gazed::test::AllocationScope scope;
		const std::uint64_t news = g_news.load();
		auto *probe = new std::vector<int>(10);
		delete probe;
		EXPECT_GE(scope.count(), 1u);
		EXPECT_GE(g_news.load() - news, 1u);
	}

	std::uint64_t mallocs = 0;
	std::uint64_t news = 0;
	{
		const std::uint64_t news_before = g_news.load();
		gazed::test::AllocationScope scope;
		for (int i = 0; i < 20; ++i) {
			ours.predict(view, box, points.data());
			const RectI next = gazed::algo::box_from_shape(*model_, points.data());
			ours.predict(view, next, points.data());
		}
		mallocs = scope.count();
		news = g_news.load() - news_before;
	}
	EXPECT_EQ(mallocs, 0u);
	EXPECT_EQ(news, 0u);
}

TEST_F(ShapePredictorTest, BoxFromShapeInvertsTheMeanShape)
{
	for (const RectI &box : { RectI{ 100, 80, 340, 320 }, RectI{ -20, 5, 60, 110 },
				  RectI{ 1000, 2000, 1399, 2299 } }) {
		const AffineTransform2d t = gazed::algo::unnormalizing_transform(*model_, box);
		std::vector<Point2f> shape(model_->num_landmarks);
		for (int i = 0; i < model_->num_landmarks; ++i) {
			const double u = model_->initial_shape[2 * i];
			const double v = model_->initial_shape[2 * i + 1];
			shape[i].x = static_cast<float>(t.m00 * u + t.m01 * v + t.b0);
			shape[i].y = static_cast<float>(t.m10 * u + t.m11 * v + t.b1);
		}
		const RectI found = gazed::algo::box_from_shape(*model_, shape.data());
		EXPECT_EQ(found.left, box.left);
		EXPECT_EQ(found.top, box.top);
		EXPECT_EQ(found.right, box.right);
		EXPECT_EQ(found.bottom, box.bottom);
	}
	std::vector<Point2f> degenerate(model_->num_landmarks, Point2f{ 5.0f, 5.0f });
	EXPECT_TRUE(gazed::algo::box_from_shape(*model_, degenerate.data()).empty());
}

TEST_F(ShapePredictorTest, TrackingFromPreviousShapeStaysClose)
{
	// Run the tracker's loop: predict, derive the next box from the shape.
	// The box should settle near the detector's.
	const cv::Mat colour = cv::imread(kGraceHopper, cv::IMREAD_COLOR);
	ASSERT_FALSE(colour.empty());
	cv::Mat grey;
	cv::cvtColor(colour, grey, cv::COLOR_BGR2GRAY);
	dlib::frontal_face_detector detector = dlib::get_frontal_face_detector();
	const std::vector<dlib::rectangle> faces = detector(dlib::cv_image<unsigned char>(grey));
	ASSERT_FALSE(faces.empty());
	const RectI face = from_dlib(faces[0]);
	ShapePredictor ours;
	std::string error;
	ASSERT_TRUE(ours.configure(*model_, error)) << error;
	std::vector<Point2f> points(model_->num_landmarks);
	RectI box = face;
	Comparison stats;
	for (int i = 0; i < 5; ++i) {
		compare_with_dlib(*reference_, ours, *model_, grey, box, "tracking", stats);
		ours.predict(view_of(grey), box, points.data());
		box = gazed::algo::box_from_shape(*model_, points.data());
		ASSERT_FALSE(box.empty());
	}
	std::printf("detector box (%ld,%ld)-(%ld,%ld), after 5 steps (%ld,%ld)-(%ld,%ld)\n",
		    face.left, face.top, face.right, face.bottom, box.left, box.top, box.right,
		    box.bottom);
	EXPECT_LT(std::abs(box.left - face.left), face.width() / 5);
	EXPECT_LT(std::abs(box.right - face.right), face.width() / 5);
	EXPECT_LT(std::abs(box.top - face.top), face.height() / 5);
	EXPECT_LT(std::abs(box.bottom - face.bottom), face.height() / 5);
	report("tracking", stats);
}
