// The eye stage's closed decision from the eye-close forest, the eyelid
// geometry and the iris area (algo/eye_aspect.h): the eye aspect ratio, the
// iris area of an observation, the per-person open-eye baselines (quantile,
// fixed capacity, what joins them, reset) and the fusion (the geometry
// decides a closure the forest only half sees, a confident forest vetoes or
// confirms, one eye's iris gone against the other's closes a wink the lids
// do not show, both irises shrinking alike does not, the open eye of a wink
// keeps its iris and stays open). No allocation per frame.
#include <cmath>
#include <limits>
#include <memory>

#include <gtest/gtest.h>

#include "algo/eye_aspect.h"
#include "algo/eye_stage.h"
#include "tests/support/alloc_counter.h"

using namespace gazed::algo;

namespace {

// An eye 30 px wide whose lids are `height` px apart at both lid points
// (dlib order: corner, two upper, corner, two lower).
std::array<Point2f, kEyeLandmarkCount> eye(float height, float width = 30.0f)
{
	const float h = 0.5f * height, x = 100.0f, y = 50.0f;
	return { Point2f{ x, y },
		 Point2f{ x + width / 3, y - h },
		 Point2f{ x + 2 * width / 3, y - h },
		 Point2f{ x + width, y },
		 Point2f{ x + 2 * width / 3, y + h },
		 Point2f{ x + width / 3, y + h } };
}

EyeOpennessFusion configured(const EyeAspectConfig &config = {})
{
	EyeOpennessFusion f;
	f.configure(config, 0.5f);
	return f;
}

// Feeds n frames of one forest P(open) and EAR, returns the last outcome.
EyeOpenness feed(EyeOpennessFusion &f, int n, float forest, float ear)
{
	EyeOpenness out;
	for (int i = 0; i < n; ++i)
		out = f.update(forest, ear);
	return out;
}

} // namespace

TEST(EyeAspect, RatioOfSixLandmarks)
{
	EXPECT_NEAR(eye_aspect_ratio(eye(9.0f)), 0.3f, 1e-6f);
	EXPECT_NEAR(eye_aspect_ratio(eye(1.5f)), 0.05f, 1e-6f);
	// Scale-free: a nearer face has the same ratio.
	EXPECT_NEAR(eye_aspect_ratio(eye(18.0f, 60.0f)), 0.3f, 1e-6f);
	// (|p1-p5| + |p2-p4|) / (2 |p0-p3|): the two lid gaps may differ.
	auto p = eye(9.0f);
	p[2].y += 3.0f;
	EXPECT_NEAR(eye_aspect_ratio(p), (9.0f + 6.0f) / 60.0f, 1e-6f);
	// No width or a point that is not finite: no ratio.
	auto same = eye(9.0f);
	same[3] = same[0];
	EXPECT_EQ(eye_aspect_ratio(same), -1.0f);
	auto bad = eye(9.0f);
	bad[4].x = std::numeric_limits<float>::quiet_NaN();
	EXPECT_EQ(eye_aspect_ratio(bad), -1.0f);
}

TEST(EyeAspect, BaselineIsAHighQuantileOfTheLastFrames)
{
	OpenEyeBaseline b;
	b.configure(50, 10, 0.8f);
	for (int i = 0; i < 9; ++i)
		b.add(0.30f);
	EXPECT_FALSE(b.ready());
	b.add(0.30f);
	EXPECT_TRUE(b.ready());
	EXPECT_FLOAT_EQ(b.value(), 0.30f);
	// A few closed frames that slipped in do not move the quantile.
	for (int i = 0; i < 5; ++i)
		b.add(0.05f);
	EXPECT_FLOAT_EQ(b.value(), 0.30f);
	// Capacity 50: after 50 frames of a new level only that level is left.
	for (int i = 0; i < 50; ++i)
		b.add(0.22f);
	EXPECT_EQ(b.count(), 50);
	EXPECT_FLOAT_EQ(b.value(), 0.22f);
	// The quantile itself: 0..0.49 in steps of 0.01, 80 % -> 0.39.
	for (int i = 0; i < 50; ++i)
		b.add(0.01f * float(i));
	EXPECT_NEAR(b.value(), 0.39f, 1e-6f);
	b.reset();
	EXPECT_EQ(b.count(), 0);
	EXPECT_FALSE(b.ready());
}

