// Allocation-free inference of a dlib ensemble-of-regression-trees landmark
// model (Kazemi & Sullivan), reproducing dlib::shape_predictor's arithmetic so
// that rounding our output gives dlib's points. The model is loaded once into
// flat arrays (ShapePredictorModel); ShapePredictor sizes its workspace in
// configure() and predict() then only computes.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "algo/image.h"

namespace gazed::algo {

// One tree node: go left (2i+1) if pixel[idx1] - pixel[idx2] > thresh, else
// right (2i+2). Pixels are integers, so the integer threshold floor(t) (clamped
// to [-256, 255]) decides exactly as dlib's float comparison with t does.
struct ShapeSplit {
	std::uint16_t idx1 = 0;
	std::uint16_t idx2 = 0;
	std::int32_t thresh = 0;
};

// An affine map p -> m * p + b in double, as dlib::point_transform_affine.
struct AffineTransform2d {
	double m00 = 1.0, m01 = 0.0;
	double m10 = 0.0, m11 = 1.0;
	double b0 = 0.0, b1 = 0.0;
};

struct ShapePredictorModel {
	int num_landmarks = 0;
	int num_cascades = 0;
	int trees_per_cascade = 0;
	int splits_per_tree = 0;		// 2^depth - 1, all trees complete
	int leaves_per_tree = 0;		// splits_per_tree + 1
	int features_per_cascade = 0;		// feature pixels sampled per cascade

	// Mean shape in box-normalised coordinates: x0, y0, x1, y1, ...
	std::vector<float> initial_shape;
	// [cascade][feature]: the landmark each feature pixel hangs off, and its
	// offset from that landmark in the mean shape.
	std::vector<std::uint16_t> anchor_idx;
	std::vector<Point2f> deltas;
	// [cascade][tree][node]
	std::vector<ShapeSplit> splits;
	// [cascade][tree][leaf][2 * num_landmarks], each leaf contiguous.
	std::vector<float> leaf_values;

	// dlib maps (0,0), (1,0), (1,1) to the box corners with Q * pinv(P) for
	// the constant corner matrix P (rows x, y, 1). This is pinv(P) row-major
	// as the dlib in use computes it, so that our transform has dlib's
	// rounding. The default is the exact inverse.
	std::array<double, 9> unnormalizing_pinv = { -1.0, 0.0, 1.0,
						     1.0, -1.0, 0.0,
						     0.0, 1.0, 0.0 };

	std::size_t leaf_size() const { return 2 * static_cast<std::size_t>(num_landmarks); }

	// Checks that sizes agree and every index is in range.
	bool validate(std::string &error) const;
};

// dlib's unnormalizing_tform(box): maps (0,0) to the top-left pixel of box and
// (1,1) to its bottom-right pixel.
AffineTransform2d unnormalizing_transform(const ShapePredictorModel &model, const RectI &box);

class ShapePredictor {
public:
	// model must outlive the predictor. Allocates the workspace.
	bool configure(const ShapePredictorModel &model, std::string &error);
	bool configured() const { return model_ != nullptr; }

	// Writes model.num_landmarks points in image pixel coordinates. dlib's
	// output for the same image and box is the double value of which these
	// floats are the nearest, rounded with floor(v + 0.5). No heap
	// allocation, no exceptions. Pixels outside the image read as 0.
	void predict(const GrayImageView &image, const RectI &box, Point2f *out);

	// The last predict()'s shape in box-normalised coordinates (x0, y0, ...),
	// exactly as dlib's current_shape; unnormalizing_transform() of it in
	// double gives dlib's unrounded points.
	const float *normalized_shape() const { return shape_.data(); }

private:
	void extract_features(const GrayImageView &image, const AffineTransform2d &to_image,
			      int cascade);

	const ShapePredictorModel *model_ = nullptr;
	std::vector<float> shape_;
	std::vector<std::uint8_t> features_;
	std::vector<std::uint32_t> leaf_index_;
	// Mean shape centred on its centroid, and its variance: the fixed "from"
	// side of dlib's find_similarity_transform(initial_shape, current_shape).
	std::vector<double> centred_initial_;
	double initial_variance_ = 0.0;
};

// The box whose unnormalizing transform maps the model's mean shape best
// (least squares, x and y scale and offset separately) onto shape
// (model.num_landmarks points in pixels): a box for landmarks that came
// without one (a recording, a test). The tracker does not use it: measured on
// the Hamilton clip, boxes re-derived from each frame's shape jitter and
// agree with dlib worse than the detector's box moved with the landmarks
// (algo/tracker.h). Returns an empty box for a degenerate shape (collapsed,
// mirrored or not finite).
RectI box_from_shape(const ShapePredictorModel &model, const Point2f *shape);

} // namespace gazed::algo
