// The corner-anchored eyeball (EyeStageConfig::corner_anchor) on geometric
// fixtures: with the corners where the head model puts them it changes
// nothing; a corner offset moves the eyeball centres by that offset at their
// depth; with a head pose whose translation is off, an error the corners
// show, it takes out most of the gaze error that the misplaced eyeballs
// cause; a yaw error, which moves the eyeballs (11 mm behind the corners)
// across the line of sight but not the corners, it cannot.
#include <cmath>
#include <cstdio>
#include <memory>
#include <string>

#include <gtest/gtest.h>

#include "algo/eye_stage.h"
#include "tests/unit/gaze_fixture.h"

using namespace gazed;
using namespace gazed::algo;

namespace {

constexpr int kCorners[4] = { 36, 39, 42, 45 };

// The eye stage on one frame of scene (both eyes fixating target), with the
// given head pose in the result and the eye corners observed at `corners`
// (image px, in kCorners order).
FrameResult run_stage(double anchor, const test::GazeScene &scene, const HeadPose &head,
		      const Point3d &target, const std::array<Point2f, 4> &corners,
		      double eyeball_depth_mm = 0.0)
{
	EyeStageConfig config;
	config.corner_anchor = anchor;
	config.eyeball_depth_mm = eyeball_depth_mm;
	config.failure_handling = false;
	auto stage = std::make_unique<EyeStage>();
	std::string error;
	EXPECT_TRUE(stage->configure_core(config, nullptr, error)) << error;
	auto obs = std::make_unique<std::array<EyeObservation, 2>>();
	SplitMix64 rng{ 8 };
	for (int eye = 0; eye < 2; ++eye) {
		const EyeSide side = eye ? EyeSide::Left : EyeSide::Right;
		const Eyeball e = scene.eyeball(side, scene.iris_radius_mm);
		double phi, theta;
		gaze_angles_head(rotate_transposed(e.rotation, sub(target, e.centre)), phi, theta);
		test::make_observation(scene, side, phi, theta, test::ObservationNoise{}, rng, (*obs)[eye]);
	}
	FrameResult r;
	r.face = true;
	r.head = head;
	for (int k = 0; k < 4; ++k)
		r.landmarks[kCorners[k]] = corners[k];
	stage->process_observations({ &(*obs)[0], &(*obs)[1] }, { 1.0f, 1.0f }, face_mean_shape(),
				    scene.camera, r);
	return r;
}

// configure_core()'s error for config, "" when it takes it.
std::string configure_error(const EyeStageConfig &config)
{
	EyeStage stage;
	std::string error;
	return stage.configure_core(config, nullptr, error) ? std::string() : error;
}

// The corners of the mean face under head, projected.
std::array<Point2f, 4> model_corners(const test::GazeScene &scene, const HeadPose &head)
{
	std::array<Point2f, 4> out;
	for (int k = 0; k < 4; ++k)
		project_point(scene.camera, head_point_in_camera(head, face_mean_shape()[kCorners[k]]),
			      out[k]);
	return out;
}

double gaze_error_deg(const FrameResult &r, const test::GazeScene &scene, const Point3d &target)
{
	const Point3d origin = scale(add(scene.eyeball(EyeSide::Right, 6.0).centre,
					 scene.eyeball(EyeSide::Left, 6.0).centre),
				     0.5);
	return test::angle_deg(Point3d{ r.gaze.dir[0], r.gaze.dir[1], r.gaze.dir[2] },
			       sub(target, origin));
}

} // namespace

TEST(CornerAnchor, CornersWhereTheModelPutsThemChangeNothing)
{
	const test::GazeScene scene(0.2);
	const Point3d target{ 80.0, 120.0, 0.0 };
	const auto corners = model_corners(scene, scene.head);
	const FrameResult off = run_stage(0.0, scene, scene.head, target, corners);
	const FrameResult on = run_stage(1.0, scene, scene.head, target, corners);
	ASSERT_TRUE(off.gaze.valid && on.gaze.valid);
	for (int a = 0; a < 3; ++a) {
		EXPECT_NEAR(on.gaze.origin_mm[a], off.gaze.origin_mm[a], 1e-9);
		EXPECT_NEAR(on.gaze.dir[a], off.gaze.dir[a], 1e-9);
	}
}

TEST(CornerAnchor, ACornerOffsetMovesTheEyeballsByItAtTheirDepth)
{
	const test::GazeScene scene;
	const Point3d target{ 0.0, 0.0, 0.0 };
	auto corners = model_corners(scene, scene.head);
	for (Point2f &c : corners) {
		c.x += 3.0f;
		c.y -= 2.0f;
	}
	const FrameResult off = run_stage(0.0, scene, scene.head, target, corners);
	const FrameResult full = run_stage(1.0, scene, scene.head, target, corners);
	const FrameResult half = run_stage(0.5, scene, scene.head, target, corners);
	const double mm_per_px = off.gaze.origin_mm[2] / scene.camera.focal_px;
	EXPECT_NEAR(full.gaze.origin_mm[0] - off.gaze.origin_mm[0], 3.0 * mm_per_px, 1e-6);
	EXPECT_NEAR(full.gaze.origin_mm[1] - off.gaze.origin_mm[1], -2.0 * mm_per_px, 1e-6);
	EXPECT_NEAR(full.gaze.origin_mm[2], off.gaze.origin_mm[2], 1e-9);
	EXPECT_NEAR(half.gaze.origin_mm[0] - off.gaze.origin_mm[0], 1.5 * mm_per_px, 1e-6);
}

