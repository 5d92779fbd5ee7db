// The daemon side of the pointer (algo/pointer.h): loads and saves the
// calibration file, starts calibrations (start_calibration() for the control
// socket, a result field's rising edge, the GPIO button, calibrate_on_start)
// and fills FrameResult::pointer each frame, after the processor and before
// the HID and GPIO sinks read it.
#pragma once

#include <atomic>
#include <cstdint>
#include <string>

#include "algo/pointer.h"
#include "daemon/pointer_config.h"
#include "daemon/result_fields.h"

namespace gazed::daemon {

class PointerOutput {
public:
	// Loads settings.calibration_file when it exists. A file that cannot be
	// read or parsed is logged (file and line) and the pointer runs
	// uncalibrated: configure() fails only on a bad calibrate_field or
	// drift_field.
	bool configure(const PointerSettings &settings, const algo::ScreenGeometry &screen,
		       std::string &error);
	// A reload's or a profile's new [pointer]/[screen] (docs/POINTER.md
	// "Reload"). The calibration in use is kept when the screen geometry,
	// pointer.source and the calibration file are unchanged; else the
	// file's (the new profile's) is loaded as configure() does. A
	// calibration that runs is cancelled (its targets were laid out for the
	// old settings). A bad calibrate_field or drift_field: false, nothing
	// changed.
	bool reconfigure(const PointerSettings &settings, const algo::ScreenGeometry &screen,
			 std::string &error);
	bool enabled() const { return settings_.enabled; }
	// Asks for a calibration; it starts on the next frame. Any thread (the
	// control socket's): only an atomic flag is set.
	void start_calibration() { start_requested_.store(true); }
	// Asks for a drift correction of the calibration in use (one target at
	// the screen centre); the same way. Without a calibration it is logged
	// and nothing runs.
	void start_drift() { drift_requested_.store(true); }
	void cancel_calibration() { calibrator_.cancel(); }
	// button_presses: the GPIO button's press count (GpioStats), or 0.
	void update(algo::FrameResult &result, std::uint64_t button_presses);
	const algo::CalibrationStatus &calibration_status() const { return calibrator_.status(); }
	const algo::PointerFit &fit() const { return pointer_.fit(); }
	std::string summary() const;

	// The calibration file: read (false with "FILE: line N: what") and write.
	static bool load_fit(const std::string &path, algo::PointerFit &fit, std::string &error);
	static bool save_fit(const std::string &path, const algo::PointerFit &fit, std::string &error);

private:
	PointerSettings settings_;
	algo::ScreenGeometry screen_;
	algo::Pointer pointer_;
	algo::Calibrator calibrator_;
	std::atomic<bool> start_requested_{ false };
	std::atomic<bool> drift_requested_{ false };
	bool has_field_ = false;
	ResultField field_ = ResultField::FacePresent;
	bool field_was_on_ = false;
	bool has_drift_field_ = false;
	ResultField drift_field_ = ResultField::FacePresent;
	bool drift_field_was_on_ = false;
	std::uint64_t button_presses_ = 0;
	bool first_frame_ = true;
	bool drift_on_settle_ = false;     // drift_on_start waits for a settled gaze
	int calibrations_ = 0;
	int failures_ = 0;
};

} // namespace gazed::daemon
