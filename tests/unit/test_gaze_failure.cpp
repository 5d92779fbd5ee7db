// Failure handling of the eye stage (section 6.4) on geometric fixtures:
// a closed eye and a two-eye outlier hold the previous state and are
// flagged; with failure handling off they are not held; a single image
// already gives an (uncalibrated) gaze.
#include <cmath>
#include <cstdio>
#include <memory>
#include <vector>

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "algo/eye_stage.h"
#include "daemon/result_fields.h"
#include "daemon/results_json.h"
#include "tests/unit/gaze_fixture.h"

using namespace gazed;
using namespace gazed::algo;

namespace {

const BinocularPrior &prior()
{
	static BinocularPrior p;
	static bool done = [] {
		std::vector<BinocularState> data;
		generate_vergence_gaze(VergenceModelConfig{}, data);
		KMeansResult result;
		std::string error;
		return train_binocular_kmeans(data, 60, 1, 100, p, result, error);
	}();
	EXPECT_TRUE(done);
	return p;
}

// Both eyes fixating a target at (x, y, z) mm in camera coordinates.
void fixate(const test::GazeScene &scene, const Point3d &target, double &phi_r, double &theta_r,
	    double &phi_l, double &theta_l)
{
	for (int eye = 0; eye < 2; ++eye) {
		const Eyeball e = scene.eyeball(eye ? EyeSide::Left : EyeSide::Right, 6.0);
		const Point3d d = rotate_transposed(e.rotation, sub(target, e.centre));
		gaze_angles_head(d, eye ? phi_l : phi_r, eye ? theta_l : theta_r);
	}
}

struct Harness {
	std::unique_ptr<EyeStage> stage = std::make_unique<EyeStage>();
	std::unique_ptr<std::array<EyeObservation, 2>> obs =
		std::make_unique<std::array<EyeObservation, 2>>();
	test::GazeScene scene;
	SplitMix64 rng{ 4 };
	std::uint64_t frame = 0;

	explicit Harness(bool failure_handling, int disparity_frames = 0)
	{
		EyeStageConfig config;
		config.failure_handling = failure_handling;
		config.disparity_frames = disparity_frames;
		std::string error;
		EXPECT_TRUE(stage->configure_core(config, &prior(), error)) << error;
	}

	FrameResult run(double phi_r, double theta_r, double phi_l, double theta_l,
			float open_r = 0.95f, float open_l = 0.95f)
	{
		test::ObservationNoise noise;
		noise.pupil_sd_px = 0.2;
		test::make_observation(scene, EyeSide::Right, phi_r, theta_r, noise, rng, (*obs)[0]);
		test::make_observation(scene, EyeSide::Left, phi_l, theta_l, noise, rng, (*obs)[1]);
		FrameResult r;
		r.frame = frame++;
		r.face = true;
		r.head = scene.head;
		stage->process_observations({ &(*obs)[0], &(*obs)[1] }, { open_r, open_l },
					    face_mean_shape(), scene.camera, r);
		return r;
	}
};

} // namespace

TEST(GazeFailure, SingleImageGivesAnUncalibratedGaze)
{
	Harness h(true);
	double pr, tr, pl, tl;
	fixate(h.scene, Point3d{ 0.0, 0.0, 0.0 }, pr, tr, pl, tl);   // the camera
	const FrameResult r = h.run(pr, tr, pl, tl);
	ASSERT_TRUE(r.gaze.valid);
	EXPECT_FALSE(r.gaze.calibrated);
	EXPECT_EQ(r.gaze.iris_radius_mm, kPopulationIrisRadiusMm);
	// Looking into the camera: about (0, 0, -1).
	EXPECT_LT(r.gaze.dir[2], -0.99);
	EXPECT_FALSE(r.eyes[kEyeRight].held);
	EXPECT_FALSE(r.eyes[kEyeLeft].outlier);
}

TEST(GazeFailure, ClosedEyeHoldsItsPreviousState)
{
	Harness h(true);
	double pr, tr, pl, tl;
	fixate(h.scene, Point3d{ 100.0, 50.0, 0.0 }, pr, tr, pl, tl);
	FrameResult r;
	for (int i = 0; i < 5; ++i)
		r = h.run(pr, tr, pl, tl);
	const double held_phi = r.eyes[kEyeRight].phi, held_theta = r.eyes[kEyeRight].theta;
	// The right eye closes while the observation would say something else.
	double pr2, tr2, pl2, tl2;
	fixate(h.scene, Point3d{ -150.0, -60.0, 0.0 }, pr2, tr2, pl2, tl2);
	r = h.run(pr2, tr2, pl2, tl2, 0.1f, 0.95f);
	EXPECT_TRUE(r.eyes[kEyeRight].closed);
	EXPECT_TRUE(r.eyes[kEyeRight].held);
	EXPECT_TRUE(r.eyes[kEyeRight].valid);
	EXPECT_EQ(r.eyes[kEyeRight].phi, held_phi);
	EXPECT_EQ(r.eyes[kEyeRight].theta, held_theta);
	EXPECT_TRUE(r.gaze.held);
	EXPECT_FALSE(r.eyes[kEyeLeft].held);
	EXPECT_NEAR(r.eyes[kEyeLeft].phi, pl2, 0.05);
	// Open again: measured again.
	r = h.run(pr2, tr2, pl2, tl2);
	EXPECT_FALSE(r.eyes[kEyeRight].held);
	EXPECT_NEAR(r.eyes[kEyeRight].phi, pr2, 0.05);

	// Without failure handling the closed eye is not held.
	Harness off(false);
	for (int i = 0; i < 5; ++i)
		r = off.run(pr, tr, pl, tl);
	r = off.run(pr2, tr2, pl2, tl2, 0.1f, 0.95f);
	EXPECT_TRUE(r.eyes[kEyeRight].closed);
	EXPECT_FALSE(r.eyes[kEyeRight].held);
	EXPECT_NEAR(r.eyes[kEyeRight].phi, pr2, 0.05);
}

