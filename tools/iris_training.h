// Shared by gazed-train-iris and the eye-observation tests: pixels of
// synthetic eyes (tools/eyesynth) as classifier training rows, and how well
// an observation matches a synthetic eye's ground truth. Offline: allocates.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

#include "algo/eye_observation.h"
#include "algo/splitmix.h"
#include "tools/eyesynth/eye_synth.h"

namespace gazed::iris_training {

// The label under ROI pixel (x, y): the synthetic label image at the image
// pixel nearest to the ROI pixel's centre.
inline int label_at(const eyesynth::EyeSample &sample, const algo::EyeObservation &obs, int x, int y)
{
	const algo::Point2f p = algo::eye_roi_to_image(obs, { float(x), float(y) });
	const long ix = std::lround(p.x), iy = std::lround(p.y);
	if (ix < 0 || iy < 0 || ix >= sample.label.width || iy >= sample.label.height)
		return 0;
	return sample.label.at(int(ix), int(iy)) ? 1 : 0;
}

// Appends up to max_pixels random o_eye pixels of the prepared eye (all of
// them when fewer) as rows of features and labels. Returns how many.
inline int append_pixels(const algo::IrisFeatureTable &table, const algo::EyePreprocessor &prep,
			 const eyesynth::EyeSample &sample, const algo::EyeObservation &obs, int max_pixels,
			 algo::SplitMix64 &rng, std::vector<std::int16_t> &features,
			 std::vector<std::uint8_t> &labels)
{
	std::vector<int> inside;
	for (int i = 0; i < obs.roi_width * obs.roi_height; ++i)
		if (obs.eye_mask[i])
			inside.push_back(i);
	// Partial Fisher-Yates: the first max_pixels of a random order.
	const int take = std::min<int>(max_pixels, int(inside.size()));
	for (int k = 0; k < take; ++k)
		std::swap(inside[k], inside[k + int(rng.next() % std::uint64_t(inside.size() - k))]);
	const int f = table.num_features();
	for (int k = 0; k < take; ++k) {
		const int x = inside[k] % obs.roi_width, y = inside[k] / obs.roi_width;
		const std::size_t row = features.size();
		features.resize(row + f);
		table.features(prep.pixels(), x, y, &features[row]);
		labels.push_back(static_cast<std::uint8_t>(label_at(sample, obs, x, y)));
	}
	return take;
}

struct EyeScore {
	int mask_pixels = 0;
	int correct_pixels = 0;        // I_prob > 0.5 agrees with the label
	int label_pixels = 0;          // label 1 inside o_eye
	int silhouette_pixels = 0;
	int intersection = 0;          // silhouette and label
	bool pupil_found = false;
	double pupil_error_px = 0.0;   // mean shift vs the true pupil centre
	double eye_width_px = 0.0;
};

inline EyeScore score_eye(const eyesynth::EyeSample &sample, const algo::EyeObservation &obs)
{
	EyeScore s;
	s.eye_width_px = sample.eye_width_px;
	for (int y = 0; y < obs.roi_height; ++y) {
		for (int x = 0; x < obs.roi_width; ++x) {
			const int i = y * obs.roi_width + x;
			const int label = label_at(sample, obs, x, y);
			if (obs.eye_mask[i]) {
				++s.mask_pixels;
				s.label_pixels += label;
				s.correct_pixels += (obs.iris_probability_q16[i] > 32768) == (label == 1);
			}
			s.silhouette_pixels += obs.silhouette[i];
			s.intersection += obs.silhouette[i] && label;
		}
	}
	s.pupil_found = obs.pupil_valid;
	if (obs.pupil_valid)
		s.pupil_error_px = std::hypot(double(obs.pupil.x) - sample.pupil_px.x,
					      double(obs.pupil.y) - sample.pupil_px.y);
	return s;
}

// The first trees of a forest, as a forest of its own.
inline algo::ForestModel first_trees(const algo::ForestModel &model, int trees)
{
	algo::ForestModel out = model;
	out.num_trees = trees;
	out.tree_roots.resize(trees);
	if (trees < model.num_trees)
		out.nodes.resize(model.tree_roots[trees]);
	int depth = 0;
	for (int t = 0; t < trees; ++t)
		depth = std::max(depth, out.tree_depth(t));
	out.max_depth = depth;
	return out;
}

// The classifier map's probability-weighted centroid inside o_eye minus that
// of label(x, y) (ROI pixel, 0..1), in image px; false when the labels weigh
// less than 10 pixels or the map nothing. A slip of the pixel grid between
// training and inference would show as the same offset on both sides.
template <typename Label>
bool map_centroid_offset(const algo::EyeObservation &obs, Label label, double &dx, double &dy)
{
	double sc = 0, scx = 0, scy = 0, sl = 0, slx = 0, sly = 0;
	for (int y = 0; y < obs.roi_height; ++y)
		for (int x = 0; x < obs.roi_width; ++x) {
			const int i = y * obs.roi_width + x;
			if (!obs.eye_mask[i])
				continue;
			const double pc = obs.iris_probability_q16[i] / 65535.0;
			const double pl = label(x, y);
			sc += pc;
			scx += pc * x;
			scy += pc * y;
			sl += pl;
			slx += pl * x;
			sly += pl * y;
		}
	if (!(sl >= 10.0 && sc > 0.0))
		return false;
	dx = (scx / sc - slx / sl) / obs.roi_scale;
	dy = (scy / sc - sly / sl) / obs.roi_scale;
	return true;
}

} // namespace gazed::iris_training
