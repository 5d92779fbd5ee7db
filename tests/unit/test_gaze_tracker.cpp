// MAP gaze by importance sampling on geometric fixtures with a known gaze
// (tests/unit/gaze_fixture.h): accuracy, the energy terms alone, the dynamic
// prior on fixations and saccades, determinism.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <memory>
#include <vector>

#include <gtest/gtest.h>

#include "algo/gaze_tracker.h"
#include "tests/unit/gaze_fixture.h"

using namespace gazed;
using namespace gazed::algo;

namespace {

struct ErrorStats {
	double median_deg = 0.0;
	double p90_deg = 0.0;
};

// Independent single frames (no temporal prior), random gazes.
ErrorStats single_frames(const GazeTrackerConfig &config, const test::ObservationNoise &noise, int n)
{
	SplitMix64 rng{ 42 };
	auto obs = std::make_unique<EyeObservation>();
	std::vector<double> errors;
	for (int i = 0; i < n; ++i) {
		test::GazeScene scene(rng.range(-0.3, 0.3));
		const double phi = rng.range(-0.45, 0.45), theta = rng.range(-0.3, 0.3);
		const EyeSide side = i % 2 ? EyeSide::Left : EyeSide::Right;
		test::make_observation(scene, side, phi, theta, noise, rng, *obs);
		GazeTracker tracker;
		tracker.configure(config);
		const Eyeball e = scene.eyeball(side, scene.iris_radius_mm);
		GazeEstimate est;
		if (!tracker.update(*obs, scene.camera, e, 1000 + i, est)) {
			errors.push_back(180.0);
			continue;
		}
		errors.push_back(test::angle_deg(est.direction, e.direction_camera(phi, theta)));
	}
	std::sort(errors.begin(), errors.end());
	return { errors[errors.size() / 2], errors[errors.size() * 9 / 10] };
}

} // namespace

TEST(GazeTracker, MapGazeErrorOnSyntheticObservations)
{
	test::ObservationNoise noise;
	noise.pupil_sd_px = 0.5;
	noise.spurious_edges = 8;
	const ErrorStats both = single_frames(GazeTrackerConfig{}, noise, 200);
	GazeTrackerConfig centre_only;
	centre_only.use_edge = false;
	const ErrorStats centre = single_frames(centre_only, noise, 200);
	GazeTrackerConfig edge_only;
	edge_only.use_centre = false;
	const ErrorStats edge = single_frames(edge_only, noise, 200);
	std::printf("single frames, pupil noise 0.5 px: both terms median %.2f p90 %.2f deg; "
		    "centre only %.2f / %.2f; edge only %.2f / %.2f\n",
		    both.median_deg, both.p90_deg, centre.median_deg, centre.p90_deg,
		    edge.median_deg, edge.p90_deg);
	EXPECT_LT(both.median_deg, 5.0);
	EXPECT_LT(both.p90_deg, 10.0);
	EXPECT_LT(edge.median_deg, 5.0);
	// The edge term adds information to a noisy centre.
	EXPECT_LE(both.median_deg, centre.median_deg * 1.05);
}

TEST(GazeTracker, NoEdgesUsesTheCentreAlone)
{
	test::GazeScene scene;
	SplitMix64 rng{ 3 };
	auto obs = std::make_unique<EyeObservation>();
	test::ObservationNoise noise;
	noise.drop_edges = true;
	test::make_observation(scene, EyeSide::Right, 0.2, -0.1, noise, rng, *obs);
	EXPECT_LT(obs->edge_count, 15);
	GazeTracker tracker;
	tracker.configure(GazeTrackerConfig{});
	const Eyeball e = scene.eyeball(EyeSide::Right, 6.0);
	GazeEstimate est;
	ASSERT_TRUE(tracker.update(*obs, scene.camera, e, 5, est));
	EXPECT_LT(test::angle_deg(est.direction, e.direction_camera(0.2, -0.1)), 2.0);

	// Neither centre nor edges: no estimate, no state.
	obs->pupil_valid = false;
	GazeTracker fresh;
	fresh.configure(GazeTrackerConfig{});
	EXPECT_FALSE(fresh.update(*obs, scene.camera, e, 5, est));
	EXPECT_FALSE(fresh.has_state());
}

// GazeCentre::LimbusHeight: the limbus fit's height, the mean shift's x. The
// mean-shift centre here sits 1.5 px low (a lid over the top of the iris)
// and the limbus fit 2 px to the side.
TEST(GazeTracker, LimbusHeightTakesTheLimbusFitsHeight)
{
	test::GazeScene scene;
	SplitMix64 rng{ 3 };
	auto obs = std::make_unique<EyeObservation>();
	test::ObservationNoise noise;
	noise.drop_edges = true;  // the centre term alone
	const double phi = 0.15, theta = 0.2;
	test::make_observation(scene, EyeSide::Right, phi, theta, noise, rng, *obs);
	const Point2f truth = obs->pupil;
	obs->pupil_mean_shift = { truth.x, truth.y + 1.5f };
	obs->pupil = { truth.x + 2.0f, truth.y };
	obs->pupil_refined = true;
	const Eyeball e = scene.eyeball(EyeSide::Right, 6.0);
	GazeTrackerConfig config;
	GazeEstimate mean_shift, limbus;
	GazeTracker a, b;
	a.configure(config);
	ASSERT_TRUE(a.update(*obs, scene.camera, e, 5, mean_shift));
	config.centre = GazeCentre::LimbusHeight;
	b.configure(config);
	ASSERT_TRUE(b.update(*obs, scene.camera, e, 5, limbus));
	std::printf("theta error: mean shift %.2f deg, limbus height %.2f deg; phi error %.2f / "
		    "%.2f deg\n", (mean_shift.theta - theta) * 180 / M_PI,
		    (limbus.theta - theta) * 180 / M_PI, (mean_shift.phi - phi) * 180 / M_PI,
		    (limbus.phi - phi) * 180 / M_PI);
	EXPECT_GT(std::fabs(mean_shift.theta - theta), 3.0 * M_PI / 180);
	EXPECT_LT(std::fabs(limbus.theta - theta), 1.0 * M_PI / 180);
	EXPECT_NEAR(limbus.phi, mean_shift.phi, 0.5 * M_PI / 180);  // x is the mean shift's
}

