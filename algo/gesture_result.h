// The blink switch's per-frame output (algo/blink_gestures.h), a member of
// FrameResult. Plain and fixed size.
#pragma once

#include <cstdint>

namespace gazed::algo {

enum class Gesture : std::uint8_t {
	None = 0,
	Blink,         // both eyes closed for blink.hold_ms .. blink.max_ms
	WinkLeft,      // the subject's left eye (image right) alone
	WinkRight,     // the subject's right eye (image left) alone
	DoubleBlink,   // two short closures of both eyes within blink.double_window_ms
	EyesOpen,      // eyes opened and kept open after resting closed
};

// What the detector is doing, for diagnostics and feedback.
enum class GestureState : std::uint8_t {
	Off = 0,       // [blink] disabled
	Unknown,       // no face, eyes not observed or tracking invalid; or not yet seen open
	Open,          // both eyes open
	Closed,        // a closure runs, not (yet) a gesture
	Armed,         // both eyes closed for hold_ms and not beyond max_ms: reopening fires
	TooLong,       // a closure past every maximum: reopening fires nothing
	OpenHold,      // reopened after a rest: the eyes-open gesture fires if they stay open
};

struct GestureResult {
	GestureState state = GestureState::Off;
	Gesture fired = Gesture::None;     // the gesture this frame completed
	Gesture pressed = Gesture::None;   // the output held on: from its frame for press_ms
	float closed_ms = 0.0f;            // both (or the one) eye(s) closed so far in this closure
	float duration_ms = 0.0f;          // on a fired frame: the closure (or open hold) it measured
	bool refractory = false;           // inside the refractory period after a gesture
	std::uint32_t count = 0;           // gestures fired since the start
};

const char *gesture_name(Gesture gesture);            // "blink", "wink_left", ..., "none"
const char *gesture_state_name(GestureState state);   // "off", "unknown", "open", ...

} // namespace gazed::algo
