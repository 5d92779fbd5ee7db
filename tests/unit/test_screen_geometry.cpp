// Gaze rays against the configured screen rectangle.
#include <cmath>
#include <string>

#include <gtest/gtest.h>

#include "algo/screen_geometry.h"
#include "daemon/config.h"

using gazed::algo::ScreenGeometry;
using gazed::algo::ScreenPoint;

namespace {

std::array<double, 3> towards(const std::array<double, 3> &from, const std::array<double, 3> &to)
{
	return { to[0] - from[0], to[1] - from[1], to[2] - from[2] };
}

} // namespace

TEST(ScreenGeometry, PixelRoundTripsThroughTheRay)
{
	for (double tilt : { 0.0, 15.0, -20.0 }) {
		ScreenGeometry screen;
		screen.tilt_deg = tilt;
		const std::array<double, 3> eye = { 30.0, -20.0, 600.0 };
		for (double x : { 0.5, 100.0, 960.0, 1919.0 }) {
			for (double y : { 0.5, 540.0, 1079.0 }) {
				const auto target = gazed::algo::screen_pixel_to_camera(screen, x, y);
				const ScreenPoint p =
					gazed::algo::intersect_screen(screen, eye, towards(eye, target));
				ASSERT_TRUE(p.hit);
				EXPECT_TRUE(p.inside);
				EXPECT_NEAR(p.x_px, x, 1e-6) << "tilt " << tilt;
				EXPECT_NEAR(p.y_px, y, 1e-6) << "tilt " << tilt;
			}
		}
	}
}

TEST(ScreenGeometry, UsersRightIsTheCamerasLeft)
{
	ScreenGeometry screen;
	const std::array<double, 3> eye = { 0.0, 0.0, 600.0 };
	// Looking towards camera -x (the user's right) lands right of centre.
	const ScreenPoint p = gazed::algo::intersect_screen(screen, eye, { -0.1, 0.2, -1.0 });
	ASSERT_TRUE(p.hit);
	EXPECT_GT(p.x_px, 960.0);
	EXPECT_NEAR(p.x_mm, 260.0 + 60.0, 1e-9);
	EXPECT_NEAR(p.y_mm, 145.0 + 120.0 - 165.0, 1e-9);
}

TEST(ScreenGeometry, AwayAndOffScreenRays)
{
	ScreenGeometry screen;
	const std::array<double, 3> eye = { 0.0, 0.0, 600.0 };
	EXPECT_FALSE(gazed::algo::intersect_screen(screen, eye, { 0.0, 0.0, 1.0 }).hit);
	EXPECT_FALSE(gazed::algo::intersect_screen(screen, eye, { 1.0, 0.0, 0.0 }).hit);
	// Above the camera: hits the plane but outside the rectangle.
	const ScreenPoint above = gazed::algo::intersect_screen(screen, eye, { 0.0, -0.2, -1.0 });
	ASSERT_TRUE(above.hit);
	EXPECT_FALSE(above.inside);
	EXPECT_TRUE(gazed::algo::screen_point_within(screen, above, 150.0));
	EXPECT_FALSE(gazed::algo::screen_point_within(screen, above, 100.0));
}

TEST(ScreenGeometry, ConfigKeysThroughTheParser)
{
	gazed::daemon::Config config;
	std::string error;
	ASSERT_TRUE(gazed::daemon::parse_config("[screen]\nwidth_mm = 300\nheight_px = 768\n"
						"centre_mm = [10, 120, -5]\ntilt_deg = 12\n",
						"s.toml", config, error))
		<< error;
	EXPECT_EQ(config.screen.width_mm, 300.0);
	EXPECT_EQ(config.screen.height_px, 768);
	EXPECT_EQ(config.screen.centre_mm[1], 120.0);
	EXPECT_EQ(config.screen.tilt_deg, 12.0);

	EXPECT_FALSE(gazed::daemon::parse_config("[screen]\ncentre_mm = [1, 2]\n", "s.toml", config,
						 error));
	EXPECT_NE(error.find("s.toml:2"), std::string::npos) << error;
	EXPECT_NE(error.find("screen.centre_mm"), std::string::npos) << error;
	EXPECT_FALSE(gazed::daemon::parse_config("[screen]\ntilt_deg = 95\n", "s.toml", config, error));
	EXPECT_NE(error.find("screen.tilt_deg"), std::string::npos) << error;
}
