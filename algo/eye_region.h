// The eye region of the paper's section 5: where an eye's ROI lies in the
// image, the eyelid splines and the mask o_eye they enclose, the similarity
// transform from the reference eye (which maps the iris classifier's pixel
// offsets onto this eye), and the contrast-normalised, border-padded ROI
// pixels the classifier and Canny read. EyePreprocessor::configure() sizes
// everything; prepare() only computes.
#pragma once

#include <array>
#include <cstdint>
#include <string>

#include "algo/eye_types.h"
#include "algo/image.h"

namespace gazed::algo {

// The reference eye the classifier's offsets are defined on (reference px):
// landmarks in dlib order (corner, two upper-lid points, corner, two
// lower-lid points), 30 px from corner to corner. Symmetric under x -> -x
// with the left eye's order, so one reference serves both eyes; the left
// eye's offsets are mirrored instead (EyeSide::Left).
inline constexpr std::array<Point2f, kEyeLandmarkCount> kReferenceEye = { {
	{ -15.0f, 0.0f }, { -5.5f, -5.0f }, { 5.5f, -5.0f },
	{ 15.0f, 0.0f }, { 5.5f, 4.0f }, { -5.5f, 4.0f },
} };

// p -> (a -b; b a) p + t: scale and rotation in a and b.
struct Similarity2f {
	float a = 1.0f;
	float b = 0.0f;
	float tx = 0.0f;
	float ty = 0.0f;

	Point2f apply(Point2f p) const { return { a * p.x - b * p.y + tx, b * p.x + a * p.y + ty }; }
	Point2f apply_vector(float dx, float dy) const { return { a * dx - b * dy, b * dx + a * dy }; }
	float scale() const;
};

// Least-squares similarity from kReferenceEye to landmarks, over the four
// landmarks that move least with a blink: both corners and the lower lid
// (indices 0, 3, 4, 5).
Similarity2f reference_similarity(const std::array<Point2f, kEyeLandmarkCount> &landmarks);

// A natural cubic spline y(u) through four knots with increasing u, in the
// eye's own frame (u along the corner-to-corner axis, v across it, down).
struct EyelidSpline {
	std::array<float, 4> u{};
	std::array<float, 4> v{};
	std::array<float, 4> second{};	// second derivatives at the knots

	float at(float uq) const;	// clamped to [u[0], u[3]]
};

struct EyelidSplines {
	Point2f origin;			// image position of the eye frame's origin (first corner)
	float cos_axis = 1.0f;		// eye frame axes: u = (cos, sin), v = (-sin, cos)
	float sin_axis = 0.0f;
	float width = 0.0f;		// corner to corner, in the frame's units
	EyelidSpline upper;
	EyelidSpline lower;
	float max_opening = 0.0f;	// largest lower - upper over u

	// false for degenerate landmarks (corners together, lids crossed).
	bool fit(const std::array<Point2f, kEyeLandmarkCount> &landmarks);
	bool inside(Point2f p) const;
	// v of the frame: distance across the eye axis, positive down.
	Point2f to_frame(Point2f p) const;
};

struct EyeRegionConfig {
	// The ROI beyond the landmarks' bounding box: left/right and up/down,
	// in eye widths (the iris can show above the upper-lid landmarks).
	float margin_x = 0.25f;
	float margin_y = 0.40f;
	// Eyes narrower than min_eye_width_roi (image px, corner to corner) are
	// upsampled (bilinear) to it, so no eye is sampled coarser than the
	// reference eye the classifier's offsets are drawn on (30 px): below
	// it the offsets round onto a few pixels and the 3x3 opening of the
	// silhouette erases an iris only 3-4 px tall. Eyes wider than
	// max_eye_width_roi are downscaled (area average) to it, so the
	// per-eye cost stays bounded. Between the two the ROI is the image's
	// own pixels. Both are the model's (IrisFeatureParams).
	float min_eye_width_roi = 30.0f;
	float max_eye_width_roi = 48.0f;
	// o_eye's grey levels are stretched so these percentiles become 0 and
	// 255, for the classifier and Canny alike (light and camera gain vary).
	int low_percentile = 2;
	int high_percentile = 98;
};

// Pixels around the ROI the classifier may read: its offsets are clamped to
// this many ROI px.
inline constexpr int kEyeRoiPad = 16;
inline constexpr int kPaddedRoiWidth = kMaxEyeRoiWidth + 2 * kEyeRoiPad;
inline constexpr int kPaddedRoiHeight = kMaxEyeRoiHeight + 2 * kEyeRoiPad;

class EyePreprocessor {
public:
	bool configure(const EyeRegionConfig &config, std::string &error);
	const EyeRegionConfig &config() const { return config_; }

	// Places the ROI (out.roi_*), resamples and normalises it, fits the
	// eyelid splines and fills out.eye_mask and out.eye_height_px; clears
	// the other maps of out. false (out.valid false) for degenerate
	// landmarks or an eye outside the image.
	bool prepare(const GrayImageView &image, const std::array<Point2f, kEyeLandmarkCount> &landmarks,
		     EyeSide side, EyeObservation &out);

	// After a successful prepare(): the normalised ROI; pixel (x, y) of the
	// ROI is pixels()[(y + kEyeRoiPad) * kPaddedRoiWidth + x + kEyeRoiPad];
	// the pad repeats the image beyond the ROI (clamped at image borders).
	const std::uint8_t *pixels() const { return padded_.data(); }
	static int padded_index(int x, int y) { return (y + kEyeRoiPad) * kPaddedRoiWidth + x + kEyeRoiPad; }
	const std::array<Point2f, kEyeLandmarkCount> &roi_landmarks() const { return roi_landmarks_; }
	const Similarity2f &similarity() const { return similarity_; }	// reference -> ROI
	const EyelidSplines &splines() const { return splines_; }		// in ROI px
	EyeSide side() const { return side_; }
	// Where o_eye can be nonzero (inclusive ROI px): per-pixel work of the
	// later steps stays inside it.
	const RectI &eye_box() const { return box_; }

private:
	static constexpr int kMaxLidSteps = 128;
	EyeRegionConfig config_;
	bool configured_ = false;
	std::array<std::uint8_t, kPaddedRoiWidth * kPaddedRoiHeight> padded_{};
	std::array<Point2f, kEyeLandmarkCount> roi_landmarks_{};
	Similarity2f similarity_;
	EyelidSplines splines_;
	EyeSide side_ = EyeSide::Right;
	RectI box_;
	std::array<int, kPaddedRoiWidth> columns_{};
	std::array<int, kPaddedRoiWidth> column_weights_{};	// bilinear, Q8, of columns_ + 1
	std::array<float, kMaxLidSteps> upper_{};
	std::array<float, kMaxLidSteps> lower_{};
};

} // namespace gazed::algo