TEST(EyeAspect, ForestAloneUntilTheBaselineIsReady)
{
	EyeOpennessFusion f = configured();
	for (int i = 0; i < 9; ++i) {
		const EyeOpenness o = f.update(0.8f, 0.3f);
		EXPECT_FALSE(o.fused);
		EXPECT_EQ(o.open, 0.8f);
		EXPECT_EQ(o.ear_ratio, 0.0f);
	}
	// The tenth frame completes the baseline; the next one is fused.
	const EyeOpenness o = f.update(0.8f, 0.3f);
	EXPECT_EQ(o.forest_open, 0.8f);
	EXPECT_FALSE(o.fused);
	const EyeOpenness next = f.update(0.8f, 0.3f);
	EXPECT_TRUE(next.fused);
	EXPECT_NEAR(next.ear_ratio, 1.0f, 1e-6f);
	EXPECT_GT(next.open, 0.95f);
	// Without landmarks (no EAR) the forest decides.
	EXPECT_EQ(f.update(0.3f, -1.0f).open, 0.3f);
}

TEST(EyeAspect, GeometryDecidesWhatTheForestOnlyHalfSees)
{
	// The right eye of the blink sequences: the forest is near 0.5 on the
	// closed seam, the lids are shut.
	EyeOpennessFusion f = configured();
	feed(f, 30, 0.79f, 0.28f);
	const EyeOpenness shut = f.update(0.52f, 0.08f);
	EXPECT_TRUE(shut.fused);
	EXPECT_LT(shut.open, 0.1f);
	// Open again.
	EXPECT_GT(f.update(0.79f, 0.28f).open, 0.9f);
	// The same relative drop for a person whose open eyes are narrower.
	EyeOpennessFusion narrow = configured();
	feed(narrow, 30, 0.79f, 0.20f);
	EXPECT_LT(narrow.update(0.52f, 0.057f).open, 0.1f);
	EXPECT_GT(narrow.update(0.79f, 0.20f).open, 0.9f);
}

TEST(EyeAspect, ConfidentForestVetoesOrConfirms)
{
	EyeOpennessFusion f = configured();
	feed(f, 30, 0.9f, 0.30f);
	// Looking down lowers the upper lid (ratio 0.5): a confident forest
	// keeps the eye open.
	EXPECT_GE(f.update(0.98f, 0.15f).open, 0.5f);
	// A hesitant forest with the same lids: closed.
	EXPECT_LT(f.update(0.6f, 0.15f).open, 0.5f);
	// A confident closed forest confirms a closure the landmarks only
	// half follow (ratio 0.8).
	EXPECT_LT(f.update(0.1f, 0.24f).open, 0.5f);
	// A wide open eye overrides a forest that is merely unsure.
	EXPECT_GE(f.update(0.3f, 0.30f).open, 0.5f);
}

TEST(EyeAspect, ClosedFramesStayOutOfTheBaseline)
{
	EyeOpennessFusion f = configured();
	feed(f, 30, 0.9f, 0.30f);
	const float before = f.baseline().value();
	// A long rest with the eyes shut (the eyes-open gesture): every frame
	// stays closed, the baseline does not sink to the closed lids.
	for (int i = 0; i < 300; ++i)
		EXPECT_LT(f.update(0.45f, 0.06f).open, 0.5f) << i;
	EXPECT_FLOAT_EQ(f.baseline().value(), before);
	EXPECT_EQ(f.baseline().count(), 30);
}

