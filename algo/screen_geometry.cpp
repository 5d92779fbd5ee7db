#include "algo/screen_geometry.h"

#include <cmath>

namespace gazed::algo {

namespace {

constexpr double kPi = 3.14159265358979323846;

double dot(const std::array<double, 3> &a, const std::array<double, 3> &b)
{
	return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}

} // namespace

ScreenAxes screen_axes(const ScreenGeometry &screen)
{
	const double t = screen.tilt_deg * kPi / 180.0;
	ScreenAxes axes;
	// A camera facing the user sees the user's right on its own left.
	axes.right = { -1.0, 0.0, 0.0 };
	// The user sits in front of the camera (z > 0). Tilt > 0 leans the top
	// away from the user (to smaller z), so going down the screen comes
	// towards the user.
	axes.down = { 0.0, std::cos(t), std::sin(t) };
	axes.normal = { 0.0, -std::sin(t), std::cos(t) };
	return axes;
}

ScreenPoint intersect_screen(const ScreenGeometry &screen, const std::array<double, 3> &origin_mm,
			     const std::array<double, 3> &dir)
{
	ScreenPoint point;
	const ScreenAxes axes = screen_axes(screen);
	const double denom = dot(dir, axes.normal);
	// The ray must travel against the normal, i.e. towards the screen.
	if (!(denom < -1e-9))
		return point;
	const std::array<double, 3> to_centre = { screen.centre_mm[0] - origin_mm[0],
						  screen.centre_mm[1] - origin_mm[1],
						  screen.centre_mm[2] - origin_mm[2] };
	const double s = dot(to_centre, axes.normal) / denom;
	if (!(s > 0.0))
		return point;
	const std::array<double, 3> hit = { origin_mm[0] + s * dir[0], origin_mm[1] + s * dir[1],
					    origin_mm[2] + s * dir[2] };
	const std::array<double, 3> rel = { hit[0] - screen.centre_mm[0], hit[1] - screen.centre_mm[1],
					    hit[2] - screen.centre_mm[2] };
	point.hit = true;
	point.x_mm = dot(rel, axes.right) + 0.5 * screen.width_mm;
	point.y_mm = dot(rel, axes.down) + 0.5 * screen.height_mm;
	point.x_px = point.x_mm * screen.width_px / screen.width_mm;
	point.y_px = point.y_mm * screen.height_px / screen.height_mm;
	point.distance_mm = s * std::sqrt(dot(dir, dir));
	point.inside = screen_point_within(screen, point, 0.0);
	return point;
}

std::array<double, 3> screen_pixel_to_camera(const ScreenGeometry &screen, double x_px,
					     double y_px)
{
	const ScreenAxes axes = screen_axes(screen);
	const double u = x_px * screen.width_mm / screen.width_px - 0.5 * screen.width_mm;
	const double v = y_px * screen.height_mm / screen.height_px - 0.5 * screen.height_mm;
	return { screen.centre_mm[0] + u * axes.right[0] + v * axes.down[0],
		 screen.centre_mm[1] + u * axes.right[1] + v * axes.down[1],
		 screen.centre_mm[2] + u * axes.right[2] + v * axes.down[2] };
}

bool screen_point_within(const ScreenGeometry &screen, const ScreenPoint &point, double margin_mm)
{
	return point.hit && point.x_mm >= -margin_mm && point.x_mm <= screen.width_mm + margin_mm &&
	       point.y_mm >= -margin_mm && point.y_mm <= screen.height_mm + margin_mm;
}

} // namespace gazed::algo
