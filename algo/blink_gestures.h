// The blink switch (issue 5): deliberate blinks, winks, double blinks and an
// "eyes open" gesture from the per-frame closed flags of both eyes. Timed by
// the frames' t_ns, never by frame counts, so it behaves the same at any
// frame rate; fixed size, no allocation. docs/BLINK_SWITCH.md has the rules.
//
// Every gesture is decided when a closure ends (the eyes reopen), not when
// the hold time is reached: a closure that goes on past its maximum (the
// user resting the eyes, dozing) must never fire, and that is only known
// once it ended. The price is that a gesture fires flicker_frames frames
// after the first open frame (the reopening must be confirmed).
#pragma once

#include <cstdint>

#include "algo/frame_result.h"
#include "algo/gesture_result.h"

namespace gazed::algo {

struct BlinkGestureConfig {
	bool enabled = false;
	bool blink = true;                 // deliberate blink: both eyes
	int hold_ms = 400;                 // both closed at least this long ...
	int max_ms = 2000;                 // ... and the closure no longer than this
	bool wink = false;                 // left and right winks
	int wink_hold_ms = 400;            // one eye closed this long, the other open throughout
	int wink_max_ms = 2000;
	bool double_blink = false;         // two closures shorter than hold_ms ...
	int double_window_ms = 700;        // ... from the first's start to the second's end
	bool eyes_open = false;            // eyes opened after a rest closed ...
	int eyes_open_rest_ms = 3000;      // ... of at least this ...
	int eyes_open_hold_ms = 500;       // ... and kept open this long
	int flicker_frames = 2;            // open runs this short inside a closure are bridged
	int refractory_ms = 700;           // after a gesture, none that starts within this
	int press_ms = 100;                // how long the output (field, HID button) stays on
};

// One frame's input: tracking is false when there is no face, either eye was
// not observed or the head pose is invalid.
struct GestureInput {
	std::int64_t t_ns = 0;
	bool tracking = false;
	bool right_closed = false;         // the subject's right eye (kEyeRight)
	bool left_closed = false;
};

GestureInput gesture_input(const FrameResult &result);

class BlinkGestures {
public:
	void configure(const BlinkGestureConfig &config);
	void reset();     // forget everything but the count (as after a lost face)
	// A live reload's new settings: the closure or double blink in progress
	// is cancelled (it never fires under half old, half new rules) and both
	// eyes must be seen open again first; the count, an output press that
	// runs and the refractory period after the last gesture are kept.
	void reconfigure(const BlinkGestureConfig &config);
	GestureResult update(const GestureInput &input);
	// Reads the eye states of result and stores the output in result.gestures.
	void update(FrameResult &result) { result.gestures = update(gesture_input(result)); }

private:
	enum class EyeState : std::uint8_t { Unknown, Open, Closed };
	struct Eye {
		EyeState state = EyeState::Unknown;
		int open_run = 0;                  // consecutive open frames (confirming)
		std::int64_t open_run_since = 0;   // t of the run's first frame
		int closures = 0;                  // in the current episode
		int closed_frames = 0;             // closed frames of the last closure
		int longest_closed_frames = 0;     // of the episode's closures
		std::int64_t closed_at = 0;        // the last closure's first closed frame
		std::int64_t reopened_at = 0;      // its first open frame
	};

	// Returns true when the eye's debounced state changed.
	bool step_eye(Eye &eye, bool closed, std::int64_t t);
	Gesture classify(std::int64_t t, float &duration_ms);
	void fire(Gesture gesture, std::int64_t t, float duration_ms, GestureResult &out);

	BlinkGestureConfig config_;
	Eye right_, left_;
	bool have_t_ = false;
	std::int64_t last_t_ = 0;

	bool episode_ = false;                 // a closure of either eye runs
	bool episode_eligible_ = false;        // it started after the refractory period
	std::int64_t episode_start_ = 0;

	bool short_pending_ = false;           // a short blink that may be a double blink's first
	std::int64_t short_start_ = 0;

	bool open_hold_ = false;               // reopened after a rest: eyes-open pending
	std::int64_t open_hold_since_ = 0;

	bool fired_once_ = false;
	std::int64_t refractory_until_ = 0;
	Gesture pressed_ = Gesture::None;
	std::int64_t press_until_ = 0;
	std::uint32_t count_ = 0;
};

} // namespace gazed::algo
