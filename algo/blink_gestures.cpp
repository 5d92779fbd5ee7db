#include "algo/blink_gestures.h"

#include <algorithm>

namespace gazed::algo {

namespace {

constexpr std::int64_t ms_ns(int ms) { return std::int64_t(ms) * 1000000; }
constexpr float ns_ms(std::int64_t ns) { return float(double(ns) * 1e-6); }

} // namespace

const char *gesture_name(Gesture gesture)
{
	switch (gesture) {
	case Gesture::None: return "none";
	case Gesture::Blink: return "blink";
	case Gesture::WinkLeft: return "wink_left";
	case Gesture::WinkRight: return "wink_right";
	case Gesture::DoubleBlink: return "double_blink";
	case Gesture::EyesOpen: return "eyes_open";
	}
	return "none";
}

const char *gesture_state_name(GestureState state)
{
	switch (state) {
	case GestureState::Off: return "off";
	case GestureState::Unknown: return "unknown";
	case GestureState::Open: return "open";
	case GestureState::Closed: return "closed";
	case GestureState::Armed: return "armed";
	case GestureState::TooLong: return "too_long";
	case GestureState::OpenHold: return "open_hold";
	}
	return "off";
}

GestureInput gesture_input(const FrameResult &result)
{
	GestureInput in;
	in.t_ns = result.t_ns;
	const EyeResult &right = result.eyes[kEyeRight];
	const EyeResult &left = result.eyes[kEyeLeft];
	in.tracking = result.face && result.state != TrackState::NoFace && result.head.valid &&
		      right.observed && left.observed;
	in.right_closed = in.tracking && right.closed;
	in.left_closed = in.tracking && left.closed;
	return in;
}

void BlinkGestures::configure(const BlinkGestureConfig &config)
{
	config_ = config;
	config_.flicker_frames = std::max(config_.flicker_frames, 0);
	count_ = 0;
	fired_once_ = false;
	pressed_ = Gesture::None;
	reset();
}

void BlinkGestures::reconfigure(const BlinkGestureConfig &config)
{
	config_ = config;
	config_.flicker_frames = std::max(config_.flicker_frames, 0);
	reset();
}

void BlinkGestures::reset()
{
	right_ = Eye();
	left_ = Eye();
	episode_ = false;
	short_pending_ = false;
	open_hold_ = false;
}

bool BlinkGestures::step_eye(Eye &eye, bool closed, std::int64_t t)
{
	switch (eye.state) {
	case EyeState::Unknown:
		// Seen open long enough before a closure may count: a face found
		// with its eyes shut has no known start of the closure.
		if (closed) {
			eye.open_run = 0;
			return false;
		}
		if (eye.open_run++ == 0)
			eye.open_run_since = t;
		if (eye.open_run > config_.flicker_frames) {
			eye.state = EyeState::Open;
			eye.open_run = 0;
			return true;
		}
		return false;
	case EyeState::Open:
		if (!closed)
			return false;
		eye.state = EyeState::Closed;
		eye.closed_at = t;
		eye.open_run = 0;
		eye.closed_frames = 1;
		eye.longest_closed_frames = std::max(eye.longest_closed_frames, 1);
		++eye.closures;
		return true;
	case EyeState::Closed:
		if (closed) {
			eye.open_run = 0;   // an open flicker inside the closure: bridged
			++eye.closed_frames;
			eye.longest_closed_frames = std::max(eye.longest_closed_frames, eye.closed_frames);
			return false;
		}
		if (eye.open_run++ == 0)
			eye.open_run_since = t;
		if (eye.open_run > config_.flicker_frames) {
			eye.state = EyeState::Open;
			eye.reopened_at = eye.open_run_since;
			eye.open_run = 0;
			return true;
		}
		return false;
	}
	return false;
}

// The episode just ended (both eyes open again): what was it?
Gesture BlinkGestures::classify(std::int64_t t, float &duration_ms)
{
	const Eye &r = right_;
	const Eye &l = left_;
	duration_ms = 0.0f;
	// A wink whose open eye flickered closed more than once, each time for
	// flicker_frames frames or fewer.
	const int flicker = config_.flicker_frames;
	for (const Eye *w : { &r, &l }) {
		const Eye &o = w == &r ? l : r;
		if (!config_.wink || w->closures != 1 || w->closed_frames <= flicker || o.closures < 2 ||
		    o.longest_closed_frames > flicker)
			continue;
		const std::int64_t wink = w->reopened_at - w->closed_at;
		if (wink < ms_ns(config_.wink_hold_ms) || wink > ms_ns(config_.wink_max_ms))
			continue;
		duration_ms = ns_ms(wink);
		if (!episode_eligible_)
			return Gesture::None;
		return w == &r ? Gesture::WinkRight : Gesture::WinkLeft;
	}
	if (r.closures > 1 || l.closures > 1)
		return Gesture::None;   // an eye closed twice while the other stayed shut: no pattern
	const std::int64_t end = std::max(r.closures ? r.reopened_at : 0, l.closures ? l.reopened_at : 0);
	const std::int64_t length = end - episode_start_;
	if (r.closures == 1 && l.closures == 1) {
		const std::int64_t both = std::min(r.reopened_at, l.reopened_at) -
					  std::max(r.closed_at, l.closed_at);
		// A closed flicker of the open eye (flicker_frames frames or fewer)
		// during a wink does not spoil the wink.
		if (config_.wink && (r.closed_frames <= flicker) != (l.closed_frames <= flicker)) {
			const Eye &winking = r.closed_frames > flicker ? r : l;
			const std::int64_t wink = winking.reopened_at - winking.closed_at;
			if (wink >= ms_ns(config_.wink_hold_ms) && wink <= ms_ns(config_.wink_max_ms)) {
				duration_ms = ns_ms(wink);
				if (!episode_eligible_)
					return Gesture::None;
				return &winking == &r ? Gesture::WinkRight : Gesture::WinkLeft;
			}
		}
		if (both <= 0)
			return Gesture::None;   // one eye after the other: neither a blink nor a wink
		if (config_.blink && both >= ms_ns(config_.hold_ms) && length <= ms_ns(config_.max_ms)) {
			duration_ms = ns_ms(both);
			return episode_eligible_ ? Gesture::Blink : Gesture::None;
		}
		if (length < ms_ns(config_.hold_ms)) {
			// A short blink: ordinary, or the second of a double blink.
			if (config_.double_blink && episode_eligible_ && short_pending_ &&
			    end - short_start_ <= ms_ns(config_.double_window_ms)) {
				short_pending_ = false;
				duration_ms = ns_ms(end - short_start_);
				return Gesture::DoubleBlink;
			}
			short_pending_ = episode_eligible_;
			short_start_ = episode_start_;
			return Gesture::None;
		}
		if (config_.eyes_open && both >= ms_ns(config_.eyes_open_rest_ms)) {
			open_hold_ = true;
			open_hold_since_ = end;
		}
		return Gesture::None;
	}
	// One eye alone; the other stayed open (confirmed) throughout.
	if (!config_.wink || !episode_eligible_)
		return Gesture::None;
	if (length < ms_ns(config_.wink_hold_ms) || length > ms_ns(config_.wink_max_ms))
		return Gesture::None;
	(void)t;
	duration_ms = ns_ms(length);
	return r.closures == 1 ? Gesture::WinkRight : Gesture::WinkLeft;
}

void BlinkGestures::fire(Gesture gesture, std::int64_t t, float duration_ms, GestureResult &out)
{
	out.fired = gesture;
	out.duration_ms = duration_ms;
	++count_;
	fired_once_ = true;
	refractory_until_ = t + ms_ns(config_.refractory_ms);
	pressed_ = gesture;
	press_until_ = t + ms_ns(config_.press_ms);
	short_pending_ = false;
	open_hold_ = false;
}

GestureResult BlinkGestures::update(const GestureInput &in)
{
	GestureResult out;
	if (!config_.enabled)
		return out;
	const std::int64_t t = in.t_ns;
	// Time running backwards (a replay starting again): start over.
	if (have_t_ && t < last_t_) {
		reset();
		fired_once_ = false;
		pressed_ = Gesture::None;
	}
	have_t_ = true;
	last_t_ = t;
	if (pressed_ != Gesture::None && t >= press_until_)
		pressed_ = Gesture::None;

	if (!in.tracking) {
		// Never guess through a lost face: whatever was under way is gone.
		reset();
	} else {
		step_eye(right_, in.right_closed, t);
		step_eye(left_, in.left_closed, t);
		const bool known = right_.state != EyeState::Unknown && left_.state != EyeState::Unknown;
		const bool any_closed = right_.state == EyeState::Closed || left_.state == EyeState::Closed;
		if (!known) {
			episode_ = false;
		} else if (!episode_ && any_closed) {
			episode_ = true;
			episode_start_ = std::min(right_.state == EyeState::Closed ? right_.closed_at : t,
						  left_.state == EyeState::Closed ? left_.closed_at : t);
			episode_eligible_ = !fired_once_ || episode_start_ >= refractory_until_;
			open_hold_ = false;
			right_.closures = right_.state == EyeState::Closed ? 1 : 0;
			left_.closures = left_.state == EyeState::Closed ? 1 : 0;
			right_.longest_closed_frames = right_.state == EyeState::Closed ? right_.closed_frames : 0;
			left_.longest_closed_frames = left_.state == EyeState::Closed ? left_.closed_frames : 0;
		} else if (episode_ && !any_closed) {
			episode_ = false;
			float duration_ms = 0.0f;
			const Gesture g = classify(t, duration_ms);
			if (g != Gesture::None)
				fire(g, t, duration_ms, out);
		}
		if (short_pending_ && t - short_start_ > ms_ns(config_.double_window_ms))
			short_pending_ = false;
		if (open_hold_ && !episode_ && out.fired == Gesture::None &&
		    t - open_hold_since_ >= ms_ns(config_.eyes_open_hold_ms) &&
		    (!fired_once_ || t >= refractory_until_))
			fire(Gesture::EyesOpen, t, ns_ms(t - open_hold_since_), out);
	}

	// Diagnostics.
	out.refractory = fired_once_ && t < refractory_until_;
	out.pressed = pressed_;
	out.count = count_;
	if (!in.tracking || right_.state == EyeState::Unknown || left_.state == EyeState::Unknown) {
		out.state = GestureState::Unknown;
	} else if (episode_) {
		out.closed_ms = ns_ms(t - episode_start_);
		const bool r = right_.state == EyeState::Closed, l = left_.state == EyeState::Closed;
		// Held since the later closure of the eyes now closed (one for a wink).
		std::int64_t latest = t;
		if (r && l)
			latest = std::max(right_.closed_at, left_.closed_at);
		else if (r || l)
			latest = r ? right_.closed_at : left_.closed_at;
		const std::int64_t since = t - latest;
		const bool two = r && l;
		const int hold = two ? config_.hold_ms : config_.wink_hold_ms;
		const int max = two ? config_.max_ms : config_.wink_max_ms;
		const bool on = two ? config_.blink : config_.wink;
		if (t - episode_start_ > ms_ns(max))
			out.state = GestureState::TooLong;
		else if (on && episode_eligible_ && since >= ms_ns(hold) &&
			 right_.closures <= 1 && left_.closures <= 1)
			out.state = GestureState::Armed;
		else
			out.state = GestureState::Closed;
	} else {
		out.state = open_hold_ ? GestureState::OpenHold : GestureState::Open;
	}
	return out;
}

} // namespace gazed::algo
