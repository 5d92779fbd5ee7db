#include "algo/random_forest.h"
#include "algo/splitmix.h"

#include <algorithm>
#include <atomic>
#include <array>
#include <bit>
#include <cmath>

namespace gazed::algo {

namespace {

// Advances state and returns the next splitmix64 output.
std::uint64_t splitmix64(std::uint64_t &state)
{
	SplitMix64 generator{ state };
	const std::uint64_t value = generator.next();
	state = generator.state;
	return value;
}

// xoshiro256**: our own generator, so a model does not change with the
// standard library's distributions.
class Rng {
public:
	explicit Rng(std::uint64_t seed)
	{
		for (std::uint64_t &word : state_)
			word = splitmix64(seed);
	}

	std::uint64_t next()
	{
		const std::uint64_t result = std::rotl(state_[1] * 5, 7) * 9;
		const std::uint64_t t = state_[1] << 17;
		state_[2] ^= state_[0];
		state_[3] ^= state_[1];
		state_[1] ^= state_[2];
		state_[0] ^= state_[3];
		state_[2] ^= t;
		state_[3] = std::rotl(state_[3], 45);
		return result;
	}

	// [0, n), by multiply-high (bias below 2^-32 for our n).
	std::uint32_t below(std::uint32_t n)
	{
		return static_cast<std::uint32_t>(((next() >> 32) * n) >> 32);
	}

private:
	std::array<std::uint64_t, 4> state_;
};

// log2 by a table over the mantissa's top bits with linear interpolation:
// split costs need ~1e-7 precision, not libm's speed.
constexpr int kLogTableBits = 10;

struct Log2Table {
	std::array<double, (1 << kLogTableBits) + 1> values;
	Log2Table()
	{
		for (int i = 0; i <= (1 << kLogTableBits); ++i)
			values[i] = std::log2(1.0 + static_cast<double>(i) / (1 << kLogTableBits));
	}
};

const Log2Table &log2_table()
{
	static const Log2Table table;
	return table;
}

// x * log2(x) for x >= 0 (0 at 0).
inline double xlog2x(double x, const Log2Table &table)
{
	if (x <= 0.0)
		return 0.0;
	const std::uint64_t bits = std::bit_cast<std::uint64_t>(x);
	const int exponent = static_cast<int>((bits >> 52) & 0x7ff) - 1023;
	const std::uint64_t mantissa = bits & ((1ull << 52) - 1);
	const int index = static_cast<int>(mantissa >> (52 - kLogTableBits));
	const std::uint64_t low_bits = mantissa & ((1ull << (52 - kLogTableBits)) - 1);
	const double fraction = static_cast<double>(low_bits) /
				static_cast<double>(1ull << (52 - kLogTableBits));
	const double log2_mantissa = table.values[index] +
				     (table.values[index + 1] - table.values[index]) * fraction;
	return x * (exponent + log2_mantissa);
}

// Total weight times entropy (bits) of a node with class weights w0, w1.
inline double weighted_entropy(double w0, double w1, const Log2Table &table)
{
	return xlog2x(w0 + w1, table) - xlog2x(w0, table) - xlog2x(w1, table);
}

std::uint32_t leaf_probability(double w0, double w1)
{
	const double total = w0 + w1;
	if (total <= 0.0)
		return 0;
	const double q = std::floor(w1 / total * kForestProbabilityOne + 0.5);
	return static_cast<std::uint32_t>(std::clamp(q, 0.0, double(kForestProbabilityOne)));
}

// Nodes with more samples estimate each candidate's value range from this
// many random samples.
constexpr std::uint32_t kRangeSamples = 2048;
// Histogram bytes filled in one pass over a node's samples (L1-sized).
constexpr std::size_t kHistogramBlockBytes = 16 * 1024;

class TreeBuilder {
public:
	TreeBuilder(const ForestTrainingConfig &config, const TrainingSet &set, std::uint64_t seed)
		: config_(config), set_(set), rng_(seed), table_(log2_table())
	{
		const int num_features = set.num_features;
		candidates_count_ = std::clamp(config.candidate_features_per_node, 1, num_features);
		bins_ = std::max(config.thresholds_per_feature, 1);
		feature_pool_.resize(num_features);
		for (int f = 0; f < num_features; ++f)
			feature_pool_[f] = static_cast<std::uint16_t>(f);
		candidates_.resize(candidates_count_);
		mins_.resize(candidates_count_);
		maxs_.resize(candidates_count_);
		multipliers_.resize(candidates_count_);
		bin_counts_.resize(candidates_count_);
		const std::size_t cells = static_cast<std::size_t>(candidates_count_) * bins_ * 2;
		if (set.weights.empty())
			counts_.resize(cells);
		else
			weights_.resize(cells);
	}

