// gazed-train-eye-close --models-dir DIR: trains the eye-close detector
// (paper section 6.4: 30 trees, depth 10, 10x augmentation by random
// similarity transforms of the landmarks) on the project's own synthetic eyes
// (tools/eyesynth) and writes DIR/eye-close.gzforest. Reproducible: fixed
// seeds, the same model whatever the thread count. Prints a progress bar and,
// last, the accuracy on held-out synthetic eyes.
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <mutex>
#include <string>

#include "algo/eye_close_detector.h"
#include "algo/random_forest.h"
#include "daemon/forest_file.h"
#include "tools/eye_close_synth.h"

namespace {

struct Options {
	std::string models_dir;
	std::string output_name = "eye-close.gzforest";
	int samples = 4000;
	int test_samples = 1000;
	int augment = 10;
	int trees = 30;
	int depth = 10;
	int features = gazed::algo::kEyeCloseDefaultFeatures;
	int candidates = 512;
	int thresholds = 32;
	int threads = 2;
	std::uint64_t seed = 1;
};

void usage(std::FILE *out)
{
	std::fprintf(out,
		     "usage: gazed-train-eye-close --models-dir DIR [--output NAME] [--samples N]\n"
		     "       [--test-samples N] [--augment K] [--trees T] [--depth D] [--features F]\n"
		     "       [--candidates C] [--thresholds K] [--threads J] [--seed S]\n"
		     "Writes DIR/NAME (default eye-close.gzforest).\n");
}

bool parse(int argc, char **argv, Options &options)
{
	for (int i = 1; i < argc; ++i) {
		const std::string arg = argv[i];
		if (arg == "--help" || arg == "-h") {
			usage(stdout);
			std::exit(0);
		}
		if (i + 1 >= argc) {
			std::fprintf(stderr, "gazed-train-eye-close: %s needs a value\n", arg.c_str());
			return false;
		}
		const std::string value = argv[++i];
		char *end = nullptr;
		const long long number = std::strtoll(value.c_str(), &end, 10);
		const bool is_number = end && *end == '\0' && !value.empty();
		if (arg == "--models-dir") {
			options.models_dir = value;
			continue;
		}
		if (arg == "--output") {
			options.output_name = value;
			continue;
		}
		if (!is_number || number < 0) {
			std::fprintf(stderr, "gazed-train-eye-close: %s: '%s' is not a non-negative integer\n",
				     arg.c_str(), value.c_str());
			return false;
		}
		const int n = static_cast<int>(number);
		if (arg == "--samples") options.samples = n;
		else if (arg == "--test-samples") options.test_samples = n;
		else if (arg == "--augment") options.augment = n;
		else if (arg == "--trees") options.trees = n;
		else if (arg == "--depth") options.depth = n;
		else if (arg == "--features") options.features = n;
		else if (arg == "--candidates") options.candidates = n;
		else if (arg == "--thresholds") options.thresholds = n;
		else if (arg == "--threads") options.threads = n;
		else if (arg == "--seed") options.seed = static_cast<std::uint64_t>(number);
		else {
			std::fprintf(stderr, "gazed-train-eye-close: unknown option %s\n", arg.c_str());
			return false;
		}
	}
	if (options.models_dir.empty()) {
		std::fprintf(stderr, "gazed-train-eye-close: --models-dir is required\n");
		return false;
	}
	if (options.samples < 10 || options.augment < 1 || options.trees < 1 || options.depth < 1 ||
	    options.depth > gazed::algo::kForestMaxDepthLimit || options.features < 1 ||
	    options.features > gazed::algo::kEyeCloseMaxFeatures || options.threads < 1) {
		std::fprintf(stderr, "gazed-train-eye-close: an option is out of range "
				     "(samples >= 10, augment/trees/features/threads >= 1, depth 1..%d)\n",
			     gazed::algo::kForestMaxDepthLimit);
		return false;
	}
	return true;
}

// One line redrawn in place on stderr.
class ProgressBar {
public:
	explicit ProgressBar(const char *what) : what_(what), start_(std::chrono::steady_clock::now()) {}

	void update(int done, int total)
	{
		const std::lock_guard<std::mutex> lock(mutex_);
		const int width = 30;
		const int filled = total > 0 ? done * width / total : width;
		if (filled == last_filled_ && done != total)
			return;
		last_filled_ = filled;
		char bar[width + 1];
		for (int k = 0; k < width; ++k)
			bar[k] = k < filled ? '#' : '.';
		bar[width] = '\0';
		std::fprintf(stderr, "\r  %-10s [%s] %d/%d  %.1f s", what_, bar, done, total, seconds());
		if (done == total)
			std::fprintf(stderr, "\n");
		std::fflush(stderr);
	}
	double seconds() const
	{
		return std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
	}

private:
	const char *what_;
	std::chrono::steady_clock::time_point start_;
	std::mutex mutex_;
	int last_filled_ = -1;
};

struct Scores {
	int total = 0, correct = 0, tp = 0, fp = 0, fn = 0;	// positives: closed
	double accuracy() const { return total ? 100.0 * correct / total : 0.0; }
	double precision() const { return tp + fp ? 100.0 * tp / (tp + fp) : 0.0; }
	double recall() const { return tp + fn ? 100.0 * tp / (tp + fn) : 0.0; }
};

Scores score(const gazed::algo::EyeCloseDetector &detector, const gazed::tools::EyeClosePatches &set)
{
	Scores s;
	for (int i = 0; i < set.count; ++i) {
		if (!set.valid[i])
			continue;
		const std::uint32_t p = detector.open_probability_q16(
			&set.pixels[static_cast<std::size_t>(i) * gazed::algo::kEyePatchPixels]);
		const bool said_closed = p < gazed::algo::kForestProbabilityOne / 2;
		const bool closed = set.open[i] == 0;
		++s.total;
		s.correct += said_closed == closed;
		s.tp += said_closed && closed;
		s.fp += said_closed && !closed;
		s.fn += !said_closed && closed;
	}
	return s;
}

} // namespace

