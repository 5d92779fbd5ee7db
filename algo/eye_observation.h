// The observation stage of the paper's section 5, per eye: eye region o_eye
// from eyelid splines, iris probability map I_prob by the pixel forest, iris
// silhouette o_sil (threshold tau, opening, strongest connected component),
// pupil centre by mean shift (Eq. 8), the iris edge map (Canny kept by
// Eq. 9) and its Euclidean distance transform. These fill an EyeObservation
// (algo/eye_types.h), which the gaze stage (section 6) consumes.
//
// For the gaze stage (how to call it):
//   EyeObserver observer;   // one per thread; it holds scratch buffers
//   observer.configure(iris_forest, EyeObserverConfig{}, error);  // allocates
//   observer.observe(frame, landmarks_36_to_41, EyeSide::Right, obs_right);
//   observer.observe(frame, landmarks_42_to_47, EyeSide::Left, obs_left);
// observe() allocates nothing and throws nothing. It returns obs.valid: the
// eye region and all maps are filled (obs.pupil_valid separately says
// whether a silhouette, hence a mean-shift centre, was found; a closed eye
// has none). ROI maps are row-major with roi_width columns; edges and
// edge_distance are in ROI px (eye_image_to_roi() / eye_roi_to_image()).
// iris_probability_q16 saturates at 65535. The model comes from
// daemon::load_forest(path, model, kIrisModelKind, params, error) and its
// params through iris_params_from_strings() into EyeObserverConfig::features.
#pragma once

#include <array>
#include <cstdint>
#include <string>

#include "algo/eye_region.h"
#include "algo/eye_types.h"
#include "algo/iris_classifier.h"
#include "algo/random_forest.h"

namespace gazed::algo {

struct EyeObserverConfig {
	EyeRegionConfig region;
	IrisFeatureParams features;	// must be the model's (from its file)
	float silhouette_threshold = 0.65f;	// tau
	// Mean shift: bandwidth sigma = this x the eye height (paper: 0.5).
	float mean_shift_bandwidth = 0.5f;
	int mean_shift_iterations = 30;
	float mean_shift_epsilon_px = 0.01f;
	// Canny on the normalised ROI: hysteresis thresholds on the Sobel
	// gradient magnitude as fractions of its largest value inside o_eye.
	float canny_high = 0.30f;
	float canny_low = 0.12f;
	// Eq. 9: kept edge pixels lie between these multiples of the expected
	// iris radius (limbus_radius_eye_widths x the corner-to-corner eye
	// width) from the centre, and their gradient points away from it
	// (cosine above edge_min_cosine). Not the silhouette height: the lids
	// cut the silhouette, so at 640x480 a band of 0.6 of its height ended
	// inside the limbus and kept fewer than the 15 edge pixels the gaze
	// tracker's edge term needs on 1620 of the 1632 eye-frames of the gaze
	// pointer's recording (docs/EYE_PIPELINE.md, "Edges in iris radii").
	float edge_min_radii = 0.6f;
	float edge_max_radii = 1.4f;
	float edge_min_cosine = 0.0f;
	// Keep only edges inside o_eye shrunk by this many px, so the eyelid
	// contour itself, which also faces away from the centre, is dropped.
	int edge_mask_erosion = 1;
	// Limbus fit (our addition, not the paper's): the mean-shift centre is
	// pulled away from the lids, which cut the iris disc, so the observed
	// pupil is refined by a circle of the expected iris radius (this share
	// of the corner-to-corner eye width: the 6 mm iris on the 30.4 mm eye of
	// the mean face) whose mean outward gradient (dark iris to bright
	// sclera) along the arc inside the eye mask is largest; centres within
	// limbus_search radii of the mean-shift centre, radii 0.85-1.15 of the
	// expected one. Only pupil changes: Eq. 9 and the gaze tracker keep
	// pupil_mean_shift, because fed with the refined centre the tracker was
	// worse on gazed-eval synthetic (docs/EYE_PIPELINE.md, "Limbus fit").
	bool limbus_fit = true;
	float limbus_radius_eye_widths = 0.197f;
	float limbus_search = 0.3f;
};

class EyeObserver {
public:
	// model must outlive the observer and match config.features (its
	// num_features); checks the model and the config, generates the
	// feature layout.
	bool configure(const ForestModel &iris_forest, const EyeObserverConfig &config, std::string &error);
	bool configured() const { return model_ != nullptr; }
	const EyeObserverConfig &config() const { return config_; }

