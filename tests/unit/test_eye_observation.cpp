// The observation stage (algo/eye_observation.h, algo/eye_region.h): the
// distance transform against brute force, Canny on a known disc, the eyelid
// splines, and the whole stage with the shipped model on synthetic eyes
// with known truth (tools/eyesynth): o_eye against the rendered label, the
// mean-shift centre against the true pupil, kept edges against the true
// iris boundary, and no allocation in observe().
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <memory>
#include <string>
#include <vector>

#include "algo/eye_observation.h"
#include "algo/gaze_tracker.h"
#include "algo/splitmix.h"
#include "tests/support/alloc_counter.h"
#include "tools/eyesynth/eye_synth.h"
#include "tools/iris_model_file.h"
#include "tools/iris_training.h"

namespace {

using namespace gazed;
using algo::Point2f;

TEST(DistanceTransform, EqualsBruteForce)
{
	algo::SplitMix64 rng{ 7 };
	const int sizes[][2] = { { 1, 1 }, { 7, 3 }, { 40, 30 }, { 96, 64 }, { 128, 5 } };
	for (const auto &size : sizes) {
		const int w = size[0], h = size[1];
		for (int density : { 0, 1, 5, 30 }) {
			std::vector<std::uint8_t> seeds(w * h);
			for (auto &s : seeds)
				s = int(rng.next() % 100) < density ? 1 : 0;
			std::vector<float> dt(w * h);
			ASSERT_TRUE(algo::distance_transform(seeds.data(), w, h, dt.data()));
			const bool any = std::count(seeds.begin(), seeds.end(), 1) > 0;
			for (int y = 0; y < h; ++y)
				for (int x = 0; x < w; ++x) {
					double best = any ? 1e30 : double(w + h);
					for (int sy = 0; sy < h; ++sy)
						for (int sx = 0; sx < w; ++sx)
							if (seeds[sy * w + sx])
								best = std::min(best, std::hypot(double(x - sx), double(y - sy)));
					ASSERT_NEAR(dt[y * w + x], best, 1e-4)
						<< w << "x" << h << " density " << density << " at " << x << "," << y;
				}
		}
	}
	std::vector<std::uint8_t> seeds(129 * 2, 1);
	std::vector<float> dt(129 * 2);
	EXPECT_FALSE(algo::distance_transform(seeds.data(), 129, 2, dt.data()));
}

TEST(Canny, FindsTheRimOfADiscAndItsOutwardGradient)
{
	const int w = 60, h = 50;
	const float cx = 30.3f, cy = 24.6f, r = 11.0f;
	std::vector<float> image(w * h);
	for (int y = 0; y < h; ++y)
		for (int x = 0; x < w; ++x) {
			// Anti-aliased dark disc on a bright ground.
			const float d = std::hypot(x - cx, y - cy) - r;
			image[y * w + x] = 40.0f + 160.0f * std::clamp(d + 0.5f, 0.0f, 1.0f);
		}
	std::vector<float> gx(w * h), gy(w * h), mag(w * h);
	std::vector<std::int32_t> stack(w * h);
	std::vector<std::uint8_t> edges(w * h);
	algo::canny(image.data(), w, h, 0.1f, 0.3f, nullptr, gx.data(), gy.data(), mag.data(), stack.data(),
		    edges.data());
	int count = 0;
	for (int y = 0; y < h; ++y)
		for (int x = 0; x < w; ++x) {
			if (!edges[y * w + x])
				continue;
			++count;
			const float dx = x - cx, dy = y - cy, d = std::hypot(dx, dy);
			EXPECT_NEAR(d, r, 1.0f) << x << "," << y;
			EXPECT_GT(gx[y * w + x] * dx + gy[y * w + x] * dy, 0.0f);
		}
	// A closed one-pixel rim: about the circumference.
	EXPECT_GT(count, int(2 * M_PI * r * 0.8));
	EXPECT_LT(count, int(2 * M_PI * r * 1.6));
}

TEST(EyelidSplines, PassThroughTheLandmarksAndBoundTheEye)
{
	const std::array<Point2f, 6> lm = { { { 10, 20 }, { 16, 15 }, { 24, 14.5f }, { 31, 19 }, { 24, 24 }, { 16, 24.5f } } };
	algo::EyelidSplines s;
	ASSERT_TRUE(s.fit(lm));
	for (int i : { 1, 2 }) {
		const Point2f f = s.to_frame(lm[i]);
		EXPECT_NEAR(s.upper.at(f.x), f.y, 1e-3);
	}
	for (int i : { 4, 5 }) {
		const Point2f f = s.to_frame(lm[i]);
		EXPECT_NEAR(s.lower.at(f.x), f.y, 1e-3);
	}
	EXPECT_TRUE(s.inside({ 20, 19.5f }));
	EXPECT_FALSE(s.inside({ 20, 12 }));
	EXPECT_FALSE(s.inside({ 20, 27 }));
	EXPECT_FALSE(s.inside({ 8, 20 }));
	// The lid points are 9.5-10.5 px apart; the splines bulge a little between.
	EXPECT_GT(s.max_opening, 9.0f);
	EXPECT_LT(s.max_opening, 12.5f);
	std::array<Point2f, 6> degenerate{};
	EXPECT_FALSE(s.fit(degenerate));
}

TEST(ReferenceSimilarity, RecoversAKnownTransform)
{
	const float scale = 1.4f, angle = 0.2f;
	algo::Similarity2f truth{ scale * std::cos(angle), scale * std::sin(angle), 50.0f, 30.0f };
	std::array<Point2f, 6> lm;
	for (int i = 0; i < 6; ++i)
		lm[i] = truth.apply(algo::kReferenceEye[i]);
	lm[1].y -= 5.0f;	// upper lid: not used
	const algo::Similarity2f s = algo::reference_similarity(lm);
	EXPECT_NEAR(s.a, truth.a, 1e-4);
	EXPECT_NEAR(s.b, truth.b, 1e-4);
	EXPECT_NEAR(s.tx, truth.tx, 1e-3);
	EXPECT_NEAR(s.ty, truth.ty, 1e-3);
}

// The shipped model and a configured observer.
struct Shipped {
	algo::ForestModel model;
	algo::EyeObserverConfig config;
	algo::EyeObserver observer;
	std::string error;
	bool ok = false;

