// The pointer's per-frame output, a member of FrameResult (algo/pointer.h
// computes it). Plain and fixed size.
#pragma once

namespace gazed::algo {

// FrameResult::pointer: the screen point, the dwell click and the joystick axes.
struct PointerResult {
	bool valid = false;                // x/y hold a position this frame
	bool calibrating = false;          // x/y are the calibration target
	bool calibrated = false;           // a fit is applied
	int target = -1;                   // calibration target index while calibrating
	double x = 0.5;                    // 0..1 over the screen, left to right
	double y = 0.5;                    // 0..1, top to bottom
	double x_px = 0.0;                 // smoothed, screen px (unclamped)
	double y_px = 0.0;
	bool on_screen = false;            // the ray meets the screen rectangle
	bool dwell_click = false;          // the dwell click's pulse
	double dwell = 0.0;                // 0..1 progress to the click
	bool joystick_valid = false;
	double joystick_x = 0.0;           // -1..1
	double joystick_y = 0.0;
};

} // namespace gazed::algo
