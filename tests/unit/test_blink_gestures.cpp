// The blink switch's logic (algo/blink_gestures.h) on synthetic per-frame eye
// states at 30 and 60 fps: exactly once per deliberate blink, ordinary blinks
// ignored, flicker bridged, a lost face cancels, refractory, and blinks, winks,
// double blinks and the eyes-open gesture told apart.
#include <cmath>
#include <cstdint>
#include <vector>

#include <gtest/gtest.h>

#include "algo/blink_gestures.h"
#include "tests/support/alloc_counter.h"

using gazed::algo::BlinkGestureConfig;
using gazed::algo::BlinkGestures;
using gazed::algo::Gesture;
using gazed::algo::GestureInput;
using gazed::algo::GestureResult;
using gazed::algo::GestureState;

namespace {

// A scripted run: segments of eye states, each lasting ms, sampled at fps.
struct Segment {
	double ms;
	bool right_closed;
	bool left_closed;
	bool tracking = true;
};

struct Fired {
	Gesture gesture;
	std::int64_t t_ns;
	float duration_ms;
};

Segment open(double ms) { return { ms, false, false }; }
Segment shut(double ms) { return { ms, true, true }; }
Segment right_shut(double ms) { return { ms, true, false }; }
Segment left_shut(double ms) { return { ms, false, true }; }
Segment lost(double ms) { return { ms, false, false, false }; }
// Exactly n frames, whatever the fps.
Segment frames(int n, double fps, bool closed) { return { (n - 0.5) * 1000.0 / fps, closed, closed }; }

class Runner {
public:
	Runner(BlinkGestureConfig config, double fps) : fps_(fps) { detector_.configure(config); }

	// Frames at t = k / fps; a segment covers the frames whose time falls in it.
	std::vector<Fired> run(const std::vector<Segment> &segments)
	{
		std::vector<Fired> fired;
		double segment_end = t_ms_;
		for (const Segment &s : segments) {
			segment_end += s.ms;
			while (frame_ms() < segment_end) {
				GestureInput in;
				in.t_ns = std::llround(frame_ms() * 1e6);
				in.tracking = s.tracking;
				in.right_closed = s.tracking && s.right_closed;
				in.left_closed = s.tracking && s.left_closed;
				last_ = detector_.update(in);
				results_.push_back(last_);
				if (last_.fired != Gesture::None)
					fired.push_back({ last_.fired, in.t_ns, last_.duration_ms });
				++frame_;
			}
		}
		t_ms_ = segment_end;
		return fired;
	}
	const std::vector<GestureResult> &results() const { return results_; }
	double frame_ms() const { return double(frame_) * 1000.0 / fps_; }

private:
	BlinkGestures detector_;
	double fps_;
	std::int64_t frame_ = 0;
	double t_ms_ = 0.0;
	GestureResult last_;
	std::vector<GestureResult> results_;
};

BlinkGestureConfig all_on()
{
	BlinkGestureConfig c;
	c.enabled = true;
	c.blink = c.wink = c.double_blink = c.eyes_open = true;
	return c;
}

int count(const std::vector<Fired> &fired, Gesture g)
{
	int n = 0;
	for (const Fired &f : fired)
		n += f.gesture == g;
	return n;
}

class AtFps : public ::testing::TestWithParam<double> {};

} // namespace

TEST_P(AtFps, DeliberateBlinkFiresOnceOnReopening)
{
	const double fps = GetParam();
	Runner run(all_on(), fps);
	const auto fired = run.run({ open(1000), shut(600), open(1500) });
	ASSERT_EQ(fired.size(), 1u);
	EXPECT_EQ(fired[0].gesture, Gesture::Blink);
	// The reopening is confirmed flicker_frames frames after the first open
	// one (the default: 2).
	ASSERT_EQ(all_on().flicker_frames, 2);
	const double first_open_ms = std::ceil(1600.0 * fps / 1000.0 - 1e-9) * 1000.0 / fps;
	EXPECT_NEAR(double(fired[0].t_ns) * 1e-6, first_open_ms + 2 * 1000.0 / fps, 0.01);
	EXPECT_NEAR(fired[0].duration_ms, 600.0, 1000.0 / fps + 0.01);
}

