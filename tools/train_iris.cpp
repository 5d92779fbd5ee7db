// gazed-train-iris --models-dir DIR [options]
//
// Trains the iris/pupil pixel classifier (paper section 5.1) on synthetic
// eyes from the project's own renderer (tools/eyesynth), measures the
// accuracy/speed curve over the number of trees on held-out synthetic eyes,
// and writes DIR/iris.gzforest with the first --trees trees. Deterministic:
// the same options give the same file.
//
// Options: --eyes N (training eyes, 5000), --pixels-per-eye K (48),
// --test-eyes M (300), --trees T (shipped, 12), --train-trees N (trained for
// the curve, 16; at least T), --depth D (13), --min-samples S (10), --candidates C
// (512), --features F (1024), --thresholds B (32), --seed S (1),
// --threads J (2), --dump DIR (PNGs of the first test eyes: ROI, I_prob,
// o_sil with edges, label), --evaluate FILE (no training: the curve of an
// existing model on the same held-out eyes, its own feature parameters;
// --models-dir is then not needed and nothing is written). After the shipped
// tree count's row, per side: the map's probability-weighted centroid inside
// o_eye minus the labels', and the mean-shift centre minus the true centre
// (open eyes, image px). The defaults
// made models/iris.gzforest.
#include <algorithm>
#include <array>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include <opencv2/imgcodecs.hpp>

#include "algo/eye_observation.h"
#include "daemon/forest_file.h"
#include "tools/eyesynth/eye_synth.h"
#include "tools/eye_observer_bench.h"
#include "tools/iris_model_file.h"
#include "tools/iris_training.h"
#include "tools/run_parallel.h"

using namespace gazed;

