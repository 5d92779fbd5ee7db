// The daemon's side of the blink switch ([blink], algo/blink_gestures.h):
// update() runs the gesture detector on each processed frame, right after
// the frame processor and before the HID and GPIO sinks, so the gestures are
// result fields ("gesture.blink", ...) those sinks map to buttons and pulses.
// outputs_written() measures, for each fired gesture, how long after the
// frame's arrival and after its processing the sinks had been written, logs
// it and keeps the worst. No allocation per frame.
#pragma once

#include <array>
#include <cstdint>
#include <string>

#include "algo/blink_gestures.h"
#include "algo/frame_result.h"

namespace gazed::daemon {

struct BlinkSwitchStats {
	std::array<std::uint64_t, 6> fired{};   // per algo::Gesture (index 0 unused)
	std::uint64_t total = 0;
	double latency_max_ms = 0.0;            // processed -> sinks written, worst
	double arrival_latency_max_ms = 0.0;    // arrival -> sinks written, worst
};

class BlinkSwitch {
public:
	void configure(const algo::BlinkGestureConfig &config);
	// A reload's new [blink] (docs/BLINK_SWITCH.md "Reload"): a closure or
	// double blink in progress is cancelled, never fired half old, half new;
	// both eyes must be seen open again before the next one counts. The
	// gesture count, a press being output and the stats go on. Allocates
	// nothing; not for the per-frame path all the same.
	void reconfigure(const algo::BlinkGestureConfig &config);
	bool active() const { return config_.enabled; }
	// After processing: fills result.gestures.
	void update(algo::FrameResult &result);
	// After the HID and GPIO sinks took result: arrival_ns when the frame
	// was handed to processing, processed_ns when its result was ready,
	// written_ns after the sinks (CLOCK_MONOTONIC).
	void outputs_written(const algo::FrameResult &result, std::int64_t arrival_ns,
			     std::int64_t processed_ns, std::int64_t written_ns);
	const BlinkSwitchStats &stats() const { return stats_; }
	std::string summary() const;

private:
	algo::BlinkGestureConfig config_;
	algo::BlinkGestures detector_;
	BlinkSwitchStats stats_;
};

} // namespace gazed::daemon