	Shipped()
	{
		ok = load_iris_model(default_iris_model_path(GAZED_SOURCE_DIR), model, config, error) &&
		     observer.configure(model, config, error);
	}
};

Shipped &shipped()
{
	static Shipped s;
	return s;
}

// Open, visible-pupil eyes at webcam-to-photo widths, another seed than the
// trainer's.
std::vector<eyesynth::EyeSample> open_eyes(int count, std::uint64_t seed, double min_width = 24.0,
					   double max_width = 60.0)
{
	eyesynth::EyeSynthParams params;
	params.eye_width_min_px = min_width;
	params.eye_width_max_px = max_width;
	params.closed_fraction = 0.0;
	params.half_fraction = 0.0;
	eyesynth::EyeSynth synth(seed, params);
	std::vector<eyesynth::EyeSample> eyes;
	eyesynth::EyeSample sample;
	while (int(eyes.size()) < count) {
		if (!synth.next(sample))
			break;
		if (sample.pupil_visible && !sample.closed && sample.openness > 0.6)
			eyes.push_back(sample);
	}
	return eyes;
}

TEST(EyeRegion, MaskHoldsTheRenderedIris)
{
	algo::EyePreprocessor prep;
	std::string error;
	ASSERT_TRUE(prep.configure({}, error)) << error;
	auto obs = std::make_unique<algo::EyeObservation>();
	long label_pixels = 0, label_inside = 0, mask_pixels = 0, mask_label = 0;
	for (const auto &eye : open_eyes(60, 4242)) {
		// True landmarks: the mask is then only as wrong as the splines.
		ASSERT_TRUE(prep.prepare(eye.image.view(), eye.landmarks_true, eye.side, *obs));
		for (int y = 0; y < obs->roi_height; ++y)
			for (int x = 0; x < obs->roi_width; ++x) {
				const int label = iris_training::label_at(eye, *obs, x, y);
				const bool in = obs->eye_mask[y * obs->roi_width + x];
				label_pixels += label;
				label_inside += label && in;
				mask_pixels += in;
				mask_label += label && in;
			}
	}
	ASSERT_GT(label_pixels, 1000);
	// The splines follow the drawn lids: nearly all visible iris is in o_eye,
	// and the iris takes a good part of o_eye.
	EXPECT_GT(double(label_inside) / label_pixels, 0.93);
	EXPECT_GT(double(mask_label) / mask_pixels, 0.2);
}

// Eyes narrower than the reference eye are upsampled to min_eye_width_roi:
// corner to corner the ROI eye is that wide, o_eye still holds the visible
// iris, and in the resampled pixels the iris is darker than the rest of
// o_eye (sclera, lid) as in the rendered image.
TEST(EyeRegion, SmallEyesAreUpsampledToTheMinimumWidth)
{
	algo::EyePreprocessor prep;
	std::string error;
	algo::EyeRegionConfig config;
	ASSERT_TRUE(prep.configure(config, error)) << error;
	auto obs = std::make_unique<algo::EyeObservation>();
	long label_pixels = 0, label_inside = 0;
	int iris_darker = 0, eyes = 0;
	for (const auto &eye : open_eyes(40, 777, 12.0, 20.0)) {
		ASSERT_TRUE(prep.prepare(eye.image.view(), eye.landmarks_true, eye.side, *obs));
		const auto &lm = prep.roi_landmarks();
		const float width = std::hypot(lm[3].x - lm[0].x, lm[3].y - lm[0].y);
		EXPECT_NEAR(width, config.min_eye_width_roi, 0.01f);
		EXPECT_GT(obs->roi_scale, 1.0f);
		double sum[2] = { 0.0, 0.0 };
		int count[2] = { 0, 0 };
		for (int y = 0; y < obs->roi_height; ++y)
			for (int x = 0; x < obs->roi_width; ++x) {
				const int label = iris_training::label_at(eye, *obs, x, y);
				const int i = y * obs->roi_width + x;
				label_pixels += label;
				label_inside += label && obs->eye_mask[i];
				if (obs->eye_mask[i]) {
					sum[label] += prep.pixels()[algo::EyePreprocessor::padded_index(x, y)];
					++count[label];
				}
			}
		++eyes;
		iris_darker += count[0] > 0 && count[1] > 0 && sum[1] / count[1] < sum[0] / count[0];
	}
	ASSERT_EQ(eyes, 40);
	EXPECT_GT(double(label_inside) / label_pixels, 0.9);
	EXPECT_GE(iris_darker, 34);
	// Eyes between the two widths keep the image's own pixels.
	config.min_eye_width_roi = 10.0f;
	ASSERT_TRUE(prep.configure(config, error)) << error;
	const auto eye = open_eyes(1, 778, 14.0, 14.5)[0];
	ASSERT_TRUE(prep.prepare(eye.image.view(), eye.landmarks_true, eye.side, *obs));
	EXPECT_EQ(obs->roi_scale, 1.0f);
	config.min_eye_width_roi = 60.0f;
	EXPECT_FALSE(prep.configure(config, error));
	EXPECT_NE(error.find("min_eye_width_roi"), std::string::npos) << error;
}

TEST(EyeObserver, PupilCentreAndEdgesOnSyntheticEyes)
{
	Shipped &s = shipped();
	ASSERT_TRUE(s.ok) << s.error;
	auto obs = std::make_unique<algo::EyeObservation>();
	std::vector<double> errors;
	long edges = 0, edges_near = 0;
	long iou_inter = 0, iou_union = 0;
	int edge_term_eyes = 0;   // enough kept edges for the gaze tracker's edge term
	for (const auto &eye : open_eyes(150, 777)) {
		ASSERT_TRUE(s.observer.observe(eye.image.view(), eye.landmarks, eye.side, *obs));
		const iris_training::EyeScore score = iris_training::score_eye(eye, *obs);
		errors.push_back(score.pupil_found ? score.pupil_error_px / eye.eye_width_px : 1.0);
		iou_inter += score.intersection;
		iou_union += score.silhouette_pixels + score.label_pixels - score.intersection;
		// The true iris boundary: label pixels next to a non-label pixel
		// inside the lids (the lid contour itself is no iris edge).
		const int w = obs->roi_width, h = obs->roi_height;
		std::vector<std::uint8_t> boundary(w * h, 0);
		for (int y = 1; y + 1 < h; ++y)
			for (int x = 1; x + 1 < w; ++x) {
				if (!iris_training::label_at(eye, *obs, x, y))
					continue;
				for (int d = 0; d < 4; ++d) {
					const int nx = x + (d == 0) - (d == 1), ny = y + (d == 2) - (d == 3);
					if (!iris_training::label_at(eye, *obs, nx, ny) &&
					    eyesynth::lid_aperture_distance(eye.landmarks_true, eye.side,
									    algo::eye_roi_to_image(*obs, { float(nx), float(ny) })) < -1.0f)
						boundary[y * w + x] = 1;
				}
			}
		std::vector<float> dt(w * h);
		ASSERT_TRUE(algo::distance_transform(boundary.data(), w, h, dt.data()));
		edge_term_eyes += obs->edge_count >= algo::GazeTrackerConfig{}.min_edge_points;
		for (int k = 0; k < obs->edge_count; ++k) {
			const Point2f p = obs->edges[k];
			++edges;
			edges_near += dt[int(p.y) * w + int(p.x)] <= 2.0f * obs->roi_scale + 0.5f;
		}
		// The edge map's DT is the distance to the kept edges.
		if (obs->edge_count > 0) {
			const Point2f p = obs->edges[0];
			EXPECT_EQ(obs->edge_distance[int(p.y) * w + int(p.x)], 0.0f);
		}
	}
	std::sort(errors.begin(), errors.end());
	const double within = double(std::count_if(errors.begin(), errors.end(), [](double e) { return e <= 0.05; })) /
			      errors.size();
	std::printf("synthetic open eyes: %zu, pupil error/eye width median %.4f, <=0.05: %.1f%%, "
		    "silhouette IoU %.3f, edges %ld, within 2 px of the iris boundary %.1f%%, "
		    "eyes with enough for the edge term %d\n",
		    errors.size(), errors[errors.size() / 2], 100.0 * within, double(iou_inter) / iou_union,
		    edges, 100.0 * edges_near / std::max(1L, edges), edge_term_eyes);
	// Floors a little below what the shipped model measures (docs/EYE_PIPELINE.md).
	EXPECT_LT(errors[errors.size() / 2], 0.09);
	EXPECT_GT(within, 0.25);
	EXPECT_GT(double(iou_inter) / iou_union, 0.45);
	// Eq. 9's band is in iris radii: with the silhouette height it kept 1205
	// edges, 41.7 % of them on the boundary (2299 and 77.2 % now).
	EXPECT_GT(edges, 150 * 12);
	EXPECT_GT(double(edges_near) / edges, 0.65);
	EXPECT_GE(edge_term_eyes, 60);   // 68 measured
}

// The limbus fit (EyeObserverConfig::limbus_fit, on by default) on the same eyes:
// its centre is nearer the true pupil than the mean-shift centre it starts
// from (measured: median 0.0506 vs 0.0599 eye widths, <= 0.05: 50.0 % vs
// 36.0 %), and it allocates nothing.
TEST(EyeObserver, LimbusFitImprovesTheCentreOnSyntheticEyes)
{
	Shipped &s = shipped();
	ASSERT_TRUE(s.ok) << s.error;
	algo::EyeObserverConfig config = s.config;
	config.limbus_fit = true;
	algo::EyeObserver observer;
	std::string error;
	ASSERT_TRUE(observer.configure(s.model, config, error)) << error;
	auto obs = std::make_unique<algo::EyeObservation>();
	const auto eyes = open_eyes(150, 777);
	std::vector<double> refined, shifted;
	int moved = 0;
	for (const auto &eye : eyes) {
		ASSERT_TRUE(observer.observe(eye.image.view(), eye.landmarks, eye.side, *obs));
		const iris_training::EyeScore a = iris_training::score_eye(eye, *obs);
		moved += obs->pupil_refined;
		obs->pupil = obs->pupil_mean_shift;
		const iris_training::EyeScore b = iris_training::score_eye(eye, *obs);
		refined.push_back(a.pupil_found ? a.pupil_error_px / eye.eye_width_px : 1.0);
		shifted.push_back(b.pupil_found ? b.pupil_error_px / eye.eye_width_px : 1.0);
	}
	std::sort(refined.begin(), refined.end());
	std::sort(shifted.begin(), shifted.end());
	std::printf("limbus fit on %d of %zu eyes: median error/eye width %.4f (mean shift %.4f)\n", moved,
		    eyes.size(), refined[refined.size() / 2], shifted[shifted.size() / 2]);
	EXPECT_GT(moved, 100);
	EXPECT_LT(refined[refined.size() / 2], 0.95 * shifted[shifted.size() / 2]);
	gazed::test::AllocationScope scope;
	for (int i = 0; i < 10; ++i)
		observer.observe(eyes[i].image.view(), eyes[i].landmarks, eyes[i].side, *obs);
	EXPECT_EQ(scope.count(), 0u);
}

// observe() is exactly its steps (guards the noipa work-around in classify()).
TEST(EyeObserver, ObserveEqualsItsSteps)
{
	Shipped &s = shipped();
	ASSERT_TRUE(s.ok) << s.error;
	auto a = std::make_unique<algo::EyeObservation>();
	auto b = std::make_unique<algo::EyeObservation>();
	for (const auto &eye : open_eyes(5, 1234)) {
		ASSERT_TRUE(s.observer.observe(eye.image.view(), eye.landmarks, eye.side, *a));
		ASSERT_TRUE(s.observer.prepare(eye.image.view(), eye.landmarks, eye.side, *b));
		s.observer.classify(*b);
		s.observer.find_pupil(*b);
		s.observer.find_edges(*b);
		const int n = a->roi_width * a->roi_height;
		long sum = 0;
		for (int i = 0; i < n; ++i) {
			ASSERT_EQ(a->iris_probability_q16[i], b->iris_probability_q16[i]) << i;
			ASSERT_EQ(a->silhouette[i], b->silhouette[i]) << i;
			sum += a->iris_probability_q16[i];
		}
		EXPECT_GT(sum, 0);
		EXPECT_EQ(a->edge_count, b->edge_count);
	}
}

TEST(EyeObserver, ObserveAllocatesNothing)
{
	Shipped &s = shipped();
	ASSERT_TRUE(s.ok) << s.error;
	const auto eyes = open_eyes(10, 99);
	auto obs = std::make_unique<algo::EyeObservation>();
	int valid = 0;
	gazed::test::AllocationScope scope;
	for (const auto &eye : eyes)
		valid += s.observer.observe(eye.image.view(), eye.landmarks, eye.side, *obs);
	EXPECT_EQ(scope.count(), 0u);
	EXPECT_EQ(valid, 10);
}

TEST(EyeObserver, RejectsDegenerateEyesAndMismatchedModels)
{
	Shipped &s = shipped();
	ASSERT_TRUE(s.ok) << s.error;
	auto obs = std::make_unique<algo::EyeObservation>();
	std::vector<std::uint8_t> pixels(100 * 100, 128);
	const algo::GrayImageView image{ pixels.data(), 100, 100, 100 };
	std::array<Point2f, 6> collapsed;
	collapsed.fill({ 50, 50 });
	EXPECT_FALSE(s.observer.observe(image, collapsed, algo::EyeSide::Right, *obs));
	EXPECT_FALSE(obs->valid);
	std::array<Point2f, 6> outside = { { { 500, 50 }, { 505, 46 }, { 510, 46 }, { 515, 50 }, { 510, 53 }, { 505, 53 } } };
	EXPECT_FALSE(s.observer.observe(image, outside, algo::EyeSide::Right, *obs));

	algo::EyeObserver other;
	algo::EyeObserverConfig config = s.config;
	config.features.num_features = s.model.num_features + 1;
	std::string error;
	EXPECT_FALSE(other.configure(s.model, config, error));
	EXPECT_NE(error.find("features"), std::string::npos) << error;
	config = s.config;
	config.silhouette_threshold = 1.5f;
	EXPECT_FALSE(other.configure(s.model, config, error));
	EXPECT_NE(error.find("silhouette_threshold"), std::string::npos) << error;
}

} // namespace
