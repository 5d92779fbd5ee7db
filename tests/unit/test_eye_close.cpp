// The eye-close detector (algo/eye_close_detector.h): framing, normalisation,
// the shipped model on held-out synthetic eyes with known open/closed truth,
// model file and parameter errors, and no allocation per call.
#include <gtest/gtest.h>

#include <array>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include <unistd.h>

#include "algo/eye_close_detector.h"
#include "algo/splitmix.h"
#include "daemon/forest_file.h"
#include "tests/support/alloc_counter.h"
#if __has_include("tools/eyesynth/eye_synth.h") && defined(GAZED_TEST_WITH_EYESYNTH)
#include "tools/eye_close_synth.h"
#define GAZED_HAVE_EYESYNTH 1
#endif

namespace {

using gazed::algo::EyeCloseDetector;
using gazed::algo::EyePatchFrame;
using gazed::algo::EyeSide;
using gazed::algo::ForestModel;
using gazed::algo::GrayImageView;
using gazed::algo::Point2f;
using gazed::algo::kEyePatchPixels;
using gazed::algo::kEyePatchSize;

// Floor of the shipped model on held-out synthetic eyes: a few points below
// what it measures (docs/EYE_PIPELINE.md).
constexpr double kSyntheticAccuracyFloor = 89.0;

const std::string kShippedModel = std::string(GAZED_SOURCE_DIR) + "/models/eye-close.gzforest";

bool load_shipped(ForestModel &forest, gazed::daemon::ForestParams &params, std::string &error)
{
	return gazed::daemon::load_forest(kShippedModel, forest, gazed::algo::kEyeCloseModelKind, params,
					  error);
}

// A crude eye on skin: an almond of sclera with a dark iris when open, a
// dark lid line when closed. Only for tests that do not need realism.
std::vector<std::uint8_t> drawn_eye(int width, int height, Point2f centre, float eye_width,
				    bool open, int skin)
{
	std::vector<std::uint8_t> image(static_cast<std::size_t>(width) * height);
	for (int y = 0; y < height; ++y)
		for (int x = 0; x < width; ++x) {
			const float u = (x - centre.x) / (0.5f * eye_width);
			const float v = (y - centre.y) / (0.5f * eye_width);
			int value = skin;
			if (open && u * u + (v * v) * 9.0f < 1.0f)
				value = 200;
			if (open && (x - centre.x) * (x - centre.x) + (y - centre.y) * (y - centre.y) <
					    0.04f * eye_width * eye_width)
				value = 30;
			if (!open && std::abs(u) < 1.0f && std::abs(v - 0.1f * (1 - u * u)) < 0.06f)
				value = 40;
			image[static_cast<std::size_t>(y) * width + x] = static_cast<std::uint8_t>(value);
		}
	return image;
}

std::array<Point2f, 6> eye_landmarks(Point2f centre, float eye_width, float opening)
{
	const float h = 0.5f * eye_width;
	return { Point2f{ centre.x - h, centre.y }, Point2f{ centre.x - h / 3, centre.y - opening },
		 Point2f{ centre.x + h / 3, centre.y - opening }, Point2f{ centre.x + h, centre.y },
		 Point2f{ centre.x + h / 3, centre.y + opening }, Point2f{ centre.x - h / 3, centre.y + opening } };
}

TEST(EyeCloseFraming, CornersLandWhereTheFramingSays)
{
	const auto landmarks = eye_landmarks({ 100.0f, 80.0f }, 40.0f, 6.0f);
	EyePatchFrame frame;
	ASSERT_TRUE(gazed::algo::eye_patch_frame(landmarks, EyeSide::Right, frame));
	// Patch x of an image point on the corner line.
	const auto patch_x = [&frame](Point2f p) {
		const float dx = p.x - frame.origin.x, dy = p.y - frame.origin.y;
		return (dx * frame.step_x.x + dy * frame.step_x.y) /
		       (frame.step_x.x * frame.step_x.x + frame.step_x.y * frame.step_x.y);
	};
	const float half = 0.5f * kEyePatchSize / gazed::algo::kEyePatchWidths;
	EXPECT_NEAR(patch_x(landmarks[0]), gazed::algo::kEyePatchCentreX - half, 1e-3);	// outer corner left
	EXPECT_NEAR(patch_x(landmarks[3]), gazed::algo::kEyePatchCentreX + half, 1e-3);
	EXPECT_NEAR(frame.image_px_per_patch_px, 40.0f * gazed::algo::kEyePatchWidths / 24.0f, 1e-4);
	// The left eye is mirrored: its outer corner (3) lands on the patch's left.
	ASSERT_TRUE(gazed::algo::eye_patch_frame(landmarks, EyeSide::Left, frame));
	EXPECT_NEAR(patch_x(landmarks[3]), gazed::algo::kEyePatchCentreX - half, 1e-3);
	// Corners that coincide give no frame.
	auto degenerate = landmarks;
	degenerate[3] = degenerate[0];
	EXPECT_FALSE(gazed::algo::eye_patch_frame(degenerate, EyeSide::Right, frame));
}

TEST(EyeCloseFraming, LeftEyePatchIsTheMirroredRightEyePatch)
{
	const int w = 200, h = 160;
	std::vector<std::uint8_t> image(w * h);
	gazed::algo::SplitMix64 rng{ 5 };
	for (std::uint8_t &p : image)
		p = static_cast<std::uint8_t>(rng.in(0, 255));
	const GrayImageView view{ image.data(), w, h, w };
	const auto landmarks = eye_landmarks({ 100.0f, 80.0f }, 24.0f, 4.0f);
	EyePatchFrame right, left;
	ASSERT_TRUE(gazed::algo::eye_patch_frame(landmarks, EyeSide::Right, right));
	ASSERT_TRUE(gazed::algo::eye_patch_frame(landmarks, EyeSide::Left, left));
	std::array<std::uint8_t, kEyePatchPixels> a, b;
	gazed::algo::sample_eye_patch(view, right, a.data());
	gazed::algo::sample_eye_patch(view, left, b.data());
	// The centre is at x = 11.5, so mirroring maps column i to 23 - i.
	int differing = 0;
	for (int y = 0; y < kEyePatchSize; ++y)
		for (int x = 0; x < kEyePatchSize; ++x)
			differing += std::abs(a[y * 24 + x] - b[y * 24 + 23 - x]) > 1;
	EXPECT_EQ(differing, 0);
}

TEST(EyeCloseCells, LightingAndContrastDoNotChangeTheCells)
{
	std::array<std::uint8_t, kEyePatchPixels> base, brighter;
	gazed::algo::SplitMix64 rng{ 9 };
	for (int k = 0; k < kEyePatchPixels; ++k) {
		base[k] = static_cast<std::uint8_t>(60 + rng.in(0, 60));
		brighter[k] = static_cast<std::uint8_t>(2 * base[k] + 7);	// gain 2, offset 7
	}
	gazed::algo::EyeCloseCells a, b;
	gazed::algo::eye_close_cells(base.data(), a);
	gazed::algo::eye_close_cells(brighter.data(), b);
	int worst = 0;
	for (int k = 0; k < gazed::algo::kEyeCellCount; ++k)
		worst = std::max(worst, std::abs(a[k] - b[k]));
	EXPECT_LE(worst, 1);
	EXPECT_EQ(a[gazed::algo::kEyeCellZero], 0);
	// A flat patch is all zeros, not amplified noise.
	std::array<std::uint8_t, kEyePatchPixels> flat;
	flat.fill(128);
	flat[0] = 130;
	gazed::algo::eye_close_cells(flat.data(), a);
	EXPECT_LE(std::abs(a[0]), 32 * 2 / 4 + 1);
}

TEST(EyeCloseLayout, SeededAndInsideOneLevel)
{
	const auto a = gazed::algo::make_eye_close_layout(512, 3);
	const auto b = gazed::algo::make_eye_close_layout(512, 3);
	const auto c = gazed::algo::make_eye_close_layout(512, 4);
	EXPECT_EQ(a.first, b.first);
	EXPECT_EQ(a.second, b.second);
	EXPECT_NE(a.first, c.first);
	const auto level = [](int cell) {
		return cell < gazed::algo::kEyeCellLevel1 ? 0 : cell < gazed::algo::kEyeCellLevel2 ? 1 : 2;
	};
	for (int f = 0; f < a.size(); ++f) {
		ASSERT_LT(a.first[f], gazed::algo::kEyeCellZero);
		ASSERT_NE(a.first[f], a.second[f]);
		if (a.second[f] != gazed::algo::kEyeCellZero) {
			ASSERT_EQ(level(a.first[f]), level(a.second[f])) << "feature " << f;
		}
	}
}

TEST(EyeCloseModel, ShippedModelLoadsAndChecksItsParameters)
{
	ForestModel forest;
	gazed::daemon::ForestParams params;
	std::string error;
	ASSERT_TRUE(load_shipped(forest, params, error)) << error;
	EXPECT_EQ(forest.num_trees, 30);	// paper: 30 trees, depth 10
	EXPECT_EQ(forest.max_depth, 10);
	EyeCloseDetector detector;
	ASSERT_TRUE(detector.configure(forest, params, error)) << error;
	EXPECT_TRUE(detector.configured());

	// Each parameter this code depends on is checked, and named.
	for (const char *key : { "features", "framing", "label", "patch_size", "num_features",
				 "layout_seed" }) {
		auto changed = params;
		changed[key] = "12x";
		EyeCloseDetector other;
		EXPECT_FALSE(other.configure(forest, changed, error)) << key;
		EXPECT_NE(error.find(key), std::string::npos) << error;
		EXPECT_FALSE(other.configured());
		changed.erase(key);
		EXPECT_FALSE(other.configure(forest, changed, error)) << key;
		EXPECT_NE(error.find(key), std::string::npos) << error;
	}
	// A forest over another number of features than the layout.
	auto fewer = params;
	fewer["num_features"] = std::to_string(forest.num_features - 1);
	EXPECT_FALSE(detector.configure(forest, fewer, error));
	EXPECT_NE(error.find("num_features"), std::string::npos) << error;
	EXPECT_FALSE(detector.configured());
	EXPECT_FLOAT_EQ(detector.open_probability_patch({}), 0.5f);
	ForestModel empty;
	EXPECT_FALSE(detector.configure(empty, error));
}

class EyeCloseModelFile : public ::testing::Test {
protected:
	void SetUp() override
	{
		path_ = std::filesystem::temp_directory_path() /
			("gazed_eye_close_" + std::to_string(::getpid()) + ".gzforest");
		std::ifstream in(kShippedModel, std::ios::binary);
		bytes_.assign(std::istreambuf_iterator<char>(in), {});
		ASSERT_GT(bytes_.size(), 100u) << kShippedModel;
	}
	void TearDown() override { std::filesystem::remove(path_); }
	void write(const std::vector<char> &bytes)
	{
		std::ofstream out(path_, std::ios::binary | std::ios::trunc);
		out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
	}
	std::string load_error(const std::string &kind = gazed::algo::kEyeCloseModelKind)
	{
		ForestModel forest;
		gazed::daemon::ForestParams params;
		std::string error;
		EXPECT_FALSE(gazed::daemon::load_forest(path_.string(), forest, kind, params, error));
		EXPECT_EQ(error.rfind(path_.string(), 0), 0u) << "error names the file: " << error;
		return error;
	}

