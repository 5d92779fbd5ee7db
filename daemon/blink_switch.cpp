#include "daemon/blink_switch.h"

#include <algorithm>
#include <cstdio>

#include "daemon/log.h"

namespace gazed::daemon {

void BlinkSwitch::configure(const algo::BlinkGestureConfig &config)
{
	config_ = config;
	detector_.configure(config);
	stats_ = BlinkSwitchStats();
	if (config.enabled)
		GAZED_LOG_INFO("blink: switch on: blink %s (%d..%d ms), winks %s (%d..%d ms), double "
			       "blink %s (%d ms), eyes open %s (rest %d ms, hold %d ms); flicker %d "
			       "frames, refractory %d ms, press %d ms",
			       config.blink ? "on" : "off", config.hold_ms, config.max_ms,
			       config.wink ? "on" : "off", config.wink_hold_ms, config.wink_max_ms,
			       config.double_blink ? "on" : "off", config.double_window_ms,
			       config.eyes_open ? "on" : "off", config.eyes_open_rest_ms,
			       config.eyes_open_hold_ms, config.flicker_frames, config.refractory_ms,
			       config.press_ms);
}

void BlinkSwitch::reconfigure(const algo::BlinkGestureConfig &config)
{
	const bool was_on = config_.enabled;
	config_ = config;
	detector_.reconfigure(config);
	if (was_on || config.enabled)
		GAZED_LOG_INFO("blink: reconfigured (switch %s): blink %s (%d..%d ms), winks %s (%d..%d "
			       "ms), double blink %s (%d ms), eyes open %s (rest %d ms, hold %d ms); "
			       "flicker %d frames, refractory %d ms, press %d ms; any gesture "
			       "in progress is cancelled",
			       config.enabled ? "on" : "off", config.blink ? "on" : "off",
			       config.hold_ms, config.max_ms, config.wink ? "on" : "off",
			       config.wink_hold_ms, config.wink_max_ms,
			       config.double_blink ? "on" : "off", config.double_window_ms,
			       config.eyes_open ? "on" : "off", config.eyes_open_rest_ms,
			       config.eyes_open_hold_ms, config.flicker_frames, config.refractory_ms,
			       config.press_ms);
}

void BlinkSwitch::update(algo::FrameResult &result)
{
	if (config_.enabled)
		detector_.update(result);
}

void BlinkSwitch::outputs_written(const algo::FrameResult &result, std::int64_t arrival_ns,
				  std::int64_t processed_ns, std::int64_t written_ns)
{
	const algo::Gesture g = result.gestures.fired;
	if (g == algo::Gesture::None)
		return;
	const double after_processing = double(written_ns - processed_ns) * 1e-6;
	const double after_arrival = double(written_ns - arrival_ns) * 1e-6;
	++stats_.fired[std::size_t(g)];
	++stats_.total;
	stats_.latency_max_ms = std::max(stats_.latency_max_ms, after_processing);
	stats_.arrival_latency_max_ms = std::max(stats_.arrival_latency_max_ms, after_arrival);
	// The monotonic times let a test line this up with GPIO edges (sim:).
	GAZED_LOG_INFO("blink: gesture %s at frame %llu (%.0f ms): sinks written %.3f ms after "
		       "processing, %.3f ms after arrival (arrival_ns %lld processed_ns %lld "
		       "written_ns %lld)",
		       algo::gesture_name(g), (unsigned long long)result.frame,
		       double(result.gestures.duration_ms), after_processing, after_arrival,
		       (long long)arrival_ns, (long long)processed_ns, (long long)written_ns);
}

std::string BlinkSwitch::summary() const
{
	char text[256];
	std::snprintf(text, sizeof(text),
		      "blink: %llu gestures (blink %llu, wink_left %llu, wink_right %llu, "
		      "double_blink %llu, eyes_open %llu); sinks written at most %.3f ms after "
		      "processing, %.3f ms after arrival",
		      (unsigned long long)stats_.total, (unsigned long long)stats_.fired[1],
		      (unsigned long long)stats_.fired[2], (unsigned long long)stats_.fired[3],
		      (unsigned long long)stats_.fired[4], (unsigned long long)stats_.fired[5],
		      stats_.latency_max_ms, stats_.arrival_latency_max_ms);
	return text;
}

} // namespace gazed::daemon
