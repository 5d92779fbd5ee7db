// The random forest (algo/random_forest.h) and its model file
// (daemon/forest_file.h) on synthetic data.
#include <gtest/gtest.h>

#include <cstdint>
#include <cstdio>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include "algo/random_forest.h"
#include "algo/splitmix.h"
#include "daemon/forest_file.h"
#include "hal/replay/recording.h"
#include "tests/support/alloc_counter.h"

namespace {

using gazed::algo::ForestModel;
using gazed::algo::ForestNode;
using gazed::algo::ForestTrainingConfig;
using gazed::algo::TrainingSet;
using gazed::algo::forest_probability;
using gazed::algo::forest_probability_q16;
using gazed::algo::kForestProbabilityOne;
using gazed::algo::train_forest;
using gazed::daemon::ForestParams;
using gazed::daemon::load_forest;
using gazed::daemon::save_forest;

// Our own generator: the data must not change with the standard library.
using TestRng = gazed::algo::SplitMix64;

// Features uniform in [-100, 100]; label(row) decides the class.
template <typename LabelFn>
TrainingSet make_set(int samples, int features, std::uint64_t seed, LabelFn &&label)
{
	TrainingSet set;
	set.num_samples = samples;
	set.num_features = features;
	TestRng rng{ seed };
	set.features.resize(static_cast<std::size_t>(samples) * features);
	for (std::int16_t &v : set.features)
		v = static_cast<std::int16_t>(rng.in(-100, 100));
	for (int i = 0; i < samples; ++i) {
		const std::int16_t *row = &set.features[static_cast<std::size_t>(i) * features];
		set.labels.push_back(label(row) ? 1 : 0);
	}
	return set;
}

bool linear_label(const std::int16_t *f) { return f[0] - f[3] > 17; }
bool xor_label(const std::int16_t *f) { return (f[1] > 0) != (f[2] > 0); }

double accuracy(const ForestModel &model, const TrainingSet &set)
{
	int correct = 0;
	for (int i = 0; i < set.num_samples; ++i) {
		const std::size_t offset = static_cast<std::size_t>(i) * set.num_features;
		const std::uint32_t p = forest_probability_q16(model, &set.features[offset]);
		const bool predicted = p > kForestProbabilityOne / 2;
		correct += predicted == (set.labels[i] != 0);
	}
	return static_cast<double>(correct) / set.num_samples;
}

ForestTrainingConfig small_config()
{
	ForestTrainingConfig config;
	config.num_trees = 20;
	config.max_depth = 10;
	config.min_samples_split = 10;
	config.candidate_features_per_node = 8;
	config.thresholds_per_feature = 32;
	config.bootstrap_fraction = 1.0;
	config.seed = 7;
	return config;
}

std::string temp_path(const std::string &name)
{
	return testing::TempDir() + "gazed_test_random_forest_" + name;
}

std::vector<std::uint8_t> read_bytes(const std::string &path)
{
	std::ifstream file(path, std::ios::binary);
	return { std::istreambuf_iterator<char>(file), std::istreambuf_iterator<char>() };
}

void write_bytes(const std::string &path, const std::vector<std::uint8_t> &bytes)
{
	std::ofstream file(path, std::ios::binary | std::ios::trunc);
	file.write(reinterpret_cast<const char *>(bytes.data()),
		   static_cast<std::streamsize>(bytes.size()));
}

void refresh_crc(std::vector<std::uint8_t> &bytes)
{
	const std::size_t body = bytes.size() - 4;
	const std::uint32_t crc = gazed::hal::crc32({ bytes.data(), body });
	for (int i = 0; i < 4; ++i)
		bytes[body + i] = static_cast<std::uint8_t>(crc >> (8 * i));
}

bool same_nodes(const ForestModel &a, const ForestModel &b)
{
	if (a.num_trees != b.num_trees || a.max_depth != b.max_depth ||
	    a.num_features != b.num_features || a.tree_roots != b.tree_roots ||
	    a.nodes.size() != b.nodes.size())
		return false;
	for (std::size_t i = 0; i < a.nodes.size(); ++i) {
		const ForestNode &x = a.nodes[i], &y = b.nodes[i];
		if (x.left != y.left || x.right != y.right || x.feature != y.feature ||
		    x.threshold != y.threshold || x.probability_q16 != y.probability_q16)
			return false;
	}
	return true;
}

TEST(RandomForest, LearnsLinearBoundaryOnHeldOutData)
{
	const TrainingSet train = make_set(4000, 8, 1, linear_label);
	const TrainingSet test = make_set(4000, 8, 2, linear_label);
	ForestModel model;
	std::string error;
	ASSERT_TRUE(train_forest(small_config(), train, model, error)) << error;
	const double held_out = accuracy(model, test);
	std::printf("linear f0 - f3 > 17: held-out accuracy %.4f\n", held_out);
	EXPECT_GE(held_out, 0.97);
}

TEST(RandomForest, LearnsXorNeedingDepth)
{
	const TrainingSet train = make_set(4000, 8, 3, xor_label);
	const TrainingSet test = make_set(4000, 8, 4, xor_label);
	ForestModel model;
	std::string error;
	ASSERT_TRUE(train_forest(small_config(), train, model, error)) << error;
	const double held_out = accuracy(model, test);
	std::printf("xor: held-out accuracy %.4f\n", held_out);
	EXPECT_GE(held_out, 0.98);

	// One split cannot do it.
	ForestTrainingConfig stump = small_config();
	stump.max_depth = 1;
	ASSERT_TRUE(train_forest(stump, train, model, error)) << error;
	EXPECT_LT(accuracy(model, test), 0.75);
}

TEST(RandomForest, SingleStumpLearnsThresholdExactly)
{
	const TrainingSet train = make_set(3000, 5, 5,
					   [](const std::int16_t *f) { return f[2] > 17; });
	ForestTrainingConfig config = small_config();
	config.num_trees = 1;
	config.max_depth = 1;
	config.candidate_features_per_node = 5;
	config.thresholds_per_feature = 256;
	config.bootstrap_fraction = 0.0;
	ForestModel model;
	std::string error;
	ASSERT_TRUE(train_forest(config, train, model, error)) << error;
	ASSERT_EQ(model.nodes.size(), 3u);
	const ForestNode &root = model.nodes[0];
	ASSERT_FALSE(root.is_leaf());
	EXPECT_EQ(root.feature, 2);
	EXPECT_EQ(root.threshold, 17);
	EXPECT_EQ(model.nodes[root.left].probability_q16, 0u);
	EXPECT_EQ(model.nodes[root.right].probability_q16, kForestProbabilityOne);
	EXPECT_EQ(model.tree_depth(0), 1);
}

TEST(RandomForest, DepthAndMinSamplesLimits)
{
	const TrainingSet train = make_set(1000, 8, 6, linear_label);
	ForestTrainingConfig config = small_config();
	config.num_trees = 5;
	config.max_depth = 4;
	config.bootstrap_fraction = 0.0;
	ForestModel model;
	std::string error;
	ASSERT_TRUE(train_forest(config, train, model, error)) << error;
	for (int t = 0; t < model.num_trees; ++t)
		EXPECT_EQ(model.tree_depth(t), 4) << "tree " << t;

	// Without bagging every tree sees every sample: count who reaches each
	// node; a split needs min_samples_split of them.
	config.max_depth = 13;
	config.min_samples_split = 150;
	ASSERT_TRUE(train_forest(config, train, model, error)) << error;
	std::vector<int> reached(model.nodes.size(), 0);
	for (int i = 0; i < train.num_samples; ++i) {
		const std::int16_t *row = &train.features[static_cast<std::size_t>(i) * 8];
		for (const std::uint32_t root : model.tree_roots) {
			std::uint32_t n = root;
			for (;;) {
				++reached[n];
				if (model.nodes[n].is_leaf())
					break;
				n = row[model.nodes[n].feature] <= model.nodes[n].threshold
					    ? model.nodes[n].left
					    : model.nodes[n].right;
			}
		}
	}
	int splits = 0;
	for (std::size_t n = 0; n < model.nodes.size(); ++n) {
		if (!model.nodes[n].is_leaf()) {
			++splits;
			EXPECT_GE(reached[n], 150) << "node " << n;
		}
	}
	EXPECT_GT(splits, 5 * 3);
	for (int t = 0; t < model.num_trees; ++t)
		EXPECT_LT(model.tree_depth(t), 13);
}

TEST(RandomForest, InferenceAllocatesNothingAndLazyEqualsArray)
{
	const TrainingSet train = make_set(3000, 8, 8, xor_label);
	ForestModel model;
	std::string error;
	ASSERT_TRUE(train_forest(small_config(), train, model, error)) << error;

	std::vector<std::uint32_t> from_array(train.num_samples), lazy(train.num_samples);
	int max_calls = 0;
	std::uint64_t allocations = 0;
	{
		gazed::test::AllocationScope scope;
		for (int i = 0; i < train.num_samples; ++i) {
			const std::int16_t *row = &train.features[static_cast<std::size_t>(i) * 8];
			from_array[i] = forest_probability_q16(model, row);
			int calls = 0;
			lazy[i] = forest_probability(model, [&](int f) {
				++calls;
				return row[f];
			});
			max_calls = std::max(max_calls, calls);
		}
		allocations = scope.count();
	}
	EXPECT_EQ(allocations, 0u);
	EXPECT_EQ(from_array, lazy);
	EXPECT_LE(max_calls, model.num_trees * model.max_depth);
	EXPECT_GT(max_calls, model.num_trees);
}

TEST(RandomForest, SameSeedSameFileOtherSeedOtherFile)
{
	const TrainingSet train = make_set(2000, 8, 9, linear_label);
	ForestTrainingConfig config = small_config();
	config.num_trees = 6;
	ForestModel a, b, c;
	std::string error;
	ASSERT_TRUE(train_forest(config, train, a, error)) << error;
	int progress_calls = 0;
	ASSERT_TRUE(train_forest(config, train, b, error, [&](int done, int total) {
		++progress_calls;
		EXPECT_EQ(total, 6);
		EXPECT_EQ(done, progress_calls);
	})) << error;
	EXPECT_EQ(progress_calls, 6);
	// Trees in reverse order, as a threaded runner might: same model.
	ForestModel d;
	ASSERT_TRUE(train_forest(config, train, d, error, {},
				 [](int count, const std::function<void(int)> &body) {
					 for (int i = count - 1; i >= 0; --i)
						 body(i);
				 }))
		<< error;
	config.seed = 8;
	ASSERT_TRUE(train_forest(config, train, c, error)) << error;

	const ForestParams params = { { "features", "8" } };
	const std::string pa = temp_path("seed_a"), pb = temp_path("seed_b");
	const std::string pc = temp_path("seed_c"), pd = temp_path("seed_d");
	ASSERT_TRUE(save_forest(pa, a, "test", params, error)) << error;
	ASSERT_TRUE(save_forest(pb, b, "test", params, error)) << error;
	ASSERT_TRUE(save_forest(pc, c, "test", params, error)) << error;
	ASSERT_TRUE(save_forest(pd, d, "test", params, error)) << error;
	EXPECT_EQ(read_bytes(pa), read_bytes(pb));
	EXPECT_EQ(read_bytes(pa), read_bytes(pd));
	EXPECT_NE(read_bytes(pa), read_bytes(pc));
	for (const std::string &p : { pa, pb, pc, pd })
		std::remove(p.c_str());
}

TEST(RandomForest, TrainerRejectsBadInput)
{
	TrainingSet set = make_set(100, 4, 10, linear_label);
	ForestModel model;
	std::string error;
	ForestTrainingConfig config = small_config();
	config.num_trees = 0;
	EXPECT_FALSE(train_forest(config, set, model, error));
	EXPECT_NE(error.find("num_trees"), std::string::npos) << error;
	set.labels[3] = 2;
	EXPECT_FALSE(train_forest(small_config(), set, model, error));
	EXPECT_NE(error.find("labels"), std::string::npos) << error;
	set.labels.pop_back();
	EXPECT_FALSE(train_forest(small_config(), set, model, error));
}

TEST(RandomForest, WeightsShiftTheLeaves)
{
	// Same features, labels by a coin: weighting the positives 3x moves a
	// single leaf's probability to 3/4.
	TrainingSet set = make_set(400, 2, 11, [](const std::int16_t *) { return false; });
	for (int i = 0; i < set.num_samples; ++i) {
		set.labels[i] = i % 2;
		set.weights.push_back(i % 2 ? 3.0f : 1.0f);
	}
	ForestTrainingConfig config = small_config();
	config.num_trees = 1;
	config.max_depth = 0;
	config.bootstrap_fraction = 0.0;
	ForestModel model;
	std::string error;
	ASSERT_TRUE(train_forest(config, set, model, error)) << error;
	ASSERT_EQ(model.nodes.size(), 1u);
	EXPECT_EQ(model.nodes[0].probability_q16, 3u * kForestProbabilityOne / 4);
}

TEST(RandomForest, ValidateRejectsBrokenModels)
{
	ForestModel model;
	model.num_trees = 1;
	model.max_depth = 1;
	model.num_features = 4;
	model.tree_roots = { 0 };
	model.nodes.resize(3);
	model.nodes[0] = { 1, 2, 3, 5, 0 };
	model.nodes[1].probability_q16 = 0;
	model.nodes[2].probability_q16 = kForestProbabilityOne;
	std::string error;
	ASSERT_TRUE(model.validate(error)) << error;

	ForestModel broken = model;
	broken.nodes[0].feature = 4;
	EXPECT_FALSE(broken.validate(error));
	EXPECT_NE(error.find("feature"), std::string::npos) << error;
	broken = model;
	broken.nodes[0].right = 3;
	EXPECT_FALSE(broken.validate(error));
	broken = model;
	broken.nodes[1] = { 0, 2, 0, 0, 0 };	// leaf with a right child
	EXPECT_FALSE(broken.validate(error));
	broken = model;
	broken.max_depth = 0;
	EXPECT_FALSE(broken.validate(error));
	EXPECT_NE(error.find("deeper"), std::string::npos) << error;
	broken = model;
	broken.nodes[2].probability_q16 = kForestProbabilityOne + 1;
	EXPECT_FALSE(broken.validate(error));
	// A node reached twice: 0 -> 1, 0 -> 2, 1 -> 2 (and 1 -> 3).
	broken = model;
	broken.max_depth = 2;
	broken.nodes.resize(4);
	broken.nodes[1] = { 2, 3, 0, 0, 0 };
	broken.nodes[3].probability_q16 = 0;
	EXPECT_FALSE(broken.validate(error));
	EXPECT_NE(error.find("parents"), std::string::npos) << error;
	broken = model;
	broken.num_trees = 2;
	EXPECT_FALSE(broken.validate(error));
}

class ForestFile : public testing::Test {
protected:
	void SetUp() override
	{
		const TrainingSet train = make_set(500, 4, 12, linear_label);
		ForestTrainingConfig config = small_config();
		config.num_trees = 2;
		config.max_depth = 2;
		std::string error;
		ASSERT_TRUE(train_forest(config, train, model_, error)) << error;
		path_ = temp_path(testing::UnitTest::GetInstance()->current_test_info()->name());
		ASSERT_TRUE(save_forest(path_, model_, "eye-close", params_, error)) << error;
		bytes_ = read_bytes(path_);
		ASSERT_GT(bytes_.size(), 40u);
	}
	void TearDown() override { std::remove(path_.c_str()); }

