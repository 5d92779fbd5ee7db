#include "algo/eye_observation.h"

#include <algorithm>
#include <cmath>

namespace gazed::algo {

void canny(const float *image, int w, int h, float low, float high, const std::uint8_t *mask,
	   float *gx, float *gy, float *magnitude, std::int32_t *stack, std::uint8_t *edges)
{
	const int n = w * h;
	float largest = 0.0f;
	for (int i = 0; i < n; ++i) {
		gx[i] = gy[i] = magnitude[i] = 0.0f;
		edges[i] = 0;
	}
	for (int y = 1; y + 1 < h; ++y) {
		for (int x = 1; x + 1 < w; ++x) {
			const float *p = image + y * w + x;
			const float dx = (p[-w + 1] + 2.0f * p[1] + p[w + 1]) - (p[-w - 1] + 2.0f * p[-1] + p[w - 1]);
			const float dy = (p[w - 1] + 2.0f * p[w] + p[w + 1]) - (p[-w - 1] + 2.0f * p[-w] + p[-w + 1]);
			const int i = y * w + x;
			gx[i] = dx;
			gy[i] = dy;
			magnitude[i] = std::sqrt(dx * dx + dy * dy);
			if (!mask || mask[i])
				largest = std::max(largest, magnitude[i]);
		}
	}
	if (largest <= 0.0f)
		return;
	const float low_abs = low * largest, high_abs = high * largest;
	constexpr float kTan22 = 0.41421356f;
	int top = 0;
	for (int y = 1; y + 1 < h; ++y) {
		for (int x = 1; x + 1 < w; ++x) {
			const int i = y * w + x;
			const float m = magnitude[i];
			if (m < low_abs)
				continue;
			const float ax = std::fabs(gx[i]), ay = std::fabs(gy[i]);
			int step;
			if (ay <= kTan22 * ax)
				step = 1;
			else if (ax <= kTan22 * ay)
				step = w;
			else
				step = (gx[i] * gy[i] > 0.0f) ? w + 1 : w - 1;
			// Ties go to one side only, so a plateau keeps a one-pixel line.
			if (!(m > magnitude[i - step] && m >= magnitude[i + step]))
				continue;
			if (m >= high_abs) {
				edges[i] = 2;
				stack[top++] = i;
			} else {
				edges[i] = 1;
			}
		}
	}
	while (top > 0) {
		const int i = stack[--top];
		const int x = i % w, y = i / w;
		for (int dy = -1; dy <= 1; ++dy) {
			for (int dx = -1; dx <= 1; ++dx) {
				const int nx = x + dx, ny = y + dy;
				if (nx < 0 || ny < 0 || nx >= w || ny >= h)
					continue;
				const int j = ny * w + nx;
				if (edges[j] == 1) {
					edges[j] = 2;
					stack[top++] = j;
				}
			}
		}
	}
	for (int i = 0; i < n; ++i)
		edges[i] = edges[i] == 2 ? 1 : 0;
}

bool distance_transform(const std::uint8_t *seeds, int w, int h, float *distance)
{
	constexpr int kMax = kMaxDistanceTransformSide;
	if (w <= 0 || h <= 0 || w > kMax || h > kMax)
		return false;
	// Squared distances stay below 2 * 128^2; "no seed" must exceed any sum
	// of them yet keep the parabola arithmetic exact in double.
	constexpr double kFar = 1e12;
	// Down each column: the exact distance to the nearest seed in it.
	for (int x = 0; x < w; ++x) {
		int last = -1;
		for (int y = 0; y < h; ++y) {
			if (seeds[y * w + x])
				last = y;
			distance[y * w + x] = last < 0 ? -1.0f : static_cast<float>(y - last);
		}
		last = -1;
		for (int y = h - 1; y >= 0; --y) {
			if (seeds[y * w + x])
				last = y;
			float &d = distance[y * w + x];
			if (last >= 0 && (d < 0.0f || static_cast<float>(last - y) < d))
				d = static_cast<float>(last - y);
		}
	}
	// Along each row: lower envelope of parabolas (x - q)^2 + f(q).
	double f[kMax], z[kMax + 1];
	int v[kMax];
	bool any = false;
	for (int y = 0; y < h; ++y) {
		float *row = distance + y * w;
		for (int q = 0; q < w; ++q) {
			f[q] = row[q] < 0.0f ? kFar : static_cast<double>(row[q]) * row[q];
			any = any || row[q] >= 0.0f;
		}
		int k = 0;
		v[0] = 0;
		z[0] = -1e300;
		z[1] = 1e300;
		for (int q = 1; q < w; ++q) {
			double s;
			for (;;) {
				const int p = v[k];
				s = ((f[q] + double(q) * q) - (f[p] + double(p) * p)) / (2.0 * (q - p));
				if (s > z[k])	// always at k == 0 (z[0] is -inf)
					break;
				--k;
			}
			++k;
			v[k] = q;
			z[k] = s;
			z[k + 1] = 1e300;
		}
		k = 0;
		for (int q = 0; q < w; ++q) {
			while (z[k + 1] < q)
				++k;
			const double dq = q - v[k];
			const double d2 = dq * dq + f[v[k]];
			row[q] = d2 >= kFar * 0.5 ? -1.0f : static_cast<float>(std::sqrt(d2));
		}
	}
	for (int i = 0; i < w * h; ++i)
		if (!any || distance[i] < 0.0f)
			distance[i] = static_cast<float>(w + h);
	return true;
}

bool EyeObserver::configure(const ForestModel &iris_forest, const EyeObserverConfig &config,
			    std::string &error)
{
	model_ = nullptr;
	if (iris_forest.num_trees < 1 || iris_forest.tree_roots.size() != std::size_t(iris_forest.num_trees) ||
	    iris_forest.nodes.empty()) {
		error = "eye observer: the iris model has no trees";
		return false;
	}
	if (iris_forest.num_features != config.features.num_features) {
		error = "eye observer: the iris model uses " + std::to_string(iris_forest.num_features) +
			" features, its parameters say " + std::to_string(config.features.num_features);
		return false;
	}
	if (!(config.silhouette_threshold > 0.0f && config.silhouette_threshold < 1.0f)) {
		error = "eye observer: silhouette_threshold must lie in (0, 1)";
		return false;
	}
	if (!(config.mean_shift_bandwidth > 0.0f) || config.mean_shift_iterations < 1) {
		error = "eye observer: mean shift needs a positive bandwidth and iterations";
		return false;
	}
	if (!(config.canny_low > 0.0f && config.canny_low <= config.canny_high && config.canny_high <= 1.0f)) {
		error = "eye observer: need 0 < canny_low <= canny_high <= 1";
		return false;
	}
	if (!(config.edge_min_radii >= 0.0f && config.edge_min_radii < config.edge_max_radii) ||
	    config.edge_mask_erosion < 0 || config.edge_mask_erosion > 8) {
		error = "eye observer: need 0 <= edge_min_radii < edge_max_radii, erosion in [0, 8]";
		return false;
	}
	EyeRegionConfig region = config.region;
	region.low_percentile = config.features.low_percentile;
	region.high_percentile = config.features.high_percentile;
	region.min_eye_width_roi = static_cast<float>(config.features.roi_min_eye_width);
	region.max_eye_width_roi = static_cast<float>(config.features.roi_max_eye_width);
	if (!layout_.generate(config.features, error) || !preprocessor_.configure(region, error))
		return false;
	config_ = config;
	config_.region = region;
	model_ = &iris_forest;
	return true;
}

bool EyeObserver::prepare(const GrayImageView &image,
			  const std::array<Point2f, kEyeLandmarkCount> &eye_landmarks, EyeSide side,
			  EyeObservation &out) const
{
	if (!model_) {
		out.valid = false;
		return false;
	}
	if (!preprocessor_.prepare(image, eye_landmarks, side, out))
		return false;
	const int n = out.roi_width * out.roi_height;
	std::fill_n(out.iris_probability_q16.begin(), n, std::uint16_t(0));
	std::fill_n(out.silhouette.begin(), n, std::uint8_t(0));
	table_.map(layout_, preprocessor_);
	return true;
}

// noipa: g++ 12 at -O2/-O3 lost this function's stores when observe() called
// it (its pure-const analysis; -fno-ipa-pure-const also cures it, and so does
// -fno-strict-aliasing, or -fsanitize=undefined; -Wstrict-aliasing=1 says
// nothing). Found by bisecting flags; test_eye_observation compares observe()
// with the steps, and passes under -O1 -fsanitize=address,undefined without
// any report. Root cause still unknown (a type-based alias assumption
// somewhere in this file or a compiler bug).
__attribute__((noipa)) void EyeObserver::classify(EyeObservation &out) const
{
	const std::uint8_t *pixels = preprocessor_.pixels();
	const int w = out.roi_width;
	const RectI &box = preprocessor_.eye_box();
	for (int y = int(box.top); y <= int(box.bottom); ++y) {
		for (int x = int(box.left); x <= int(box.right); ++x) {
			const int i = y * w + x;
			if (!out.eye_mask[i])
				continue;
			const std::uint32_t p = iris_probability_q16(*model_, table_, pixels, x, y);
			out.iris_probability_q16[i] = static_cast<std::uint16_t>(std::min<std::uint32_t>(p, 65535));
		}
	}
}

namespace {

// 3x3 erosion or dilation inside box (pixels outside it count as unset and
// are not written).
void morphology(const std::uint8_t *in, int w, const RectI &box, bool erode, std::uint8_t *out)
{
	const int x0 = int(box.left), x1 = int(box.right), y0 = int(box.top), y1 = int(box.bottom);
	for (int y = y0; y <= y1; ++y) {
		for (int x = x0; x <= x1; ++x) {
			int set = 0;
			for (int ny = std::max(y - 1, y0); ny <= std::min(y + 1, y1); ++ny)
				for (int nx = std::max(x - 1, x0); nx <= std::min(x + 1, x1); ++nx)
					set += in[ny * w + nx];
			out[y * w + x] = erode ? (set == 9 ? 1 : 0) : (set > 0 ? 1 : 0);
		}
	}
}

constexpr int kLimbusPoints = 24;

struct LimbusArc {
	std::array<float, kLimbusPoints> c, s;
	LimbusArc()
	{
		for (int k = 0; k < kLimbusPoints; ++k) {
			c[k] = std::cos(6.2831853f * k / kLimbusPoints);
			s[k] = std::sin(6.2831853f * k / kLimbusPoints);
		}
	}
};

const LimbusArc kLimbusArc;

// Mean outward gradient along the circle's points that lie where allowed
// (w x h sub-image, gradient gx, gy); -1e30 when under a quarter of them do.
float limbus_score(const float *gx, const float *gy, const std::uint8_t *allowed, int w, int h,
		   float cx, float cy, float r, const LimbusArc &arc)
{
	float sum = 0.0f;
	int visible = 0;
	for (int k = 0; k < kLimbusPoints; ++k) {
		const float x = cx + r * arc.c[k], y = cy + r * arc.s[k];
		if (!(x >= 1.0f && y >= 1.0f && x < w - 2.0f && y < h - 2.0f))
			continue;
		const int xi = static_cast<int>(x), yi = static_cast<int>(y);
		const float fx = x - xi, fy = y - yi;
		const int i = yi * w + xi;
		if (!allowed[std::lround(y) * w + std::lround(x)])
			continue;
		const float w00 = (1.0f - fx) * (1.0f - fy), w10 = fx * (1.0f - fy);
		const float w01 = (1.0f - fx) * fy, w11 = fx * fy;
		const float ax = w00 * gx[i] + w10 * gx[i + 1] + w01 * gx[i + w] + w11 * gx[i + w + 1];
		const float ay = w00 * gy[i] + w10 * gy[i + 1] + w01 * gy[i + w] + w11 * gy[i + w + 1];
		sum += ax * arc.c[k] + ay * arc.s[k];
		++visible;
	}
	return visible * 4 >= kLimbusPoints ? sum / visible : -1e30f;
}

} // namespace

void EyeObserver::find_pupil(EyeObservation &out) const
{
	out.pupil_valid = false;
	out.pupil_refined = false;
	const int w = out.roi_width;
	const RectI &box = preprocessor_.eye_box();
	const int x0 = int(box.left), x1 = int(box.right), y0 = int(box.top), y1 = int(box.bottom);
	const std::uint32_t threshold = static_cast<std::uint32_t>(config_.silhouette_threshold * 65536.0f);
	std::uint8_t *binary = work_a_.data();
	for (int y = y0; y <= y1; ++y)
		for (int x = x0; x <= x1; ++x) {
			const int i = y * w + x;
			binary[i] = out.eye_mask[i] && out.iris_probability_q16[i] > threshold ? 1 : 0;
		}
	morphology(binary, w, box, true, work_b_.data());
	morphology(work_b_.data(), w, box, false, binary);

	// Connected components (8-connected); the strongest has the largest
	// sum of I_prob.
	std::int32_t *labels = labels_.data();
	for (int y = y0; y <= y1; ++y)
		std::fill_n(labels + y * w + x0, x1 - x0 + 1, 0);
	int next_label = 0, best_label = 0;
	std::uint64_t best_sum = 0;
	for (int sy = y0; sy <= y1; ++sy) {
		for (int sx = x0; sx <= x1; ++sx) {
			const int start = sy * w + sx;
			if (!binary[start] || labels[start])
				continue;
			const int label = ++next_label;
			std::uint64_t sum = 0;
			int top = 0;
			stack_[top++] = start;
			labels[start] = label;
			while (top > 0) {
				const int i = stack_[--top];
				sum += out.iris_probability_q16[i];
				const int x = i % w, y = i / w;
				for (int ny = std::max(y - 1, y0); ny <= std::min(y + 1, y1); ++ny)
					for (int nx = std::max(x - 1, x0); nx <= std::min(x + 1, x1); ++nx) {
						const int j = ny * w + nx;
						if (binary[j] && !labels[j]) {
							labels[j] = label;
							stack_[top++] = j;
						}
					}
			}
			if (sum > best_sum) {
				best_sum = sum;
				best_label = label;
			}
		}
	}
	if (!best_label)
		return;
	int min_x = w, max_x = -1, min_y = out.roi_height, max_y = -1, count = 0;
	double sx = 0.0, sy = 0.0;
	for (int y = y0; y <= y1; ++y) {
		for (int x = x0; x <= x1; ++x) {
			const int i = y * w + x;
			const bool in = labels[i] == best_label;
			out.silhouette[i] = in ? 1 : 0;
			if (!in)
				continue;
			min_x = std::min(min_x, x);
			max_x = std::max(max_x, x);
			min_y = std::min(min_y, y);
			max_y = std::max(max_y, y);
			sx += x;
			sy += y;
			++count;
		}
	}

	// Mean shift (Eq. 8): Gaussian kernel of bandwidth sigma, weighted by
	// I_prob over o_sil, from the silhouette's centroid. The kernel is
	// separable, so each step needs one exp per column and per row.
	float cx = static_cast<float>(sx / count), cy = static_cast<float>(sy / count);
	const float sigma = std::max(0.5f, config_.mean_shift_bandwidth * out.eye_height_px * out.roi_scale);
	const float inv_two_sigma2 = 1.0f / (2.0f * sigma * sigma);
	float *kx = kernel_.data();
	float *ky = kernel_.data() + kMaxEyeRoiWidth;
	for (int iteration = 0; iteration < config_.mean_shift_iterations; ++iteration) {
		for (int x = min_x; x <= max_x; ++x)
			kx[x] = std::exp(-(x - cx) * (x - cx) * inv_two_sigma2);
		for (int y = min_y; y <= max_y; ++y)
			ky[y] = std::exp(-(y - cy) * (y - cy) * inv_two_sigma2);
		double total = 0.0, mx = 0.0, my = 0.0;
		for (int y = min_y; y <= max_y; ++y) {
			for (int x = min_x; x <= max_x; ++x) {
				const int i = y * w + x;
				if (!out.silhouette[i])
					continue;
				const double weight = double(kx[x]) * ky[y] * out.iris_probability_q16[i];
				total += weight;
				mx += weight * x;
				my += weight * y;
			}
		}
		if (total <= 0.0)
			break;
		const float nx = static_cast<float>(mx / total), ny = static_cast<float>(my / total);
		const float shift = std::hypot(nx - cx, ny - cy);
		cx = nx;
		cy = ny;
		if (shift < config_.mean_shift_epsilon_px * out.roi_scale)
			break;
	}
	out.pupil = eye_roi_to_image(out, { cx, cy });
	out.pupil_mean_shift = out.pupil;
	out.pupil_valid = true;
}

void EyeObserver::find_edges(EyeObservation &out) const
{
	out.edge_count = 0;
	const int w = out.roi_width, h = out.roi_height, n = w * h;
	float *edge_distance = out.edge_distance.data();
	if (!out.pupil_valid) {
		std::fill_n(edge_distance, n, static_cast<float>(w + h));
		return;
	}
	// Canny over the eye's box and a margin for the gradient: a sub-image
	// of bw x bh from (bx, by), 3x3 binomial smoothing first (the pad
	// supplies the neighbours of border pixels).
	const RectI &eye_box = preprocessor_.eye_box();
	const int bx = std::max(0, int(eye_box.left) - 2), by = std::max(0, int(eye_box.top) - 2);
	const int bw = std::min(w - 1, int(eye_box.right) + 2) - bx + 1;
	const int bh = std::min(h - 1, int(eye_box.bottom) + 2) - by + 1;
	const std::uint8_t *pixels = preprocessor_.pixels();
	float *smooth = smooth_.data();
	std::uint8_t *sub_mask = work_b_.data();
	for (int y = 0; y < bh; ++y) {
		for (int x = 0; x < bw; ++x) {
			const std::uint8_t *p = pixels + EyePreprocessor::padded_index(bx + x, by + y);
			constexpr int s = kPaddedRoiWidth;
			const int sum = p[-s - 1] + 2 * p[-s] + p[-s + 1] + 2 * p[-1] + 4 * p[0] + 2 * p[1] +
					p[s - 1] + 2 * p[s] + p[s + 1];
			smooth[y * bw + x] = static_cast<float>(sum) * (1.0f / 16.0f);
			sub_mask[y * bw + x] = out.eye_mask[(by + y) * w + bx + x];
		}
	}
	std::uint8_t *sub_edges = work_a_.data();
	canny(smooth, bw, bh, config_.canny_low, config_.canny_high, sub_mask, gx_.data(), gy_.data(),
	      magnitude_.data(), stack_.data(), sub_edges);

	// Where edges may be kept: o_eye shrunk, so the eyelids' own contour goes.
	std::uint8_t *allowed = sub_mask;
	std::uint8_t *eroded = reinterpret_cast<std::uint8_t *>(labels_.data());
	const RectI sub_box{ 0, 0, bw - 1, bh - 1 };
	for (int k = 0; k < config_.edge_mask_erosion; ++k) {
		morphology(allowed, bw, sub_box, true, eroded);
		std::copy_n(eroded, bw * bh, allowed);
	}

	const float r0 = expected_iris_radius_roi();
	if (config_.limbus_fit)
		fit_limbus(out, bx, by, bw, bh, allowed, r0);

	// Eq. 9: distance from the centre within [min, max] x the expected iris
	// radius, gradient (dark iris to bright sclera) pointing away from it.
	std::uint8_t *seeds = eroded;
	std::fill_n(seeds, n, std::uint8_t(0));
	const Point2f c = eye_image_to_roi(out, out.pupil_mean_shift);
	const float d_min = config_.edge_min_radii * r0, d_max = config_.edge_max_radii * r0;
	for (int y = 0; y < bh; ++y) {
		for (int x = 0; x < bw; ++x) {
			const int i = y * bw + x;
			if (!sub_edges[i] || !allowed[i])
				continue;
			const float dx = static_cast<float>(bx + x) - c.x, dy = static_cast<float>(by + y) - c.y;
			const float d = std::sqrt(dx * dx + dy * dy);
			const float dot = gx_[i] * dx + gy_[i] * dy;
			if (d < d_min || d > d_max || dot <= config_.edge_min_cosine * d * magnitude_[i])
				continue;
			seeds[(by + y) * w + bx + x] = 1;
			if (out.edge_count < kMaxIrisEdgePoints)
				out.edges[out.edge_count++] = { static_cast<float>(bx + x), static_cast<float>(by + y) };
		}
	}
	distance_transform(seeds, w, h, edge_distance);
}

float EyeObserver::expected_iris_radius_roi() const
{
	const auto &lm = preprocessor_.roi_landmarks();
	return config_.limbus_radius_eye_widths * std::hypot(lm[3].x - lm[0].x, lm[3].y - lm[0].y);
}

// Coarse grid (steps of r0 / 4 over +-limbus_search r0, three radii), then a
// fine one (r0 / 12, +-r0 / 4) around the best; gx_, gy_ hold the Canny
// gradient of the bw x bh sub-image at (bx, by); r0 the expected iris radius.
void EyeObserver::fit_limbus(EyeObservation &out, int bx, int by, int bw, int bh,
			     const std::uint8_t *allowed, float r0) const
{
	const LimbusArc &arc = kLimbusArc;
	if (!(r0 >= 1.5f))
		return;
	const Point2f start = eye_image_to_roi(out, out.pupil_mean_shift);
	const float sx = start.x - bx, sy = start.y - by;
	float best = -1e30f, best_x = sx, best_y = sy, best_r = r0;
	const int coarse = std::max(1, static_cast<int>(std::lround(config_.limbus_search * 4.0f)));
	const float coarse_step = r0 / 4.0f;
	for (int j = -coarse; j <= coarse; ++j)
		for (int i = -coarse; i <= coarse; ++i)
			for (int k = -1; k <= 1; ++k) {
				const float x = sx + i * coarse_step, y = sy + j * coarse_step;
				const float r = r0 * (1.0f + 0.15f * k);
				const float score = limbus_score(gx_.data(), gy_.data(), allowed, bw, bh, x, y, r, arc);
				if (score > best) {
					best = score;
					best_x = x;
					best_y = y;
					best_r = r;
				}
			}
	if (!(best > 0.0f))
		return;
	const float fine_step = r0 / 12.0f;
	const float cx = best_x, cy = best_y, cr = best_r;
	for (int j = -3; j <= 3; ++j)
		for (int i = -3; i <= 3; ++i)
			for (int k = -1; k <= 1; ++k) {
				const float x = cx + i * fine_step, y = cy + j * fine_step;
				const float r = cr + k * 0.05f * r0;
				const float score = limbus_score(gx_.data(), gy_.data(), allowed, bw, bh, x, y, r, arc);
				if (score > best) {
					best = score;
					best_x = x;
					best_y = y;
				}
			}
	out.pupil = eye_roi_to_image(out, { best_x + bx, best_y + by });
	out.pupil_refined = true;
}

bool EyeObserver::observe(const GrayImageView &image,
			  const std::array<Point2f, kEyeLandmarkCount> &eye_landmarks, EyeSide side,
			  EyeObservation &out) const
{
	if (!prepare(image, eye_landmarks, side, out))
		return false;
	classify(out);
	find_pupil(out);
	find_edges(out);
	return out.valid;
}

} // namespace gazed::algo
