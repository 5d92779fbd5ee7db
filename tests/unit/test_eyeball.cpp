// Eyeball geometry and iris-radius calibration on geometric fixtures with a
// known truth (tests/unit/gaze_fixture.h).
#include <cmath>
#include <cstdio>
#include <memory>

#include <gtest/gtest.h>

#include "algo/eyeball.h"
#include "tests/unit/gaze_fixture.h"

using namespace gazed;
using namespace gazed::algo;

TEST(Eyeball, CentreIsBehindTheEyelidMeanAlongTheFaceAxis)
{
	const ModelShape &mean = face_mean_shape();
	const Point3d c = eyeball_centre_head(mean, EyeSide::Right);
	Point3d lid;
	for (int i = 36; i < 42; ++i)
		lid = add(lid, mean[i]);
	lid = scale(lid, 1.0 / 6.0);
	EXPECT_NEAR(c.x, lid.x, 1e-9);
	EXPECT_NEAR(c.y, lid.y, 1e-9);
	EXPECT_NEAR(c.z - lid.z, 12.5, 1e-9);
	// The subject's right eye is on the head's -x side.
	EXPECT_LT(c.x, 0.0);
	EXPECT_GT(eyeball_centre_head(mean, EyeSide::Left).x, 0.0);

	// It turns with the head: at 30 degrees yaw it is still 12.5 mm behind
	// the lid mean along the rotated axis.
	test::GazeScene scene(0.5);
	const Eyeball e = scene.eyeball(EyeSide::Right, 6.0);
	const Point3d lid_camera = add(rotate(scene.head.rotation, lid), Point3d{ 0, 0, 600 });
	const Point3d axis = rotate(scene.head.rotation, Point3d{ 0, 0, 1 });
	EXPECT_NEAR(dot(sub(e.centre, lid_camera), axis), 12.5, 1e-9);
}

TEST(Eyeball, LookingAtTheCameraIsMinusZ)
{
	const Point3d d = gaze_direction_head(0.0, 0.0);
	EXPECT_NEAR(d.z, -1.0, 1e-12);
	double phi, theta;
	gaze_angles_head(gaze_direction_head(0.3, -0.2), phi, theta);
	EXPECT_NEAR(phi, 0.3, 1e-12);
	EXPECT_NEAR(theta, -0.2, 1e-12);
}

TEST(Eyeball, BackProjectionInvertsProjection)
{
	test::GazeScene scene(0.3);
	for (EyeSide side : { EyeSide::Right, EyeSide::Left }) {
		const Eyeball e = scene.eyeball(side, 5.8);
		for (double phi = -0.6; phi <= 0.6; phi += 0.2) {
			for (double theta = -0.4; theta <= 0.4; theta += 0.2) {
				Point2f p;
				ASSERT_TRUE(project_point(scene.camera, e.iris_centre(phi, theta), p));
				double bp, bt;
				ASSERT_TRUE(back_project_iris_centre(scene.camera, e, p, bp, bt));
				EXPECT_NEAR(bp, phi, 1e-4);
				EXPECT_NEAR(bt, theta, 1e-4);
			}
		}
	}
}

TEST(Eyeball, HoughMeasuresTheRadiusFrontal)
{
	test::GazeScene scene;
	scene.iris_radius_mm = 5.6;
	SplitMix64 rng{ 1 };
	auto obs = std::make_unique<EyeObservation>();
	test::ObservationNoise noise;
	test::make_observation(scene, EyeSide::Right, 0.05, 0.0, noise, rng, *obs);
	const Eyeball e = scene.eyeball(EyeSide::Right, kPopulationIrisRadiusMm);
	const IrisMeasurement m = measure_iris_radius(*obs, scene.camera, e, 0.05, 0.0,
						      IrisCalibrationConfig{});
	ASSERT_TRUE(m.valid) << m.rejected;
	std::printf("frontal: radius %.3f mm (true 5.6), %d inliers, arc %.0f deg\n", m.radius_mm,
		    m.inliers, m.arc_deg);
	EXPECT_NEAR(m.radius_mm, 5.6, 0.2);
}