TEST(GazeFailure, TwoEyeOutlierHoldsTheWrongEye)
{
	Harness h(true);
	double pr, tr, pl, tl;
	fixate(h.scene, Point3d{ 80.0, 40.0, 0.0 }, pr, tr, pl, tl);
	FrameResult r;
	for (int i = 0; i < 5; ++i)
		r = h.run(pr, tr, pl, tl);
	EXPECT_FALSE(r.eyes[kEyeLeft].outlier);
	const double held_phi = r.eyes[kEyeLeft].phi;
	// The left eye's observation jumps 0.4 rad sideways; the right eye stays.
	r = h.run(pr, tr, pl - 0.4, tl);
	EXPECT_TRUE(r.eyes[kEyeLeft].outlier);
	EXPECT_TRUE(r.eyes[kEyeLeft].held);
	EXPECT_EQ(r.eyes[kEyeLeft].phi, held_phi);
	EXPECT_FALSE(r.eyes[kEyeRight].outlier);
	EXPECT_FALSE(r.eyes[kEyeRight].held);
	EXPECT_EQ(h.stage->outliers(), 1u);

	Harness off(false);
	for (int i = 0; i < 5; ++i)
		r = off.run(pr, tr, pl, tl);
	r = off.run(pr, tr, pl - 0.4, tl);
	EXPECT_FALSE(r.eyes[kEyeLeft].outlier);
	EXPECT_FALSE(r.eyes[kEyeLeft].held);
	EXPECT_NEAR(r.eyes[kEyeLeft].phi, pl - 0.4, 0.05);
}

// One eye steadily higher than the other (its eyeball or its lids give it a
// bias of its own), over saccades between targets, which free the gaze from
// the dynamic prior: the paper's test flags the first frames at every target;
// with the steady disparity taken out it flags none once the mean has
// settled, and still flags a jump.
TEST(GazeFailure, SteadyVerticalDisparityIsTakenOut)
{
	const Point3d targets[] = { { 60.0, 30.0, 0.0 },   { -150.0, -60.0, 0.0 },
				    { 150.0, 90.0, 0.0 },  { -90.0, 110.0, 0.0 },
				    { 120.0, -100.0, 0.0 }, { -140.0, 20.0, 0.0 } };
	const double bias = 0.25;  // rad, more than the test's 0.2
	Harness plain(true), debiased(true, 20);
	std::uint64_t settled_at = 0;
	double pr = 0, tr = 0, pl = 0, tl = 0;
	for (int k = 0; k < 6; ++k) {
		fixate(plain.scene, targets[k], pr, tr, pl, tl);
		if (k == 3)
			settled_at = debiased.stage->outliers();  // after 60 frames
		for (int i = 0; i < 20; ++i) {
			plain.run(pr, tr, pl, tl + bias);
			debiased.run(pr, tr, pl, tl + bias);
		}
	}
	std::printf("steady 0.25 rad vertical disparity, 6 targets x 20 frames: %llu outliers "
		    "with the paper's test, %llu with it taken out (time constant 20 frames), "
		    "%llu of them at the last 3 targets\n",
		    static_cast<unsigned long long>(plain.stage->outliers()),
		    static_cast<unsigned long long>(debiased.stage->outliers()),
		    static_cast<unsigned long long>(debiased.stage->outliers() - settled_at));
	EXPECT_GE(plain.stage->outliers(), 12u);
	EXPECT_EQ(debiased.stage->outliers(), settled_at);  // none at the last 3 targets
	const FrameResult r = debiased.run(pr, tr, pl - 0.4, tl + bias);
	EXPECT_TRUE(r.eyes[kEyeLeft].outlier);
	EXPECT_FALSE(r.eyes[kEyeRight].outlier);
}