	void build(std::vector<ForestNode> &nodes)
	{
		const std::uint32_t n = static_cast<std::uint32_t>(set_.num_samples);
		if (config_.bootstrap_fraction <= 0.0) {
			samples_.resize(n);
			for (std::uint32_t i = 0; i < n; ++i)
				samples_[i] = i;
		} else {
			const double drawn = std::floor(config_.bootstrap_fraction * n + 0.5);
			const std::size_t count =
				std::max<std::size_t>(1, static_cast<std::size_t>(drawn));
			samples_.resize(count);
			for (std::uint32_t &sample : samples_)
				sample = rng_.below(n);
		}
		range_samples_.resize(kRangeSamples);
		nodes_ = &nodes;
		build_node(0, static_cast<std::uint32_t>(samples_.size()), 0);
	}

private:
	double weight(std::uint32_t sample) const
	{
		return set_.weights.empty() ? 1.0 : static_cast<double>(set_.weights[sample]);
	}

	const std::int16_t *row(std::uint32_t sample) const
	{
		return set_.features.data() + static_cast<std::size_t>(sample) * set_.num_features;
	}

	std::uint32_t build_node(std::uint32_t begin, std::uint32_t end, int depth)
	{
		const std::uint32_t index = static_cast<std::uint32_t>(nodes_->size());
		nodes_->push_back({});
		double w0 = 0.0, w1 = 0.0;
		for (std::uint32_t i = begin; i < end; ++i) {
			const std::uint32_t s = samples_[i];
			(set_.labels[s] ? w1 : w0) += weight(s);
		}
		const std::uint32_t min_split =
			static_cast<std::uint32_t>(config_.min_samples_split);
		const bool stop = depth >= config_.max_depth || end - begin < min_split ||
				  w0 <= 0.0 || w1 <= 0.0;
		std::uint16_t feature = 0;
		std::int16_t threshold = 0;
		if (stop || !find_split(begin, end, w0, w1, feature, threshold)) {
			(*nodes_)[index].probability_q16 = leaf_probability(w0, w1);
			return index;
		}
		// Partition in place: left (value <= threshold) first.
		std::uint32_t middle = begin;
		for (std::uint32_t i = begin; i < end; ++i) {
			if (row(samples_[i])[feature] <= threshold)
				std::swap(samples_[i], samples_[middle++]);
		}
		const std::uint32_t left = build_node(begin, middle, depth + 1);
		const std::uint32_t right = build_node(middle, end, depth + 1);
		ForestNode &node = (*nodes_)[index];
		node.left = left;
		node.right = right;
		node.feature = feature;
		node.threshold = threshold;
		return index;
	}

	// Per candidate: bin b holds values v with clamp(((v - min) * multiplier) >> 32) == b,
	// the clamp catching values outside a range estimated from a subsample.
	inline std::size_t bin_of(std::int16_t v, int c) const
	{
		const std::int64_t offset = std::max<std::int64_t>(0, std::int64_t(v) - mins_[c]);
		const std::uint64_t bin =
			(static_cast<std::uint64_t>(offset) * multipliers_[c]) >> 32;
		return static_cast<std::size_t>(std::min<std::uint64_t>(bin, bin_counts_[c] - 1));
	}

	// Samples outer, candidates inner (rows are read in address order, the
	// candidates being sorted), in blocks of candidates whose histograms fit
	// the L1 cache.
	template <typename Count>
	void fill_histogram(std::uint32_t begin, std::uint32_t end, std::vector<Count> &histogram)
	{
		std::fill(histogram.begin(), histogram.end(), Count(0));
		const std::size_t stride = static_cast<std::size_t>(bins_) * 2;
		const int block = std::max<int>(1, static_cast<int>(kHistogramBlockBytes /
								    (stride * sizeof(Count))));
		const std::uint16_t *candidates = candidates_.data();
		const std::int16_t *mins = mins_.data();
		const std::uint64_t *multipliers = multipliers_.data();
		const int *bin_counts = bin_counts_.data();
		for (int first = 0; first < candidates_count_; first += block) {
			const int last = std::min(candidates_count_, first + block);
			for (std::uint32_t i = begin; i < end; ++i) {
				const std::uint32_t s = samples_[i];
				const std::int16_t *values = row(s);
				Count *h = histogram.data() + (set_.labels[s] ? 1 : 0);
				const Count w = static_cast<Count>(weight(s));
				for (int c = first; c < last; ++c) {
					const std::int64_t offset = std::max<std::int64_t>(
						0, std::int64_t(values[candidates[c]]) - mins[c]);
					const std::uint64_t scaled =
						static_cast<std::uint64_t>(offset) * multipliers[c];
					const std::uint64_t last =
						static_cast<std::uint64_t>(bin_counts[c] - 1);
					const std::uint64_t bin = std::min(scaled >> 32, last);
					h[c * stride + bin * 2] += w;
				}
			}
		}
	}

