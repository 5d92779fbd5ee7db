// Per-frame output of kiosk attention (algo/attention.h), a member of
// FrameResult. Fixed size.
#pragma once

#include <cstdint>

#include "algo/screen_geometry.h"

namespace gazed::algo {

struct AttentionResult {
	bool enabled = false;                  // attention ran on this frame
	bool looking = false;                  // this frame's condition
	bool active = false;                   // a confirmed look is in progress (between start and end)
	bool started = false;                  // a start event on this frame
	bool ended = false;                    // an end event on this frame
	bool counts = false;                   // a counts event on this frame
	std::uint64_t look = 0;                // number of the current/last confirmed look, from 1
	std::int64_t start_t_ns = 0;           // the look's first looking frame
	std::int64_t end_t_ns = 0;             // on ended: its first not-looking frame
	std::uint64_t start_frame = 0;         // FrameResult::frame of those two frames
	std::uint64_t end_frame = 0;
	double duration_ms = 0.0;              // on ended: end - start; while active: so far
	ScreenPoint point;                     // the ray on the screen this frame (hit false: none)
	// The counts event (valid on counts = true).
	std::int64_t period_start_t_ns = 0;
	std::int64_t period_end_t_ns = 0;
	std::uint32_t period_started = 0;      // looks started in the period
	std::uint32_t period_ended = 0;        // looks ended in the period
	double period_dwell_ms = 0.0;          // time inside confirmed looks within the period
	std::uint64_t total_looks = 0;         // since the start
	double total_dwell_ms = 0.0;           // of ended looks, since the start
};

} // namespace gazed::algo
