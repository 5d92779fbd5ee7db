#include "algo/iris_classifier.h"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdlib>

#include "algo/splitmix.h"

namespace gazed::algo {

std::map<std::string, std::string> iris_params_to_strings(const IrisFeatureParams &params)
{
	return {
		{ "layout_version", std::to_string(kIrisFeatureLayoutVersion) },
		{ "patch_size", std::to_string(params.patch_size) },
		{ "num_features", std::to_string(params.num_features) },
		{ "layout_seed", std::to_string(params.layout_seed) },
		{ "low_percentile", std::to_string(params.low_percentile) },
		{ "high_percentile", std::to_string(params.high_percentile) },
		{ "roi_min_eye_width", std::to_string(params.roi_min_eye_width) },
		{ "roi_max_eye_width", std::to_string(params.roi_max_eye_width) },
	};
}

namespace {

bool get_integer(const std::map<std::string, std::string> &strings, const char *key, long long low,
		 long long high, long long &out, std::string &error)
{
	const auto it = strings.find(key);
	if (it == strings.end()) {
		error = std::string("iris model: parameter '") + key + "' is missing";
		return false;
	}
	errno = 0;
	char *end = nullptr;
	const unsigned long long value = std::strtoull(it->second.c_str(), &end, 10);
	if (it->second.empty() || *end != '\0' || errno != 0 || it->second[0] == '-' ||
	    value < static_cast<unsigned long long>(low) ||
	    (high >= 0 && value > static_cast<unsigned long long>(high))) {
		error = std::string("iris model: parameter '") + key + "' = \"" + it->second +
			"\" is not an integer in range";
		return false;
	}
	out = static_cast<long long>(value);
	return true;
}

} // namespace

bool iris_params_from_strings(const std::map<std::string, std::string> &strings,
			      IrisFeatureParams &out, std::string &error)
{
	long long version = 0, patch = 0, features = 0, seed = 0, low = 0, high = 0;
	long long min_width = 0, max_width = 0;
	// The version first: an older model lacks the newer keys.
	if (!get_integer(strings, "layout_version", 0, 1000000, version, error))
		return false;
	if (version != kIrisFeatureLayoutVersion) {
		error = "iris model: feature layout version " + std::to_string(version) +
			", this build computes version " + std::to_string(kIrisFeatureLayoutVersion) +
			" (retrain it with gazed-train-iris)";
		return false;
	}
	if (
	    !get_integer(strings, "patch_size", 3, 31, patch, error) ||
	    !get_integer(strings, "num_features", 1, kMaxIrisFeatures, features, error) ||
	    !get_integer(strings, "layout_seed", 0, -1, seed, error) ||
	    !get_integer(strings, "low_percentile", 0, 100, low, error) ||
	    !get_integer(strings, "high_percentile", 0, 100, high, error) ||
	    !get_integer(strings, "roi_min_eye_width", 2, 64, min_width, error) ||
	    !get_integer(strings, "roi_max_eye_width", 8, 64, max_width, error))
		return false;
	if (min_width > max_width) {
		error = "iris model: roi_min_eye_width " + std::to_string(min_width) + " exceeds roi_max_eye_width " +
			std::to_string(max_width);
		return false;
	}
	IrisFeatureParams params;
	params.patch_size = static_cast<int>(patch);
	params.num_features = static_cast<int>(features);
	params.layout_seed = static_cast<std::uint64_t>(seed);
	params.low_percentile = static_cast<int>(low);
	params.high_percentile = static_cast<int>(high);
	params.roi_min_eye_width = static_cast<int>(min_width);
	params.roi_max_eye_width = static_cast<int>(max_width);
	out = params;
	return true;
}

bool IrisFeatureLayout::generate(const IrisFeatureParams &p, std::string &error)
{
	if (p.patch_size < 3 || p.patch_size > 31 || p.patch_size % 2 == 0) {
		error = "iris features: patch_size must be odd and in [3, 31], not " +
			std::to_string(p.patch_size);
		return false;
	}
	if (p.num_features < 1 || p.num_features > kMaxIrisFeatures) {
		error = "iris features: num_features must be in [1, " + std::to_string(kMaxIrisFeatures) +
			"], not " + std::to_string(p.num_features);
		return false;
	}
	params = p;
	offsets.resize(p.num_features);
	SplitMix64 rng{ p.layout_seed };
	const int half = p.patch_size / 2;
	for (auto &o : offsets) {
		do {
			for (auto &v : o)
				v = static_cast<std::int8_t>(rng.in(-half, half));
		} while (o[0] == o[2] && o[1] == o[3]);
	}
	return true;
}

void IrisFeatureTable::map(const IrisFeatureLayout &layout, const EyePreprocessor &preprocessor)
{
	const Similarity2f &s = preprocessor.similarity();
	const float mirror = preprocessor.side() == EyeSide::Left ? -1.0f : 1.0f;
	count_ = static_cast<int>(layout.offsets.size());
	const auto index = [&](int dx, int dy) {
		const Point2f v = s.apply_vector(mirror * static_cast<float>(dx), static_cast<float>(dy));
		const int x = std::clamp(static_cast<int>(std::lround(v.x)), -kEyeRoiPad, kEyeRoiPad);
		const int y = std::clamp(static_cast<int>(std::lround(v.y)), -kEyeRoiPad, kEyeRoiPad);
		return y * kPaddedRoiWidth + x;
	};
	for (int f = 0; f < count_; ++f) {
		const auto &o = layout.offsets[f];
		first_[f] = index(o[0], o[1]);
		second_[f] = index(o[2], o[3]);
	}
}

void IrisFeatureTable::features(const std::uint8_t *pixels, int x, int y, std::int16_t *out) const
{
	const int index = EyePreprocessor::padded_index(x, y);
	for (int f = 0; f < count_; ++f)
		out[f] = feature(pixels, index, f);
}

} // namespace gazed::algo