TEST_P(AtFps, SeveralDeliberateBlinksEachOnce)
{
	Runner run(all_on(), GetParam());
	std::vector<Segment> script = { open(1000) };
	for (int i = 0; i < 10; ++i) {
		script.push_back(shut(400 + 100 * (i % 5)));   // 400 .. 800 ms
		script.push_back(open(1200));
	}
	const auto fired = run.run(script);
	EXPECT_EQ(count(fired, Gesture::Blink), 10);
	EXPECT_EQ(fired.size(), 10u);
}

TEST_P(AtFps, OrdinaryBlinksNeverFire)
{
	// Blinks of 100 .. 350 ms, 1.5 s apart (no double blink), every gesture on.
	Runner run(all_on(), GetParam());
	std::vector<Segment> script = { open(1000) };
	for (int i = 0; i < 40; ++i) {
		script.push_back(shut(100 + 50 * (i % 6)));
		script.push_back(open(1500));
	}
	EXPECT_TRUE(run.run(script).empty());
}

TEST_P(AtFps, TooLongClosureNeverFiresABlink)
{
	BlinkGestureConfig c = all_on();
	c.eyes_open = false;
	Runner run(c, GetParam());
	EXPECT_TRUE(run.run({ open(1000), shut(2500), open(2000) }).empty());
	bool too_long = false;
	for (const GestureResult &r : run.results())
		too_long |= r.state == GestureState::TooLong;
	EXPECT_TRUE(too_long);
}

TEST_P(AtFps, OneFrameOpenFlickerIsBridged)
{
	const double fps = GetParam();
	// 300 ms shut, one open frame, 300 ms shut: one 600 ms blink ...
	Runner run(all_on(), fps);
	auto fired = run.run({ open(1000), shut(300), frames(1, fps, false), shut(300), open(1500) });
	ASSERT_EQ(fired.size(), 1u);
	EXPECT_EQ(fired[0].gesture, Gesture::Blink);
	// ... and without the tolerance, two short closures (a double blink here,
	// they are within its window) but no deliberate blink.
	BlinkGestureConfig strict = all_on();
	strict.flicker_frames = 0;
	Runner strict_run(strict, fps);
	fired = strict_run.run({ open(1000), shut(300), frames(1, fps, false), shut(300), open(1500) });
	EXPECT_EQ(count(fired, Gesture::Blink), 0);
}

TEST_P(AtFps, LostFaceMidGestureCancels)
{
	const double fps = GetParam();
	Runner run(all_on(), fps);
	// Closed, one lost frame, closed on: no blink.
	auto fired = run.run({ open(1000), shut(300), lost(1000.0 / fps), shut(400), open(1500) });
	EXPECT_TRUE(fired.empty());
	// Lost while closed and found again with the eyes shut: its start is unknown.
	fired = run.run({ shut(200), lost(500), shut(500), open(1500) });
	EXPECT_TRUE(fired.empty());
	// A wink with the face lost in the middle.
	fired = run.run({ right_shut(300), lost(100), right_shut(300), open(1500) });
	EXPECT_TRUE(fired.empty());
	// A long lost segment alone never fires, and a blink afterwards still does.
	fired = run.run({ lost(3000), open(500), shut(500), open(1500) });
	ASSERT_EQ(fired.size(), 1u);
	EXPECT_EQ(fired[0].gesture, Gesture::Blink);
}

TEST_P(AtFps, RefractoryPeriod)
{
	BlinkGestureConfig c = all_on();
	c.refractory_ms = 1000;
	Runner run(c, GetParam());
	// The second blink starts 300 ms after the first fired: ignored.
	auto fired = run.run({ open(1000), shut(500), open(300), shut(500), open(2000) });
	EXPECT_EQ(fired.size(), 1u);
	// 1.2 s later: counted.
	fired = run.run({ shut(500), open(1200), shut(500), open(2000) });
	EXPECT_EQ(fired.size(), 2u);
}

