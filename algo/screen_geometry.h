// Where a 3D gaze ray meets the screen. The screen is a flat rectangle placed
// relative to the camera in camera coordinates (x right, y down, z forward
// into the scene, mm). Its pixel x runs left to right as the user sees it,
// which is the camera's -x for a camera that faces the user; pixel y runs
// down. Used by the pointer (calibration targets, cursor) and by kiosk
// attention (is the gaze on the screen).
#pragma once

#include <array>

namespace gazed::algo {

struct ScreenGeometry {
	double width_mm = 520.0;               // visible area
	double height_mm = 290.0;
	int width_px = 1920;
	int height_px = 1080;
	// Screen centre in camera coordinates: a camera on top of a monitor
	// sees it below itself (y > 0) in its own plane (z = 0).
	std::array<double, 3> centre_mm{ 0.0, 165.0, 0.0 };
	// Rotation of the screen about the camera's x axis: 0 is the screen
	// plane parallel to the image plane; > 0 tilts its top away from the
	// user (a screen leaning back).
	double tilt_deg = 0.0;
};

struct ScreenPoint {
	bool hit = false;                      // the ray points at the screen plane (forward)
	bool inside = false;                   // inside the rectangle (no margin)
	double x_mm = 0.0;                     // from the top-left corner, user's view
	double y_mm = 0.0;
	double x_px = 0.0;                     // same point in screen pixels
	double y_px = 0.0;
	double distance_mm = 0.0;              // ray origin to the hit point
};

// Screen axes in camera coordinates: unit right (user's right), unit down,
// and the unit normal pointing at the user (+z for tilt 0: the user sits in
// front of the camera).
struct ScreenAxes {
	std::array<double, 3> right;
	std::array<double, 3> down;
	std::array<double, 3> normal;
};
ScreenAxes screen_axes(const ScreenGeometry &screen);

// A ray from origin (mm) along dir (need not be unit) against the screen plane.
ScreenPoint intersect_screen(const ScreenGeometry &screen, const std::array<double, 3> &origin_mm,
			     const std::array<double, 3> &dir);

// The camera-coordinate point of a screen pixel (calibration targets).
std::array<double, 3> screen_pixel_to_camera(const ScreenGeometry &screen, double x_px,
					     double y_px);

// Inside the rectangle grown by margin_mm on every side.
bool screen_point_within(const ScreenGeometry &screen, const ScreenPoint &point, double margin_mm);

} // namespace gazed::algo
