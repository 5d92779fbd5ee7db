// gazed-forest-bench: trains a forest (default 60 trees, depth 13) on a
// synthetic pixel-difference-like task, prints the training time, inference
// ns/sample, and held-out accuracy and ns/sample for the first 5, 10, 20, 30
// and 60 trees: the curve that will choose the tree count on real features.
#include <algorithm>
#include <atomic>
#include <chrono>
#include <mutex>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <thread>
#include <vector>

#include "algo/random_forest.h"
#include "algo/splitmix.h"
#include "tools/run_parallel.h"

namespace {

using gazed::algo::ForestModel;
using gazed::algo::ForestTrainingConfig;
using gazed::algo::TrainingSet;

struct Options {
	int samples = 200000;
	int test_samples = 20000;
	int features = 512;
	int trees = 60;
	int depth = 13;
	int candidates = 512;
	int thresholds = 32;
	int threads = 2;
	std::uint64_t seed = 1;
};

using SplitMix = gazed::algo::SplitMix64;

constexpr int kLatents = 8;

// Like pixel pairs: every feature is the difference of two of 8 hidden
// "pixels" (or of one and 0) plus noise; the label is a nonlinear function of
// the hidden values with 3% of the labels flipped.
TrainingSet make_set(const Options &options, int samples, std::uint64_t seed)
{
	SplitMix layout{ 12345 };	// the same feature layout for train and test
	std::vector<int> first(options.features), second(options.features);
	for (int f = 0; f < options.features; ++f) {
		first[f] = layout.in(0, kLatents - 1);
		second[f] = layout.in(0, kLatents);	// kLatents: the constant 0
	}
	SplitMix rng{ seed };
	TrainingSet set;
	set.num_samples = samples;
	set.num_features = options.features;
	set.features.resize(static_cast<std::size_t>(samples) * options.features);
	set.labels.resize(samples);
	int latent[kLatents + 1];
	for (int i = 0; i < samples; ++i) {
		for (int k = 0; k < kLatents; ++k)
			latent[k] = rng.in(-128, 127);
		latent[kLatents] = 0;
		const bool a = latent[0] + latent[1] - latent[2] > 20;
		const bool b = latent[3] > 0 && latent[4] < latent[5];
		bool label = a != b;
		if (rng.next() % 100 < 3)
			label = !label;
		set.labels[i] = label ? 1 : 0;
		std::int16_t *row = &set.features[static_cast<std::size_t>(i) * options.features];
		for (int f = 0; f < options.features; ++f)
			row[f] = static_cast<std::int16_t>(latent[first[f]] - latent[second[f]] +
							   rng.in(-16, 16));
	}
	return set;
}

// The first trees of a forest: a forest of its own.
ForestModel first_trees(const ForestModel &model, int trees)
{
	ForestModel out = model;
	out.num_trees = trees;
	out.tree_roots.resize(trees);
	if (trees < model.num_trees)
		out.nodes.resize(model.tree_roots[trees]);
	return out;
}

struct Evaluation {
	double accuracy;
	double ns_per_sample;
	double lazy_ns_per_sample;
};

double nanoseconds(std::chrono::steady_clock::time_point start,
		   std::chrono::steady_clock::time_point stop)
{
	return std::chrono::duration<double, std::nano>(stop - start).count();
}

Evaluation evaluate(const ForestModel &model, const TrainingSet &set)
{
	const int features = set.num_features;
	std::vector<std::uint32_t> probabilities(set.num_samples);
	const int rounds = 3;
	double best = 1e300, best_lazy = 1e300;
	std::uint64_t checksum = 0;
	for (int round = 0; round < rounds; ++round) {
		auto start = std::chrono::steady_clock::now();
		for (int i = 0; i < set.num_samples; ++i)
			probabilities[i] = gazed::algo::forest_probability_q16(
				model, &set.features[static_cast<std::size_t>(i) * features]);
		auto stop = std::chrono::steady_clock::now();
		best = std::min(best, nanoseconds(start, stop));
		start = std::chrono::steady_clock::now();
		for (int i = 0; i < set.num_samples; ++i) {
			const std::int16_t *row =
				&set.features[static_cast<std::size_t>(i) * features];
			checksum += gazed::algo::forest_probability(model, [row](int f) {
				return row[f];
			});
		}
		stop = std::chrono::steady_clock::now();
		best_lazy = std::min(best_lazy, nanoseconds(start, stop));
	}
	int correct = 0;
	std::uint64_t array_sum = 0;
	for (int i = 0; i < set.num_samples; ++i) {
		array_sum += probabilities[i];
		const bool predicted = probabilities[i] > gazed::algo::kForestProbabilityOne / 2;
		correct += predicted == (set.labels[i] != 0);
	}
	if (array_sum * rounds != checksum)
		std::fprintf(stderr, "warning: lazy and array inference disagree\n");
	return { static_cast<double>(correct) / set.num_samples, best / set.num_samples,
		 best_lazy / set.num_samples };
}

bool parse(int argc, char **argv, Options &options)
{
	for (int i = 1; i < argc; ++i) {
		const std::string arg = argv[i];
		if (arg == "--help" || i + 1 >= argc) {
			std::printf("usage: gazed-forest-bench [--samples N] [--test-samples N] "
				    "[--features F] [--trees T] [--depth D] [--candidates C] "
				    "[--thresholds K] [--threads J] [--seed S]\n");
			return false;
		}
		const long value = std::strtol(argv[++i], nullptr, 10);
		if (arg == "--samples") options.samples = static_cast<int>(value);
		else if (arg == "--test-samples") options.test_samples = static_cast<int>(value);
		else if (arg == "--features") options.features = static_cast<int>(value);
		else if (arg == "--trees") options.trees = static_cast<int>(value);
		else if (arg == "--depth") options.depth = static_cast<int>(value);
		else if (arg == "--candidates") options.candidates = static_cast<int>(value);
		else if (arg == "--thresholds") options.thresholds = static_cast<int>(value);
		else if (arg == "--threads") options.threads = static_cast<int>(value);
		else if (arg == "--seed") options.seed = static_cast<std::uint64_t>(value);
		else {
			std::fprintf(stderr, "gazed-forest-bench: unknown option %s\n",
				     arg.c_str());
			return false;
		}
	}
	return options.samples > 0 && options.test_samples > 0 && options.features > 0 &&
	       options.trees > 0 && options.threads > 0;
}

} // namespace

