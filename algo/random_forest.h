// Binary-classification random forest over int16 features: the machinery of
// the paper's iris/pupil pixel classifier (section 5.1) and eye-close
// detector (section 6.4). Training is offline and allocates; inference walks
// a flat node array with integers only and allocates nothing.
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

namespace gazed::algo {

// 1.0 in the Q16 fixed point of leaf and forest probabilities.
inline constexpr std::uint32_t kForestProbabilityOne = 65536;
// Deepest tree the trainer builds and validate() accepts.
inline constexpr int kForestMaxDepthLimit = 30;

// One node of the flat layout (16 bytes). A split sends a sample to left when
// feature_value <= threshold, else to right. A leaf has left == right == 0:
// index 0 is the first tree's root and never anyone's child.
struct ForestNode {
	std::uint32_t left = 0;
	std::uint32_t right = 0;
	std::uint16_t feature = 0;		// splits only: index into the features
	std::int16_t threshold = 0;		// splits only
	std::uint32_t probability_q16 = 0;	// leaves only: P(label 1), 0..65536

	bool is_leaf() const { return left == 0; }
};

// Trees are stored one after another in nodes, tree t starting at
// tree_roots[t], a parent before its children (the trainer writes each tree
// breadth-first, so the levels every sample visits share cache lines).
struct ForestModel {
	int num_trees = 0;
	int max_depth = 0;	// bound on every tree's depth (root alone: depth 0)
	int num_features = 0;	// features are indices 0..num_features-1
	std::vector<ForestNode> nodes;
	std::vector<std::uint32_t> tree_roots;

	// Structural check: counts agree, every tree occupies its own contiguous
	// range, children lie after their parent inside that range, every node
	// but a root has exactly one parent, features < num_features, leaf
	// probabilities <= 1, depth <= max_depth. Allocates (load time only).
	bool validate(std::string &error) const;

	// The deepest leaf of tree t (0 for a single leaf); t must be in range
	// of a valid model. Allocates.
	int tree_depth(int t) const;
};

namespace detail {

// One step down from a split (branch-free: the way a sample goes is
// unpredictable); a leaf stays where it is. Returns whether it moved.
template <typename FeatureFn>
inline bool forest_step(const ForestNode *nodes, std::uint32_t &index, FeatureFn &feature)
{
	const ForestNode &node = nodes[index];
	if (node.is_leaf())
		return false;
	const std::int16_t value = feature(static_cast<int>(node.feature));
	const std::uint32_t go_right = 0u - static_cast<std::uint32_t>(value > node.threshold);
	index = (node.left & ~go_right) | (node.right & go_right);
	return true;
}

} // namespace detail

// Average of the trees' leaf probabilities, Q16 (0..65536), rounded.
// feature(int index) -> std::int16_t is called once per split visited, so
// features can be computed lazily (pixel-pair differences). The model must
// have passed validate(). No allocation, no floating point.
template <typename FeatureFn>
std::uint32_t forest_probability(const ForestModel &model, FeatureFn &&feature)
{
	const ForestNode *nodes = model.nodes.data();
	const std::uint32_t *roots = model.tree_roots.data();
	const std::size_t trees = model.tree_roots.size();
	std::uint64_t sum = 0;
	std::size_t t = 0;
	// Four trees at a time: their paths are independent chains of loads, so
	// walking them together hides each one's latency.
	for (; t + 4 <= trees; t += 4) {
		std::uint32_t a = roots[t], b = roots[t + 1], c = roots[t + 2], d = roots[t + 3];
		for (;;) {
			bool moved = detail::forest_step(nodes, a, feature);
			moved |= detail::forest_step(nodes, b, feature);
			moved |= detail::forest_step(nodes, c, feature);
			moved |= detail::forest_step(nodes, d, feature);
			if (!moved)
				break;
		}
		sum += nodes[a].probability_q16 + nodes[b].probability_q16;
		sum += nodes[c].probability_q16 + nodes[d].probability_q16;
	}
	for (; t < trees; ++t) {
		std::uint32_t index = roots[t];
		while (detail::forest_step(nodes, index, feature)) {
		}
		sum += nodes[index].probability_q16;
	}
	return static_cast<std::uint32_t>((sum + trees / 2) / trees);
}

// The same over a precomputed array of model.num_features values.
std::uint32_t forest_probability_q16(const ForestModel &model, const std::int16_t *features);

struct ForestTrainingConfig {
	int num_trees = 10;
	int max_depth = 13;		// paper: 13 for pixels, 10 for eye-close
	int min_samples_split = 10;	// a node with fewer samples is a leaf (paper: 10)
	int candidate_features_per_node = 512;	// paper: 512; clamped to num_features
	// Thresholds tried per candidate feature: the node's value range of the
	// feature cut into this many equal bins; when the range has at most this
	// many values every integer threshold is tried (exact).
	int thresholds_per_feature = 32;
	// Bootstrap size per tree as a fraction of the samples, drawn with
	// replacement (at most 16); <= 0: every tree sees every sample once (no bagging).
	double bootstrap_fraction = 1.0;
	std::uint64_t seed = 1;
};

// num_samples x num_features int16 features, row-major, with 0/1 labels and
// optional per-sample weights (empty: all 1).
struct TrainingSet {
	int num_samples = 0;
	int num_features = 0;
	std::vector<std::int16_t> features;
	std::vector<std::uint8_t> labels;
	std::vector<float> weights;
};

// Called after each finished tree with (trees done, trees in total), from
// whichever thread finished it: with a parallel_for, possibly from two
// threads at once, so such a caller serialises it (algo/ holds no locks).
using ForestProgressFn = std::function<void(int, int)>;
// Runs body(i) for i in [0, count), in any order and on any threads, and
// returns when all are done. algo/ starts no threads itself: a caller that
// wants parallel training passes one (see tools/forest_bench.cpp). Empty:
// serial. Each tree is trained from its own seed, so the model does not
// depend on the order or the thread count.
using ForestParallelFor = std::function<void(int, const std::function<void(int)>&)>;

// Trains a forest; splits maximise information gain (entropy) over random
// candidate features and thresholds; a node becomes a leaf at max_depth,
// below min_samples_split samples, when pure, or when no split gains.
// Deterministic: the same config and data give a bit-identical model.
bool train_forest(const ForestTrainingConfig &config, const TrainingSet &set, ForestModel &out,
		  std::string &error, ForestProgressFn progress = {},
		  ForestParallelFor parallel_for = {});

} // namespace gazed::algo
