// The arithmetic below follows dlib 19.24's shape_predictor::operator(),
// extract_feature_pixel_values(), find_similarity_transform() and
// unnormalizing_tform() step by step: same types, same order of operations
// (the build disables FMA contraction), so that our shapes are dlib's bit for
// bit. Where we deviate (the 2x2 similarity in closed form instead of an SVD)
// the difference is a few ulps of a double before the cast to float.
#include "algo/shape_predictor.h"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <cstddef>
#include <initializer_list>

namespace gazed::algo {

namespace {

constexpr int kMinThresh = -256;	// below every pixel difference: always left
constexpr int kMaxThresh = 255;		// at or above every pixel difference: always right
constexpr int kMaxIndex = 65535;	// ShapeSplit and anchor indices are uint16

bool is_power_of_two(long value)
{
	return value > 0 && (value & (value - 1)) == 0;
}

// dlib's point_transform_affine::operator(): m * p + b, in that order.
inline void apply(const AffineTransform2d &t, double x, double y, double &out_x, double &out_y)
{
	double mx = t.m00 * x;
	mx += t.m01 * y;
	double my = t.m10 * x;
	my += t.m11 * y;
	out_x = mx + t.b0;
	out_y = my + t.b1;
}

// dlib converts vector<double,2> to point with floor(v + 0.5).
inline double round_like_dlib(double v)
{
	return std::floor(v + 0.5);
}

} // namespace

bool ShapePredictorModel::validate(std::string &error) const
{
	const std::string where = "shape predictor model: ";
	if (num_landmarks < 1 || num_landmarks > kMaxIndex + 1) {
		error = where + "number of landmarks " + std::to_string(num_landmarks) +
			" is outside 1.." + std::to_string(kMaxIndex + 1);
		return false;
	}
	if (num_cascades < 0 || trees_per_cascade < 0) {
		error = where + "negative number of cascades or trees";
		return false;
	}
	if (!is_power_of_two(leaves_per_tree) || splits_per_tree != leaves_per_tree - 1) {
		error = where + "trees must be complete: " + std::to_string(splits_per_tree) +
			" splits and " + std::to_string(leaves_per_tree) + " leaves per tree";
		return false;
	}
	if (features_per_cascade < 1 || features_per_cascade > kMaxIndex + 1) {
		error = where + "feature pixels per cascade " +
			std::to_string(features_per_cascade) + " is outside 1.." +
			std::to_string(kMaxIndex + 1);
		return false;
	}

	const std::size_t cascades = static_cast<std::size_t>(num_cascades);
	const std::size_t trees = cascades * static_cast<std::size_t>(trees_per_cascade);
	const std::size_t features = cascades * static_cast<std::size_t>(features_per_cascade);
	auto size_error = [&](const char *what, std::size_t have, std::size_t want) {
		error = where + what + " has " + std::to_string(have) + " entries, expected " +
			std::to_string(want);
		return false;
	};
	if (initial_shape.size() != leaf_size())
		return size_error("initial shape", initial_shape.size(), leaf_size());
	if (anchor_idx.size() != features)
		return size_error("anchor index table", anchor_idx.size(), features);
	if (deltas.size() != features)
		return size_error("anchor delta table", deltas.size(), features);
	if (splits.size() != trees * static_cast<std::size_t>(splits_per_tree))
		return size_error("split table", splits.size(),
				  trees * static_cast<std::size_t>(splits_per_tree));
	const std::size_t leaf_floats = trees * static_cast<std::size_t>(leaves_per_tree) *
					leaf_size();
	if (leaf_values.size() != leaf_floats)
		return size_error("leaf table", leaf_values.size(), leaf_floats);

	for (float v : initial_shape) {
		if (!std::isfinite(v)) {
			error = where + "initial shape has a non-finite coordinate";
			return false;
		}
	}
	for (std::size_t i = 0; i < features; ++i) {
		if (anchor_idx[i] >= num_landmarks) {
			error = where + "anchor " + std::to_string(i % features_per_cascade) +
				" of cascade " + std::to_string(i / features_per_cascade) +
				" refers to landmark " + std::to_string(anchor_idx[i]) + " of " +
				std::to_string(num_landmarks);
			return false;
		}
		if (!std::isfinite(deltas[i].x) || !std::isfinite(deltas[i].y)) {
			error = where + "anchor delta " + std::to_string(i) + " is not finite";
			return false;
		}
	}
	for (std::size_t i = 0; i < splits.size(); ++i) {
		const ShapeSplit &split = splits[i];
		if (split.idx1 >= features_per_cascade || split.idx2 >= features_per_cascade) {
			const std::size_t per_cascade = splits.size() / cascades;
			error = where + "split " + std::to_string(i % per_cascade) +
				" of cascade " + std::to_string(i / per_cascade) +
				" refers to feature pixel " +
				std::to_string(std::max(split.idx1, split.idx2)) + " of " +
				std::to_string(features_per_cascade);
			return false;
		}
		if (split.thresh < kMinThresh || split.thresh > kMaxThresh) {
			error = where + "split " + std::to_string(i) + " has threshold " +
				std::to_string(split.thresh) + " outside -256..255";
			return false;
		}
	}
	for (double v : unnormalizing_pinv) {
		if (!std::isfinite(v)) {
			error = where + "unnormalizing matrix is not finite";
			return false;
		}
	}
	return true;
}

AffineTransform2d unnormalizing_transform(const ShapePredictorModel &model, const RectI &box)
{
	// dlib passes the corners through vector<float,2>, then solves
	// m = Q * pinv(P) with Q's columns tl, tr, br. dlib (DLIB_USE_BLAS) does
	// that product in the BLAS's dgemm, compiled code outside our build: the
	// reference dgemm accumulates C = C + Q(i,l) * pinv(l,j) over l, and
	// Debian's arm64 build of it fuses each step into one fmadd (GCC's
	// default -ffp-contract=fast on aarch64), while x86-64's baseline has no
	// FMA and rounds product and sum apart. We build with -ffp-contract=off,
	// so the fused steps are written out where the BLAS fuses.
	const double qx[3] = { static_cast<float>(box.left), static_cast<float>(box.right),
			       static_cast<float>(box.right) };
	const double qy[3] = { static_cast<float>(box.top), static_cast<float>(box.top),
			       static_cast<float>(box.bottom) };
	const std::array<double, 9> &pinv = model.unnormalizing_pinv;
	double mx[3];
	double my[3];
	for (int c = 0; c < 3; ++c) {
		double sx = qx[0] * pinv[c];
		double sy = qy[0] * pinv[c];
#if defined(__aarch64__)
		sx = std::fma(qx[1], pinv[3 + c], sx);
		sx = std::fma(qx[2], pinv[6 + c], sx);
		sy = std::fma(qy[1], pinv[3 + c], sy);
		sy = std::fma(qy[2], pinv[6 + c], sy);
#else
		sx += qx[1] * pinv[3 + c];
		sx += qx[2] * pinv[6 + c];
		sy += qy[1] * pinv[3 + c];
		sy += qy[2] * pinv[6 + c];
#endif
		mx[c] = sx;
		my[c] = sy;
	}
	AffineTransform2d t;
	t.m00 = mx[0];
	t.m01 = mx[1];
	t.b0 = mx[2];
	t.m10 = my[0];
	t.m11 = my[1];
	t.b1 = my[2];
	return t;
}

bool ShapePredictor::configure(const ShapePredictorModel &model, std::string &error)
{
	model_ = nullptr;
	if (!model.validate(error))
		return false;

	const int n = model.num_landmarks;
	shape_.assign(model.leaf_size(), 0.0f);
	features_.assign(static_cast<std::size_t>(model.features_per_cascade), 0);
	leaf_index_.assign(static_cast<std::size_t>(model.trees_per_cascade), 0);

	// find_similarity_transform's "from" statistics, in dlib's order.
	double mean_x = 0.0;
	double mean_y = 0.0;
	for (int i = 0; i < n; ++i) {
		mean_x += static_cast<double>(model.initial_shape[2 * i]);
		mean_y += static_cast<double>(model.initial_shape[2 * i + 1]);
	}
	mean_x /= static_cast<double>(n);
	mean_y /= static_cast<double>(n);
	centred_initial_.assign(2 * static_cast<std::size_t>(n), 0.0);
	double variance = 0.0;
	for (int i = 0; i < n; ++i) {
		const double dx = static_cast<double>(model.initial_shape[2 * i]) - mean_x;
		const double dy = static_cast<double>(model.initial_shape[2 * i + 1]) - mean_y;
		centred_initial_[2 * i] = dx;
		centred_initial_[2 * i + 1] = dy;
		variance += dx * dx + dy * dy;
	}
	initial_variance_ = variance / static_cast<double>(n);

	model_ = &model;
	return true;
}

void ShapePredictor::extract_features(const GrayImageView &image,
				      const AffineTransform2d &to_image, int cascade)
{
	const ShapePredictorModel &model = *model_;
	const int n = model.num_landmarks;
	const float *__restrict shape = shape_.data();
	const double *__restrict from = centred_initial_.data();

	// tform = matrix_cast<float>(find_similarity_transform(initial, current).get_m()).
	// Umeyama's c * R for 2-D points in closed form: with cov = U D V^T,
	// c R = trace(D S) / sigma * U S V^T = [a -b; b a] / sigma, where
	// a = cov00 + cov11 and b = cov10 - cov01, for either sign of det(cov).
	float t00 = 1.0f, t01 = 0.0f, t10 = 0.0f, t11 = 1.0f;
	if (n > 1 && initial_variance_ != 0.0) {
		double mean_x = 0.0;
		double mean_y = 0.0;
		for (int i = 0; i < n; ++i) {
			mean_x += static_cast<double>(shape[2 * i]);
			mean_y += static_cast<double>(shape[2 * i + 1]);
		}
		mean_x /= static_cast<double>(n);
		mean_y /= static_cast<double>(n);
		double c00 = 0.0, c01 = 0.0, c10 = 0.0, c11 = 0.0;
		for (int i = 0; i < n; ++i) {
			const double tx = static_cast<double>(shape[2 * i]) - mean_x;
			const double ty = static_cast<double>(shape[2 * i + 1]) - mean_y;
			c00 += tx * from[2 * i];
			c01 += tx * from[2 * i + 1];
			c10 += ty * from[2 * i];
			c11 += ty * from[2 * i + 1];
		}
		const double count = static_cast<double>(n);
		c00 /= count;
		c01 /= count;
		c10 /= count;
		c11 /= count;
		const double inv_sigma = 1.0 / initial_variance_;
		const double a = inv_sigma * (c00 + c11);
		const double b = inv_sigma * (c10 - c01);
		t00 = static_cast<float>(a);
		t01 = static_cast<float>(-b);
		t10 = static_cast<float>(b);
		t11 = static_cast<float>(a);
	}

	const std::size_t base = static_cast<std::size_t>(cascade) *
				 static_cast<std::size_t>(model.features_per_cascade);
	const std::uint16_t *__restrict anchors = model.anchor_idx.data() + base;
	const Point2f *__restrict deltas = model.deltas.data() + base;
	std::uint8_t *__restrict features = features_.data();
	const double width = image.empty() ? 0.0 : static_cast<double>(image.width);
	const double height = image.empty() ? 0.0 : static_cast<double>(image.height);

	for (int f = 0; f < model.features_per_cascade; ++f) {
		const int anchor = anchors[f];
		// tform * delta + location(current_shape, anchor), all in float.
		float px = t00 * deltas[f].x;
		px += t01 * deltas[f].y;
		px += shape[2 * anchor];
		float py = t10 * deltas[f].x;
		py += t11 * deltas[f].y;
		py += shape[2 * anchor + 1];

		double ix;
		double iy;
		apply(to_image, static_cast<double>(px), static_cast<double>(py), ix, iy);
		const double x = round_like_dlib(ix);
		const double y = round_like_dlib(iy);
		// Comparing the doubles is dlib's rectangle::contains() on the rounded
		// longs, and also rejects NaN.
		if (x >= 0.0 && y >= 0.0 && x < width && y < height)
			features[f] = image.at(static_cast<long>(x), static_cast<long>(y));
		else
			features[f] = 0;
	}
}

void ShapePredictor::predict(const GrayImageView &image, const RectI &box, Point2f *out)
{
	assert(model_ != nullptr);
	const ShapePredictorModel &model = *model_;
	const std::size_t elements = model.leaf_size();
	const std::size_t splits_per_tree = static_cast<std::size_t>(model.splits_per_tree);
	const std::size_t leaves_per_tree = static_cast<std::size_t>(model.leaves_per_tree);
	const std::size_t trees = static_cast<std::size_t>(model.trees_per_cascade);
	const AffineTransform2d to_image = unnormalizing_transform(model, box);

	float *__restrict shape = shape_.data();
	for (std::size_t e = 0; e < elements; ++e)
		shape[e] = model.initial_shape[e];

	const std::uint8_t *__restrict features = features_.data();
	std::uint32_t *__restrict leaf_index = leaf_index_.data();
	// A leaf is read once per call from a 65 MB table: prefetch it while the
	// previous leaves are added.
	constexpr std::size_t kPrefetchDistance = 4;
	constexpr std::size_t kCacheLine = 64;
	const std::size_t leaf_bytes = elements * sizeof(float);

	for (int cascade = 0; cascade < model.num_cascades; ++cascade) {
		extract_features(image, to_image, cascade);

		const std::size_t first_tree = static_cast<std::size_t>(cascade) * trees;
		const ShapeSplit *__restrict splits = model.splits.data() +
						      first_tree * splits_per_tree;
		const float *__restrict leaves = model.leaf_values.data() +
						 first_tree * leaves_per_tree * elements;

		// The features are fixed within a cascade, so every tree's leaf is
		// known before any is added.
		for (std::size_t tree = 0; tree < trees; ++tree) {
			const ShapeSplit *__restrict nodes = splits + tree * splits_per_tree;
			std::size_t node = 0;
			while (node < splits_per_tree) {
				const ShapeSplit &split = nodes[node];
				const int diff = static_cast<int>(features[split.idx1]) -
						 static_cast<int>(features[split.idx2]);
				node = 2 * node + (diff > split.thresh ? 1 : 2);
			}
			leaf_index[tree] = static_cast<std::uint32_t>(
				tree * leaves_per_tree + (node - splits_per_tree));
		}

		for (std::size_t tree = 0; tree < trees; ++tree) {
			if (tree + kPrefetchDistance < trees) {
				const char *ahead = reinterpret_cast<const char *>(
					leaves + leaf_index[tree + kPrefetchDistance] * elements);
				for (std::size_t b = 0; b < leaf_bytes; b += kCacheLine)
					__builtin_prefetch(ahead + b);
			}
			// current_shape += leaf: element-wise, tree by tree, as dlib.
			const float *__restrict leaf = leaves + leaf_index[tree] * elements;
			for (std::size_t e = 0; e < elements; ++e)
				shape[e] += leaf[e];
		}
	}

	for (int i = 0; i < model.num_landmarks; ++i) {
		double x;
		double y;
		apply(to_image, static_cast<double>(shape[2 * i]),
		      static_cast<double>(shape[2 * i + 1]), x, y);
		out[i].x = static_cast<float>(x);
		out[i].y = static_cast<float>(y);
	}
}

RectI box_from_shape(const ShapePredictorModel &model, const Point2f *shape)
{
	// Per axis, fit image = offset + scale * normalised over all landmarks;
	// the unnormalizing transform has offset = left and scale = right - left.
	const int n = model.num_landmarks;
	if (n < 2 || model.initial_shape.size() != model.leaf_size())
		return RectI{};
	double mean_u = 0.0, mean_v = 0.0, mean_x = 0.0, mean_y = 0.0;
	for (int i = 0; i < n; ++i) {
		mean_u += model.initial_shape[2 * i];
		mean_v += model.initial_shape[2 * i + 1];
		mean_x += shape[i].x;
		mean_y += shape[i].y;
	}
	mean_u /= n;
	mean_v /= n;
	mean_x /= n;
	mean_y /= n;
	double suu = 0.0, sux = 0.0, svv = 0.0, svy = 0.0;
	for (int i = 0; i < n; ++i) {
		const double du = model.initial_shape[2 * i] - mean_u;
		const double dv = model.initial_shape[2 * i + 1] - mean_v;
		suu += du * du;
		sux += du * (shape[i].x - mean_x);
		svv += dv * dv;
		svy += dv * (shape[i].y - mean_y);
	}
	if (!(suu > 0.0) || !(svv > 0.0))
		return RectI{};
	const double scale_x = sux / suu;
	const double scale_y = svy / svv;
	const double left = mean_x - scale_x * mean_u;
	const double top = mean_y - scale_y * mean_v;
	const double right = left + scale_x;
	const double bottom = top + scale_y;
	constexpr double kLimit = 1e9;
	for (double v : { left, top, right, bottom }) {
		if (!std::isfinite(v) || std::fabs(v) > kLimit)
			return RectI{};
	}
	RectI box;
	box.left = static_cast<long>(round_like_dlib(left));
	box.top = static_cast<long>(round_like_dlib(top));
	box.right = static_cast<long>(round_like_dlib(right));
	box.bottom = static_cast<long>(round_like_dlib(bottom));
	// A shape collapsed to a point or mirrored is no face.
	if (box.right <= box.left || box.bottom <= box.top)
		return RectI{};
	return box;
}

} // namespace gazed::algo
