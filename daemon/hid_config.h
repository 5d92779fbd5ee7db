// The [hid] section of the config: which HID devices gazed drives and which
// result fields (daemon/result_fields.h) move which axis or press which button.
// Documented key by key in config/gazed.toml; reports in docs/HID_REPORTS.md.
#pragma once

#include <array>
#include <string>

#include "hal/hid_reports.h"

namespace gazed::daemon {

struct HidAxisConfig {
	std::string field;   // a result field name, "" for none (the axis rests centred)
	double from = -1.0;  // field value mapped to the axis minimum ...
	double to = 1.0;     // ... and to its maximum; from > to inverts the axis

	bool operator==(const HidAxisConfig &) const = default;
};

struct HidConfig {
	// Device specs (hal/hid.h): "hidg:hid.joystick", "hidg:/dev/hidg0",
	// "uhid", "hidapi:VID:PID[:SERIAL]", "hidapi:/dev/hidrawN"; "" for none.
	std::string joystick;
	std::string pointer;

	// Joystick X, Y, Rx, Ry. yaw > 0 turns the face to the image's right,
	// which is the user's left: the ranges run from + to - so that turning
	// right moves right.
	std::array<HidAxisConfig, hal::kJoystickAxes> joystick_axes = { {
		{ "", -1.0, 1.0 },
		{ "", -1.0, 1.0 },
		{ "head.yaw", 30.0, -30.0 },
		{ "head.pitch", -20.0, 20.0 },
	} };
	std::array<std::string, hal::kJoystickButtons> joystick_buttons = { "face" };

	// Pointer X (left to right) and Y (top to bottom) over the whole screen.
	std::array<HidAxisConfig, 2> pointer_axes = { {
		{ "head.yaw", 20.0, -20.0 },
		{ "head.pitch", -12.0, 12.0 },
	} };
	std::array<std::string, hal::kPointerButtons> pointer_buttons = {};

	// A button is pressed while its field is >= this (flags are 0 or 1).
	double button_threshold = 0.5;

	// A profile switch reopens the devices when this changes.
	bool operator==(const HidConfig &) const = default;
};

} // namespace gazed::daemon