	std::filesystem::path path_;
	std::vector<char> bytes_;
};

TEST_F(EyeCloseModelFile, TruncatedCorruptAndMismatchedFilesAreClearErrors)
{
	auto truncated = bytes_;
	truncated.resize(truncated.size() / 2);
	write(truncated);
	EXPECT_NE(load_error().find("truncated"), std::string::npos);

	auto corrupt = bytes_;
	corrupt[corrupt.size() / 2] ^= 0x5a;
	write(corrupt);
	EXPECT_NE(load_error().find("checksum mismatch"), std::string::npos);

	auto version = bytes_;
	version[8] = 9;
	write(version);
	EXPECT_NE(load_error().find("unsupported format version"), std::string::npos);

	write(bytes_);
	EXPECT_NE(load_error("iris-pixel").find("expected \"iris-pixel\""), std::string::npos);

	std::filesystem::remove(path_);
	EXPECT_NE(load_error().find("no such file"), std::string::npos);
}

TEST(EyeCloseDetector, NoAllocationPerCall)
{
	ForestModel forest;
	gazed::daemon::ForestParams params;
	std::string error;
	ASSERT_TRUE(load_shipped(forest, params, error)) << error;
	EyeCloseDetector detector;
	ASSERT_TRUE(detector.configure(forest, params, error)) << error;
	const int w = 160, h = 120;
	const auto image = drawn_eye(w, h, { 80.0f, 60.0f }, 40.0f, true, 120);
	const GrayImageView view{ image.data(), w, h, w };
	const auto landmarks = eye_landmarks({ 80.0f, 60.0f }, 40.0f, 6.0f);
	std::array<std::uint8_t, kEyePatchPixels> patch{};
	std::array<std::uint8_t, 30 * 30> big_patch{};
	const GrayImageView patch_view{ patch.data(), 24, 24, 24 };
	const GrayImageView big_view{ big_patch.data(), 30, 30, 30 };
	float sum = 0.0f;
	std::uint64_t allocations = 0;
	{
		gazed::test::AllocationScope scope;
		for (int k = 0; k < 50; ++k) {
			sum += detector.open_probability(view, landmarks, EyeSide::Right);
			sum += detector.open_probability(view, landmarks, EyeSide::Left);
			sum += detector.open_probability_patch(patch_view);
			sum += detector.open_probability_patch(patch_view, EyeSide::Left);
			sum += detector.open_probability_patch(big_view);
		}
		allocations = scope.count();
	}
	EXPECT_EQ(allocations, 0u);
	EXPECT_GE(sum, 0.0f);
}

TEST(EyeCloseDetector, LeftOverloadMirrors)
{
	ForestModel forest;
	gazed::daemon::ForestParams params;
	std::string error;
	ASSERT_TRUE(load_shipped(forest, params, error)) << error;
	EyeCloseDetector detector;
	ASSERT_TRUE(detector.configure(forest, params, error)) << error;
	gazed::algo::SplitMix64 rng{ 11 };
	for (int trial = 0; trial < 20; ++trial) {
		std::array<std::uint8_t, kEyePatchPixels> patch, mirrored;
		for (int k = 0; k < kEyePatchPixels; ++k)
			patch[k] = static_cast<std::uint8_t>(rng.in(0, 255));
		for (int y = 0; y < 24; ++y)
			for (int x = 0; x < 24; ++x)
				mirrored[y * 24 + x] = patch[y * 24 + 23 - x];
		EXPECT_EQ(detector.open_probability_patch({ patch.data(), 24, 24, 24 }, EyeSide::Left),
			  detector.open_probability_patch({ mirrored.data(), 24, 24, 24 }));
	}
}

#ifdef GAZED_HAVE_EYESYNTH
// The shipped model on synthetic eyes it was not trained on (another seed),
// framed from their noisy landmarks without augmentation.
TEST(EyeCloseDetector, ShippedModelOnHeldOutSyntheticEyes)
{
	ForestModel forest;
	gazed::daemon::ForestParams params;
	std::string error;
	ASSERT_TRUE(load_shipped(forest, params, error)) << error;
	EyeCloseDetector detector;
	ASSERT_TRUE(detector.configure(forest, params, error)) << error;
	gazed::tools::EyeCloseSynthConfig config;
	config.base_samples = 600;
	config.augment = 1;
	config.seed = 424242;	// training uses seed 1 (and 1000004 for its held-out set)
	gazed::tools::EyeClosePatches set;
	ASSERT_TRUE(gazed::tools::make_eye_close_patches(config, set, error)) << error;
	int correct = 0, closed = 0;
	for (int i = 0; i < set.count; ++i) {
		const std::uint32_t p = detector.open_probability_q16(&set.pixels[i * kEyePatchPixels]);
		correct += (p >= gazed::algo::kForestProbabilityOne / 2) == (set.open[i] != 0);
		closed += set.open[i] == 0;
	}
	const double accuracy = 100.0 * correct / set.count;
	std::printf("held-out synthetic: %d eyes (%d closed), accuracy %.2f%%\n", set.count, closed,
		    accuracy);
	EXPECT_GT(closed, set.count / 5);
	EXPECT_GT(set.count - closed, set.count / 5);
	EXPECT_GE(accuracy, kSyntheticAccuracyFloor);
}

// The whole pipeline, from render to forest, on a small set: it learns.
TEST(EyeCloseDetector, SmallForestTrainedOnSyntheticEyesGeneralises)
{
	gazed::tools::EyeCloseSynthConfig config;
	config.base_samples = 500;
	config.augment = 2;
	config.seed = 99;
	gazed::tools::EyeClosePatches train, test;
	std::string error;
	ASSERT_TRUE(gazed::tools::make_eye_close_patches(config, train, error)) << error;
	config.seed = 100;
	config.base_samples = 300;
	config.augment = 1;
	ASSERT_TRUE(gazed::tools::make_eye_close_patches(config, test, error)) << error;
	const auto layout = gazed::algo::make_eye_close_layout(512, gazed::algo::kEyeCloseDefaultLayoutSeed);
	const auto set = gazed::tools::eye_close_training_set(train, layout);
	gazed::algo::ForestTrainingConfig forest_config;
	forest_config.num_trees = 8;
	forest_config.max_depth = 8;
	forest_config.candidate_features_per_node = 128;
	ForestModel forest;
	ASSERT_TRUE(gazed::algo::train_forest(forest_config, set, forest, error)) << error;
	EyeCloseDetector detector;
	ASSERT_TRUE(detector.configure(forest, gazed::algo::eye_close_model_params(512,
			gazed::algo::kEyeCloseDefaultLayoutSeed), error)) << error;
	int correct = 0;
	for (int i = 0; i < test.count; ++i) {
		const std::uint32_t p = detector.open_probability_q16(&test.pixels[i * kEyePatchPixels]);
		correct += (p >= gazed::algo::kForestProbabilityOne / 2) == (test.open[i] != 0);
	}
	const double accuracy = 100.0 * correct / test.count;
	std::printf("small forest, held-out synthetic: accuracy %.2f%%\n", accuracy);
	EXPECT_GE(accuracy, 80.0);
}
#endif

} // namespace