TEST(EyeAspect, FaceFoundWithItsEyesShut)
{
	// While the baseline fills, the forest gates it: shut frames it calls
	// closed do not become the open-eye reference.
	EyeOpennessFusion f = configured();
	for (int i = 0; i < 40; ++i)
		EXPECT_EQ(f.update(0.1f, 0.06f).open, 0.1f);
	EXPECT_EQ(f.baseline().count(), 0);
	feed(f, 10, 0.9f, 0.30f);
	EXPECT_TRUE(f.baseline().ready());
	EXPECT_LT(f.update(0.45f, 0.06f).open, 0.5f);
}

TEST(EyeAspect, ResetForgetsThePerson)
{
	EyeOpennessFusion f = configured();
	feed(f, 30, 0.9f, 0.30f);
	f.reset();
	EXPECT_EQ(f.baseline().count(), 0);
	const EyeOpenness o = f.update(0.45f, 0.06f);
	EXPECT_FALSE(o.fused);
	EXPECT_EQ(o.open, 0.45f);
}

TEST(EyeAspect, DisabledIsTheForestAlone)
{
	EyeAspectConfig config;
	config.enabled = false;
	EyeOpennessFusion f = configured(config);
	feed(f, 30, 0.9f, 0.30f);
	const EyeOpenness o = f.update(0.52f, 0.06f);
	EXPECT_FALSE(o.fused);
	EXPECT_EQ(o.open, 0.52f);
}

// An observation whose o_eye is a w x h block of the ROI with the iris
// probability p inside an r x r square of it.
EyeObservation observation(int w, int h, int r, float p, float roi_scale)
{
	EyeObservation obs;
	obs.valid = true;
	obs.roi_width = w + 4;
	obs.roi_height = h + 4;
	obs.roi_scale = roi_scale;
	for (int y = 0; y < h; ++y)
		for (int x = 0; x < w; ++x) {
			const int i = (y + 2) * obs.roi_width + x + 2;
			obs.eye_mask[i] = 1;
			obs.iris_probability_q16[i] = x < r && y < r ? std::uint16_t(p * 65535.0f) : 0;
		}
	// Outside o_eye the map does not count.
	obs.iris_probability_q16[0] = 65535;
	return obs;
}

TEST(EyeAspect, IrisAreaIsTheMassBetweenTheLidsPerSquaredEyeWidth)
{
	// 10 x 10 ROI px of iris at P 1; the eye 20 image px wide at 2 ROI px per
	// image px is 40 ROI px wide: 100 / 1600.
	const auto wide20 = eye(6.0f, 20.0f);
	EXPECT_NEAR(iris_area(observation(40, 16, 10, 1.0f, 2.0f), wide20), 100.0f / 1600.0f, 1e-4f);
	EXPECT_NEAR(iris_area(observation(40, 16, 10, 0.5f, 2.0f), wide20), 50.0f / 1600.0f, 1e-4f);
	// Scale-free: the same eye resampled at 1 ROI px per image px.
	EXPECT_NEAR(iris_area(observation(20, 8, 5, 1.0f, 1.0f), wide20), 25.0f / 400.0f, 1e-4f);
	EyeObservation invalid = observation(40, 16, 10, 1.0f, 2.0f);
	invalid.valid = false;
	EXPECT_EQ(iris_area(invalid, wide20), -1.0f);
	EXPECT_EQ(iris_area(observation(40, 16, 10, 1.0f, 2.0f), eye(6.0f, 0.0f)), -1.0f);
}

// Feeds n open frames with an iris area, both eyes' baselines.
void feed_iris(EyeOpennessFusion &f, int n, float iris)
{
	for (int i = 0; i < n; ++i)
		f.update(0.9f, 0.30f, iris, 1.0f);
}