int main(int argc, char **argv)
{
	using namespace gazed;
	Options options;
	if (!parse(argc, argv, options)) {
		usage(stderr);
		return 2;
	}
	const std::string path = options.models_dir + "/" + options.output_name;
	const auto start = std::chrono::steady_clock::now();

	tools::EyeCloseSynthConfig data;
	data.base_samples = options.samples;
	data.augment = options.augment;
	data.seed = options.seed;
	data.threads = options.threads;
	std::printf("eye-close: rendering %d synthetic eyes x %d augmented patches (seed %llu)\n",
		    options.samples, options.augment, static_cast<unsigned long long>(options.seed));
	std::fflush(stdout);
	tools::EyeClosePatches train;
	std::string error;
	{
		ProgressBar bar("rendering");
		if (!tools::make_eye_close_patches(data, train, error,
						   [&bar](int done, int total) { bar.update(done, total); })) {
			std::fprintf(stderr, "gazed-train-eye-close: %s\n", error.c_str());
			return 1;
		}
	}
	int closed = 0;
	for (int i = 0; i < train.count; ++i)
		closed += train.valid[i] && train.open[i] == 0;
	const algo::EyeCloseFeatureLayout layout =
		algo::make_eye_close_layout(options.features, algo::kEyeCloseDefaultLayoutSeed);
	const algo::TrainingSet set = tools::eye_close_training_set(train, layout);
	std::printf("eye-close: %d patches (%d closed, %d open) x %d features\n", set.num_samples,
		    closed, set.num_samples - closed, options.features);
	std::fflush(stdout);

	algo::ForestTrainingConfig config;
	config.num_trees = options.trees;
	config.max_depth = options.depth;
	config.min_samples_split = 10;
	config.candidate_features_per_node = options.candidates;
	config.thresholds_per_feature = options.thresholds;
	config.bootstrap_fraction = 1.0;
	config.seed = options.seed;
	const int threads = options.threads;
	const auto parallel_for = [threads](int count, const std::function<void(int)> &body) {
		tools::run_parallel(count, threads, body);
	};
	algo::ForestModel model;
	const auto train_start = std::chrono::steady_clock::now();
	{
		ProgressBar bar("training");
		if (!algo::train_forest(config, set, model, error,
					[&bar](int done, int total) { bar.update(done, total); },
					parallel_for)) {
			std::fprintf(stderr, "gazed-train-eye-close: %s\n", error.c_str());
			return 1;
		}
	}
	const double train_seconds =
		std::chrono::duration<double>(std::chrono::steady_clock::now() - train_start).count();
	const auto params = algo::eye_close_model_params(options.features, algo::kEyeCloseDefaultLayoutSeed);
	if (!daemon::save_forest(path, model, algo::kEyeCloseModelKind, params, error)) {
		std::fprintf(stderr, "gazed-train-eye-close: %s\n", error.c_str());
		return 1;
	}
	std::printf("eye-close: %d trees, depth %d, %zu nodes (%.1f KB), forest trained in %.1f s; wrote %s\n",
		    model.num_trees, model.max_depth, model.nodes.size(),
		    model.nodes.size() * sizeof(algo::ForestNode) / 1024.0, train_seconds, path.c_str());

	algo::EyeCloseDetector detector;
	if (!detector.configure(model, params, error)) {
		std::fprintf(stderr, "gazed-train-eye-close: %s\n", error.c_str());
		return 1;
	}
	const Scores on_train = score(detector, train);
	// Held-out: other eyes than training, framed from their noisy landmarks
	// with one augmented frame each; every eye the renderer draws (half-closed
	// ones judged by its closed flag), and the clear cases only.
	tools::EyeClosePatches test, test_all;
	if (options.test_samples > 0) {
		tools::EyeCloseSynthConfig held_out = data;
		held_out.base_samples = options.test_samples;
		held_out.augment = 2;
		held_out.seed = options.seed + 1000003;
		ProgressBar bar("held-out");
		if (!tools::make_eye_close_patches(held_out, test, error,
						   [&bar](int done, int total) { bar.update(done, total); })) {
			std::fprintf(stderr, "gazed-train-eye-close: %s\n", error.c_str());
			return 1;
		}
		held_out.clear_only = false;
		held_out.seed = options.seed + 2000003;
		ProgressBar bar_all("held-out2");
		if (!tools::make_eye_close_patches(held_out, test_all, error,
						   [&bar_all](int done, int total) { bar_all.update(done, total); })) {
			std::fprintf(stderr, "gazed-train-eye-close: %s\n", error.c_str());
			return 1;
		}
	}
	const double total_seconds =
		std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
	std::printf("eye-close: training patches accuracy %.2f%%\n", on_train.accuracy());
	if (test.count > 0) {
		const Scores all = score(detector, test_all);
		std::printf("eye-close: held-out synthetic, every eye incl. half-closed: %d patches, "
			    "accuracy %.2f%%\n", all.total, all.accuracy());
		const Scores s = score(detector, test);
		std::printf("eye-close: held-out synthetic: closed precision %.2f%%, recall %.2f%%\n",
			    s.precision(), s.recall());
		std::printf("eye-close: %d held-out synthetic patches (clear cases), accuracy %.2f%% (%.1f s in all)\n",
			    s.total, s.accuracy(), total_seconds);
	} else {
		std::printf("eye-close: done in %.1f s\n", total_seconds);
	}
	return 0;
}