	template <typename Count>
	void best_boundary(const std::vector<Count> &histogram, double w0, double w1,
			   double &best_cost, int &best_candidate, int &best_bin) const
	{
		const std::size_t stride = static_cast<std::size_t>(bins_) * 2;
		for (int c = 0; c < candidates_count_; ++c) {
			const Count *h = histogram.data() + c * stride;
			double left0 = 0.0, left1 = 0.0;
			for (int b = 0; b + 1 < bin_counts_[c]; ++b) {
				if (h[b * 2] == 0 && h[b * 2 + 1] == 0)
					continue;	// same partition as the previous boundary
				left0 += static_cast<double>(h[b * 2]);
				left1 += static_cast<double>(h[b * 2 + 1]);
				const double right0 = w0 - left0, right1 = w1 - left1;
				if (right0 + right1 <= 0.0)
					break;
				const double cost = weighted_entropy(left0, left1, table_) +
						    weighted_entropy(right0, right1, table_);
				if (cost < best_cost) {
					best_cost = cost;
					best_candidate = c;
					best_bin = b;
				}
			}
		}
	}

	bool find_split(std::uint32_t begin, std::uint32_t end, double w0, double w1,
			std::uint16_t &best_feature, std::int16_t &best_threshold)
	{
		const int count = candidates_count_;
		// Partial Fisher-Yates: count distinct random features.
		const std::uint32_t pool = static_cast<std::uint32_t>(feature_pool_.size());
		for (int c = 0; c < count; ++c) {
			const std::uint32_t pick = c + rng_.below(pool - c);
			std::swap(feature_pool_[c], feature_pool_[pick]);
			candidates_[c] = feature_pool_[c];
		}
		// Rows are then read in address order.
		std::sort(candidates_.begin(), candidates_.end());

		// Each candidate's value range: exact in small nodes, from a random
		// subsample in large ones (outliers then fall into the end bins).
		const std::uint16_t *candidates = candidates_.data();
		std::int16_t *mins = mins_.data();
		std::int16_t *maxs = maxs_.data();
		const std::uint32_t n = end - begin;
		const bool subsample = n > kRangeSamples;
		const std::uint32_t range_count = std::min(n, kRangeSamples);
		for (std::uint32_t k = 0; k < range_count; ++k)
			range_samples_[k] = samples_[subsample ? begin + rng_.below(n) : begin + k];
		std::fill(mins_.begin(), mins_.end(), INT16_MAX);
		std::fill(maxs_.begin(), maxs_.end(), INT16_MIN);
		for (std::uint32_t k = 0; k < range_count; ++k) {
			const std::int16_t *values = row(range_samples_[k]);
			for (int c = 0; c < count; ++c) {
				mins[c] = std::min(mins[c], values[candidates[c]]);
				maxs[c] = std::max(maxs[c], values[candidates[c]]);
			}
		}
		const std::uint64_t bins = static_cast<std::uint64_t>(bins_);
		for (int c = 0; c < count; ++c) {
			const std::uint64_t values =
				static_cast<std::uint64_t>(maxs[c] - mins[c]) + 1;
			if (values <= bins) {
				bin_counts_[c] = static_cast<int>(values);
				multipliers_[c] = 1ull << 32;
			} else {
				bin_counts_[c] = bins_;
				multipliers_[c] = (bins << 32) / values;
			}
		}

		const double parent_cost = weighted_entropy(w0, w1, table_);
		// A split must gain more than rounding noise.
		double best_cost = parent_cost - 1e-9 * (w0 + w1);
		int best_candidate = -1;
		int best_bin = 0;
		// Integer counts when unweighted: half the histogram, exact sums.
		if (set_.weights.empty()) {
			fill_histogram(begin, end, counts_);
			best_boundary(counts_, w0, w1, best_cost, best_candidate, best_bin);
		} else {
			fill_histogram(begin, end, weights_);
			best_boundary(weights_, w0, w1, best_cost, best_candidate, best_bin);
		}
		if (best_candidate < 0)
			return false;

		// The threshold halfway between the largest value left and the
		// smallest value right of the chosen bin boundary.
		const std::uint16_t feature = candidates[best_candidate];
		int left_max = INT16_MIN, right_min = INT16_MAX;
		for (std::uint32_t i = begin; i < end; ++i) {
			const std::int16_t v = row(samples_[i])[feature];
			if (static_cast<int>(bin_of(v, best_candidate)) <= best_bin)
				left_max = std::max<int>(left_max, v);
			else
				right_min = std::min<int>(right_min, v);
		}
		best_feature = feature;
		best_threshold = static_cast<std::int16_t>((left_max + right_min) >> 1);
		return true;
	}