TEST(EyeAspect, OneIrisGoneAgainstTheOtherClosesAWinkTheLidsDoNotShow)
{
	// The winking eye: the forest unsure, the lids 0.78 of their open EAR,
	// its iris area half of its open one while the other eye's is whole.
	EyeOpennessFusion right = configured(), left = configured();
	feed(right, 30, 0.9f, 0.30f);
	feed_iris(right, 30, 0.06f);
	feed_iris(left, 30, 0.05f);
	EXPECT_NEAR(right.iris_ratio(0.03f), 0.5f, 1e-5f);
	const float relative = iris_relative(right.iris_ratio(0.03f), left.iris_ratio(0.05f));
	EXPECT_EQ(iris_relative(0.5f, 0.0f), -1.0f);
	EXPECT_EQ(iris_relative(-1.0f, 1.0f), -1.0f);
	EXPECT_EQ(iris_relative(0.0f, 1.0f), 0.0f);
	const EyeOpenness without = right.preview(0.55f, 0.78f * 0.30f);
	EXPECT_GT(without.open, 0.5f);
	const EyeOpenness wink = right.update(0.55f, 0.78f * 0.30f, 0.03f, relative);
	EXPECT_TRUE(wink.iris_fused);
	EXPECT_NEAR(wink.iris_relative, 0.5f, 1e-5f);
	EXPECT_NEAR(wink.iris_ratio, 0.5f, 1e-5f);
	EXPECT_LT(wink.open, 0.2f);
	// Looking down: both irises at 0.6 of their open area, relative 1: the
	// iris adds nothing, the lids and the forest decide as before (also
	// when both lids are shut and the landmarks miss it).
	const EyeOpenness down = right.update(0.55f, 0.78f * 0.30f, 0.036f, 1.0f);
	EXPECT_TRUE(down.iris_fused);
	EXPECT_NEAR(down.open, without.open, 1e-6f);
	EXPECT_LT(right.update(0.2f, 0.75f * 0.30f, 0.01f, 1.0f).open, 0.5f);
	// A closed frame stays out of the iris baseline.
	const int before = right.iris_baseline().count();
	right.update(0.3f, 0.5f * 0.30f, 0.001f, 0.02f);
	EXPECT_EQ(right.iris_baseline().count(), before);
}

TEST(EyeAspect, TheOpenEyeOfAWinkKeepsItsIrisAndStaysOpen)
{
	// Seed 12's right wink, the left (open) eye: the landmarks lower its lids
	// with the winking eye's (EAR 0.65 of its open one), the forest is unsure
	// (0.62), its own iris is still 0.8 of its open area while the winking
	// eye's is 0.4: relative 2.
	EyeOpennessFusion left = configured();
	feed(left, 30, 0.9f, 0.30f);
	feed_iris(left, 30, 0.05f);
	const float lids = 0.65f * 0.30f;
	const EyeOpenness without = left.preview(0.62f, lids);
	EXPECT_LT(without.open, 0.5f);
	const EyeOpenness open_eye = left.update(0.62f, lids, 0.8f * 0.05f, 2.0f);
	EXPECT_TRUE(open_eye.iris_open);
	EXPECT_GT(open_eye.open, 0.5f);
	// Not in a blink: both irises mostly gone, this one less (own 0.5,
	// relative 2 again): the own ratio is below iris_open_ratio.
	const EyeOpenness blink = left.update(0.62f, lids, 0.5f * 0.05f, 2.0f);
	EXPECT_FALSE(blink.iris_open);
	EXPECT_NEAR(blink.open, without.open, 1e-6f);
	// Not when the other eye's iris is about as large (relative 1.1): the
	// other eye is not winking.
	const EyeOpenness alike = left.update(0.62f, lids, 0.8f * 0.05f, 1.1f);
	EXPECT_FALSE(alike.iris_open);
	EXPECT_NEAR(alike.open, without.open, 1e-6f);
	// Bounded by the weaker of the two: just above iris_open_ratio the term
	// is small and a confident closed forest stays closed.
	EXPECT_LT(left.update(0.1f, lids, 0.72f * 0.05f, 4.0f).open, 0.5f);
	// iris_open_ratio = 2 leaves it out.
	EyeAspectConfig off;
	off.iris_open_ratio = 2.0f;
	EyeOpennessFusion g = configured(off);
	feed(g, 30, 0.9f, 0.30f);
	feed_iris(g, 30, 0.05f);
	const EyeOpenness no_term = g.update(0.62f, lids, 0.8f * 0.05f, 2.0f);
	EXPECT_FALSE(no_term.iris_open);
	EXPECT_LT(no_term.open, 0.5f);
}

