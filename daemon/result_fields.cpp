#include "daemon/result_fields.h"

#include <array>

namespace gazed::daemon {

namespace {

constexpr std::array kFields = {
	ResultFieldInfo{ ResultField::FacePresent, "face", "" },
	ResultFieldInfo{ ResultField::FitQuality, "fit_quality", "" },
	ResultFieldInfo{ ResultField::HeadValid, "head.valid", "" },
	ResultFieldInfo{ ResultField::HeadYaw, "head.yaw", "deg" },
	ResultFieldInfo{ ResultField::HeadPitch, "head.pitch", "deg" },
	ResultFieldInfo{ ResultField::HeadRoll, "head.roll", "deg" },
	ResultFieldInfo{ ResultField::HeadX, "head.x", "mm" },
	ResultFieldInfo{ ResultField::HeadY, "head.y", "mm" },
	ResultFieldInfo{ ResultField::HeadZ, "head.z", "mm" },
	ResultFieldInfo{ ResultField::EyesClosed, "eyes.closed", "" },
	ResultFieldInfo{ ResultField::EyesAnyClosed, "eyes.any_closed", "" },
	ResultFieldInfo{ ResultField::RightClosed, "eyes.right.closed", "" },
	ResultFieldInfo{ ResultField::LeftClosed, "eyes.left.closed", "" },
	ResultFieldInfo{ ResultField::RightOpen, "eyes.right.open", "" },
	ResultFieldInfo{ ResultField::LeftOpen, "eyes.left.open", "" },
	ResultFieldInfo{ ResultField::GazeValid, "gaze.valid", "" },
	ResultFieldInfo{ ResultField::GazeHeld, "gaze.held", "" },
	ResultFieldInfo{ ResultField::GazeYaw, "gaze.yaw", "deg" },
	ResultFieldInfo{ ResultField::GazePitch, "gaze.pitch", "deg" },
	ResultFieldInfo{ ResultField::GazeX, "gaze.x", "" },
	ResultFieldInfo{ ResultField::GazeY, "gaze.y", "" },
	ResultFieldInfo{ ResultField::GazeZ, "gaze.z", "" },
	ResultFieldInfo{ ResultField::PointerValid, "pointer.valid", "" },
	ResultFieldInfo{ ResultField::PointerX, "pointer.x", "" },
	ResultFieldInfo{ ResultField::PointerY, "pointer.y", "" },
	ResultFieldInfo{ ResultField::PointerXPx, "pointer.x_px", "px" },
	ResultFieldInfo{ ResultField::PointerYPx, "pointer.y_px", "px" },
	ResultFieldInfo{ ResultField::PointerOnScreen, "pointer.on_screen", "" },
	ResultFieldInfo{ ResultField::PointerDwellClick, "pointer.dwell_click", "" },
	ResultFieldInfo{ ResultField::PointerCalibrating, "pointer.calibrating", "" },
	ResultFieldInfo{ ResultField::PointerCalibrated, "pointer.calibrated", "" },
	ResultFieldInfo{ ResultField::JoystickX, "joystick.x", "" },
	ResultFieldInfo{ ResultField::JoystickY, "joystick.y", "" },
	ResultFieldInfo{ ResultField::GestureBlink, "gesture.blink", "" },
	ResultFieldInfo{ ResultField::GestureWinkLeft, "gesture.wink_left", "" },
	ResultFieldInfo{ ResultField::GestureWinkRight, "gesture.wink_right", "" },
	ResultFieldInfo{ ResultField::GestureDoubleBlink, "gesture.double_blink", "" },
	ResultFieldInfo{ ResultField::GestureEyesOpen, "gesture.eyes_open", "" },
	ResultFieldInfo{ ResultField::GestureAny, "gesture.any", "" },
	ResultFieldInfo{ ResultField::GestureArmed, "gesture.armed", "" },
	ResultFieldInfo{ ResultField::AttentionLooking, "attention.looking", "" },
	ResultFieldInfo{ ResultField::AttentionActive, "attention.active", "" },
	ResultFieldInfo{ ResultField::AttentionStarted, "attention.started", "" },
	ResultFieldInfo{ ResultField::AttentionEnded, "attention.ended", "" },
	ResultFieldInfo{ ResultField::AttentionDuration, "attention.duration_ms", "ms" },
	ResultFieldInfo{ ResultField::AttentionScreenX, "attention.screen_x", "mm" },
	ResultFieldInfo{ ResultField::AttentionScreenY, "attention.screen_y", "mm" },
	ResultFieldInfo{ ResultField::AttentionLooks, "attention.looks", "" },
};

} // namespace

std::span<const ResultFieldInfo> result_fields() { return kFields; }

bool parse_result_field(std::string_view name, ResultField &field)
{
	for (const ResultFieldInfo &info : kFields) {
		if (name == info.name) {
			field = info.field;
			return true;
		}
	}
	return false;
}

const char *result_field_name(ResultField field)
{
	for (const ResultFieldInfo &info : kFields)
		if (info.field == field)
			return info.name;
	return "?";
}

double result_field_value(const algo::FrameResult &result, ResultField field, bool &valid)
{
	const algo::HeadPose &head = result.head;
	valid = true;
	switch (field) {
	case ResultField::FacePresent:
		return result.face ? 1.0 : 0.0;
	case ResultField::FitQuality:
		return result.face ? result.fit_quality : 0.0;
	case ResultField::HeadValid:
		return head.valid ? 1.0 : 0.0;
	default:
		break;
	}
	// Pointer fields (algo/pointer.h).
	const algo::PointerResult &pointer = result.pointer;
	switch (field) {
	case ResultField::PointerValid: return pointer.valid ? 1.0 : 0.0;
	case ResultField::PointerCalibrating: return pointer.calibrating ? 1.0 : 0.0;
	case ResultField::PointerCalibrated: return pointer.calibrated ? 1.0 : 0.0;
	case ResultField::PointerDwellClick: return pointer.dwell_click ? 1.0 : 0.0;
	case ResultField::PointerX:
	case ResultField::PointerY:
	case ResultField::PointerXPx:
	case ResultField::PointerYPx:
	case ResultField::PointerOnScreen:
		valid = pointer.valid;
		switch (field) {
		case ResultField::PointerX: return pointer.valid ? pointer.x : 0.0;
		case ResultField::PointerY: return pointer.valid ? pointer.y : 0.0;
		case ResultField::PointerXPx: return pointer.valid ? pointer.x_px : 0.0;
		case ResultField::PointerYPx: return pointer.valid ? pointer.y_px : 0.0;
		default: return pointer.valid && pointer.on_screen ? 1.0 : 0.0;
		}
	case ResultField::JoystickX:
		valid = pointer.joystick_valid;
		return valid ? pointer.joystick_x : 0.0;
	case ResultField::JoystickY:
		valid = pointer.joystick_valid;
		return valid ? pointer.joystick_y : 0.0;
	default:
		break;
	}
	// The blink switch: valid while it runs; a press outlasts a lost face.
	const algo::GestureResult &gestures = result.gestures;
	const algo::Gesture pressed = gestures.pressed;
	switch (field) {
	case ResultField::GestureBlink:
	case ResultField::GestureWinkLeft:
	case ResultField::GestureWinkRight:
	case ResultField::GestureDoubleBlink:
	case ResultField::GestureEyesOpen:
	case ResultField::GestureAny:
	case ResultField::GestureArmed: {
		valid = gestures.state != algo::GestureState::Off;
		if (!valid)
			return 0.0;
		bool on = false;
		switch (field) {
		case ResultField::GestureBlink: on = pressed == algo::Gesture::Blink; break;
		case ResultField::GestureWinkLeft: on = pressed == algo::Gesture::WinkLeft; break;
		case ResultField::GestureWinkRight: on = pressed == algo::Gesture::WinkRight; break;
		case ResultField::GestureDoubleBlink: on = pressed == algo::Gesture::DoubleBlink; break;
		case ResultField::GestureEyesOpen: on = pressed == algo::Gesture::EyesOpen; break;
		case ResultField::GestureAny: on = pressed != algo::Gesture::None; break;
		default: on = gestures.state == algo::GestureState::Armed; break;
		}
		return on ? 1.0 : 0.0;
	}
	default:
		break;
	}
	// [attention]: valid while it runs.
	const algo::AttentionResult &attention = result.attention;
	switch (field) {
	case ResultField::AttentionLooking:
		valid = attention.enabled;
		return attention.looking ? 1.0 : 0.0;
	case ResultField::AttentionActive:
		valid = attention.enabled;
		return attention.active ? 1.0 : 0.0;
	case ResultField::AttentionStarted:
		valid = attention.enabled;
		return attention.started ? 1.0 : 0.0;
	case ResultField::AttentionEnded:
		valid = attention.enabled;
		return attention.ended ? 1.0 : 0.0;
	case ResultField::AttentionDuration:
		valid = attention.enabled && (attention.active || attention.ended);
		return valid ? attention.duration_ms : 0.0;
	case ResultField::AttentionScreenX:
		valid = attention.enabled && attention.point.hit;
		return valid ? attention.point.x_mm : 0.0;
	case ResultField::AttentionScreenY:
		valid = attention.enabled && attention.point.hit;
		return valid ? attention.point.y_mm : 0.0;
	case ResultField::AttentionLooks:
		valid = attention.enabled;
		return double(attention.total_looks);
	default:
		break;
	}
	// Eye fields: valid only where the eye stage ran on this frame.
	const algo::EyeResult &right = result.eyes[algo::kEyeRight];
	const algo::EyeResult &left = result.eyes[algo::kEyeLeft];
	const algo::GazeResult &gaze = result.gaze;
	const bool eyes = result.face && right.observed;
	switch (field) {
	case ResultField::EyesClosed:
		valid = eyes;
		return eyes && right.closed && left.closed ? 1.0 : 0.0;
	case ResultField::EyesAnyClosed:
		valid = eyes;
		return eyes && (right.closed || left.closed) ? 1.0 : 0.0;
	case ResultField::RightClosed:
		valid = eyes;
		return eyes && right.closed ? 1.0 : 0.0;
	case ResultField::LeftClosed:
		valid = eyes;
		return eyes && left.closed ? 1.0 : 0.0;
	case ResultField::RightOpen:
		valid = eyes;
		return eyes ? right.open : 0.0;
	case ResultField::LeftOpen:
		valid = eyes;
		return eyes ? left.open : 0.0;
	case ResultField::GazeValid:
		return eyes && gaze.valid ? 1.0 : 0.0;
	case ResultField::GazeHeld:
		valid = eyes && gaze.valid;
		return valid && gaze.held ? 1.0 : 0.0;
	case ResultField::GazeYaw:
	case ResultField::GazePitch:
	case ResultField::GazeX:
	case ResultField::GazeY:
	case ResultField::GazeZ:
		if (!eyes || !gaze.valid) {
			valid = false;
			return 0.0;
		}
		switch (field) {
		case ResultField::GazeYaw: return gaze.yaw_deg;
		case ResultField::GazePitch: return gaze.pitch_deg;
		case ResultField::GazeX: return gaze.dir[0];
		case ResultField::GazeY: return gaze.dir[1];
		default: return gaze.dir[2];
		}
	default:
		break;
	}
	if (!result.face || !head.valid) {
		valid = false;
		return 0.0;
	}
	switch (field) {
	case ResultField::HeadYaw:
		return head.yaw_deg;
	case ResultField::HeadPitch:
		return head.pitch_deg;
	case ResultField::HeadRoll:
		return head.roll_deg;
	case ResultField::HeadX:
		return head.t_mm[0];
	case ResultField::HeadY:
		return head.t_mm[1];
	case ResultField::HeadZ:
		return head.t_mm[2];
	default:
		valid = false;
		return 0.0;
	}
}

} // namespace gazed::daemon