namespace {

struct Options {
	std::string models_dir;
	int eyes = 5000;
	int pixels_per_eye = 48;
	int test_eyes = 300;
	int trees = 12;
	int train_trees = 16;
	int depth = 13;
	int min_samples = 10;
	int candidates = 512;
	int features = 1024;
	int thresholds = 32;
	std::uint64_t seed = 1;
	int threads = 2;
	std::string dump_dir;	// PGMs of the first test eyes: ROI, I_prob, o_sil
	std::string evaluate;	// a model to evaluate instead of training one
};

double seconds_since(std::chrono::steady_clock::time_point start)
{
	return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

bool parse(int argc, char **argv, Options &o)
{
	for (int i = 1; i < argc; ++i) {
		const std::string arg = argv[i];
		if (i + 1 >= argc) {
			std::fprintf(stderr, "gazed-train-iris: '%s' needs a value\n", arg.c_str());
			return false;
		}
		const char *value = argv[++i];
		if (arg == "--models-dir") {
			o.models_dir = value;
			continue;
		}
		if (arg == "--dump") {
			o.dump_dir = value;
			continue;
		}
		if (arg == "--evaluate") {
			o.evaluate = value;
			continue;
		}
		char *end = nullptr;
		const long long v = std::strtoll(value, &end, 10);
		if (*end != '\0' || v < 0) {
			std::fprintf(stderr, "gazed-train-iris: %s: '%s' is not a count\n", arg.c_str(), value);
			return false;
		}
		if (arg == "--eyes") o.eyes = int(v);
		else if (arg == "--pixels-per-eye") o.pixels_per_eye = int(v);
		else if (arg == "--test-eyes") o.test_eyes = int(v);
		else if (arg == "--trees") o.trees = int(v);
		else if (arg == "--train-trees") o.train_trees = int(v);
		else if (arg == "--depth") o.depth = int(v);
		else if (arg == "--min-samples") o.min_samples = int(v);
		else if (arg == "--candidates") o.candidates = int(v);
		else if (arg == "--features") o.features = int(v);
		else if (arg == "--thresholds") o.thresholds = int(v);
		else if (arg == "--seed") o.seed = std::uint64_t(v);
		else if (arg == "--threads") o.threads = int(v);
		else {
			std::fprintf(stderr, "gazed-train-iris: unknown option '%s'\n", arg.c_str());
			return false;
		}
	}
	if (o.models_dir.empty() && o.evaluate.empty()) {
		std::fprintf(stderr, "usage: gazed-train-iris --models-dir DIR [--eyes N] [--trees T] ...\n");
		return false;
	}
	if (o.train_trees < o.trees)
		o.train_trees = o.trees;
	if (o.trees < 1 || o.eyes < 1 || o.threads < 1 || o.pixels_per_eye < 1) {
		std::fprintf(stderr, "gazed-train-iris: trees, eyes, threads and pixels-per-eye must be >= 1\n");
		return false;
	}
	return true;
}

// Eyes as the observer sees them in use: mostly open, some half or fully
// closed, every width from far to near.
eyesynth::EyeSynthParams synth_params()
{
	eyesynth::EyeSynthParams p;
	p.eye_width_min_px = 12.0;
	p.eye_width_max_px = 80.0;
	p.closed_fraction = 0.1;
	p.half_fraction = 0.15;
	return p;
}

struct CurvePoint {
	int trees;
	double pixel_accuracy;
	double silhouette_iou;
	double pupil_within_5;	// share of eyes with the centre within 0.05 eye width
	double pupil_median;	// median error / eye width
	double us_per_eye;	// classify() only, mean over the test eyes
	double us_observe;	// whole observe()
	std::size_t bytes;
};

// Side by side, 4x: normalised ROI with the pupil (white) and truth
// (black), I_prob, o_sil + o_eye outline + kept edges, label.
void dump(const std::string &stem, const eyesynth::EyeSample &t, const algo::EyeObserver &observer,
	  const algo::EyeObservation &obs)
{
	const int w = obs.roi_width, h = obs.roi_height, z = 4;
	eyesynth::GrayImage out;
	out.resize(4 * w * z, h * z, 0);
	const algo::Point2f c = algo::eye_image_to_roi(obs, obs.pupil);
	const algo::Point2f g = algo::eye_image_to_roi(obs, t.pupil_px);
	std::vector<std::uint8_t> edge(w * h, 0);
	for (int k = 0; k < obs.edge_count; ++k)
		edge[int(obs.edges[k].y) * w + int(obs.edges[k].x)] = 1;
	for (int y = 0; y < h * z; ++y)
		for (int x = 0; x < w * z; ++x) {
			const int i = (y / z) * w + x / z;
			std::uint8_t v = observer.preprocessor().pixels()[algo::EyePreprocessor::padded_index(x / z, y / z)];
			const float fx = float(x) / z, fy = float(y) / z;
			if (obs.pupil_valid && std::hypot(fx - c.x, fy - c.y) < 0.4f)
				v = 255;
			if (std::hypot(fx - g.x, fy - g.y) < 0.4f)
				v = 0;
			out.at(x, y) = v;
			out.at(x + w * z, y) = std::uint8_t(obs.iris_probability_q16[i] >> 8);
			out.at(x + 2 * w * z, y) = edge[i] ? 255 : obs.silhouette[i] ? 160 : obs.eye_mask[i] ? 60 : 0;
			out.at(x + 3 * w * z, y) = iris_training::label_at(t, obs, x / z, y / z) ? 200 : (obs.eye_mask[i] ? 60 : 0);
		}
	cv::imwrite(stem + ".png", cv::Mat(out.height, out.width, CV_8UC1, out.pixels.data()));
}

} // namespace

int main(int argc, char **argv)
{
	Options o;
	if (!parse(argc, argv, o))
		return 2;
	std::string error;
	algo::IrisFeatureParams feature_params;
	feature_params.num_features = o.features;
	algo::EyeObserverConfig observer_config;
	observer_config.features = feature_params;
	algo::EyeRegionConfig region = observer_config.region;
	region.low_percentile = feature_params.low_percentile;
	region.high_percentile = feature_params.high_percentile;
	region.min_eye_width_roi = static_cast<float>(feature_params.roi_min_eye_width);
	region.max_eye_width_roi = static_cast<float>(feature_params.roi_max_eye_width);
	algo::IrisFeatureLayout layout;
	algo::EyePreprocessor prep;
	if (!layout.generate(feature_params, error) || !prep.configure(region, error)) {
		std::fprintf(stderr, "gazed-train-iris: %s\n", error.c_str());
		return 2;
	}

	const auto start = std::chrono::steady_clock::now();
	auto obs = std::make_unique<algo::EyeObservation>();
	algo::ForestModel forest;
	double train_seconds = 0.0;
	if (!o.evaluate.empty()) {
		if (!load_iris_model(o.evaluate, forest, observer_config, error)) {
			std::fprintf(stderr, "gazed-train-iris: %s\n", error.c_str());
			return 1;
		}
		o.trees = o.train_trees = forest.num_trees;
		std::printf("evaluating %s (%d trees)\n", o.evaluate.c_str(), forest.num_trees);
	} else {
		// Training rows.
		eyesynth::EyeSynth synth(o.seed, synth_params());
		algo::SplitMix64 pick{ o.seed * 7919 + 13 };
		algo::IrisFeatureTable table;
		algo::TrainingSet set;
		set.num_features = o.features;
		set.features.reserve(std::size_t(o.eyes) * o.pixels_per_eye * o.features);
		eyesynth::EyeSample sample;
		int used_eyes = 0;
		for (int e = 0; e < o.eyes; ++e) {
			if (!synth.next(sample, error)) {
				std::fprintf(stderr, "gazed-train-iris: synthetic eye %d: %s\n", e, error.c_str());
				return 1;
			}
			if (!prep.prepare(sample.image.view(), sample.landmarks, sample.side, *obs))
				continue;
			table.map(layout, prep);
			if (iris_training::append_pixels(table, prep, sample, *obs, o.pixels_per_eye, pick, set.features,
							 set.labels) > 0)
				++used_eyes;
			if ((e + 1) % 500 == 0) {
				std::printf("\rrendering eyes %d/%d", e + 1, o.eyes);
				std::fflush(stdout);
			}
		}
		set.num_samples = int(set.labels.size());
		const long positives = std::count(set.labels.begin(), set.labels.end(), 1);
		std::printf("\r%d eyes (%d with an eye region), %d pixels (%.1f%% iris/pupil) x %d features, %.1f s\n",
			    o.eyes, used_eyes, set.num_samples, 100.0 * positives / std::max(1, set.num_samples),
			    o.features, seconds_since(start));

		algo::ForestTrainingConfig config;
		config.num_trees = o.train_trees;
		config.max_depth = o.depth;
		config.min_samples_split = o.min_samples;
		config.candidate_features_per_node = o.candidates;
		config.thresholds_per_feature = o.thresholds;
		config.bootstrap_fraction = 1.0;
		config.seed = o.seed;
		const int threads = o.threads;
		const auto parallel_for = [threads](int count, const std::function<void(int)> &body) {
			tools::run_parallel(count, threads, body);
		};
		std::mutex progress_mutex;
		const auto train_start = std::chrono::steady_clock::now();
		const auto progress = [&](int done, int total) {
			std::lock_guard<std::mutex> lock(progress_mutex);
			const double elapsed = seconds_since(train_start);
			std::printf("\rtraining trees %d/%d, %.0f s, about %.0f s left ", done, total, elapsed,
				    elapsed / done * (total - done));
			std::fflush(stdout);
		};
		std::printf("training %d trees, depth %d, min %d samples, %d candidates x %d thresholds, %d thread(s)\n",
			    config.num_trees, config.max_depth, config.min_samples_split,
			    config.candidate_features_per_node, config.thresholds_per_feature, threads);
		if (!algo::train_forest(config, set, forest, error, progress, parallel_for)) {
			std::fprintf(stderr, "\ngazed-train-iris: %s\n", error.c_str());
			return 1;
		}
		train_seconds = seconds_since(train_start);
		std::printf("\ntrained in %.1f s, %zu nodes\n", train_seconds, forest.nodes.size());
		set = algo::TrainingSet();
	}

	// Held-out synthetic eyes (another seed), rendered once.
	eyesynth::EyeSynth test_synth(o.seed + 1000003, synth_params());
	std::vector<eyesynth::EyeSample> tests(o.test_eyes);
	for (auto &t : tests)
		if (!test_synth.next(t, error)) {
			std::fprintf(stderr, "gazed-train-iris: test eye: %s\n", error.c_str());
			return 1;
		}

	// Eyes as a webcam sees them (30-40 px wide, open), for the timing.
	eyesynth::EyeSynthParams webcam_params = synth_params();
	webcam_params.eye_width_min_px = 30.0;
	webcam_params.eye_width_max_px = 40.0;
	webcam_params.closed_fraction = 0.0;
	webcam_params.half_fraction = 0.0;
	eyesynth::EyeSynth webcam_synth(o.seed + 2000003, webcam_params);
	std::vector<eyesynth::EyeSample> webcam_samples(100);
	std::vector<EyeBenchInput> webcam;
	for (auto &t : webcam_samples) {
		if (!webcam_synth.next(t, error)) {
			std::fprintf(stderr, "gazed-train-iris: test eye: %s\n", error.c_str());
			return 1;
		}
		webcam.push_back({ t.image.view(), t.landmarks, t.side });
	}

	std::vector<int> counts;
	for (int t : { 1, 2, 4, 6, 8, 10, 12, 16, 20, 24, 30, 40, 60 })
		if (t <= o.train_trees)
			counts.push_back(t);
	if (std::find(counts.begin(), counts.end(), o.train_trees) == counts.end())
		counts.push_back(o.train_trees);
	if (std::find(counts.begin(), counts.end(), o.trees) == counts.end())
		counts.push_back(o.trees);
	std::sort(counts.begin(), counts.end());
	std::printf("accuracy on %d held-out synthetic eyes (pupil columns: open eyes), time per eye "
		    "on 100 open eyes 30-40 px wide:\n", o.test_eyes);
	std::printf("%6s %9s %9s %11s %11s %11s %11s %9s\n", "trees", "pixel_acc", "sil_IoU", "pupil<=.05w",
		    "pupil_med/w", "classify_us", "eye_us", "KB");
	for (int trees : counts) {
		const algo::ForestModel model = iris_training::first_trees(forest, trees);
		algo::EyeObserver observer;
		if (!observer.configure(model, observer_config, error)) {
			std::fprintf(stderr, "gazed-train-iris: %s\n", error.c_str());
			return 1;
		}
		std::array<std::vector<std::array<double, 2>>, 2> centroid, shift;
		long mask = 0, correct = 0, inter = 0, uni = 0;
		int open = 0, within = 0;
		std::vector<double> pupil_errors;
		int timed = 0;
		for (const auto &t : tests) {
			if (!observer.observe(t.image.view(), t.landmarks, t.side, *obs))
				continue;
			++timed;
			if (!o.dump_dir.empty() && trees == o.trees && timed <= 40)
				dump(o.dump_dir + "/eye" + std::to_string(timed), t, observer, *obs);
			const iris_training::EyeScore s = iris_training::score_eye(t, *obs);
			if (trees == o.trees && !t.closed && t.pupil_visible && t.openness > 0.5) {
				// The map's centroid against the labels' (o_eye), and the
				// mean shift against the true centre, image px, per side.
				const int side = t.side == algo::EyeSide::Left;
				double dx = 0, dy = 0;
				if (iris_training::map_centroid_offset(
					    *obs, [&](int x, int y) { return double(iris_training::label_at(t, *obs, x, y)); },
					    dx, dy)) {
					centroid[side].push_back({ dx, dy });
					if (obs->pupil_valid)
						shift[side].push_back({ obs->pupil_mean_shift.x - t.pupil_px.x,
									obs->pupil_mean_shift.y - t.pupil_px.y });
				}
			}
			mask += s.mask_pixels;
			correct += s.correct_pixels;
			inter += s.intersection;
			uni += s.silhouette_pixels + s.label_pixels - s.intersection;
			if (!t.closed && t.pupil_visible && t.openness > 0.5) {
				++open;
				const double e = s.pupil_found ? s.pupil_error_px / t.eye_width_px : 1e9;
				pupil_errors.push_back(e);
				within += e <= 0.05;
			}
		}
		std::sort(pupil_errors.begin(), pupil_errors.end());
		CurvePoint p;
		p.trees = trees;
		p.pixel_accuracy = double(correct) / std::max(1L, mask);
		p.silhouette_iou = double(inter) / std::max(1L, uni);
		p.pupil_within_5 = double(within) / std::max(1, open);
		p.pupil_median = pupil_errors.empty() ? 0.0 : pupil_errors[pupil_errors.size() / 2];
		const EyeBenchTimes times = bench_eye_observer(observer, webcam, 3);
		p.us_per_eye = times.classify_us;
		p.us_observe = times.total_us;
		p.bytes = model.nodes.size() * sizeof(algo::ForestNode);
		std::printf("%6d %9.4f %9.4f %11.3f %11.4f %11.1f %11.1f %9zu\n", p.trees, p.pixel_accuracy,
			    p.silhouette_iou, p.pupil_within_5, p.pupil_median, p.us_per_eye, p.us_observe,
			    p.bytes / 1024);
		for (int side = 0; side < 2 && trees == o.trees; ++side)
			for (const auto *v : { &centroid[side], &shift[side] }) {
				double mx = 0, my = 0;
				std::vector<double> xs, ys;
				for (const auto &d : *v) {
					mx += d[0];
					my += d[1];
					xs.push_back(d[0]);
					ys.push_back(d[1]);
				}
				std::sort(xs.begin(), xs.end());
				std::sort(ys.begin(), ys.end());
				const std::size_t n = v->size();
				std::printf("%s eyes, %s over %zu: mean dx %+.3f dy %+.3f, median dx %+.3f dy %+.3f px\n",
					    side ? "left" : "right",
					    v == &centroid[side] ? "map centroid - label centroid" : "mean shift - true centre",
					    n, n ? mx / n : 0.0, n ? my / n : 0.0, n ? xs[n / 2] : 0.0, n ? ys[n / 2] : 0.0);
			}
		std::fflush(stdout);
	}

	if (!o.evaluate.empty())
		return 0;
	const algo::ForestModel shipped = iris_training::first_trees(forest, o.trees);
	const std::string path = o.models_dir + "/iris.gzforest";
	if (!daemon::save_forest(path, shipped, algo::kIrisModelKind, algo::iris_params_to_strings(feature_params),
				 error)) {
		std::fprintf(stderr, "gazed-train-iris: %s\n", error.c_str());
		return 1;
	}
	std::printf("wrote %s: %d trees, %zu nodes, %zu KB; total %.1f s (training %.1f s)\n", path.c_str(),
		    o.trees, shipped.nodes.size(), shipped.nodes.size() * sizeof(algo::ForestNode) / 1024,
		    seconds_since(start), train_seconds);
	return 0;
}