// The first calibration frames look away from the camera (up to 30
// degrees): the foreshortening correction keeps the calibrated radius on the
// truth, where a plain circle fit would shrink it.
TEST(Eyeball, CalibrationConvergesWhenTheFirstFramesLookAway)
{
	const double truth = 5.4;
	SplitMix64 rng{ 7 };
	auto obs = std::make_unique<std::array<EyeObservation, 2>>();
	double corrected_error = 0.0, plain_error = 0.0;
	for (bool correct : { true, false }) {
		IrisCalibrationConfig config;
		config.correct_foreshortening = correct;
		IrisCalibrator calibrator;
		calibrator.configure(config);
		test::ObservationNoise noise;
		noise.pupil_sd_px = 0.3;
		noise.spurious_edges = 6;
		int frame = 0;
		while (!calibrator.done() && frame < 100) {
			test::GazeScene scene(0.1 * std::sin(frame * 0.3));
			scene.iris_radius_mm = truth;
			// Looking away: 0.35 .. 0.5 rad sideways, alternating sides, and down.
			const double phi = (frame % 2 ? 1 : -1) * (0.35 + 0.15 * rng.uniform());
			const double theta = 0.15 * rng.uniform();
			std::array<IrisMeasurement, 2> m;
			for (int eye = 0; eye < 2; ++eye) {
				const EyeSide side = eye ? EyeSide::Left : EyeSide::Right;
				test::make_observation(scene, side, phi, theta, noise, rng, (*obs)[eye]);
				const Eyeball e = scene.eyeball(side, kPopulationIrisRadiusMm);
				double bp, bt;
				back_project_iris_centre(scene.camera, e, (*obs)[eye].pupil, bp, bt);
				m[eye] = measure_iris_radius((*obs)[eye], scene.camera, e, bp, bt, config);
			}
			calibrator.add_frame(m[0], m[1]);
			++frame;
		}
		ASSERT_TRUE(calibrator.done());
		const double error = std::fabs(calibrator.iris_radius_mm() - truth);
		std::printf("looking away, correction %s: %.3f mm after %d frames (true %.1f)\n",
			    correct ? "on" : "off", calibrator.iris_radius_mm(), frame, truth);
		(correct ? corrected_error : plain_error) = error;
	}
	EXPECT_LT(corrected_error, 0.2);
	EXPECT_LT(corrected_error, plain_error);
}

TEST(Eyeball, CalibratorUsesThePopulationRadiusUntilDone)
{
	IrisCalibrator calibrator;
	IrisCalibrationConfig config;
	config.frames = 3;
	calibrator.configure(config);
	EXPECT_EQ(calibrator.iris_radius_mm(), kPopulationIrisRadiusMm);
	IrisMeasurement a, none;
	a.valid = true;
	a.radius_mm = 5.0;
	calibrator.add_frame(a, none);
	calibrator.add_frame(none, none);   // no measurement: does not count
	calibrator.add_frame(a, a);
	EXPECT_FALSE(calibrator.done());
	IrisMeasurement wild = a;
	wild.radius_mm = 7.4;                // beyond 12 % of the median: trimmed
	calibrator.add_frame(wild, a);
	ASSERT_TRUE(calibrator.done());
	EXPECT_NEAR(calibrator.iris_radius_mm(), 5.0, 1e-9);
}

TEST(Eyeball, AKnownRadiusReplacesTheCalibration)
{
	IrisCalibrator calibrator;
	calibrator.configure(IrisCalibrationConfig{});
	calibrator.set_radius(5.7);
	ASSERT_TRUE(calibrator.done());
	EXPECT_NEAR(calibrator.iris_radius_mm(), 5.7, 1e-9);
	IrisMeasurement m;
	m.valid = true;
	m.radius_mm = 7.0;
	calibrator.add_frame(m, m);          // done: ignored
	EXPECT_NEAR(calibrator.iris_radius_mm(), 5.7, 1e-9);
	calibrator.set_radius(20.0);         // clamped as a measured radius
	EXPECT_EQ(calibrator.iris_radius_mm(), kMaxIrisRadiusMm);
	calibrator.reset();
	EXPECT_FALSE(calibrator.done());
	EXPECT_EQ(calibrator.iris_radius_mm(), kPopulationIrisRadiusMm);
}
