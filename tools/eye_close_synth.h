// Synthetic training and test patches for the eye-close detector
// (algo/eye_close_detector.h), from the project's own eye renderer
// (tools/eyesynth): each rendered eye is framed by the detector's own
// landmark framing after a random similarity transform of its (dlib-like,
// noisy) landmarks, `augment` times (paper section 6.4: 10x). Used by
// gazed-train-eye-close, gazed-eval eyes --synthetic and the unit tests.
// Offline code: allocates freely. Deterministic in the seed, whatever the
// thread count.
#pragma once

#include <algorithm>
#include <array>
#include <atomic>
#include <cmath>
#include <cstdint>
#include <functional>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "algo/eye_close_detector.h"
#include "algo/splitmix.h"
#include "tools/eyesynth/eye_synth.h"
#include "tools/run_parallel.h"

namespace gazed::tools {

struct EyeCloseSynthConfig {
	int base_samples = 4000;	// rendered eyes
	int augment = 10;		// patches per rendered eye
	std::uint64_t seed = 1;
	int threads = 2;
	// The similarity transforms of the landmarks (about their corners'
	// midpoint): log-scale, rotation and shift (fractions of the eye width)
	// sigmas, cut at 2.5 sigma.
	double scale_sigma = 0.10;
	double rotation_sigma_deg = 7.0;
	double shift_x_sigma = 0.08;
	double shift_y_sigma = 0.05;
	double patch_jpeg_fraction = 0.6;	// patches stored as JPEG at 24x24, as CEW's
	double patch_blur_fraction = 0.7;	// extra blur at patch scale ...
	double patch_blur_max_sigma = 1.5;	// ... sigma up to this many patch pixels
	double gamma_sigma = 0.25;		// log-gamma of a random tone curve
	double mirror_fraction = 0.0;		// extra mirroring (0: canonical only)
	// Only clear cases: closed below this openness, open above the next with
	// the pupil visible; half-closed eyes in between are not drawn (a blink
	// detector's question is lids shut or not; its caller holds the state).
	double clear_closed_below = 0.15;
	double clear_open_above = 0.45;
	bool clear_only = true;
	// Wider lash range than the renderer's default, open and closed alike: a
	// closed lid's downward lashes then range up to a thick dark band, as
	// on real closed eyes (the renderer's default draws a thin line).
	bool heavy_lashes = true;
	// Opt-in, off by default (the shipped model is trained without them;
	// docs/EYE_PIPELINE.md has what they gave): the look of real closed
	// lids the renderer does not draw (lid_bands()): on this share of closed
	// eyes a soft dark lash band along the closed seam, hanging below it and
	// thickest mid-lid, with the closed lid's skin above brightened as a
	// highlighted bulge; on this share of open eyes the same kind of band
	// along the upper margin. Off, nothing is drawn from the random stream.
	double closed_band_fraction = 0.0;
	double open_band_fraction = 0.0;
	// Opt-in sensor noise at patch scale (after the tone curve, before blur
	// and JPEG): Gaussian, sigma uniform up to this many grey levels; 0: off
	// (and no draw).
	double patch_noise_max = 0.0;
};

struct EyeClosePatches {
	int count = 0;
	std::vector<std::uint8_t> pixels;	// count x 576, canonical orientation
	std::vector<std::uint8_t> open;	// 1 = open
	std::vector<float> openness;	// the renderer's openness (0 closed .. 1 open)
	std::vector<std::uint8_t> side;	// EyeSide
	std::vector<std::uint8_t> valid;	// 0: not a clear case (see clear_only), left out
};

// The renderer's ranges for the detector: square crops wide enough for any
// augmented frame, eyes of the sizes a camera sees.
inline eyesynth::EyeSynthParams eye_close_synth_params()
{
	eyesynth::EyeSynthParams params;
	params.eye_width_min_px = 14.0;
	params.eye_width_max_px = 56.0;
	params.crop_width_factor = 2.6;
	params.crop_aspect = 1.0;
	params.closed_fraction = 0.45;
	params.half_fraction = 0.10;
	return params;
}

namespace detail {

inline double gaussian(algo::SplitMix64 &rng)
{
	const double u1 = std::max(rng.uniform(), 1e-12);
	const double u2 = rng.uniform();
	return std::sqrt(-2.0 * std::log(u1)) * std::cos(6.283185307179586 * u2);
}

inline double clipped_gaussian(algo::SplitMix64 &rng, double sigma)
{
	return std::clamp(gaussian(rng), -2.5, 2.5) * sigma;
}

// Separable Gaussian blur of a 24x24 patch, edges repeated.
inline void gaussian_blur_patch(std::uint8_t *patch, double sigma)
{
	constexpr int n = algo::kEyePatchSize;
	const int radius = std::max(1, static_cast<int>(std::ceil(3.0 * sigma)));
	std::vector<double> kernel(2 * radius + 1);
	double total = 0.0;
	for (int k = -radius; k <= radius; ++k)
		total += kernel[k + radius] = std::exp(-0.5 * k * k / (sigma * sigma));
	for (double &w : kernel)
		w /= total;
	std::array<double, n * n> rows{}, out{};
	for (int y = 0; y < n; ++y)
		for (int x = 0; x < n; ++x) {
			double v = 0.0;
			for (int k = -radius; k <= radius; ++k)
				v += kernel[k + radius] * patch[y * n + std::clamp(x + k, 0, n - 1)];
			rows[y * n + x] = v;
		}
	for (int y = 0; y < n; ++y)
		for (int x = 0; x < n; ++x) {
			double v = 0.0;
			for (int k = -radius; k <= radius; ++k)
				v += kernel[k + radius] * rows[std::clamp(y + k, 0, n - 1) * n + x];
			out[y * n + x] = v;
		}
	for (int k = 0; k < n * n; ++k)
		patch[k] = static_cast<std::uint8_t>(std::clamp(out[k] + 0.5, 0.0, 255.0));
}

} // namespace detail

// Lid bands (EyeCloseSynthConfig::closed_band_fraction): painted on the
// rendered crop along the lid line in the eye's own frame (u along the true
// corners, v down), before the patch is framed from the noisy landmarks.
// Closed: the seam is the lower lid (the renderer shuts the upper onto it);
// open: the upper lid's margin, the band lying on and above it.
inline void lid_bands(eyesynth::EyeSample &sample, const EyeCloseSynthConfig &config,
		      algo::SplitMix64 &rng)
{
	const bool closed = sample.openness < config.clear_closed_below;
	const double fraction = closed ? config.closed_band_fraction : config.open_band_fraction;
	if (config.closed_band_fraction <= 0.0 && config.open_band_fraction <= 0.0)
		return;
	// Every draw is made whether or not the band is painted (same stream).
	const double draw = rng.uniform();
	const double darkness = rng.range(0.25, 0.85);
	const double thickness = rng.range(0.015, 0.06);	// sigma, eye widths
	const double offset = rng.range(0.0, 0.05);	// centre below (closed), above (open)
	const double skew = rng.range(-0.25, 0.25);	// where along the lid it is thickest
	const double bulge = rng.range(0.0, 0.25);	// closed lid highlight
	if (draw >= fraction)
		return;
	const auto &lm = sample.landmarks_true;
	const double ox = lm[0].x, oy = lm[0].y;
	const double W = std::hypot(lm[3].x - ox, lm[3].y - oy);
	if (!(W > 1.0))
		return;
	const double ux = (lm[3].x - ox) / W, uy = (lm[3].y - oy) / W;
	// The line in (u, v): corners at v = 0, the two middle lid points between.
	const int mid_a = closed ? 5 : 1, mid_b = closed ? 4 : 2;
	double pu[4] = { 0.0, 0.0, 0.0, W }, pv[4] = { 0.0, 0.0, 0.0, 0.0 };
	for (int k = 0; k < 2; ++k) {
		const algo::Point2f q = lm[k == 0 ? mid_a : mid_b];
		const double dx = q.x - ox, dy = q.y - oy;
		pu[k + 1] = dx * ux + dy * uy;
		pv[k + 1] = -dx * uy + dy * ux;
	}
	if (!(pu[1] > 0.0 && pu[2] > pu[1] && W > pu[2]))
		return;
	const auto line_v = [&](double u) {
		for (int k = 0; k < 3; ++k)
			if (u <= pu[k + 1]) {
				const double t = (u - pu[k]) / (pu[k + 1] - pu[k]);
				// Cosine ease between the points.
				const double e = 0.5 - 0.5 * std::cos(M_PI * t);
				return pv[k] + (pv[k + 1] - pv[k]) * e;
			}
		return 0.0;
	};
	const double sigma = std::max(0.5, thickness * W);
	const double centre_shift = (closed ? 1.0 : -1.0) * offset * W;
	eyesynth::GrayImage &image = sample.image;
	for (int y = 0; y < image.height; ++y)
		for (int x = 0; x < image.width; ++x) {
			const double dx = x - ox, dy = y - oy;
			const double u = dx * ux + dy * uy, v = -dx * uy + dy * ux;
			if (u < -0.1 * W || u > 1.1 * W)
				continue;
			const double un = std::clamp(u / W, 0.0, 1.0);
			const double along = std::clamp(un + skew * un * (1.0 - un), 0.0, 1.0);
			const double taper = std::pow(std::sin(M_PI * along), 0.6);
			const double lv = line_v(std::clamp(u, 0.0, W));
			// Thicker mid-lid, thin at the corners.
			const double s = sigma * (0.4 + 0.6 * taper);
			const double dv = v - (lv + centre_shift * taper);
			double value = image.at(x, y);
			if (closed && bulge > 0.0) {
				const double db = (v - (lv - 0.15 * W)) / (0.12 * W);
				value *= 1.0 + bulge * std::exp(-0.5 * db * db) * taper;
			}
			value *= 1.0 - darkness * taper * std::exp(-0.5 * dv * dv / (s * s));
			image.at(x, y) =
				static_cast<std::uint8_t>(std::clamp(value + 0.5, 0.0, 255.0));
		}
}

// What happens to a crop after it is cut, at 24x24: a tone curve, noise,
// blur and the JPEG round trip the CEW crops went through.
inline void patch_effects(std::uint8_t *patch, const EyeCloseSynthConfig &config, algo::SplitMix64 &rng)
{
	const double gamma = std::exp(detail::clipped_gaussian(rng, config.gamma_sigma));
	const bool blur = rng.uniform() < config.patch_blur_fraction;
	const double sigma = rng.range(0.3, config.patch_blur_max_sigma);
	const bool jpeg = rng.uniform() < config.patch_jpeg_fraction;
	const int quality = rng.in(40, 95);
	const double noise =
		config.patch_noise_max > 0.0 ? rng.range(0.0, config.patch_noise_max) : 0.0;
	std::uint8_t lut[256];
	for (int v = 0; v < 256; ++v)
		lut[v] = static_cast<std::uint8_t>(std::clamp(255.0 * std::pow(v / 255.0, gamma) + 0.5, 0.0, 255.0));
	for (int k = 0; k < algo::kEyePatchPixels; ++k)
		patch[k] = lut[patch[k]];
	if (noise > 0.0)
		for (int k = 0; k < algo::kEyePatchPixels; ++k) {
			const double value = patch[k] + noise * detail::gaussian(rng) + 0.5;
			patch[k] = static_cast<std::uint8_t>(std::clamp(value, 0.0, 255.0));
		}
	if (blur)
		detail::gaussian_blur_patch(patch, sigma);
	if (jpeg) {
		eyesynth::GrayImage small;
		small.resize(algo::kEyePatchSize, algo::kEyePatchSize);
		std::copy(patch, patch + algo::kEyePatchPixels, small.pixels.begin());
		std::string jpeg_error;
		if (eyesynth::jpeg_round_trip(small, quality, jpeg_error))
			std::copy(small.pixels.begin(), small.pixels.end(), patch);
	}
}

// A random similarity transform of the six landmarks about the corners'
// midpoint.
inline std::array<algo::Point2f, algo::kEyeLandmarkCount>
augment_landmarks(const std::array<algo::Point2f, algo::kEyeLandmarkCount> &landmarks,
		  const EyeCloseSynthConfig &config, algo::SplitMix64 &rng)
{
	const double cx = 0.5 * (landmarks[0].x + landmarks[3].x);
	const double cy = 0.5 * (landmarks[0].y + landmarks[3].y);
	const double width = std::hypot(landmarks[3].x - landmarks[0].x, landmarks[3].y - landmarks[0].y);
	const double scale = std::exp(detail::clipped_gaussian(rng, config.scale_sigma));
	const double angle = detail::clipped_gaussian(rng, config.rotation_sigma_deg) * M_PI / 180.0;
	const double tx = detail::clipped_gaussian(rng, config.shift_x_sigma) * width;
	const double ty = detail::clipped_gaussian(rng, config.shift_y_sigma) * width;
	const double c = scale * std::cos(angle), s = scale * std::sin(angle);
	std::array<algo::Point2f, algo::kEyeLandmarkCount> out;
	for (int k = 0; k < algo::kEyeLandmarkCount; ++k) {
		const double x = landmarks[k].x - cx, y = landmarks[k].y - cy;
		out[k] = { static_cast<float>(cx + c * x - s * y + tx),
			   static_cast<float>(cy + s * x + c * y + ty) };
	}
	return out;
}

// progress(done, total) after each rendered eye, from any thread (the
// caller serialises).
inline bool make_eye_close_patches(const EyeCloseSynthConfig &config, EyeClosePatches &out,
				   std::string &error,
				   const std::function<void(int, int)> &progress = {})
{
	const int base = config.base_samples;
	const int augment = std::max(1, config.augment);
	eyesynth::EyeSynth synth(config.seed, eye_close_synth_params());
	std::vector<eyesynth::EyeSpec> specs(base);
	for (eyesynth::EyeSpec &spec : specs) {
		do
			spec = synth.next_spec();
		while (config.clear_only && spec.openness >= config.clear_closed_below &&
		       spec.openness <= config.clear_open_above);
	}
	algo::SplitMix64 look_rng{ config.seed ^ 0x6c61736865730000ull };
	for (eyesynth::EyeSpec &spec : specs) {
		if (!config.heavy_lashes)
			break;
		spec.appearance.lash_amount = look_rng.range(0.4, 1.0);
		spec.appearance.lash_length_frac = look_rng.range(0.05, 0.22);
		spec.appearance.lash_darkness = look_rng.range(0.6, 1.0);
	}
	out.count = base * augment;
	out.pixels.assign(static_cast<std::size_t>(out.count) * algo::kEyePatchPixels, 0);
	out.open.assign(out.count, 0);
	out.openness.assign(out.count, 0.0f);
	out.side.assign(out.count, 0);
	out.valid.assign(out.count, 0);
	std::atomic<int> done{ 0 };
	std::atomic<bool> failed{ false };
	std::string first_error;
	std::mutex error_mutex;
	run_parallel(base, config.threads, [&](int i) {
		eyesynth::EyeSample sample;
		std::string render_error;
		if (!eyesynth::render_eye(specs[i], sample, render_error)) {
			const std::lock_guard<std::mutex> lock(error_mutex);
			if (!failed.exchange(true))
				first_error = "synthetic eye " + std::to_string(i) + ": " + render_error;
			return;
		}
		algo::SplitMix64 rng{ config.seed * 0x9e3779b97f4a7c15ull + static_cast<std::uint64_t>(i) * 7919u + 17u };
		if (config.clear_only || sample.openness < config.clear_closed_below ||
		    sample.openness > config.clear_open_above)
			lid_bands(sample, config, rng);
		// An open eye whose lids hide the pupil (looking far down; the
		// renderer calls it closed) is neither clear case.
		const bool clear = sample.openness < config.clear_closed_below ||
				   (sample.openness > config.clear_open_above && sample.pupil_visible);
		const bool skip = config.clear_only && !clear;
		for (int a = 0; a < augment; ++a) {
			const int index = i * augment + a;
			out.open[index] = sample.closed ? 0 : 1;
			out.openness[index] = static_cast<float>(sample.openness);
			out.side[index] = static_cast<std::uint8_t>(sample.side);
			const auto landmarks = a == 0 && augment > 1 ? sample.landmarks
						     : augment_landmarks(sample.landmarks, config, rng);
			algo::EyePatchFrame frame;
			std::uint8_t *patch = &out.pixels[static_cast<std::size_t>(index) * algo::kEyePatchPixels];
			if (!algo::eye_patch_frame(landmarks, sample.side, frame))
				continue;
			out.valid[index] = skip ? 0 : 1;
			algo::sample_eye_patch(sample.image.view(), frame, patch);
			if (rng.uniform() < config.mirror_fraction)
				for (int y = 0; y < algo::kEyePatchSize; ++y)
					std::reverse(patch + y * algo::kEyePatchSize,
						     patch + (y + 1) * algo::kEyePatchSize);
			patch_effects(patch, config, rng);
		}
		const int finished = ++done;
		if (progress)
			progress(finished, base);
	});
	if (failed) {
		error = first_error;
		return false;
	}
	return true;
}

// The forest's training rows: every layout feature of every patch.
inline algo::TrainingSet eye_close_training_set(const EyeClosePatches &patches,
						const algo::EyeCloseFeatureLayout &layout)
{
	algo::TrainingSet set;
	set.num_samples = 0;
	for (std::uint8_t v : patches.valid)
		set.num_samples += v;
	set.num_features = layout.size();
	set.features.resize(static_cast<std::size_t>(set.num_samples) * set.num_features);
	algo::EyeCloseCells cells;
	int row_index = 0;
	for (int i = 0; i < patches.count; ++i) {
		if (!patches.valid[i])
			continue;
		set.labels.push_back(patches.open[i]);
		algo::eye_close_cells(&patches.pixels[static_cast<std::size_t>(i) * algo::kEyePatchPixels],
				      cells);
		std::int16_t *row = &set.features[static_cast<std::size_t>(row_index++) * set.num_features];
		for (int f = 0; f < set.num_features; ++f)
			row[f] = layout.feature(cells, f);
	}
	return set;
}

} // namespace gazed::tools