// [eyes] eyeball_depth_mm moves both eyeball centres along the head's own
// depth axis, so with the head turned the origin moves sideways too; the
// gaze of the same pupils turns.
TEST(EyeballDepth, MovesTheCentresAlongTheHeadsDepthAxis)
{
	const test::GazeScene scene(0.3);
	const Point3d target{ 80.0, 120.0, 0.0 };
	const auto corners = model_corners(scene, scene.head);
	const FrameResult model = run_stage(1.0, scene, scene.head, target, corners);
	const FrameResult shallower = run_stage(1.0, scene, scene.head, target, corners, -4.0);
	ASSERT_TRUE(model.gaze.valid && shallower.gaze.valid);
	const std::array<double, 9> &r = scene.head.rotation;
	const double axis[3] = { r[2], r[5], r[8] };
	for (int a = 0; a < 3; ++a)
		EXPECT_NEAR(shallower.gaze.origin_mm[a] - model.gaze.origin_mm[a], -4.0 * axis[a], 1e-9);
	EXPECT_GT(test::angle_deg(Point3d{ model.gaze.dir[0], model.gaze.dir[1], model.gaze.dir[2] },
				  Point3d{ shallower.gaze.dir[0], shallower.gaze.dir[1],
					   shallower.gaze.dir[2] }),
		  1.0);

	EyeStageConfig config;
	config.eyeball_depth_mm = 9.0;
	const std::string error = configure_error(config);
	EXPECT_NE(error.find("eyeball_depth_mm"), std::string::npos) << error;
}

namespace {

struct AnchorErrors {
	double truth = 0.0, off = 0.0, on = 0.0;     // mean gaze error, deg
};

// The eyes (observations and corners) are the true scene's; the stage is
// given the head pose `given`.
AnchorErrors errors_with_head(const test::GazeScene &scene, const HeadPose &given)
{
	const auto corners = model_corners(scene, scene.head);
	AnchorErrors e;
	int n = 0;
	for (double x : { -150.0, 0.0, 150.0 })
		for (double y : { 60.0, 160.0 }) {
			const Point3d target{ x, y, 0.0 };
			e.truth += gaze_error_deg(run_stage(0.0, scene, scene.head, target, corners),
						  scene, target);
			e.off += gaze_error_deg(run_stage(0.0, scene, given, target, corners), scene,
						target);
			e.on += gaze_error_deg(run_stage(1.0, scene, given, target, corners), scene,
					       target);
			++n;
		}
	e.truth /= n;
	e.off /= n;
	e.on /= n;
	return e;
}

// camera_from_head turned by angle (rad) about the head's own axis (0 x, 1 y, 2 z).
HeadPose turned(const HeadPose &head, int axis, double angle)
{
	const double c = std::cos(angle), s = std::sin(angle);
	std::array<double, 9> r{ 1, 0, 0, 0, 1, 0, 0, 0, 1 };
	const int i = (axis + 1) % 3, j = (axis + 2) % 3;
	r[i * 3 + i] = c;
	r[i * 3 + j] = -s;
	r[j * 3 + i] = s;
	r[j * 3 + j] = c;
	HeadPose out = head;
	for (int row = 0; row < 3; ++row)
		for (int col = 0; col < 3; ++col) {
			double sum = 0.0;
			for (int k = 0; k < 3; ++k)
				sum += head.rotation[row * 3 + k] * r[k * 3 + col];
			out.rotation[row * 3 + col] = sum;
		}
	return out;
}

} // namespace

TEST(CornerAnchor, TakesOutATranslationErrorNotAYawError)
{
	const test::GazeScene scene(0.1);
	HeadPose shifted = scene.head;
	shifted.t_mm[0] += 1.5;
	shifted.t_mm[1] -= 1.0;
	const AnchorErrors t = errors_with_head(scene, shifted);
	const AnchorErrors yaw = errors_with_head(scene, turned(scene.head, 1, M_PI / 180.0));
	std::printf("mean gaze error, deg (true head pose %.2f): head off by (1.5, -1) mm: %.2f "
		    "with the head's eyeballs, %.2f corner-anchored; yaw 1 deg off: %.2f, %.2f\n",
		    t.truth, t.off, t.on, yaw.off, yaw.on);
	EXPECT_GT(t.off, 3.0);
	EXPECT_LT(t.on, t.truth + 0.2 * (t.off - t.truth));
	// The yaw case is what it cannot see: within 0.3 deg of no anchor.
	EXPECT_NEAR(yaw.on, yaw.off, 0.3);
}

TEST(CornerAnchor, AShareOutsideZeroToOneIsRefused)
{
	EyeStageConfig config;
	config.corner_anchor = 1.5;
	const std::string error = configure_error(config);
	EXPECT_NE(error.find("corner_anchor"), std::string::npos) << error;
}