TEST_P(AtFps, WinksAreTheirOwnGestures)
{
	const double fps = GetParam();
	Runner run(all_on(), fps);
	auto fired = run.run({ open(1000), right_shut(500), open(1500), left_shut(600), open(1500),
			       shut(500), open(1500) });
	ASSERT_EQ(fired.size(), 3u);
	EXPECT_EQ(fired[0].gesture, Gesture::WinkRight);
	EXPECT_EQ(fired[1].gesture, Gesture::WinkLeft);
	EXPECT_EQ(fired[2].gesture, Gesture::Blink);
	// Each wink showed armed (gesture.armed) once held for wink_hold_ms, as the blink did.
	int armed_runs = 0;
	for (std::size_t i = 1; i < run.results().size(); ++i)
		armed_runs += run.results()[i].state == GestureState::Armed &&
			      run.results()[i - 1].state != GestureState::Armed;
	EXPECT_EQ(armed_runs, 3);
	// A short one-eyed closure is nothing; winks off: nothing.
	fired = run.run({ left_shut(200), open(1500) });
	EXPECT_TRUE(fired.empty());
	BlinkGestureConfig no_wink = all_on();
	no_wink.wink = false;
	Runner run2(no_wink, fps);
	EXPECT_TRUE(run2.run({ open(1000), right_shut(500), open(1500) }).empty());
	// One closed frame of the open eye during a wink: still the wink.
	Runner run3(all_on(), fps);
	fired = run3.run({ open(1000), left_shut(200), frames(1, fps, true), left_shut(300),
			   open(1500) });
	ASSERT_EQ(fired.size(), 1u);
	EXPECT_EQ(fired[0].gesture, Gesture::WinkLeft);
}

TEST_P(AtFps, OpenEyeFlickeringClosedMoreThanOnceInAWinkIsStillTheWink)
{
	// Seed 12 of tools/eval-blink-seeds.sh: the landmarks lower both lids in
	// a wink, and the open eye was seen closed on two single frames of it.
	// Segments of whole frames, their boundaries half a frame off the frames.
	const double fps = GetParam();
	const double period = 1000.0 / fps;
	const auto n = [&](int frames, bool right, bool left) {
		return Segment{ frames * period, right, left };
	};
	const int f = int(std::lround(fps / 30.0));   // frames per 33 ms
	const auto wink = [&](int open_eye_closed_frames) {
		return std::vector<Segment>{ { 1000.0 - 0.5 * period, false, false },
					     n(4 * f, true, false),
					     n(open_eye_closed_frames, true, true),
					     n(6 * f, true, false),
					     n(open_eye_closed_frames, true, true),
					     n(4 * f, true, false),
					     n(45 * f, false, false) };
	};
	Runner run(all_on(), fps);
	auto fired = run.run(wink(1));
	ASSERT_EQ(fired.size(), 1u);
	EXPECT_EQ(fired[0].gesture, Gesture::WinkRight);
	EXPECT_GT(fired[0].duration_ms, 450.0f);
	// Longer than a flicker (3 frames) twice: the other eye closed too, no
	// pattern.
	Runner run2(all_on(), fps);
	EXPECT_TRUE(run2.run(wink(3)).empty());
	// Winks off: nothing.
	BlinkGestureConfig no_wink = all_on();
	no_wink.wink = false;
	Runner run3(no_wink, fps);
	EXPECT_TRUE(run3.run(wink(1)).empty());
}

