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
