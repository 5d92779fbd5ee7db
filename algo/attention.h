// Kiosk attention (issue 5): is the tracked person looking at the screen,
// and for how long. Per frame, "looking" is: a face, both eyes observed and
// open (when required), and a ray that meets the screen rectangle grown by
// margin_mm: the gaze ray (origin between the eyeballs, mean gaze) or, with
// source Head, the head's forward ray from the head-model origin (head pose
// is steadier than gaze in this pipeline).
//
// Looks (all times from FrameResult::t_ns):
// - a look begins at its first looking frame; it is confirmed once looking
//   has held for min_look_ms (not-looking gaps shorter than end_grace_ms are
//   bridged): the start event is reported on the confirming frame and
//   carries the first looking frame's time;
// - it ends once not-looking has held for end_grace_ms (a blink or a lost
//   frame is shorter than the grace and does not end it): the end event is
//   reported on the frame the grace runs out and carries the first
//   not-looking frame's time; duration = end - start;
// - a candidate that ends before it is confirmed is no look.
// Counts every period_s: looks started, looks ended, dwell ms inside the
// period, and whether a look is active.
//
// One face: the tracker follows one face, and this is its look. Other people
// in view are counted apart, on the face verifier's passes (algo/
// people_count.h), and added in the counts event (daemon/attention_events).
// Fixed size, no allocation.
#pragma once

#include <cstdint>

#include "algo/attention_result.h"
#include "algo/frame_result.h"
#include "algo/screen_geometry.h"

namespace gazed::algo {

enum class AttentionSource : std::uint8_t { Gaze, Head };

struct AttentionConfig {
	AttentionSource source = AttentionSource::Gaze;
	double margin_mm = 50.0;               // around the screen rectangle
	bool eyes_open = true;                 // require both eyes observed and open
	int min_look_ms = 500;                 // looking must hold this long for a look
	int end_grace_ms = 400;                // not-looking must hold this long to end it
	double period_s = 60.0;                // counts every period; 0: none
};

const char *attention_source_name(AttentionSource source);

// Where the head's forward ray (from the head-model origin) meets the screen:
// the head source's test, for the tracked face and the others in view.
ScreenPoint head_ray_on_screen(const ScreenGeometry &screen, const HeadPose &head);


class Attention {
public:
	void configure(const AttentionConfig &config, const ScreenGeometry &screen);
	void reset();
	// A live reload's new settings. A confirmed look in progress ends here:
	// out gets its end (ended, end_t_ns: the first not-looking frame of a
	// gap that runs, else t_ns, the last frame seen; end_frame alike) and
	// true is returned; a candidate not yet confirmed is dropped. The look
	// number, the totals and the counts period go on (the ended look counts
	// in it), so event consumers see one continuous series.
	bool reconfigure(const AttentionConfig &config, const ScreenGeometry &screen,
			 std::int64_t t_ns, std::uint64_t frame, AttentionResult &out);
	// Fills out (usually &frame.attention) from frame.
	void update(const FrameResult &frame, AttentionResult &out);
	// The frame's looking condition alone (no timing); point is the hit.
	bool looking(const FrameResult &frame, ScreenPoint &point) const;

private:
	enum class State : std::uint8_t { Idle, Pending, Active };
	void add_dwell(std::int64_t until_ns);

	AttentionConfig config_;
	ScreenGeometry screen_;
	State state_ = State::Idle;
	bool in_gap_ = false;                  // not looking since gap_t_ns_ within a candidate/look
	std::int64_t first_t_ns_ = 0;          // first looking frame of the candidate/look
	std::int64_t gap_t_ns_ = 0;            // first not-looking frame of the current gap
	std::uint64_t first_frame_ = 0;
	std::uint64_t gap_frame_ = 0;
	std::int64_t dwell_from_ns_ = 0;       // dwell of the active look counted up to here
	bool period_open_ = false;
	std::int64_t period_start_ns_ = 0;
	std::uint32_t period_started_ = 0;
	std::uint32_t period_ended_ = 0;
	double period_dwell_ms_ = 0.0;
	std::uint64_t looks_ = 0;
	double total_dwell_ms_ = 0.0;
};

} // namespace gazed::algo
