// The iris/pupil pixel classifier of the paper's section 5.1: a random forest
// over pixel-pair differences. Feature f of a pixel is the grey level at one
// offset minus the grey level at another, both offsets drawn (from a seed)
// inside a patch_size x patch_size patch of the reference eye
// (algo/eye_region.h) and mapped onto the current eye by the similarity
// transform from the reference eye; the left eye's offsets are mirrored, so
// one model serves both eyes. Integers only per pixel.
#pragma once

#include <array>
#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "algo/eye_region.h"
#include "algo/random_forest.h"

namespace gazed::algo {

// The model file's kind (daemon/forest_file.h) and the parameters it carries.
inline constexpr const char *kIrisModelKind = "iris-pixel";
// 2: eyes narrower than roi_min_eye_width are upsampled into the ROI (1:
// they were not); a version-1 model was trained on other pixels and is
// refused.
inline constexpr int kIrisFeatureLayoutVersion = 2;
inline constexpr int kMaxIrisFeatures = 4096;

struct IrisFeatureParams {
	int patch_size = 15;		// paper: 15 (reference px)
	int num_features = 2048;	// the pool the trainer draws 512 candidates from per node
	std::uint64_t layout_seed = 20160724;
	// The ROI preparation the model was trained with (EyeRegionConfig).
	int low_percentile = 2;
	int high_percentile = 98;
	int roi_min_eye_width = 30;	// EyeRegionConfig::min_eye_width_roi
	int roi_max_eye_width = 48;	// EyeRegionConfig::max_eye_width_roi
};

// As the strings stored in the model file: "layout_version", "patch_size",
// "num_features", "layout_seed", "low_percentile", "high_percentile",
// "roi_min_eye_width", "roi_max_eye_width".
std::map<std::string, std::string> iris_params_to_strings(const IrisFeatureParams &params);
// Fails naming the key that is missing or out of range, or a layout version
// this build does not compute.
bool iris_params_from_strings(const std::map<std::string, std::string> &strings,
			      IrisFeatureParams &out, std::string &error);

// Reference-eye offsets of every feature: (x1, y1, x2, y2), each in
// [-patch_size/2, patch_size/2], the two points distinct.
struct IrisFeatureLayout {
	IrisFeatureParams params;
	std::vector<std::array<std::int8_t, 4>> offsets;

	bool generate(const IrisFeatureParams &params, std::string &error);	// allocates
};

// The layout mapped onto one eye: per feature the two offsets as indices
// into EyePreprocessor::pixels(). Fixed capacity: no allocation.
class IrisFeatureTable {
public:
	int num_features() const { return count_; }
	// For the eye prepared last by preprocessor.
	void map(const IrisFeatureLayout &layout, const EyePreprocessor &preprocessor);

	std::int16_t feature(const std::uint8_t *pixels, int index, int f) const
	{
		return static_cast<std::int16_t>(int(pixels[index + first_[f]]) - int(pixels[index + second_[f]]));
	}
	// All features of ROI pixel (x, y) (the trainer's rows).
	void features(const std::uint8_t *pixels, int x, int y, std::int16_t *out) const;

private:
	int count_ = 0;
	std::array<std::int32_t, kMaxIrisFeatures> first_{};
	std::array<std::int32_t, kMaxIrisFeatures> second_{};
};

// P(iris or pupil) of ROI pixel (x, y), Q16, by the forest; features are
// computed only where a tree asks for them.
inline std::uint32_t iris_probability_q16(const ForestModel &model, const IrisFeatureTable &table,
					  const std::uint8_t *pixels, int x, int y)
{
	const int index = EyePreprocessor::padded_index(x, y);
	return forest_probability(model, [&](int f) { return table.feature(pixels, index, f); });
}

} // namespace gazed::algo
