// The iris/pupil pixel classifier (algo/iris_classifier.h): its feature
// layout and parameters, the model file as the observer loads it (truncated,
// corrupt, wrong kind, missing or mismatched parameters are clear errors),
// the left eye's mirrored offsets, and the shipped model's pixel accuracy on
// held-out synthetic eyes.
#include <gtest/gtest.h>

#include <cstdio>
#include <fstream>
#include <iterator>
#include <memory>
#include <string>
#include <vector>

#include "algo/eye_observation.h"
#include "algo/iris_classifier.h"
#include "daemon/forest_file.h"
#include "tests/support/run_command.h"
#include "tools/eyesynth/eye_synth.h"
#include "tools/iris_model_file.h"
#include "tools/iris_training.h"

namespace {

using namespace gazed;
using algo::Point2f;

TEST(IrisFeatureLayout, DeterministicInsideThePatch)
{
	algo::IrisFeatureParams params;
	params.num_features = 500;
	algo::IrisFeatureLayout a, b, c;
	std::string error;
	ASSERT_TRUE(a.generate(params, error)) << error;
	ASSERT_TRUE(b.generate(params, error)) << error;
	params.layout_seed += 1;
	ASSERT_TRUE(c.generate(params, error)) << error;
	EXPECT_EQ(a.offsets, b.offsets);
	EXPECT_NE(a.offsets, c.offsets);
	for (const auto &o : a.offsets) {
		for (int v : o)
			EXPECT_LE(std::abs(v), 7);
		EXPECT_FALSE(o[0] == o[2] && o[1] == o[3]);
	}
	params.patch_size = 14;
	EXPECT_FALSE(a.generate(params, error));
	EXPECT_NE(error.find("patch_size"), std::string::npos) << error;
	params.patch_size = 15;
	params.num_features = algo::kMaxIrisFeatures + 1;
	EXPECT_FALSE(a.generate(params, error));
	EXPECT_NE(error.find("num_features"), std::string::npos) << error;
}

TEST(IrisFeatureParams, RoundTripAndErrors)
{
	algo::IrisFeatureParams params;
	params.num_features = 777;
	params.layout_seed = 123456789012345ull;
	auto strings = algo::iris_params_to_strings(params);
	algo::IrisFeatureParams back;
	std::string error;
	ASSERT_TRUE(algo::iris_params_from_strings(strings, back, error)) << error;
	EXPECT_EQ(back.num_features, 777);
	EXPECT_EQ(back.layout_seed, 123456789012345ull);
	auto missing = strings;
	missing.erase("patch_size");
	EXPECT_FALSE(algo::iris_params_from_strings(missing, back, error));
	EXPECT_NE(error.find("'patch_size' is missing"), std::string::npos) << error;
	auto bad = strings;
	bad["num_features"] = "12x";
	EXPECT_FALSE(algo::iris_params_from_strings(bad, back, error));
	EXPECT_NE(error.find("num_features"), std::string::npos) << error;
	EXPECT_EQ(back.roi_min_eye_width, params.roi_min_eye_width);
	EXPECT_EQ(back.roi_max_eye_width, params.roi_max_eye_width);
	auto version = strings;
	version["layout_version"] = "3";
	EXPECT_FALSE(algo::iris_params_from_strings(version, back, error));
	EXPECT_NE(error.find("layout version 3"), std::string::npos) << error;
	// A model of layout 1 (no upsampling of small eyes, no ROI keys) is
	// refused by its version, not by a missing key.
	auto old = strings;
	old["layout_version"] = "1";
	old.erase("roi_min_eye_width");
	old.erase("roi_max_eye_width");
	EXPECT_FALSE(algo::iris_params_from_strings(old, back, error));
	EXPECT_NE(error.find("layout version 1"), std::string::npos) << error;
	EXPECT_NE(error.find("retrain"), std::string::npos) << error;
	auto crossed = strings;
	crossed["roi_min_eye_width"] = "50";
	crossed["roi_max_eye_width"] = "40";
	EXPECT_FALSE(algo::iris_params_from_strings(crossed, back, error));
	EXPECT_NE(error.find("roi_min_eye_width"), std::string::npos) << error;
}

// A small forest over 64 features, for the file tests.
algo::ForestModel small_forest()
{
	algo::TrainingSet set;
	set.num_samples = 400;
	set.num_features = 64;
	algo::SplitMix64 rng{ 3 };
	for (int i = 0; i < set.num_samples * set.num_features; ++i)
		set.features.push_back(static_cast<std::int16_t>(rng.in(-50, 50)));
	for (int i = 0; i < set.num_samples; ++i)
		set.labels.push_back(set.features[i * 64] > 0);
	algo::ForestTrainingConfig config;
	config.num_trees = 3;
	config.max_depth = 4;
	algo::ForestModel model;
	std::string error;
	EXPECT_TRUE(algo::train_forest(config, set, model, error)) << error;
	return model;
}

std::string read_bytes(const std::string &path)
{
	std::ifstream in(path, std::ios::binary);
	return { std::istreambuf_iterator<char>(in), {} };
}

void write_bytes(const std::string &path, const std::string &bytes)
{
	std::ofstream(path, std::ios::binary) << bytes;
}

TEST(IrisModelFile, LoadsAndRejectsBadFilesClearly)
{
	const algo::ForestModel model = small_forest();
	algo::IrisFeatureParams params;
	params.num_features = 64;
	const std::string dir = test::make_temp_dir();
	const std::string path = dir + "/iris.gzforest";
	std::string error;
	ASSERT_TRUE(daemon::save_forest(path, model, algo::kIrisModelKind, algo::iris_params_to_strings(params), error))
		<< error;
	algo::ForestModel loaded;
	algo::EyeObserverConfig config;
	ASSERT_TRUE(load_iris_model(path, loaded, config, error)) << error;
	EXPECT_EQ(config.features.num_features, 64);
	algo::EyeObserver observer;
	EXPECT_TRUE(observer.configure(loaded, config, error)) << error;

	const std::string bytes = read_bytes(path);
	const std::string broken = dir + "/broken.gzforest";
	write_bytes(broken, bytes.substr(0, bytes.size() / 2));
	EXPECT_FALSE(load_iris_model(broken, loaded, config, error));
	EXPECT_NE(error.find(broken), std::string::npos) << error;
	EXPECT_NE(error.find("truncated"), std::string::npos) << error;

	std::string flipped = bytes;
	flipped[bytes.size() / 2] ^= 0x10;
	write_bytes(broken, flipped);
	EXPECT_FALSE(load_iris_model(broken, loaded, config, error));
	EXPECT_NE(error.find("checksum"), std::string::npos) << error;

	EXPECT_FALSE(load_iris_model(dir + "/absent.gzforest", loaded, config, error));
	EXPECT_NE(error.find("absent.gzforest"), std::string::npos) << error;

	ASSERT_TRUE(daemon::save_forest(broken, model, "eye-close", algo::iris_params_to_strings(params), error));
	EXPECT_FALSE(load_iris_model(broken, loaded, config, error));
	EXPECT_NE(error.find("kind"), std::string::npos) << error;

	auto strings = algo::iris_params_to_strings(params);
	strings.erase("layout_seed");
	ASSERT_TRUE(daemon::save_forest(broken, model, algo::kIrisModelKind, strings, error));
	EXPECT_FALSE(load_iris_model(broken, loaded, config, error));
	EXPECT_NE(error.find("layout_seed"), std::string::npos) << error;
	EXPECT_NE(error.find(broken), std::string::npos) << error;

	params.num_features = 65;	// the forest has 64
	ASSERT_TRUE(daemon::save_forest(broken, model, algo::kIrisModelKind, algo::iris_params_to_strings(params), error));
	EXPECT_FALSE(load_iris_model(broken, loaded, config, error));
	EXPECT_NE(error.find("64 features"), std::string::npos) << error;
	std::remove(path.c_str());
	std::remove(broken.c_str());
	::rmdir(dir.c_str());
}

// A right eye and its mirror image as a left eye give the same features at
// mirrored pixels: one model serves both eyes.
TEST(IrisFeatureTable, LeftEyeIsTheMirroredRightEye)
{
	eyesynth::EyeSynthParams p;
	p.side = 0;
	p.closed_fraction = 0.0;
	p.half_fraction = 0.0;
	p.eye_width_min_px = 30.0;
	p.eye_width_max_px = 40.0;
	eyesynth::EyeSynth synth(5, p);
	eyesynth::EyeSample right;
	ASSERT_TRUE(synth.next(right));
	eyesynth::GrayImage mirrored = right.image;
	const int w = right.image.width;
	for (int y = 0; y < right.image.height; ++y)
		for (int x = 0; x < w; ++x)
			mirrored.at(x, y) = right.image.at(w - 1 - x, y);
	const auto mirror = [w](Point2f q) { return Point2f{ float(w - 1) - q.x, q.y }; };
	std::array<Point2f, 6> left_lm;
	const int order[6] = { 3, 2, 1, 0, 5, 4 };
	for (int i = 0; i < 6; ++i)
		left_lm[i] = mirror(right.landmarks[order[i]]);

	algo::IrisFeatureParams params;
	params.num_features = 256;
	algo::IrisFeatureLayout layout;
	std::string error;
	ASSERT_TRUE(layout.generate(params, error));
	algo::EyePreprocessor prep_r, prep_l;
	ASSERT_TRUE(prep_r.configure({}, error) && prep_l.configure({}, error));
	auto obs_r = std::make_unique<algo::EyeObservation>();
	auto obs_l = std::make_unique<algo::EyeObservation>();
	ASSERT_TRUE(prep_r.prepare(right.image.view(), right.landmarks, algo::EyeSide::Right, *obs_r));
	ASSERT_TRUE(prep_l.prepare(mirrored.view(), left_lm, algo::EyeSide::Left, *obs_l));
	algo::IrisFeatureTable table_r, table_l;
	table_r.map(layout, prep_r);
	table_l.map(layout, prep_l);
	std::vector<std::int16_t> fr(256), fl(256);
	int compared = 0, equal = 0;
	for (int y = 0; y < obs_r->roi_height; ++y)
		for (int x = 0; x < obs_r->roi_width; ++x) {
			if (!obs_r->eye_mask[y * obs_r->roi_width + x])
				continue;
			const Point2f q = algo::eye_image_to_roi(*obs_l, mirror(algo::eye_roi_to_image(*obs_r, { float(x), float(y) })));
			const int lx = int(std::lround(q.x)), ly = int(std::lround(q.y));
			ASSERT_NEAR(q.x, lx, 1e-3);
			if (lx < 0 || ly < 0 || lx >= obs_l->roi_width || ly >= obs_l->roi_height)
				continue;
			table_r.features(prep_r.pixels(), x, y, fr.data());
			table_l.features(prep_l.pixels(), lx, ly, fl.data());
			++compared;
			equal += fr == fl;
		}
	ASSERT_GT(compared, 100);
	EXPECT_GT(double(equal) / compared, 0.95) << equal << " of " << compared;
}

TEST(IrisClassifier, ShippedModelOnHeldOutSyntheticEyes)
{
	algo::ForestModel model;
	algo::EyeObserverConfig config;
	std::string error;
	ASSERT_TRUE(load_iris_model(default_iris_model_path(GAZED_SOURCE_DIR), model, config, error)) << error;
	algo::EyeObserver observer;
	ASSERT_TRUE(observer.configure(model, config, error)) << error;
	eyesynth::EyeSynthParams p;
	p.closed_fraction = 0.0;
	p.half_fraction = 0.0;
	p.eye_width_min_px = 20.0;
	p.eye_width_max_px = 70.0;
	eyesynth::EyeSynth synth(31337, p);
	auto obs = std::make_unique<algo::EyeObservation>();
	long mask = 0, correct = 0;
	for (int i = 0; i < 100; ++i) {
		eyesynth::EyeSample eye;
		ASSERT_TRUE(synth.next(eye));
		if (!observer.observe(eye.image.view(), eye.landmarks, eye.side, *obs))
			continue;
		const auto s = iris_training::score_eye(eye, *obs);
		mask += s.mask_pixels;
		correct += s.correct_pixels;
	}
	ASSERT_GT(mask, 10000);
	const double accuracy = double(correct) / mask;
	std::printf("pixel accuracy inside o_eye: %.4f over %ld pixels\n", accuracy, mask);
	EXPECT_GT(accuracy, 0.86);	// measured 0.89 (gazed-train-iris)
}

} // namespace