TEST(EyeAspect, IrisTakesNoPartUntilItsBaselineIsReadyOrWhenDisabled)
{
	EyeOpennessFusion f = configured();
	EXPECT_EQ(f.iris_ratio(0.05f), -1.0f);
	feed_iris(f, 9, 0.05f);
	EXPECT_EQ(f.iris_ratio(0.05f), -1.0f);
	feed_iris(f, 1, 0.05f);
	EXPECT_NEAR(f.iris_ratio(0.05f), 1.0f, 1e-5f);
	EXPECT_EQ(f.iris_ratio(-1.0f), -1.0f);
	// No relative figure (the other eye not observed): no iris term.
	const EyeOpenness alone = f.update(0.52f, -1.0f, 0.01f, -1.0f);
	EXPECT_FALSE(alone.iris_fused);
	EXPECT_EQ(alone.open, 0.52f);

	EyeAspectConfig config;
	config.iris_enabled = false;
	EyeOpennessFusion g = configured(config);
	feed_iris(g, 30, 0.05f);
	EXPECT_EQ(g.iris_baseline().count(), 0);
	const EyeOpenness o = g.update(0.52f, -1.0f, 0.01f, 0.2f);
	EXPECT_FALSE(o.iris_fused);
	EXPECT_EQ(o.open, 0.52f);
	// reset() forgets the iris baseline too.
	f.reset();
	EXPECT_EQ(f.iris_baseline().count(), 0);
}

TEST(EyeAspect, ConfigIsChecked)
{
	std::string error;
	EXPECT_TRUE(check_eye_aspect_config(EyeAspectConfig{}, error)) << error;
	EyeAspectConfig c;
	c.closed_ratio = 1.2f;
	EXPECT_FALSE(check_eye_aspect_config(c, error));
	EXPECT_NE(error.find("ear_closed_ratio"), std::string::npos) << error;
	c = {};
	c.baseline_frames = kOpenBaselineCapacity + 1;
	EXPECT_FALSE(check_eye_aspect_config(c, error));
	EXPECT_NE(error.find("ear_baseline_frames"), std::string::npos) << error;
	c = {};
	c.iris_closed_ratio = 1.0f;
	EXPECT_FALSE(check_eye_aspect_config(c, error));
	EXPECT_NE(error.find("iris_closed_ratio"), std::string::npos) << error;
	c = {};
	c.baseline_min_frames = c.baseline_frames + 1;
	EXPECT_FALSE(check_eye_aspect_config(c, error));
	c = {};
	c.iris_open_ratio = 0.0f;
	EXPECT_FALSE(check_eye_aspect_config(c, error));
	EXPECT_NE(error.find("iris_open_ratio"), std::string::npos) << error;
	// The eye stage refuses a bad one.
	EyeStageConfig stage_config;
	stage_config.aspect.closed_ratio = 0.0f;
	auto stage = std::make_unique<EyeStage>();
	EXPECT_FALSE(stage->configure_core(stage_config, nullptr, error));
	EXPECT_NE(error.find("ear_closed_ratio"), std::string::npos) << error;
}

TEST(EyeAspect, NoAllocationPerFrame)
{
	EyeOpennessFusion f = configured();
	EyeAspectConfig big;
	big.baseline_frames = kOpenBaselineCapacity;
	EyeOpennessFusion g = configured(big);
	const auto open = eye(9.0f), shut = eye(1.5f);
	float sink = 0.0f;
	gazed::test::AllocationScope scope;
	for (int i = 0; i < 1000; ++i) {
		const auto &p = i % 40 < 10 ? shut : open;
		sink += f.update(0.7f, eye_aspect_ratio(p)).open;
		sink += g.update(0.7f, eye_aspect_ratio(p), i % 40 < 10 ? 0.01f : 0.05f, 1.0f).open;
		if (i == 500)
			f.reset();
	}
	EXPECT_EQ(scope.count(), 0u);
	EXPECT_GT(sink, 0.0f);
}
