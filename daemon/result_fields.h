// Named numeric fields of a FrameResult, for the output sinks' config
// ("axis_x = \"head.yaw\"", "pulse = \"eyes.closed\""). A name is resolved
// once at configure time into a ResultField; reading it per frame is a
// switch, no string work and no allocation.
#pragma once

#include <span>
#include <string_view>

#include "algo/frame_result.h"

namespace gazed::daemon {

enum class ResultField {
	FacePresent,   // "face": 1 while a face is tracked, else 0
	FitQuality,    // "fit_quality": 0..1
	HeadValid,     // "head.valid": 1 while the head pose is valid
	HeadYaw,       // "head.yaw": degrees
	HeadPitch,     // "head.pitch": degrees
	HeadRoll,      // "head.roll": degrees
	HeadX,         // "head.x": mm, camera coordinates
	HeadY,         // "head.y": mm
	HeadZ,         // "head.z": mm
	// Eye stage (algo/eye_stage.h); invalid while it does not run.
	EyesClosed,      // "eyes.closed": 1 when both eyes are closed
	EyesAnyClosed,   // "eyes.any_closed": 1 when either eye is closed (a wink counts)
	RightClosed,     // "eyes.right.closed": the subject's right eye (image's left)
	LeftClosed,      // "eyes.left.closed"
	RightOpen,       // "eyes.right.open": P(open) 0..1
	LeftOpen,        // "eyes.left.open"
	GazeValid,       // "gaze.valid": 1 while both eyes have a gaze (measured or held)
	GazeHeld,        // "gaze.held": 1 when either eye holds its previous state
	GazeYaw,         // "gaze.yaw": degrees, > 0 looks towards the image's right
	GazePitch,       // "gaze.pitch": degrees, > 0 looks down
	GazeX,           // "gaze.x": unit direction, camera coordinates (into the camera: z = -1)
	GazeY,           // "gaze.y"
	GazeZ,           // "gaze.z"
	// [pointer] (algo/pointer.h); invalid while the pointer has no position.
	PointerValid,       // "pointer.valid": 1 while the pointer has a position
	PointerX,           // "pointer.x": 0..1 left to right over the screen
	PointerY,           // "pointer.y": 0..1 top to bottom
	PointerXPx,         // "pointer.x_px": screen px
	PointerYPx,         // "pointer.y_px"
	PointerOnScreen,    // "pointer.on_screen": 1 when the ray meets the screen
	PointerDwellClick,  // "pointer.dwell_click": 1 during the dwell click's pulse
	PointerCalibrating, // "pointer.calibrating": 1 while a calibration shows its targets
	PointerCalibrated,  // "pointer.calibrated": 1 when a calibration is applied
	JoystickX,          // "joystick.x": -1..1, > 0 the user's right
	JoystickY,          // "joystick.y": -1..1, > 0 down
	// The blink switch ([blink], algo/blink_gestures.h): 1 from the frame
	// that completes the gesture for blink.press_ms; invalid while it is off.
	GestureBlink,        // "gesture.blink": deliberate blink, both eyes
	GestureWinkLeft,     // "gesture.wink_left": the subject's left eye
	GestureWinkRight,    // "gesture.wink_right"
	GestureDoubleBlink,  // "gesture.double_blink"
	GestureEyesOpen,     // "gesture.eyes_open": opened and kept open after a rest
	GestureAny,          // "gesture.any": any of the above
	GestureArmed,        // "gesture.armed": closed long enough, reopening now fires (feedback)
	// [attention] (algo/attention.h); invalid while attention is off.
	AttentionLooking,   // "attention.looking": 1 on a frame that meets the looking condition
	AttentionActive,    // "attention.active": 1 from a look's start event to its end event (GPIO level)
	AttentionStarted,   // "attention.started": 1 on the frame a start event is reported
	AttentionEnded,     // "attention.ended": 1 on the frame an end event is reported
	AttentionDuration,  // "attention.duration_ms": the active or just ended look's duration
	AttentionScreenX,   // "attention.screen_x": mm from the screen's left edge; valid where the ray meets it
	AttentionScreenY,   // "attention.screen_y": mm from its top edge
	AttentionLooks,     // "attention.looks": looks started since gazed started
};

struct ResultFieldInfo {
	ResultField field;
	const char *name;
	const char *unit;   // "" for flags and ratios
};

// Every field, in declaration order.
std::span<const ResultFieldInfo> result_fields();

// False when name is no field; the caller names the config key in its error.
bool parse_result_field(std::string_view name, ResultField &field);
const char *result_field_name(ResultField field);

// The field's value in result; flags are 0 or 1. A field of a stage that has
// no valid output this frame (no face, no head pose) reads valid = false and
// value 0.
double result_field_value(const algo::FrameResult &result, ResultField field, bool &valid);

} // namespace gazed::daemon
