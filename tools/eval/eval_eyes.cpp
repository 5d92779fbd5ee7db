// gazed-eval eyes DIR: the eye-close detector (algo/eye_close_detector.h) on
// folders of eye crops, DIR/open and DIR/closed (e.g. the CEW crops in
// ../shared/data/eyes-open-closed-dev), each crop taken as the framed eye
// patch; a name ending in _L is the subject's left eye and is mirrored into
// the detector's canonical orientation. Prints precision and recall of
// "closed", then `eyes: N crops, accuracy X%`.
#include <algorithm>
#include <array>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "algo/eye_close_detector.h"
#include "daemon/forest_file.h"
#include "hal/replay/recording.h"
#include "tools/eval/eval_registry.h"

namespace gazed::eval {

namespace {

namespace fs = std::filesystem;

// The repository's models/ folder, from this file's own path.
std::string default_model_path()
{
	std::string file = __FILE__;
	const std::string tail = "tools/eval/eval_eyes.cpp";
	if (file.size() >= tail.size() && file.compare(file.size() - tail.size(), tail.size(), tail) == 0)
		return file.substr(0, file.size() - tail.size()) + "models/eye-close.gzforest";
	return "models/eye-close.gzforest";
}

struct Crop {
	std::string path;
	bool closed = false;
	algo::EyeSide side = algo::EyeSide::Right;
	float open_probability = 0.5f;
};

bool list_crops(const std::string &dir, bool closed, std::vector<Crop> &crops, std::string &error)
{
	std::error_code ec;
	fs::directory_iterator it(dir, ec);
	if (ec) {
		error = dir + ": " + ec.message();
		return false;
	}
	std::vector<std::string> names;
	for (const fs::directory_entry &entry : it) {
		if (!entry.is_regular_file())
			continue;
		std::string ext = entry.path().extension().string();
		std::transform(ext.begin(), ext.end(), ext.begin(), ::tolower);
		if (ext == ".jpg" || ext == ".jpeg" || ext == ".png" || ext == ".pgm" || ext == ".bmp")
			names.push_back(entry.path().string());
	}
	std::sort(names.begin(), names.end());
	for (const std::string &name : names) {
		Crop crop;
		crop.path = name;
		crop.closed = closed;
		const std::string stem = fs::path(name).stem().string();
		if (stem.size() >= 2 && stem.compare(stem.size() - 2, 2, "_L") == 0)
			crop.side = algo::EyeSide::Left;
		crops.push_back(crop);
	}
	return true;
}

void write_failures(const std::string &path, const std::vector<const Crop *> &failures)
{
	const int scale = 4, cell = 24 * scale + 4, columns = 16;
	const int shown = std::min<int>(static_cast<int>(failures.size()), 512);
	const int rows = std::max(1, (shown + columns - 1) / columns);
	cv::Mat sheet(rows * cell, columns * cell, CV_8UC3, cv::Scalar(40, 40, 40));
	for (int k = 0; k < shown; ++k) {
		const Crop &crop = *failures[k];
		cv::Mat gray = cv::imread(crop.path, cv::IMREAD_GRAYSCALE), big, colour;
		if (gray.empty())
			continue;
		cv::resize(gray, big, cv::Size(24 * scale, 24 * scale), 0, 0, cv::INTER_NEAREST);
		cv::cvtColor(big, colour, cv::COLOR_GRAY2BGR);
		// Red frame: a closed eye called open; blue: an open eye called closed.
		const cv::Scalar frame = crop.closed ? cv::Scalar(0, 0, 255) : cv::Scalar(255, 128, 0);
		const cv::Rect cell_rect((k % columns) * cell, (k / columns) * cell, cell, cell);
		sheet(cell_rect).setTo(frame);
		colour.copyTo(sheet(cv::Rect(cell_rect.x + 2, cell_rect.y + 2, 24 * scale, 24 * scale)));
	}
	if (!cv::imwrite(path, sheet))
		std::fprintf(stderr, "gazed-eval eyes: cannot write %s\n", path.c_str());
	else
		std::printf("failures: %d crops in %s (red: closed called open, blue: open called closed)\n",
			    shown, path.c_str());
}

// The six truth lids of one eye ("right" or "left") of a truth line of
// gazed-make-sequence, and its closed flag; false when the eye is absent.
bool truth_eye(const std::string &line, const char *eye, std::array<algo::Point2f, 6> &lids,
	       bool &closed)
{
	const std::size_t at = line.find(std::string("\"") + eye + "\":{");
	if (at == std::string::npos)
		return false;
	const std::size_t end = line.find('}', at);
	const std::size_t c = line.find("\"closed\":", at);
	const std::size_t l = line.find("\"lids_px\":[", at);
	if (c == std::string::npos || l == std::string::npos || c > end || l > end)
		return false;
	closed = line.compare(c + 9, 4, "true") == 0;
	const char *p = line.c_str() + l + 11;
	for (auto &q : lids)
		if (std::sscanf(p, "[%f,%f]", &q.x, &q.y) != 2)
			return false;
		else
			p = std::strchr(p, ']') + 1, p += *p == ',';
	return true;
}

float median(std::vector<float> v)
{
	if (v.empty())
		return 0.0f;
	std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
	return v[v.size() / 2];
}

// gazed-eval eyes --sequence REC: the detector on a gazed-make-sequence
// recording, framed from the truth lids (not the tracker's landmarks): P(open)
// medians per eye on truth-open and truth-closed frames, and accuracy at 0.5.
// --failures PNG writes the canonical patches of the closed-truth frames
// (each eye as the detector sees it, left mirrored) and of a few open ones.
int run_sequence(const std::string &recording, const algo::EyeCloseDetector &detector,
		 const std::string &montage_path)
{
	hal::RecordingReader reader;
	std::string error;
	if (!reader.open(recording, error)) {
		std::fprintf(stderr, "gazed-eval eyes: %s\n", error.c_str());
		return 5;
	}
	std::ifstream truth_file(recording + ".truth.jsonl");
	std::vector<std::string> truth;
	for (std::string l; std::getline(truth_file, l);)
		truth.push_back(l);
	if (truth.size() < 2) {
		std::fprintf(stderr, "gazed-eval eyes: %s.truth.jsonl: missing or empty\n",
			     recording.c_str());
		return 5;
	}
	const int width = static_cast<int>(reader.header().width);
	const int height = static_cast<int>(reader.header().height);
	std::vector<std::uint8_t> pixels(reader.frame_bytes());
	std::vector<float> p[2][2];	// [eye][closed]
	int correct[2] = {}, total[2] = {};
	std::vector<std::array<std::uint8_t, algo::kEyePatchPixels>> shown;
	hal::RecordedFrame frame;
	for (std::size_t index = 1;; ++index) {
		const hal::RecordingStatus status = reader.read_next(frame, pixels, error);
		if (status == hal::RecordingStatus::EndOfStream)
			break;
		if (status != hal::RecordingStatus::Ok) {
			std::fprintf(stderr, "gazed-eval eyes: %s\n", error.c_str());
			return 5;
		}
		if (index >= truth.size())
			break;
		const algo::GrayImageView view{ pixels.data(), width, height, width };
		std::array<std::uint8_t, algo::kEyePatchPixels> pair[2];
		bool both = true;
		for (int e = 0; e < 2; ++e) {
			std::array<algo::Point2f, 6> lids;
			bool closed = false;
			if (!truth_eye(truth[index], e == 0 ? "right" : "left", lids, closed)) {
				both = false;
				continue;
			}
			const algo::EyeSide side = e == 0 ? algo::EyeSide::Right : algo::EyeSide::Left;
			const float open = detector.open_probability(view, lids, side);
			p[e][closed].push_back(open);
			++total[e];
			correct[e] += (open < 0.5f) == closed;
			algo::EyePatchFrame patch_frame;
			if (algo::eye_patch_frame(lids, side, patch_frame))
				algo::sample_eye_patch(view, patch_frame, pair[e].data());
			both = both && (closed || index % 40 == 0);
		}
		if (both && shown.size() < 256) {
			shown.push_back(pair[0]);
			shown.push_back(pair[1]);
		}
	}
	for (int e = 0; e < 2; ++e)
		std::printf("%s eye: P(open) median %.3f on %zu closed-truth frames, %.3f on %zu open; "
			    "accuracy %.1f%%\n", e == 0 ? "right" : "left", median(p[e][1]),
			    p[e][1].size(), median(p[e][0]), p[e][0].size(),
			    total[e] ? 100.0 * correct[e] / total[e] : 0.0);
	if (!montage_path.empty() && !shown.empty()) {
		const int scale = 4, cell = 24 * scale + 4, columns = 16;
		const int rows = (static_cast<int>(shown.size()) + columns - 1) / columns;
		cv::Mat sheet(rows * cell, columns * cell, CV_8UC1, cv::Scalar(40));
		for (std::size_t k = 0; k < shown.size(); ++k) {
			cv::Mat patch(24, 24, CV_8UC1, shown[k].data()), big;
			cv::resize(patch, big, cv::Size(24 * scale, 24 * scale), 0, 0, cv::INTER_NEAREST);
			big.copyTo(sheet(cv::Rect(static_cast<int>(k % columns) * cell + 2,
						  static_cast<int>(k / columns) * cell + 2, 24 * scale,
						  24 * scale)));
		}
		if (cv::imwrite(montage_path, sheet))
			std::printf("patches: %zu (right, left pairs) in %s\n", shown.size(),
				    montage_path.c_str());
	}
	return 0;
}

int run_eyes(int argc, char **argv)
{
	std::string dir, model_path = default_model_path(), failures_path, sequence;
	for (int i = 1; i < argc; ++i) {
		const std::string arg = argv[i];
		if ((arg == "--model" || arg == "--failures") && i + 1 < argc) {
			(arg == "--model" ? model_path : failures_path) = argv[++i];
		} else if (arg == "--sequence" && i + 1 < argc) {
			sequence = argv[++i];
		} else if (!arg.empty() && arg[0] != '-' && dir.empty()) {
			dir = arg;
		} else {
			std::fprintf(stderr, "usage: gazed-eval eyes DIR [--model FILE] [--failures PNG]\n");
			return 2;
		}
	}
	if (dir.empty() == sequence.empty()) {
		std::fprintf(stderr, "usage: gazed-eval eyes DIR [--model FILE] [--failures PNG]\n"
				     "       gazed-eval eyes --sequence REC.gzrec [--model FILE] [--failures PNG]\n");
		return 2;
	}
	algo::ForestModel forest;
	daemon::ForestParams params;
	std::string error;
	algo::EyeCloseDetector detector;
	if (!daemon::load_forest(model_path, forest, algo::kEyeCloseModelKind, params, error)) {
		std::fprintf(stderr, "gazed-eval eyes: %s\n", error.c_str());	// names the file
		return 4;
	}
	if (!detector.configure(forest, params, error)) {
		std::fprintf(stderr, "gazed-eval eyes: %s: %s\n", model_path.c_str(), error.c_str());
		return 4;
	}
	if (!sequence.empty())
		return run_sequence(sequence, detector, failures_path);
	std::vector<Crop> crops;
	if (!list_crops(dir + "/open", false, crops, error) ||
	    !list_crops(dir + "/closed", true, crops, error)) {
		std::fprintf(stderr, "gazed-eval eyes: %s\n", error.c_str());
		return 5;
	}
	if (crops.empty()) {
		std::fprintf(stderr, "gazed-eval eyes: %s: no images in open/ or closed/\n", dir.c_str());
		return 5;
	}
	int tp = 0, fp = 0, fn = 0, correct = 0, unreadable = 0;
	int side_total[2] = {}, side_correct[2] = {};
	double seconds = 0.0;
	std::vector<const Crop *> failures;
	for (Crop &crop : crops) {
		cv::Mat image = cv::imread(crop.path, cv::IMREAD_GRAYSCALE);
		if (image.empty()) {
			std::fprintf(stderr, "gazed-eval eyes: %s: cannot be decoded, counted as wrong\n",
				     crop.path.c_str());
			++unreadable;
			continue;
		}
		const algo::GrayImageView view{ image.data, image.cols, image.rows,
						static_cast<int>(image.step[0]) };
		const auto start = std::chrono::steady_clock::now();
		crop.open_probability = detector.open_probability_patch(view, crop.side);
		seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
		const bool said_closed = crop.open_probability < 0.5f;
		const int side = static_cast<int>(crop.side);
		++side_total[side];
		if (said_closed == crop.closed) {
			++correct;
			++side_correct[side];
		} else {
			failures.push_back(&crop);
		}
		tp += said_closed && crop.closed;
		fp += said_closed && !crop.closed;
		fn += !said_closed && crop.closed;
	}
	const int n = static_cast<int>(crops.size());
	if (!failures_path.empty())
		write_failures(failures_path, failures);
	std::printf("model: %s (%d trees, depth %d, %d features)\n", model_path.c_str(),
		    forest.num_trees, forest.max_depth, forest.num_features);
	std::printf("per eye: right %d/%d, left %d/%d correct; %.2f us per crop\n", side_correct[0],
		    side_total[0], side_correct[1], side_total[1],
		    n > unreadable ? 1e6 * seconds / (n - unreadable) : 0.0);
	std::printf("closed: precision %.2f%% (%d of %d called closed), recall %.2f%% (%d of %d closed)\n",
		    tp + fp ? 100.0 * tp / (tp + fp) : 0.0, tp, tp + fp,
		    tp + fn ? 100.0 * tp / (tp + fn) : 0.0, tp, tp + fn);
	std::printf("eyes: %d crops, accuracy %.2f%%\n", n, 100.0 * correct / n);
	return 0;
}

} // namespace

GAZED_EVAL_SUBCOMMAND("eyes", "DIR [--model FILE] [--failures PNG]: eye-close detector on DIR/open, DIR/closed crops",
		      run_eyes);

} // namespace gazed::eval
