#include "algo/eye_aspect.h"

#include <algorithm>
#include <cmath>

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
	if (config.baseline_frames < 1 || config.baseline_frames > kEarBaselineCapacity) {
		error = "eye stage: ear_baseline_frames must be between 1 and " +
			std::to_string(kEarBaselineCapacity);
		return false;
	}
	if (config.baseline_min_frames < 1 || config.baseline_min_frames > config.baseline_frames) {
		error = "eye stage: the EAR baseline's minimum frames must be between 1 and "
			"ear_baseline_frames";
		return false;
	}
	if (!(config.baseline_quantile >= 0.0f && config.baseline_quantile <= 1.0f)) {
		error = "eye stage: the EAR baseline quantile must be between 0 and 1";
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

float ear_open_probability(float ratio, float closed_ratio)
{
	return logistic((ratio - closed_ratio) / kEarRatioScale);
}

float fuse_open_probabilities(float forest_open, float ear_open)
{
	return logistic(logit(forest_open) + logit(ear_open));
}

void EarBaseline::configure(int capacity, int min_frames, float quantile)
{
	capacity_ = std::clamp(capacity, 1, kEarBaselineCapacity);
	min_frames_ = std::clamp(min_frames, 1, capacity_);
	quantile_ = std::clamp(quantile, 0.0f, 1.0f);
	reset();
}

void EarBaseline::reset()
{
	count_ = 0;
	next_ = 0;
	value_ = 0.0f;
}

void EarBaseline::add(float ear)
{
	ring_[next_] = ear;
	next_ = (next_ + 1) % capacity_;
	count_ = std::min(count_ + 1, capacity_);
	// A selection over at most kEarBaselineCapacity floats: cheap enough per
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
}

EyeOpenness EyeOpennessFusion::update(float forest_open, float ear)
{
	EyeOpenness out;
	out.forest_open = forest_open;
	out.open = forest_open;
	out.ear = ear;
	if (!config_.enabled || !(ear >= 0.0f))
		return out;
	const bool ready = baseline_.ready() && baseline_.value() > 0.0f;
	if (ready) {
		out.ear_ratio = ear / baseline_.value();
		out.open = fuse_open_probabilities(
			forest_open, ear_open_probability(out.ear_ratio, config_.closed_ratio));
		out.fused = true;
	}
	if (out.open >= closed_threshold_)
		baseline_.add(ear);
	return out;
}

} // namespace gazed::algo
