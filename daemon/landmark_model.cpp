#include "daemon/landmark_model.h"

#include <algorithm>
#include <array>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <exception>
#include <fstream>
#include <sstream>
#include <sys/stat.h>

#include <dlib/image_processing/shape_predictor.h>
#include <dlib/matrix.h>
#include <dlib/serialize.h>

namespace gazed::daemon {

namespace {

// dlib's split threshold t as the integer floor(t), clamped to what a
// difference of two 8-bit pixels can beat: for integer d, d > t <=> d > floor(t).
std::int32_t integer_threshold(float thresh)
{
	if (std::isnan(thresh))
		return 255;	// d > NaN is always false: always right
	const float floored = std::floor(thresh);
	if (floored >= 255.0f)
		return 255;
	if (floored <= -256.0f)
		return -256;
	return static_cast<std::int32_t>(floored);
}

// pinv(P) for P's columns (0,0,1), (1,0,1), (1,1,1), exactly as
// dlib::find_affine_transform computes it inside unnormalizing_tform().
std::array<double, 9> dlib_unnormalizing_pinv()
{
	dlib::matrix<double, 3, 0> corners(3, 3);
	const double xs[3] = { 0.0, 1.0, 1.0 };
	const double ys[3] = { 0.0, 0.0, 1.0 };
	for (long i = 0; i < 3; ++i) {
		corners(0, i) = xs[i];
		corners(1, i) = ys[i];
		corners(2, i) = 1.0;
	}
	const dlib::matrix<double> inverse = dlib::pinv(corners);
	std::array<double, 9> out{};
	for (long r = 0; r < 3; ++r)
		for (long c = 0; c < 3; ++c)
			out[r * 3 + c] = inverse(r, c);
	return out;
}

enum class ParseResult { Ok, NotShapePredictor, Unsupported };

// Reads the components of a serialized dlib::shape_predictor (the layout of
// dlib's deserialize(shape_predictor&)) one tree at a time into out.
// input_bytes bounds what corrupt counts can make us reserve: every value
// takes at least a byte in dlib's encoding. dlib's own errors are thrown.
bool parse_shape_predictor(std::istream &in, std::size_t input_bytes,
			   algo::ShapePredictorModel &out, ParseResult &result, std::string &error)
{
	result = ParseResult::Unsupported;
	int version = 0;
	dlib::deserialize(version, in);
	if (version != 1) {
		// dlib's deserialize(shape_predictor&) rejects it the same way.
		error = "version " + std::to_string(version) + " where dlib writes 1";
		result = ParseResult::NotShapePredictor;
		return false;
	}

	dlib::matrix<float, 0, 1> initial_shape;
	dlib::deserialize(initial_shape, in);
	if (initial_shape.size() < 2 || initial_shape.size() % 2 != 0) {
		error = "initial shape has " + std::to_string(initial_shape.size()) +
			" coordinates";
		return false;
	}
	out.num_landmarks = static_cast<int>(initial_shape.size() / 2);
	out.initial_shape.resize(initial_shape.size());
	for (long i = 0; i < initial_shape.size(); ++i)
		out.initial_shape[i] = initial_shape(i);
	const std::size_t leaf_size = out.leaf_size();

	unsigned long cascades = 0;
	dlib::deserialize(cascades, in);
	out.num_cascades = static_cast<int>(cascades);
	dlib::impl::regression_tree tree;
	for (unsigned long c = 0; c < cascades; ++c) {
		unsigned long trees = 0;
		dlib::deserialize(trees, in);
		if (c == 0) {
			out.trees_per_cascade = static_cast<int>(trees);
		} else if (trees != static_cast<unsigned long>(out.trees_per_cascade)) {
			error = "unsupported tree shape: cascade " + std::to_string(c) + " has " +
				std::to_string(trees) + " trees, cascade 0 has " +
				std::to_string(out.trees_per_cascade);
			return false;
		}
		for (unsigned long t = 0; t < trees; ++t) {
			// regression_tree's deserialize is a hidden friend: ADL only.
			using dlib::deserialize;
			deserialize(tree, in);
			const std::size_t leaves = tree.leaf_values.size();
			if (c == 0 && t == 0) {
				out.splits_per_tree = static_cast<int>(tree.splits.size());
				out.leaves_per_tree = static_cast<int>(leaves);
				out.splits.reserve(std::min<std::size_t>(
					cascades * trees * tree.splits.size(), input_bytes));
				out.leaf_values.reserve(std::min<std::size_t>(
					cascades * trees * leaves * leaf_size, input_bytes));
			}
			const bool complete = leaves > 0 && (leaves & (leaves - 1)) == 0 &&
					      tree.splits.size() + 1 == leaves;
			if (!complete || leaves != static_cast<std::size_t>(out.leaves_per_tree)) {
				error = "non-uniform depth: cascade " +
					std::to_string(c) + " tree " + std::to_string(t) + " has " +
					std::to_string(tree.splits.size()) + " splits and " +
					std::to_string(leaves) + " leaves, the first tree " +
					std::to_string(out.splits_per_tree) + " and " +
					std::to_string(out.leaves_per_tree) +
					"; only complete trees of one depth are supported";
				return false;
			}
			for (const dlib::impl::split_feature &split : tree.splits) {
				if (split.idx1 > 65535 || split.idx2 > 65535) {
					error = "split feature index " +
						std::to_string(std::max(split.idx1, split.idx2)) +
						" does not fit 16 bits";
					return false;
				}
				algo::ShapeSplit flat;
				flat.idx1 = static_cast<std::uint16_t>(split.idx1);
				flat.idx2 = static_cast<std::uint16_t>(split.idx2);
				flat.thresh = integer_threshold(split.thresh);
				out.splits.push_back(flat);
			}
			for (const dlib::matrix<float, 0, 1> &leaf : tree.leaf_values) {
				if (static_cast<std::size_t>(leaf.size()) != leaf_size) {
					error = "a leaf of cascade " + std::to_string(c) + " tree " +
						std::to_string(t) + " has " +
						std::to_string(leaf.size()) + " values, expected " +
						std::to_string(leaf_size);
					return false;
				}
				for (long e = 0; e < leaf.size(); ++e)
					out.leaf_values.push_back(leaf(e));
			}
		}
	}

	std::vector<std::vector<unsigned long>> anchor_idx;
	std::vector<std::vector<dlib::vector<float, 2>>> deltas;
	dlib::deserialize(anchor_idx, in);
	dlib::deserialize(deltas, in);
	if (anchor_idx.size() != cascades || deltas.size() != cascades) {
		error = "feature pixel tables for " + std::to_string(anchor_idx.size()) + " and " +
			std::to_string(deltas.size()) + " cascades, expected " +
			std::to_string(cascades);
		return false;
	}
	out.features_per_cascade = cascades ? static_cast<int>(anchor_idx[0].size()) : 1;
	out.anchor_idx.clear();
	out.deltas.clear();
	for (unsigned long c = 0; c < cascades; ++c) {
		if (anchor_idx[c].size() != static_cast<std::size_t>(out.features_per_cascade) ||
		    deltas[c].size() != anchor_idx[c].size()) {
			error = "cascade " + std::to_string(c) + " samples " +
				std::to_string(anchor_idx[c].size()) + " feature pixels with " +
				std::to_string(deltas[c].size()) + " offsets, cascade 0 " +
				std::to_string(out.features_per_cascade) +
				"; only a fixed feature pool size is supported";
			return false;
		}
		for (std::size_t f = 0; f < anchor_idx[c].size(); ++f) {
			if (anchor_idx[c][f] >= static_cast<unsigned long>(out.num_landmarks)) {
				error = "feature pixel " + std::to_string(f) + " of cascade " +
					std::to_string(c) + " is anchored to landmark " +
					std::to_string(anchor_idx[c][f]) + " of " +
					std::to_string(out.num_landmarks);
				return false;
			}
			out.anchor_idx.push_back(static_cast<std::uint16_t>(anchor_idx[c][f]));
			out.deltas.push_back(algo::Point2f{ deltas[c][f].x(), deltas[c][f].y() });
		}
	}
	out.unnormalizing_pinv = dlib_unnormalizing_pinv();
	if (!out.validate(error))
		return false;
	result = ParseResult::Ok;
	return true;
}

} // namespace

bool flatten_shape_predictor(const dlib::shape_predictor &predictor,
			     algo::ShapePredictorModel &out, std::string &error)
{
	// dlib keeps the model private; its serialization is the public view of
	// it (and the format of the .dat file).
	out = algo::ShapePredictorModel{};
	try {
		std::ostringstream serialized(std::ios::binary);
		dlib::serialize(predictor, serialized);
		std::string bytes = std::move(serialized).str();
		const std::size_t size = bytes.size();
		std::istringstream in(std::move(bytes), std::ios::binary);
		ParseResult result;
		if (!parse_shape_predictor(in, size, out, result, error)) {
			error = "dlib shape predictor: " + error;
			out = algo::ShapePredictorModel{};
			return false;
		}
	} catch (const std::exception &e) {
		error = std::string("dlib shape predictor: cannot flatten: ") + e.what();
		out = algo::ShapePredictorModel{};
		return false;
	}
	return true;
}

bool load_dlib_landmark_model(const std::string &path, algo::ShapePredictorModel &out,
			      std::string &error)
{
	const std::string where = "landmark model " + path + ": ";
	struct stat info;
	if (stat(path.c_str(), &info) != 0) {
		error = where + (errno == ENOENT ? "no such file" : std::strerror(errno));
		return false;
	}
	if (!S_ISREG(info.st_mode)) {
		error = where + "not a regular file";
		return false;
	}
	if (info.st_size == 0) {
		error = where + "the file is empty";
		return false;
	}
	std::ifstream in(path, std::ios::binary);
	if (!in) {
		error = where + "cannot be read: " + std::strerror(errno);
		return false;
	}

	// The file is read with dlib's own deserialize() of each component, in
	// the layout of deserialize(shape_predictor&), one tree at a time:
	// building a dlib::shape_predictor first and flattening it would keep
	// two copies of the 70 MB model and take three times as long.
	bool parsed = false;
	ParseResult result = ParseResult::Unsupported;
	std::string parse_error;
	try {
		parsed = parse_shape_predictor(in, static_cast<std::size_t>(info.st_size), out,
					       result, parse_error);
	} catch (const std::exception &e) {
		// A stream that ran dry means the file stopped early; otherwise the
		// bytes are not what dlib writes for a shape predictor.
		std::string what = e.what();
		while (!what.empty() && (what.back() == '\n' || what.back() == ' '))
			what.pop_back();
		for (char &c : what)
			if (c == '\n')
				c = ' ';
		in.clear();
		const bool at_end = in.rdbuf()->sgetc() == std::char_traits<char>::eof();
		out = algo::ShapePredictorModel{};
		if (at_end)
			error = where + "truncated: the file (" + std::to_string(info.st_size) +
				" bytes) ends before the model does (dlib: " + what + ")";
		else
			error = where + "not a dlib shape predictor (dlib: " + what + ")";
		return false;
	}
	if (!parsed) {
		out = algo::ShapePredictorModel{};
		if (result == ParseResult::NotShapePredictor)
			error = where + "not a dlib shape predictor (" + parse_error + ")";
		else
			error = where + "unsupported shape predictor: " + parse_error;
		return false;
	}
	return true;
}

} // namespace gazed::daemon