TEST(GazeFailure, FirstFrameOutlierStandsFlagged)
{
	// Nothing to hold on a first frame (or a single image): the estimate is
	// reported, flagged outlier, not held; the next frame starts afresh.
	Harness h(true);
	double pr, tr, pl, tl;
	fixate(h.scene, Point3d{ 80.0, 40.0, 0.0 }, pr, tr, pl, tl);
	FrameResult r = h.run(pr, tr, pl - 0.4, tl);
	EXPECT_EQ(h.stage->outliers(), 1u);
	ASSERT_TRUE(r.eyes[kEyeLeft].outlier || r.eyes[kEyeRight].outlier);
	for (int eye = 0; eye < 2; ++eye) {
		EXPECT_TRUE(r.eyes[eye].valid) << eye;
		EXPECT_FALSE(r.eyes[eye].held) << eye;
	}
	EXPECT_TRUE(r.gaze.valid);
	EXPECT_FALSE(r.gaze.held);
	EXPECT_NEAR(r.eyes[kEyeLeft].phi, pl - 0.4, 0.05);
	// A consistent frame after it is measured, not held, not an outlier.
	r = h.run(pr, tr, pl, tl);
	EXPECT_FALSE(r.eyes[kEyeLeft].outlier);
	EXPECT_FALSE(r.eyes[kEyeLeft].held);
	EXPECT_NEAR(r.eyes[kEyeLeft].phi, pl, 0.05);
}

TEST(GazeFailure, CalibrationCompletesAndIsFlagged)
{
	Harness h(true);
	h.scene.iris_radius_mm = 5.5;
	double pr, tr, pl, tl;
	fixate(h.scene, Point3d{ 30.0, -20.0, 0.0 }, pr, tr, pl, tl);
	FrameResult r;
	int frames = 0;
	while (!r.gaze.calibrated && frames < 60) {
		r = h.run(pr, tr, pl, tl);
		++frames;
	}
	std::printf("calibrated after %d frames: %.3f mm (true 5.5)\n", frames,
		    r.gaze.iris_radius_mm);
	EXPECT_EQ(frames, 21);   // the 21st frame is the first with the calibrated radius
	EXPECT_NEAR(r.gaze.iris_radius_mm, 5.5, 0.2);
}

// The JSON line and the sinks' named fields carry what the stage found.
TEST(GazeFailure, ResultsCarryEyesAndGaze)
{
	Harness h(true);
	double pr, tr, pl, tl;
	fixate(h.scene, Point3d{ 120.0, 0.0, 0.0 }, pr, tr, pl, tl);
	FrameResult r = h.run(pr, tr, pl, tl, 0.9f, 0.2f);
	r.head.valid = true;
	char line[daemon::kResultLineCapacity];
	const std::size_t n = daemon::format_result_line(r, line, sizeof(line));
	ASSERT_GT(n, 0u);
	const nlohmann::json j = nlohmann::json::parse(std::string(line, n));
	ASSERT_TRUE(j.contains("eyes"));
	EXPECT_FALSE(j["eyes"]["right"]["closed"].get<bool>());
	EXPECT_TRUE(j["eyes"]["left"]["closed"].get<bool>());
	EXPECT_NEAR(j["eyes"]["right"]["open"].get<double>(), 0.9, 1e-3);
	EXPECT_TRUE(j["eyes"]["right"]["valid"].get<bool>());
	EXPECT_EQ(j["eyes"]["right"]["pupil"].size(), 2u);
	EXPECT_EQ(j["eyes"]["right"]["observed_pupil"].size(), 2u);
	// The left eye closed in the first frame: nothing to hold.
	EXPECT_FALSE(j["eyes"]["left"]["valid"].get<bool>());
	EXPECT_FALSE(j["eyes"]["left"].contains("gaze"));
	EXPECT_FALSE(j["gaze"]["valid"].get<bool>());
	EXPECT_FALSE(j["gaze"]["calibrated"].get<bool>());
	EXPECT_EQ(j["gaze"]["origin_mm"].size(), 3u);

	bool valid = false;
	daemon::ResultField field;
	ASSERT_TRUE(daemon::parse_result_field("eyes.left.closed", field));
	EXPECT_EQ(daemon::result_field_value(r, field, valid), 1.0);
	EXPECT_TRUE(valid);
	ASSERT_TRUE(daemon::parse_result_field("eyes.closed", field));
	EXPECT_EQ(daemon::result_field_value(r, field, valid), 0.0);
	ASSERT_TRUE(daemon::parse_result_field("gaze.valid", field));
	EXPECT_EQ(daemon::result_field_value(r, field, valid), 0.0);

	// Both open: a gaze, towards the image's right (the target is at +x).
	r = h.run(pr, tr, pl, tl);
	ASSERT_TRUE(r.gaze.valid);
	ASSERT_TRUE(daemon::parse_result_field("gaze.yaw", field));
	const double yaw = daemon::result_field_value(r, field, valid);
	EXPECT_TRUE(valid);
	EXPECT_GT(yaw, 0.0);
	ASSERT_TRUE(daemon::parse_result_field("gaze.z", field));
	EXPECT_LT(daemon::result_field_value(r, field, valid), -0.9);
}