TEST(GazeTracker, Deterministic)
{
	test::GazeScene scene;
	SplitMix64 rng{ 9 };
	auto obs = std::make_unique<EyeObservation>();
	test::ObservationNoise noise;
	noise.pupil_sd_px = 0.5;
	test::make_observation(scene, EyeSide::Left, -0.1, 0.1, noise, rng, *obs);
	const Eyeball e = scene.eyeball(EyeSide::Left, 6.0);
	GazeTracker a, b;
	a.configure(GazeTrackerConfig{});
	b.configure(GazeTrackerConfig{});
	GazeEstimate ea, eb;
	ASSERT_TRUE(a.update(*obs, scene.camera, e, 77, ea));
	ASSERT_TRUE(b.update(*obs, scene.camera, e, 77, eb));
	EXPECT_EQ(ea.phi, eb.phi);
	EXPECT_EQ(ea.theta, eb.theta);
}

namespace {

struct SequenceStats {
	double fixation_jitter_deg = 0.0;   // RMS of the error on fixation frames
	double saccade_error_deg = 0.0;     // error on the first frame after each saccade
	double engaged = 0.0;               // share of fixation frames with the prior on
};

// Fixations of 30 frames at random targets joined by saccades of 0.25-0.5 rad.
SequenceStats sequence(const GazeTrackerConfig &config, double pupil_sd)
{
	SplitMix64 rng{ 11 };
	auto obs = std::make_unique<EyeObservation>();
	test::GazeScene scene;
	test::ObservationNoise noise;
	noise.pupil_sd_px = pupil_sd;
	noise.spurious_edges = 8;
	GazeTracker tracker;
	tracker.configure(config);
	const Eyeball e = scene.eyeball(EyeSide::Right, 6.0);
	double phi = 0.0, theta = 0.0;
	double sum2 = 0.0, saccade_sum = 0.0;
	int fixation_frames = 0, saccades = 0, engaged = 0;
	for (int fixation = 0; fixation < 12; ++fixation) {
		if (fixation > 0) {
			const double a = rng.range(0.0, 2.0 * M_PI), amplitude = rng.range(0.25, 0.5);
			phi = std::clamp(phi + amplitude * std::cos(a), -0.5, 0.5);
			theta = std::clamp(theta + amplitude * std::sin(a), -0.3, 0.3);
		}
		for (int f = 0; f < 30; ++f) {
			test::make_observation(scene, EyeSide::Right, phi, theta, noise, rng, *obs);
			GazeEstimate est;
			tracker.update(*obs, scene.camera, e, std::uint64_t(fixation * 100 + f), est);
			const double error = test::angle_deg(est.direction, e.direction_camera(phi, theta));
			if (f == 0 && fixation > 0) {
				saccade_sum += error;
				++saccades;
			} else if (f >= 3) {
				sum2 += error * error;
				++fixation_frames;
				engaged += est.fixation;
			}
		}
	}
	return { std::sqrt(sum2 / fixation_frames), saccade_sum / saccades,
		 double(engaged) / fixation_frames };
}

} // namespace

// Fixations: the dynamic prior lowers the jitter. Saccades: it lets go, so
// the first frame after a jump is already near the new target.
TEST(GazeTracker, DynamicPriorFixationVersusSaccade)
{
	GazeTrackerConfig off;
	off.use_dynamic = false;
	const SequenceStats with = sequence(GazeTrackerConfig{}, 0.3);
	const SequenceStats without = sequence(off, 0.3);
	std::printf("dynamic prior on: fixation RMS %.2f deg, first frame after saccade %.2f deg; "
		    "off: %.2f / %.2f\n",
		    with.fixation_jitter_deg, with.saccade_error_deg, without.fixation_jitter_deg,
		    without.saccade_error_deg);
	EXPECT_LT(with.fixation_jitter_deg, 0.9 * without.fixation_jitter_deg);
	EXPECT_LT(with.saccade_error_deg, 2.5);
	EXPECT_LT(with.saccade_error_deg, without.saccade_error_deg + 0.5);
}

// The paper's threshold "0.01 rad or 8 degree": measured here. 0.01 rad is
// below the frame-to-frame noise of the back-projected centre, so the prior
// rarely engages and the jitter stays; 8 degrees engages it on fixations.
TEST(GazeTracker, DynamicThresholdByMeasurement)
{
	GazeTrackerConfig narrow;
	narrow.dynamic_threshold = 0.01;
	GazeTrackerConfig wide;   // the default, 8 degrees
	const SequenceStats a = sequence(narrow, 0.3);
	const SequenceStats b = sequence(wide, 0.3);
	std::printf("threshold 0.01 rad: engaged on %.0f %% of fixation frames, RMS %.2f deg, "
		    "saccade %.2f deg; 8 deg: %.0f %%, RMS %.2f deg, saccade %.2f deg\n",
		    100.0 * a.engaged, a.fixation_jitter_deg, a.saccade_error_deg, 100.0 * b.engaged,
		    b.fixation_jitter_deg, b.saccade_error_deg);
	EXPECT_LT(a.engaged, 0.3);
	EXPECT_GT(b.engaged, 0.9);
	EXPECT_LT(b.fixation_jitter_deg, a.fixation_jitter_deg);
}