int main(int argc, char **argv)
{
	Options options;
	if (!parse(argc, argv, options))
		return 2;
	const TrainingSet train = make_set(options, options.samples, options.seed * 2 + 1);
	const TrainingSet test = make_set(options, options.test_samples, options.seed * 2 + 2);

	ForestTrainingConfig config;
	config.num_trees = options.trees;
	config.max_depth = options.depth;
	config.min_samples_split = 10;
	config.candidate_features_per_node = options.candidates;
	config.thresholds_per_feature = options.thresholds;
	config.bootstrap_fraction = 1.0;
	config.seed = options.seed;

	// Trees from an atomic counter on J threads; the model does not depend on J.
	const int threads = options.threads;
	const auto parallel_for = [threads](int count, const std::function<void(int)> &body) {
		gazed::tools::run_parallel(count, threads, body);
	};

	std::printf("synthetic task: %d train / %d held-out samples x %d features\n",
		    options.samples, options.test_samples, options.features);
	std::printf("training %d trees, depth %d, %d candidate features x %d thresholds, "
		    "%d thread(s)\n",
		    config.num_trees, config.max_depth, config.candidate_features_per_node,
		    config.thresholds_per_feature, threads);
	std::fflush(stdout);
	ForestModel model;
	std::string error;
	const auto start = std::chrono::steady_clock::now();
	std::mutex progress_mutex;
	const auto progress = [&start, &progress_mutex](int done, int total) {
		const std::lock_guard<std::mutex> lock(progress_mutex);
		if (done % 10 == 0 || done == total) {
			const double s = std::chrono::duration<double>(
						 std::chrono::steady_clock::now() - start)
						 .count();
			std::printf("  %d/%d trees, %.1f s\n", done, total, s);
			std::fflush(stdout);
		}
	};
	if (!gazed::algo::train_forest(config, train, model, error, progress, parallel_for)) {
		std::fprintf(stderr, "gazed-forest-bench: %s\n", error.c_str());
		return 1;
	}
	const double seconds =
		std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
	int deepest = 0;
	for (int t = 0; t < model.num_trees; ++t)
		deepest = std::max(deepest, model.tree_depth(t));
	std::printf("training: %.1f s (%.2f s per tree), %zu nodes (%.1f MB), deepest tree %d\n",
		    seconds, seconds / model.num_trees, model.nodes.size(),
		    model.nodes.size() * sizeof(gazed::algo::ForestNode) / 1e6, deepest);
	const Evaluation full = evaluate(model, test);
	std::printf("inference, %d trees: %.0f ns/sample (array), %.0f ns/sample (lazy features)\n",
		    model.num_trees, full.ns_per_sample, full.lazy_ns_per_sample);

	std::printf("\n trees  held-out accuracy  ns/sample\n");
	for (const int trees : { 5, 10, 20, 30, 60 }) {
		if (trees > model.num_trees)
			break;
		const Evaluation e = evaluate(first_trees(model, trees), test);
		std::printf(" %5d  %17.4f  %9.0f\n", trees, e.accuracy, e.ns_per_sample);
	}
	return 0;
}