	// Loads path_ expecting failure; the error names the file and says what.
	void expect_error(const std::string &what, const std::string &kind = "eye-close")
	{
		ForestModel loaded;
		ForestParams params;
		std::string error;
		EXPECT_FALSE(load_forest(path_, loaded, kind, params, error));
		EXPECT_NE(error.find(path_), std::string::npos) << error;
		EXPECT_NE(error.find(what), std::string::npos) << error;
	}

	ForestModel model_;
	const ForestParams params_ = { { "patch_size", "32" }, { "pairs", "pixel differences" } };
	std::string path_;
	std::vector<std::uint8_t> bytes_;
};

TEST_F(ForestFile, RoundTripIsExact)
{
	ForestModel loaded;
	ForestParams params;
	std::string error;
	ASSERT_TRUE(load_forest(path_, loaded, "eye-close", params, error)) << error;
	EXPECT_TRUE(same_nodes(model_, loaded));
	EXPECT_EQ(params, params_);
	const std::string again = path_ + ".again";
	ASSERT_TRUE(save_forest(again, loaded, "eye-close", params, error)) << error;
	EXPECT_EQ(read_bytes(again), bytes_);
	std::remove(again.c_str());
}

TEST_F(ForestFile, TruncatedAtAnyLength)
{
	for (const std::size_t size :
	     { std::size_t(0), std::size_t(5), std::size_t(8), std::size_t(12), std::size_t(23),
	       std::size_t(40), bytes_.size() / 2, bytes_.size() - 4, bytes_.size() - 1 }) {
		write_bytes(path_, { bytes_.begin(), bytes_.begin() + size });
		SCOPED_TRACE("size " + std::to_string(size));
		expect_error("truncated");
	}
	std::vector<std::uint8_t> longer = bytes_;
	longer.push_back(0);
	write_bytes(path_, longer);
	expect_error("trailing bytes");
}

TEST_F(ForestFile, AnyFlippedByteIsCaught)
{
	// Past magic, version and size every byte is under the checksum.
	for (std::size_t i = 20; i < bytes_.size(); ++i) {
		std::vector<std::uint8_t> flipped = bytes_;
		flipped[i] ^= 0x10;
		write_bytes(path_, flipped);
		SCOPED_TRACE("byte " + std::to_string(i));
		expect_error("checksum mismatch");
	}
	std::vector<std::uint8_t> flipped = bytes_;
	flipped[3] ^= 1;
	write_bytes(path_, flipped);
	expect_error("wrong magic");
}

TEST_F(ForestFile, WrongKindVersionModelAndMissingFile)
{
	expect_error("model kind is \"eye-close\", expected \"iris-pixel\"", "iris-pixel");

	std::vector<std::uint8_t> patched = bytes_;
	patched[8] = 2;
	refresh_crc(patched);
	write_bytes(path_, patched);
	expect_error("unsupported format version 2");

	// A split pointing back at the root, with a valid checksum.
	patched = bytes_;
	const std::size_t first_node = bytes_.size() - 4 - model_.nodes.size() * 16;
	ASSERT_FALSE(model_.nodes[0].is_leaf());
	patched[first_node] = 0;
	patched[first_node + 1] = 0;
	patched[first_node + 2] = 0;
	patched[first_node + 3] = 0;
	patched[first_node + 4] = 0;	// also right: a leaf needs left == right == 0
	refresh_crc(patched);
	write_bytes(path_, patched);
	expect_error("invalid forest");

	std::remove(path_.c_str());
	expect_error("no such file");
}

} // namespace
