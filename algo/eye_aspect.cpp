#include "algo/eye_aspect.h"

#include <algorithm>
#include <cmath>
#include <cstdint>

namespace gazed::algo {

namespace {

float distance(Point2f a, Point2f b) { return std::hypot(a.x - b.x, a.y - b.y); }

float logit(float p)
{
	p = std::clamp(p, kFusionClamp, 1.0f - kFusionClamp);
	return std::log(p / (1.0f - p));
}

float logistic(float x) { return 1.0f / (1.0f + std::exp(-x)); }

} // namespace

bool check_eye_aspect_config(const EyeAspectConfig &config, std::string &error)
{
	if (!(config.closed_ratio > 0.0f && config.closed_ratio < 1.0f)) {
		error = "eye stage: ear_closed_ratio must be between 0 and 1";
		return false;
	}
	if (config.baseline_frames < 1 || config.baseline_frames > kOpenBaselineCapacity) {
		error = "eye stage: ear_baseline_frames must be between 1 and " +
			std::to_string(kOpenBaselineCapacity);
		return false;
	}
	if (!(config.iris_closed_ratio > 0.0f && config.iris_closed_ratio < 1.0f)) {
		error = "eye stage: iris_closed_ratio must be between 0 and 1";
		return false;
	}
	if (!(config.iris_open_ratio > 0.0f && config.iris_open_ratio <= 2.0f)) {
		error = "eye stage: iris_open_ratio must be above 0 and at most 2";
		return false;
	}
	if (config.baseline_min_frames < 1 || config.baseline_min_frames > config.baseline_frames) {
		error = "eye stage: the open-eye baselines' minimum frames must be between 1 and "
			"ear_baseline_frames";
		return false;
	}
	if (!(config.baseline_quantile >= 0.0f && config.baseline_quantile <= 1.0f)) {
		error = "eye stage: the open-eye baseline quantile must be between 0 and 1";
		return false;
	}
	return true;
}

float eye_aspect_ratio(const std::array<Point2f, kEyeLandmarkCount> &p)
{
	for (const Point2f &q : p)
		if (!std::isfinite(q.x) || !std::isfinite(q.y))
			return -1.0f;
	const float width = distance(p[0], p[3]);
	if (!(width > 1e-3f))
		return -1.0f;
	return (distance(p[1], p[5]) + distance(p[2], p[4])) / (2.0f * width);
}

float iris_area(const EyeObservation &obs, const std::array<Point2f, kEyeLandmarkCount> &p)
{
	const float width_roi = distance(p[0], p[3]) * obs.roi_scale;
	if (!obs.valid || !(width_roi > 1e-3f))
		return -1.0f;
	const int n = obs.roi_width * obs.roi_height;
	std::uint64_t mass_q16 = 0;
	for (int i = 0; i < n; ++i)
		if (obs.eye_mask[i])
			mass_q16 += obs.iris_probability_q16[i];
	return float(double(mass_q16) / 65536.0 / (double(width_roi) * width_roi));
}

float iris_relative(float ratio, float other_ratio)
{
	return ratio >= 0.0f && other_ratio > 0.0f ? ratio / other_ratio : -1.0f;
}

float ratio_open_probability(float ratio, float closed_ratio)
{
	return logistic((ratio - closed_ratio) / kOpenRatioScale);
}

void OpenEyeBaseline::configure(int capacity, int min_frames, float quantile)
{
	capacity_ = std::clamp(capacity, 1, kOpenBaselineCapacity);
	min_frames_ = std::clamp(min_frames, 1, capacity_);
	quantile_ = std::clamp(quantile, 0.0f, 1.0f);
	reset();
}

void OpenEyeBaseline::reset()
{
	count_ = 0;
	next_ = 0;
	value_ = 0.0f;
}

void OpenEyeBaseline::add(float value)
{
	ring_[next_] = value;
	next_ = (next_ + 1) % capacity_;
	count_ = std::min(count_ + 1, capacity_);
	// A selection over at most kOpenBaselineCapacity floats: cheap enough per
	// frame, and nothing to keep sorted.
	std::copy_n(ring_.begin(), count_, scratch_.begin());
	const int k = std::clamp(int(std::lround(quantile_ * float(count_ - 1))), 0, count_ - 1);
	std::nth_element(scratch_.begin(), scratch_.begin() + k, scratch_.begin() + count_);
	value_ = scratch_[k];
}

void EyeOpennessFusion::configure(const EyeAspectConfig &config, float closed_threshold)
{
	config_ = config;
	closed_threshold_ = closed_threshold;
	baseline_.configure(config.baseline_frames, config.baseline_min_frames,
			    config.baseline_quantile);
	iris_baseline_.configure(config.baseline_frames, config.baseline_min_frames,
				 config.baseline_quantile);
}

float EyeOpennessFusion::iris_ratio(float iris) const
{
	if (!(iris >= 0.0f) || !iris_baseline_.ready() || !(iris_baseline_.value() > 0.0f))
		return -1.0f;
	return iris / iris_baseline_.value();
}

EyeOpenness EyeOpennessFusion::decide(float forest_open, float ear, float iris,
				      float iris_relative) const
{
	EyeOpenness out;
	out.forest_open = forest_open;
	out.open = forest_open;
	out.ear = ear;
	out.iris_area = iris;
	out.iris_ratio = std::max(iris_ratio(iris), 0.0f);
	float log_odds = logit(forest_open);
	if (config_.enabled && ear >= 0.0f && baseline_.ready() && baseline_.value() > 0.0f) {
		out.ear_ratio = ear / baseline_.value();
		log_odds += logit(ratio_open_probability(out.ear_ratio, config_.closed_ratio));
		out.fused = true;
	}
	if (config_.iris_enabled && iris_relative >= 0.0f) {
		out.iris_relative = iris_relative;
		// Evidence of one eye closing only: two irises alike say nothing
		// about whether both lids are shut.
		log_odds += std::min(0.0f, logit(ratio_open_probability(iris_relative,
									 config_.iris_closed_ratio)));
		out.iris_fused = true;
		// The open eye of a wink: the landmarks lower its lids with the
		// winking one's, and only the iris tells the two apart. Both must
		// agree: the other eye's iris gone (also true when both are nearly
		// shut and this one merely less so) and this eye's own iris near
		// its open area (false in a blink, and looking down lowers both
		// eyes' alike, leaving the relative near 1).
		if (iris_relative > 0.0f && out.iris_ratio > 0.0f) {
			const float other_closed = -logit(ratio_open_probability(
				1.0f / iris_relative, config_.iris_closed_ratio));
			const float own_open =
				logit(ratio_open_probability(out.iris_ratio, config_.iris_open_ratio));
			const float open_term = std::max(0.0f, std::min(other_closed, own_open));
			log_odds += open_term;
			out.iris_open = open_term > 0.0f;
		}
	}
	if (out.fused || out.iris_fused)
		out.open = logistic(log_odds);
	return out;
}

EyeOpenness EyeOpennessFusion::preview(float forest_open, float ear) const
{
	return decide(forest_open, ear, -1.0f, -1.0f);
}

EyeOpenness EyeOpennessFusion::update(float forest_open, float ear, float iris,
				      float iris_relative)
{
	const EyeOpenness out = decide(forest_open, ear, iris, iris_relative);
	if (out.open >= closed_threshold_) {
		if (config_.enabled && ear >= 0.0f)
			baseline_.add(ear);
		if (config_.iris_enabled && iris >= 0.0f)
			iris_baseline_.add(iris);
	}
	return out;
}

std::array<EyeOpenness, 2> EyeOpennessFusion::update_both(std::array<EyeOpennessFusion, 2> &fusion,
							  const std::array<float, 2> &forest_open,
							  const std::array<float, 2> &ear,
							  const std::array<float, 2> &iris)
{
	const std::array<float, 2> ratio{ fusion[0].iris_ratio(iris[0]), fusion[1].iris_ratio(iris[1]) };
	std::array<EyeOpenness, 2> out;
	for (int eye = 0; eye < 2; ++eye)
		out[eye] = fusion[eye].update(forest_open[eye], ear[eye], iris[eye],
					      iris_relative(ratio[eye], ratio[1 - eye]));
	return out;
}

} // namespace gazed::algo