	const ForestTrainingConfig &config_;
	const TrainingSet &set_;
	Rng rng_;
	const Log2Table &table_;
	int candidates_count_ = 0;
	int bins_ = 0;
	std::vector<std::uint32_t> samples_;
	std::vector<std::uint16_t> feature_pool_;
	std::vector<std::uint16_t> candidates_;
	std::vector<std::int16_t> mins_;
	std::vector<std::int16_t> maxs_;
	std::vector<std::uint64_t> multipliers_;
	std::vector<int> bin_counts_;
	std::vector<std::uint32_t> range_samples_;
	std::vector<std::uint32_t> counts_;
	std::vector<double> weights_;
	std::vector<ForestNode> *nodes_ = nullptr;
};

bool check_config(const ForestTrainingConfig &config, const TrainingSet &set, std::string &error)
{
	if (config.num_trees < 1) {
		error = "num_trees must be at least 1";
		return false;
	}
	if (config.max_depth < 0 || config.max_depth > kForestMaxDepthLimit) {
		error = "max_depth must be in 0.." + std::to_string(kForestMaxDepthLimit);
		return false;
	}
	if (config.min_samples_split < 2) {
		error = "min_samples_split must be at least 2";
		return false;
	}
	if (config.candidate_features_per_node < 1 || config.thresholds_per_feature < 1) {
		error = "candidate_features_per_node and thresholds_per_feature must be at least 1";
		return false;
	}
	if (!std::isfinite(config.bootstrap_fraction) || config.bootstrap_fraction > 16.0) {
		error = "bootstrap_fraction must be finite and at most 16";
		return false;
	}
	if (set.num_samples < 1 || set.num_features < 1 || set.num_features > 65536) {
		error = "training set needs at least one sample and 1..65536 features";
		return false;
	}
	const std::size_t n = static_cast<std::size_t>(set.num_samples);
	if (set.features.size() != n * static_cast<std::size_t>(set.num_features) ||
	    set.labels.size() != n || (!set.weights.empty() && set.weights.size() != n)) {
		error = "training set arrays do not match num_samples x num_features";
		return false;
	}
	for (const std::uint8_t label : set.labels) {
		if (label > 1) {
			error = "training labels must be 0 or 1";
			return false;
		}
	}
	for (const float w : set.weights) {
		if (!(w >= 0.0f) || !std::isfinite(w)) {
			error = "training weights must be finite and non-negative";
			return false;
		}
	}
	return true;
}

} // namespace

bool ForestModel::validate(std::string &error) const
{
	if (num_trees < 1 || tree_roots.size() != static_cast<std::size_t>(num_trees)) {
		error = "num_trees " + std::to_string(num_trees) + " does not match " +
			std::to_string(tree_roots.size()) + " tree roots";
		return false;
	}
	if (max_depth < 0 || max_depth > kForestMaxDepthLimit) {
		error = "max_depth " + std::to_string(max_depth) + " out of range";
		return false;
	}
	if (num_features < 1 || num_features > 65536) {
		error = "num_features " + std::to_string(num_features) + " out of range";
		return false;
	}
	if (nodes.empty() || nodes.size() > UINT32_MAX) {
		error = "node count " + std::to_string(nodes.size()) + " out of range";
		return false;
	}
	if (tree_roots[0] != 0) {
		error = "the first tree does not start at node 0";
		return false;
	}
	std::vector<std::uint8_t> parents(nodes.size(), 0);
	std::vector<int> depth(nodes.size(), 0);
	for (int t = 0; t < num_trees; ++t) {
		const std::size_t begin = tree_roots[t];
		const std::size_t end = t + 1 < num_trees ? tree_roots[t + 1] : nodes.size();
		if (begin >= end || end > nodes.size()) {
			error = "tree " + std::to_string(t) +
				" has an empty or out-of-range node range";
			return false;
		}
		for (std::size_t i = begin; i < end; ++i) {
			const ForestNode &node = nodes[i];
			const std::string where =
				"tree " + std::to_string(t) + " node " + std::to_string(i);
			if (i != begin && parents[i] != 1) {
				error = where + " has " + std::to_string(parents[i]) +
					" parents, not 1";
				return false;
			}
			if (depth[i] > max_depth) {
				error = where + " is deeper than max_depth " +
					std::to_string(max_depth);
				return false;
			}
			if (node.is_leaf()) {
				if (node.right != 0 ||
				    node.probability_q16 > kForestProbabilityOne) {
					error = where + ": malformed leaf";
					return false;
				}
				continue;
			}
			if (node.left <= i || node.right <= i || node.left >= end ||
			    node.right >= end || node.left == node.right) {
				error = where +
					": child index outside the tree or not after its parent";
				return false;
			}
			if (node.feature >= num_features) {
				error = where + ": feature " + std::to_string(node.feature) +
					" >= num_features " + std::to_string(num_features);
				return false;
			}
			for (const std::uint32_t child : { node.left, node.right }) {
				parents[child] =
					static_cast<std::uint8_t>(std::min(parents[child] + 1, 2));
				depth[child] = depth[i] + 1;
			}
		}
	}
	return true;
}

int ForestModel::tree_depth(int t) const
{
	const std::size_t begin = tree_roots[t];
	const std::size_t end = t + 1 < num_trees ? tree_roots[t + 1] : nodes.size();
	std::vector<int> depth(end - begin, 0);
	int deepest = 0;
	for (std::size_t i = begin; i < end; ++i) {
		const ForestNode &node = nodes[i];
		deepest = std::max(deepest, depth[i - begin]);
		if (!node.is_leaf()) {
			depth[node.left - begin] = depth[i - begin] + 1;
			depth[node.right - begin] = depth[i - begin] + 1;
		}
	}
	return deepest;
}

std::uint32_t forest_probability_q16(const ForestModel &model, const std::int16_t *features)
{
	return forest_probability(model, [features](int index) { return features[index]; });
}

bool train_forest(const ForestTrainingConfig &config, const TrainingSet &set, ForestModel &out,
		  std::string &error, ForestProgressFn progress, ForestParallelFor parallel_for)
{
	if (!check_config(config, set, error))
		return false;
	std::vector<std::vector<ForestNode>> trees(config.num_trees);
	std::atomic<int> done{ 0 };
	const auto train_tree = [&](int t) {
		// Each tree's seed depends only on the forest seed and its index.
		std::uint64_t seed_state = config.seed ^ (0xa0761d6478bd642full * (t + 1));
		TreeBuilder builder(config, set, splitmix64(seed_state));
		builder.build(trees[t]);
		const int finished = ++done;
		if (progress)
			progress(finished, config.num_trees);
	};
	if (parallel_for)
		parallel_for(config.num_trees, train_tree);
	else
		for (int t = 0; t < config.num_trees; ++t)
			train_tree(t);

	ForestModel model;
	model.num_trees = config.num_trees;
	model.max_depth = config.max_depth;
	model.num_features = set.num_features;
	std::size_t total = 0;
	for (const std::vector<ForestNode> &tree : trees)
		total += tree.size();
	if (total > UINT32_MAX) {
		error = "forest too large: " + std::to_string(total) + " nodes";
		return false;
	}
	// Each tree in breadth-first order: the top levels, which every sample
	// visits, share cache lines (pre-order scatters the right subtrees).
	model.nodes.reserve(total);
	std::vector<std::uint32_t> order, position;
	for (const std::vector<ForestNode> &tree : trees) {
		const std::uint32_t offset = static_cast<std::uint32_t>(model.nodes.size());
		model.tree_roots.push_back(offset);
		order.assign(1, 0);
		position.assign(tree.size(), 0);
		for (std::size_t k = 0; k < order.size(); ++k) {
			position[order[k]] = static_cast<std::uint32_t>(k);
			const ForestNode &node = tree[order[k]];
			if (!node.is_leaf()) {
				order.push_back(node.left);
				order.push_back(node.right);
			}
		}
		for (const std::uint32_t old_index : order) {
			ForestNode node = tree[old_index];
			if (!node.is_leaf()) {
				node.left = offset + position[node.left];
				node.right = offset + position[node.right];
			}
			model.nodes.push_back(node);
		}
	}
	if (!model.validate(error)) {
		error = "trained forest is invalid: " + error;
		return false;
	}
	out = std::move(model);
	return true;
}

} // namespace gazed::algo