	// eye_landmarks: the six landmarks of one eye in dlib order (36-41 for
	// EyeSide::Right, 42-47 for EyeSide::Left), image px. Not thread-safe
	// (scratch buffers are members).
	bool observe(const GrayImageView &image, const std::array<Point2f, kEyeLandmarkCount> &eye_landmarks,
		     EyeSide side, EyeObservation &out) const;

	// Splits observe() at the classifier, for timing and for the tools.
	bool prepare(const GrayImageView &image, const std::array<Point2f, kEyeLandmarkCount> &eye_landmarks,
		     EyeSide side, EyeObservation &out) const;
	void classify(EyeObservation &out) const;	// I_prob over o_eye
	void find_pupil(EyeObservation &out) const;	// o_sil and mean shift
	void find_edges(EyeObservation &out) const;	// Canny, limbus fit, Eq. 9, DT

	const EyePreprocessor &preprocessor() const { return preprocessor_; }

private:
	// The expected iris radius in ROI px, from the eye's corner landmarks.
	float expected_iris_radius_roi() const;
	void fit_limbus(EyeObservation &out, int bx, int by, int bw, int bh,
			const std::uint8_t *allowed, float r0) const;

	const ForestModel *model_ = nullptr;
	EyeObserverConfig config_;
	IrisFeatureLayout layout_;
	mutable EyePreprocessor preprocessor_;
	mutable IrisFeatureTable table_;
	mutable std::array<std::uint8_t, kMaxEyeRoiPixels> work_a_{};
	mutable std::array<std::uint8_t, kMaxEyeRoiPixels> work_b_{};
	mutable std::array<std::int32_t, kMaxEyeRoiPixels> labels_{};
	mutable std::array<std::int32_t, kMaxEyeRoiPixels> stack_{};
	mutable std::array<float, kMaxEyeRoiPixels> smooth_{};
	mutable std::array<float, kMaxEyeRoiPixels> gx_{};
	mutable std::array<float, kMaxEyeRoiPixels> gy_{};
	mutable std::array<float, kMaxEyeRoiPixels> magnitude_{};
	mutable std::array<float, kMaxEyeRoiWidth + kMaxEyeRoiHeight> kernel_{};
};

// Canny edges of a w x h float image (row stride w) into edges (1 = edge):
// Sobel gradient (zero on the border rows and columns), non-maximum
// suppression, hysteresis between low and high, both fractions of the
// largest gradient magnitude over the pixels where mask is nonzero (all
// pixels for a null mask). gx, gy, magnitude: w * h scratch that holds the
// gradient afterwards; stack: w * h. No allocation.
void canny(const float *image, int w, int h, float low, float high, const std::uint8_t *mask,
	   float *gx, float *gy, float *magnitude, std::int32_t *stack, std::uint8_t *edges);

// Exact Euclidean distance transform of the w x h binary seeds (nonzero =
// seed) into distance (px, row stride w): exact 1D distances down each
// column, then Felzenszwalb-Huttenlocher's lower envelope of parabolas
// along each row. Without any seed every distance is w + h. w, h <= 128
// (false otherwise). No allocation.
inline constexpr int kMaxDistanceTransformSide = 128;
bool distance_transform(const std::uint8_t *seeds, int w, int h, float *distance);

} // namespace gazed::algo