TEST_P(AtFps, DoubleBlinkToldApartFromBlinks)
{
	const double fps = GetParam();
	Runner run(all_on(), fps);
	// Two 150 ms blinks 150 ms apart: one double blink, no blink.
	auto fired = run.run({ open(1000), shut(150), open(150), shut(150), open(1500) });
	ASSERT_EQ(fired.size(), 1u);
	EXPECT_EQ(fired[0].gesture, Gesture::DoubleBlink);
	// Two ordinary blinks further apart than the window: nothing.
	fired = run.run({ shut(150), open(800), shut(150), open(1500) });
	EXPECT_TRUE(fired.empty());
	// An ordinary blink followed by a deliberate one: a blink, not a double.
	fired = run.run({ shut(150), open(200), shut(500), open(1500) });
	ASSERT_EQ(fired.size(), 1u);
	EXPECT_EQ(fired[0].gesture, Gesture::Blink);
	// A triple blink: the double fires once, the third falls in the refractory period.
	fired = run.run({ shut(120), open(120), shut(120), open(120), shut(120), open(1500) });
	ASSERT_EQ(fired.size(), 1u);
	EXPECT_EQ(fired[0].gesture, Gesture::DoubleBlink);
	// Double blinks off: the same pair fires nothing.
	BlinkGestureConfig c = all_on();
	c.double_blink = false;
	Runner run2(c, fps);
	EXPECT_TRUE(run2.run({ open(1000), shut(150), open(150), shut(150), open(1500) }).empty());
}

TEST_P(AtFps, EyesOpenAfterRest)
{
	const double fps = GetParam();
	BlinkGestureConfig c = all_on();
	Runner run(c, fps);
	// Resting closed 4 s, then opening for good: eyes_open once, 500 ms after.
	auto fired = run.run({ open(1000), shut(4000), open(2000) });
	ASSERT_EQ(fired.size(), 1u);
	EXPECT_EQ(fired[0].gesture, Gesture::EyesOpen);
	EXPECT_NEAR(fired[0].duration_ms, 500.0, 1000.0 / fps + 0.01);
	// Opening only briefly (a glance, closed again): nothing.
	fired = run.run({ shut(4000), open(300), shut(1000) });
	EXPECT_TRUE(fired.empty());
	// A short rest (2.5 s, past blink.max_ms, short of the rest time): nothing.
	Runner run2(c, fps);
	fired = run2.run({ open(1000), shut(2500), open(2000) });
	EXPECT_TRUE(fired.empty());
}

TEST_P(AtFps, PressLastsPressMs)
{
	const double fps = GetParam();
	BlinkGestureConfig c = all_on();
	c.press_ms = 100;
	Runner run(c, fps);
	run.run({ open(1000), shut(500), open(1500) });
	int pressed = 0, first = -1;
	for (std::size_t i = 0; i < run.results().size(); ++i) {
		if (run.results()[i].pressed == Gesture::Blink) {
			if (first < 0)
				first = int(i);
			++pressed;
		}
	}
	ASSERT_GE(first, 0);
	EXPECT_EQ(run.results()[first].fired, Gesture::Blink);
	// The frames in [fire, fire + 100 ms).
	EXPECT_EQ(pressed, int(std::ceil(100.0 * fps / 1000.0 - 1e-9)));
	EXPECT_EQ(run.results().back().count, 1u);
}

INSTANTIATE_TEST_SUITE_P(Fps, AtFps, ::testing::Values(30.0, 60.0),
			 [](const auto &info) { return std::to_string(int(info.param)) + "fps"; });

TEST(BlinkGestures, DisabledDoesNothing)
{
	BlinkGestureConfig c = all_on();
	c.enabled = false;
	Runner run(c, 30.0);
	EXPECT_TRUE(run.run({ open(1000), shut(500), open(1500) }).empty());
	EXPECT_EQ(run.results().back().state, GestureState::Off);
}

TEST(BlinkGestures, UpdateAllocatesNothing)
{
	BlinkGestures detector;
	detector.configure(all_on());
	gazed::algo::FrameResult result;
	result.face = true;
	result.state = gazed::algo::TrackState::Tracked;
	result.head.valid = true;
	result.eyes[0].observed = result.eyes[1].observed = true;
	int fired = 0;
	gazed::test::AllocationScope scope;
	for (int i = 0; i < 3000; ++i) {
		result.t_ns = std::int64_t(i) * 33333333;
		const bool closed = i % 60 >= 40 && i % 60 < 55;   // 500 ms shut every 2 s
		result.eyes[0].closed = result.eyes[1].closed = closed;
		detector.update(result);
		fired += result.gestures.fired == Gesture::Blink;
	}
	EXPECT_EQ(scope.count(), 0u);
	EXPECT_EQ(fired, 50);
}
