#include "algo/attention.h"

#include <algorithm>

namespace gazed::algo {

const char *attention_source_name(AttentionSource source)
{
	return source == AttentionSource::Head ? "head" : "gaze";
}

void Attention::configure(const AttentionConfig &config, const ScreenGeometry &screen)
{
	config_ = config;
	screen_ = screen;
	reset();
}

void Attention::reset()
{
	state_ = State::Idle;
	in_gap_ = false;
	period_open_ = false;
	period_started_ = period_ended_ = 0;
	period_dwell_ms_ = 0.0;
	looks_ = 0;
	total_dwell_ms_ = 0.0;
}

bool Attention::reconfigure(const AttentionConfig &config, const ScreenGeometry &screen,
			    std::int64_t t_ns, std::uint64_t frame, AttentionResult &out)
{
	out = AttentionResult{};
	out.enabled = true;
	out.look = looks_;
	bool ended = false;
	if (state_ == State::Active) {
		const std::int64_t end_t = in_gap_ ? gap_t_ns_ : std::max(t_ns, first_t_ns_);
		add_dwell(end_t);
		out.ended = true;
		out.end_t_ns = end_t;
		out.end_frame = in_gap_ ? gap_frame_ : std::max(frame, first_frame_);
		out.start_t_ns = first_t_ns_;
		out.start_frame = first_frame_;
		out.duration_ms = double(end_t - first_t_ns_) * 1e-6;
		total_dwell_ms_ += out.duration_ms;
		++period_ended_;
		ended = true;
	}
	config_ = config;
	screen_ = screen;
	state_ = State::Idle;
	in_gap_ = false;
	out.total_looks = looks_;
	out.total_dwell_ms = total_dwell_ms_;
	return ended;
}

ScreenPoint head_ray_on_screen(const ScreenGeometry &screen, const HeadPose &head)
{
	// The face looks along the head's -z (algo/face_model.h): minus the
	// third column of camera_from_head.
	const std::array<double, 9> &r = head.rotation;
	return intersect_screen(screen, head.t_mm, { -r[2], -r[5], -r[8] });
}

bool Attention::looking(const FrameResult &frame, ScreenPoint &point) const
{
	point = ScreenPoint{};
	if (!frame.face)
		return false;
	const EyeResult &right = frame.eyes[kEyeRight];
	const EyeResult &left = frame.eyes[kEyeLeft];
	const bool eyes_open = right.observed && left.observed && !right.closed && !left.closed;
	if (config_.eyes_open && !eyes_open)
		return false;
	if (config_.source == AttentionSource::Gaze) {
		if (!frame.gaze.valid)
			return false;
		point = intersect_screen(screen_, frame.gaze.origin_mm, frame.gaze.dir);
	} else {
		if (!frame.head.valid)
			return false;
		point = head_ray_on_screen(screen_, frame.head);
	}
	return screen_point_within(screen_, point, config_.margin_mm);
}

void Attention::add_dwell(std::int64_t until_ns)
{
	const std::int64_t from = std::max(dwell_from_ns_, period_start_ns_);
	if (until_ns > from)
		period_dwell_ms_ += double(until_ns - from) * 1e-6;
	dwell_from_ns_ = std::max(dwell_from_ns_, until_ns);
}

void Attention::update(const FrameResult &frame, AttentionResult &out)
{
	const std::int64_t t = frame.t_ns;
	out = AttentionResult{};
	out.enabled = true;
	out.look = looks_;
	if (!period_open_) {
		period_open_ = true;
		period_start_ns_ = t;
	}
	const bool look = looking(frame, out.point);
	out.looking = look;
	const std::int64_t grace_ns = std::int64_t(config_.end_grace_ms) * 1000000;
	const std::int64_t min_ns = std::int64_t(config_.min_look_ms) * 1000000;

	switch (state_) {
	case State::Idle:
		if (look) {
			state_ = State::Pending;
			first_t_ns_ = t;
			first_frame_ = frame.frame;
			in_gap_ = false;
		}
		break;
	case State::Pending:
	case State::Active:
		if (look) {
			in_gap_ = false;
		} else if (!in_gap_) {
			in_gap_ = true;
			gap_t_ns_ = t;
			gap_frame_ = frame.frame;
		}
		if (in_gap_ && t - gap_t_ns_ >= grace_ns) {
			if (state_ == State::Active) {
				add_dwell(gap_t_ns_);
				out.ended = true;
				out.end_t_ns = gap_t_ns_;
				out.start_t_ns = first_t_ns_;
				out.start_frame = first_frame_;
				out.end_frame = gap_frame_;
				out.duration_ms = double(gap_t_ns_ - first_t_ns_) * 1e-6;
				total_dwell_ms_ += out.duration_ms;
				++period_ended_;
			}
			state_ = State::Idle;
			in_gap_ = false;
		}
		break;
	}
	// Confirmation can happen on the candidate's first frame (min_look_ms 0).
	if (state_ == State::Pending && look && t - first_t_ns_ >= min_ns) {
		state_ = State::Active;
		out.started = true;
		++looks_;
		++period_started_;
		out.look = looks_;
		dwell_from_ns_ = first_t_ns_;
	}
	if (state_ == State::Active) {
		out.active = true;
		out.start_t_ns = first_t_ns_;
		out.start_frame = first_frame_;
		out.duration_ms = double((in_gap_ ? gap_t_ns_ : t) - first_t_ns_) * 1e-6;
	}

	if (config_.period_s > 0.0 && t - period_start_ns_ >= std::int64_t(config_.period_s * 1e9)) {
		if (state_ == State::Active)
			add_dwell(in_gap_ ? gap_t_ns_ : t);
		out.counts = true;
		out.period_start_t_ns = period_start_ns_;
		out.period_end_t_ns = t;
		out.period_started = period_started_;
		out.period_ended = period_ended_;
		out.period_dwell_ms = period_dwell_ms_;
		period_start_ns_ = t;
		period_started_ = period_ended_ = 0;
		period_dwell_ms_ = 0.0;
	}
	out.total_looks = looks_;
	out.total_dwell_ms = total_dwell_ms_;
}

} // namespace gazed::algo
