#include "algo/eye_region.h"

#include <algorithm>
#include <cmath>

namespace gazed::algo {

float Similarity2f::scale() const
{
	return std::sqrt(a * a + b * b);
}

Similarity2f reference_similarity(const std::array<Point2f, kEyeLandmarkCount> &landmarks)
{
	static constexpr int kUsed[4] = { 0, 3, 4, 5 };
	double rx = 0.0, ry = 0.0, qx = 0.0, qy = 0.0;
	for (int i : kUsed) {
		rx += kReferenceEye[i].x;
		ry += kReferenceEye[i].y;
		qx += landmarks[i].x;
		qy += landmarks[i].y;
	}
	rx /= 4.0;
	ry /= 4.0;
	qx /= 4.0;
	qy /= 4.0;
	double den = 0.0, sa = 0.0, sb = 0.0;
	for (int i : kUsed) {
		const double ax = kReferenceEye[i].x - rx, ay = kReferenceEye[i].y - ry;
		const double bx = landmarks[i].x - qx, by = landmarks[i].y - qy;
		den += ax * ax + ay * ay;
		sa += ax * bx + ay * by;
		sb += ax * by - ay * bx;
	}
	Similarity2f s;
	s.a = static_cast<float>(sa / den);
	s.b = static_cast<float>(sb / den);
	s.tx = static_cast<float>(qx - (s.a * rx - s.b * ry));
	s.ty = static_cast<float>(qy - (s.b * rx + s.a * ry));
	return s;
}

namespace {

// Natural spline: zero second derivative at both ends, two interior unknowns.
void fit_spline(EyelidSpline &s)
{
	const float h0 = s.u[1] - s.u[0], h1 = s.u[2] - s.u[1], h2 = s.u[3] - s.u[2];
	const float r1 = 6.0f * ((s.v[2] - s.v[1]) / h1 - (s.v[1] - s.v[0]) / h0);
	const float r2 = 6.0f * ((s.v[3] - s.v[2]) / h2 - (s.v[2] - s.v[1]) / h1);
	const float a11 = 2.0f * (h0 + h1), a12 = h1, a21 = h1, a22 = 2.0f * (h1 + h2);
	const float det = a11 * a22 - a12 * a21;
	s.second = { 0.0f, (r1 * a22 - a12 * r2) / det, (a11 * r2 - a21 * r1) / det, 0.0f };
}

} // namespace

float EyelidSpline::at(float uq) const
{
	uq = std::clamp(uq, u[0], u[3]);
	const int i = uq < u[1] ? 0 : (uq < u[2] ? 1 : 2);
	const float h = u[i + 1] - u[i];
	const float left = u[i + 1] - uq, right = uq - u[i];
	return second[i] * left * left * left / (6.0f * h) +
	       second[i + 1] * right * right * right / (6.0f * h) +
	       (v[i] / h - second[i] * h / 6.0f) * left + (v[i + 1] / h - second[i + 1] * h / 6.0f) * right;
}

Point2f EyelidSplines::to_frame(Point2f p) const
{
	const float dx = p.x - origin.x, dy = p.y - origin.y;
	return { cos_axis * dx + sin_axis * dy, -sin_axis * dx + cos_axis * dy };
}

bool EyelidSplines::fit(const std::array<Point2f, kEyeLandmarkCount> &lm)
{
	const float ax = lm[3].x - lm[0].x, ay = lm[3].y - lm[0].y;
	width = std::sqrt(ax * ax + ay * ay);
	if (!(width >= 2.0f) || !std::isfinite(width))
		return false;
	origin = lm[0];
	cos_axis = ax / width;
	sin_axis = ay / width;
	// Knots in u order; a landmark beyond its neighbour (a bad shape) is
	// pushed inside so the spline stays a function of u.
	const auto knots = [&](EyelidSpline &s, int first, int second) {
		const Point2f p1 = to_frame(lm[first]), p2 = to_frame(lm[second]);
		s.u = { 0.0f, std::clamp(p1.x, 0.05f * width, 0.85f * width), 0.0f, width };
		s.u[2] = std::clamp(p2.x, s.u[1] + 0.05f * width, 0.95f * width);
		s.v = { 0.0f, p1.y, p2.y, 0.0f };
		fit_spline(s);
	};
	knots(upper, 1, 2);
	knots(lower, 5, 4);
	max_opening = 0.0f;
	for (int k = 1; k < 32; ++k) {
		const float u = width * static_cast<float>(k) / 32.0f;
		max_opening = std::max(max_opening, lower.at(u) - upper.at(u));
	}
	return true;
}

bool EyelidSplines::inside(Point2f p) const
{
	const Point2f f = to_frame(p);
	if (f.x < 0.0f || f.x > width)
		return false;
	return f.y >= upper.at(f.x) && f.y <= lower.at(f.x);
}

bool EyePreprocessor::configure(const EyeRegionConfig &config, std::string &error)
{
	if (!(config.margin_x >= 0.0f && config.margin_x <= 1.0f) ||
	    !(config.margin_y >= 0.0f && config.margin_y <= 1.0f)) {
		error = "eye region: margins must lie in [0, 1] eye widths";
		return false;
	}
	if (!(config.max_eye_width_roi >= 8.0f && config.max_eye_width_roi <= kMaxEyeRoiWidth / 1.5f)) {
		error = "eye region: max_eye_width_roi must lie in [8, " +
			std::to_string(static_cast<int>(kMaxEyeRoiWidth / 1.5f)) + "]";
		return false;
	}
	if (!(config.min_eye_width_roi >= 2.0f && config.min_eye_width_roi <= config.max_eye_width_roi)) {
		error = "eye region: min_eye_width_roi must lie in [2, max_eye_width_roi]";
		return false;
	}
	if (config.low_percentile < 0 || config.high_percentile > 100 ||
	    config.low_percentile >= config.high_percentile) {
		error = "eye region: need 0 <= low_percentile < high_percentile <= 100";
		return false;
	}
	config_ = config;
	configured_ = true;
	return true;
}

bool EyePreprocessor::prepare(const GrayImageView &image,
			      const std::array<Point2f, kEyeLandmarkCount> &landmarks, EyeSide side,
			      EyeObservation &out)
{
	out.valid = false;
	out.pupil_valid = false;
	out.edge_count = 0;
	out.roi_width = 0;
	out.roi_height = 0;
	side_ = side;
	if (!configured_ || image.empty())
		return false;
	float min_x = landmarks[0].x, max_x = min_x, min_y = landmarks[0].y, max_y = min_y;
	for (const Point2f &p : landmarks) {
		if (!std::isfinite(p.x) || !std::isfinite(p.y))
			return false;
		min_x = std::min(min_x, p.x);
		max_x = std::max(max_x, p.x);
		min_y = std::min(min_y, p.y);
		max_y = std::max(max_y, p.y);
	}
	const float eye_width = std::hypot(landmarks[3].x - landmarks[0].x, landmarks[3].y - landmarks[0].y);
	if (!(eye_width >= 2.0f))
		return false;
	const float cx = 0.5f * (min_x + max_x), cy = 0.5f * (min_y + max_y);
	if (cx < 0.0f || cy < 0.0f || cx >= static_cast<float>(image.width) ||
	    cy >= static_cast<float>(image.height))
		return false;
	const float scale = eye_width < config_.min_eye_width_roi ? config_.min_eye_width_roi / eye_width
								  : std::min(1.0f, config_.max_eye_width_roi / eye_width);
	const float box_w = (max_x - min_x + 2.0f * config_.margin_x * eye_width) * scale;
	const float box_h = (max_y - min_y + 2.0f * config_.margin_y * eye_width) * scale;
	const int w = std::clamp(static_cast<int>(std::ceil(box_w)), 8, kMaxEyeRoiWidth);
	const int h = std::clamp(static_cast<int>(std::ceil(box_h)), 8, kMaxEyeRoiHeight);
	Point2f origin = { cx - 0.5f * static_cast<float>(w - 1) / scale,
			   cy - 0.5f * static_cast<float>(h - 1) / scale };
	if (scale == 1.0f)
		origin = { std::round(origin.x), std::round(origin.y) };
	out.roi_width = w;
	out.roi_height = h;
	out.roi_scale = scale;
	out.roi_origin = origin;

	// Resample with the pad, clamped at the image's borders: bilinear when
	// upsampling, area average when downscaling, the pixels themselves at
	// scale 1; the source columns once per eye, not per pixel.
	const float inv = 1.0f / scale;
	const int padded_w = w + 2 * kEyeRoiPad;
	const long last_x = image.width - 1, last_y = image.height - 1;
	if (scale > 1.0f) {
		for (int x = 0; x < padded_w; ++x) {
			const float sx = origin.x + static_cast<float>(x - kEyeRoiPad) * inv;
			const float fx = std::floor(sx);
			columns_[x] = static_cast<int>(fx);
			column_weights_[x] = static_cast<int>(std::lround((sx - fx) * 256.0f));
		}
		for (int y = -kEyeRoiPad; y < h + kEyeRoiPad; ++y) {
			std::uint8_t *row = &padded_[padded_index(-kEyeRoiPad, y)];
			const float sy = origin.y + static_cast<float>(y) * inv;
			const float fy = std::floor(sy);
			const int wy = static_cast<int>(std::lround((sy - fy) * 256.0f));
			const long iy = static_cast<long>(fy);
			const std::uint8_t *r0 = image.data + std::clamp(iy, 0L, last_y) * image.stride;
			const std::uint8_t *r1 = image.data + std::clamp(iy + 1, 0L, last_y) * image.stride;
			for (int x = 0; x < padded_w; ++x) {
				const long x0 = std::clamp(long(columns_[x]), 0L, last_x);
				const long x1 = std::clamp(long(columns_[x]) + 1, 0L, last_x);
				const int wx = column_weights_[x];
				const int top = r0[x0] * (256 - wx) + r0[x1] * wx;
				const int bottom = r1[x0] * (256 - wx) + r1[x1] * wx;
				row[x] = static_cast<std::uint8_t>((top * (256 - wy) + bottom * wy + 32768) >> 16);
			}
		}
	} else {
		const int footprint = std::max(1, static_cast<int>(std::lround(inv)));
		const float first_x = origin.x - 0.5f * static_cast<float>(footprint - 1);
		for (int x = 0; x < padded_w; ++x)
			columns_[x] = static_cast<int>(std::lround(first_x + static_cast<float>(x - kEyeRoiPad) * inv));
		for (int y = -kEyeRoiPad; y < h + kEyeRoiPad; ++y) {
			std::uint8_t *row = &padded_[padded_index(-kEyeRoiPad, y)];
			const float image_y = origin.y + static_cast<float>(y) * inv;
			if (footprint == 1) {
				const long iy = std::clamp(std::lround(image_y), 0L, last_y);
				const std::uint8_t *src = image.data + iy * image.stride;
				for (int x = 0; x < padded_w; ++x)
					row[x] = src[std::clamp(long(columns_[x]), 0L, last_x)];
				continue;
			}
			const long y0 = std::lround(image_y - 0.5f * static_cast<float>(footprint - 1));
			for (int x = 0; x < padded_w; ++x) {
				const long x0 = columns_[x];
				int sum = 0;
				for (int dy = 0; dy < footprint; ++dy) {
					const long iy = std::clamp(y0 + dy, 0L, last_y);
					const std::uint8_t *src = image.data + iy * image.stride;
					for (int dx = 0; dx < footprint; ++dx)
						sum += src[std::clamp(x0 + dx, 0L, last_x)];
				}
				row[x] = static_cast<std::uint8_t>(sum / (footprint * footprint));
			}
		}
	}

	for (int i = 0; i < kEyeLandmarkCount; ++i)
		roi_landmarks_[i] = eye_image_to_roi(out, landmarks[i]);
	if (!splines_.fit(roi_landmarks_))
		return false;
	similarity_ = reference_similarity(roi_landmarks_);
	out.eye_height_px = splines_.max_opening / scale;

	// o_eye, and the grey-level histogram inside it, over the landmarks'
	// box (the lids lie inside it but for a spline's overshoot): the lids
	// tabulated at whole steps of u, interpolated between.
	float lm_x0 = roi_landmarks_[0].x, lm_x1 = lm_x0, lm_y0 = roi_landmarks_[0].y, lm_y1 = lm_y0;
	for (const Point2f &p : roi_landmarks_) {
		lm_x0 = std::min(lm_x0, p.x);
		lm_x1 = std::max(lm_x1, p.x);
		lm_y0 = std::min(lm_y0, p.y);
		lm_y1 = std::max(lm_y1, p.y);
	}
	const int overshoot = 2 + static_cast<int>(0.1f * splines_.width);
	box_.left = std::clamp(static_cast<int>(std::floor(lm_x0)) - 1, 0, w - 1);
	box_.right = std::clamp(static_cast<int>(std::ceil(lm_x1)) + 1, 0, w - 1);
	box_.top = std::clamp(static_cast<int>(std::floor(lm_y0)) - overshoot, 0, h - 1);
	box_.bottom = std::clamp(static_cast<int>(std::ceil(lm_y1)) + overshoot, 0, h - 1);
	const int steps = std::min(kMaxLidSteps - 1, static_cast<int>(std::ceil(splines_.width)));
	const float step = splines_.width / static_cast<float>(steps);
	for (int k = 0; k <= steps; ++k) {
		upper_[k] = splines_.upper.at(static_cast<float>(k) * step);
		lower_[k] = splines_.lower.at(static_cast<float>(k) * step);
	}
	std::fill_n(out.eye_mask.begin(), w * h, std::uint8_t(0));
	std::array<int, 256> histogram{};
	int inside = 0;
	const float inv_step = 1.0f / step;
	for (int y = int(box_.top); y <= int(box_.bottom); ++y) {
		const float dy = static_cast<float>(y) - splines_.origin.y;
		for (int x = int(box_.left); x <= int(box_.right); ++x) {
			const float dx = static_cast<float>(x) - splines_.origin.x;
			const float u = splines_.cos_axis * dx + splines_.sin_axis * dy;
			const float v = -splines_.sin_axis * dx + splines_.cos_axis * dy;
			if (u < 0.0f || u > splines_.width)
				continue;
			const float t = u * inv_step;
			const int k = std::min(static_cast<int>(t), steps - 1);
			const float f = t - static_cast<float>(k);
			const float up = upper_[k] + f * (upper_[k + 1] - upper_[k]);
			const float low = lower_[k] + f * (lower_[k + 1] - lower_[k]);
			if (v < up || v > low)
				continue;
			out.eye_mask[y * w + x] = 1;
			++histogram[padded_[padded_index(x, y)]];
			++inside;
		}
	}
	if (inside < 16) {
		// Too few pixels to judge contrast by (a nearly closed eye): the
		// whole ROI.
		histogram.fill(0);
		for (int y = 0; y < h; ++y)
			for (int x = 0; x < w; ++x)
				++histogram[padded_[padded_index(x, y)]];
		inside = w * h;
	}
	const int low_count = inside * config_.low_percentile / 100;
	const int high_count = inside * config_.high_percentile / 100;
	int low = 0, high = 255, seen = 0;
	for (int v = 0; v < 256; ++v) {
		if (seen <= low_count)
			low = v;
		seen += histogram[v];
		if (seen <= high_count)
			high = v + 1;
	}
	high = std::max(high, low + 16);
	std::array<std::uint8_t, 256> lut;
	for (int v = 0; v < 256; ++v)
		lut[v] = static_cast<std::uint8_t>(std::clamp((v - low) * 255 / (high - low), 0, 255));
	for (int y = -kEyeRoiPad; y < h + kEyeRoiPad; ++y) {
		std::uint8_t *row = &padded_[padded_index(-kEyeRoiPad, y)];
		for (int x = 0; x < w + 2 * kEyeRoiPad; ++x)
			row[x] = lut[row[x]];
	}
	out.valid = true;
	return true;
}

} // namespace gazed::algo
