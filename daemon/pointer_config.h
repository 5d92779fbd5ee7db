// The [pointer] section of the config (documented in config/gazed.toml and
// docs/POINTER.md): the gaze/head pointer, its calibration and joystick axes.
#pragma once

#include <string>

#include "algo/pointer.h"

namespace gazed::daemon {

struct PointerSettings {
	bool enabled = false;
	algo::PointerConfig pointer;
	algo::CalibrationConfig calibration;
	std::string calibration_file;          // "" : calibrations are not kept
	bool calibrate_on_start = false;       // start a calibration on the first frame
	std::string calibrate_field;           // a result field whose rising edge starts one
	bool calibrate_on_button = false;      // the [gpio] button starts one
	// A drift correction (algo::Calibrator::start_drift()): one target at
	// the screen centre re-centres the calibration in use.
	bool drift_on_start = false;           // on the first frame, when a calibration is loaded
	std::string drift_field;               // a result field whose rising edge starts one
};

} // namespace gazed::daemon
