// Live reload's logic (daemon/reload.h, docs/CONTROL.md "Reload"): what a
// re-read config changes (through the real parser), the checks against the
// running daemon, the command line laid over again; and the reconfigure
// entry points with state in flight: a blink closure in progress is
// cancelled, an attention look in progress ends with an end event, the
// pointer calibration is kept while the screen stays.
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "algo/attention.h"
#include "algo/blink_gestures.h"
#include "daemon/attention_events.h"
#include "daemon/blink_switch.h"
#include "daemon/config.h"
#include "daemon/pointer_output.h"
#include "daemon/reload.h"
#include "tests/support/alloc_counter.h"
#include "tests/support/run_command.h"

using namespace gazed;
using gazed::daemon::Config;

namespace {

Config parsed(const std::string &text)
{
	Config c;
	std::string error;
	EXPECT_TRUE(daemon::parse_config(text, "test.toml", c, error)) << error;
	return c;
}

bool has(const std::vector<std::string> &v, const std::string &item)
{
	for (const std::string &s : v)
		if (s == item)
			return true;
	return false;
}

// 30 fps frames: a face 600 mm in front of the camera, its head facing it
// (head source: looking at the default screen) or turned 40 deg away.
algo::FrameResult frame(std::int64_t i, bool at_screen)
{
	algo::FrameResult f;
	f.frame = std::uint64_t(i);
	f.t_ns = 1000000000 + i * 33333334;
	f.face = true;
	f.state = algo::TrackState::Tracked;
	for (algo::EyeResult &eye : f.eyes) {
		eye.observed = eye.valid = true;
		eye.open = 0.9f;
	}
	f.head.valid = true;
	f.head.t_mm = { 0.0, 150.0, 600.0 };
	const double a = at_screen ? 0.0 : 40.0 * M_PI / 180.0;
	// camera_from_head: a turn about y; the face looks along its -z.
	f.head.rotation = { std::cos(a), 0, std::sin(a), 0, 1, 0, -std::sin(a), 0, std::cos(a) };
	return f;
}

algo::AttentionConfig head_rules()
{
	algo::AttentionConfig c;
	c.source = algo::AttentionSource::Head;
	c.eyes_open = false;
	c.min_look_ms = 300;
	c.end_grace_ms = 300;
	c.period_s = 0.0;
	return c;
}

} // namespace

TEST(ReloadChanges, NothingChangedIsNothing)
{
	const Config a = parsed("[blink]\nenabled = true\n");
	const daemon::ReloadChanges c = daemon::compare_configs(a, a);
	EXPECT_FALSE(c.any_live());
	EXPECT_TRUE(c.restart.empty());
	EXPECT_EQ(daemon::live_sections(c), "");
	EXPECT_EQ(daemon::restart_sections(c), "");
}

TEST(ReloadChanges, LiveSectionsAndRestartSectionsAreNamedExactly)
{
	const Config a = parsed("[blink]\nenabled = true\nhold_ms = 400\n[camera]\nwidth = 640\n");
	const Config b = parsed("[blink]\nenabled = true\nhold_ms = 250\n[camera]\nwidth = 320\n"
				"[mqtt]\nport = 1884\n[tracker]\nmin_face_px = 40\nbox_hold_px = 3\n"
				"reframe_iou = 0.6\n");
	const daemon::ReloadChanges c = daemon::compare_configs(a, b);
	EXPECT_TRUE(c.blink);
	EXPECT_FALSE(c.pointer);
	EXPECT_FALSE(c.attention);
	EXPECT_TRUE(c.thresholds);
	EXPECT_EQ(c.live, (std::vector<std::string>{ "[tracker] min_face_px", "[tracker] box_hold_px",
						     "[tracker] reframe_iou", "[blink]" }));
	EXPECT_EQ(c.restart, (std::vector<std::string>{ "[camera]", "[mqtt]" }));
	EXPECT_EQ(daemon::restart_sections(c), "[camera], [mqtt]");
}

TEST(ReloadChanges, ScreenChangesReachThePointerAndAttentionOnlyWhenOn)
{
	const Config off = parsed("");
	const Config moved = parsed("[screen]\ntilt_deg = 10\n");
	daemon::ReloadChanges c = daemon::compare_configs(off, moved);
	EXPECT_TRUE(c.screen);
	EXPECT_FALSE(c.pointer);
	EXPECT_FALSE(c.attention);
	const Config on = parsed("[pointer]\nenabled = true\n[attention]\nenabled = true\n");
	const Config on_moved =
		parsed("[pointer]\nenabled = true\n[attention]\nenabled = true\n[screen]\ntilt_deg = 10\n");
	c = daemon::compare_configs(on, on_moved);
	EXPECT_TRUE(c.pointer);
	EXPECT_TRUE(c.attention);
	EXPECT_TRUE(c.attention_rules);
	// Only the events file: attention changes, its rules do not.
	const Config events = parsed("[pointer]\nenabled = true\n[attention]\nenabled = true\n"
				     "events = \"/tmp/x.jsonl\"\n");
	c = daemon::compare_configs(on, events);
	EXPECT_TRUE(c.attention);
	EXPECT_FALSE(c.attention_rules);
	EXPECT_FALSE(c.pointer);
	// Counting the others in view: applied live, the look rules unchanged.
	const Config alone = parsed("[pointer]\nenabled = true\n[attention]\nenabled = true\n"
				    "count_others = false\n");
	c = daemon::compare_configs(on, alone);
	EXPECT_TRUE(c.attention);
	EXPECT_FALSE(c.attention_rules);
}

TEST(ReloadChanges, ModelsOutputsAndDevicesAreTold)
{
	const Config a = parsed("");
	const Config b = parsed("[eyes]\nclosed_threshold = 0.6\n[output]\nresults = \"/tmp/r.jsonl\"\n"
				"[gpio]\nlevel_line = \"sim:/tmp/l.txt\"\nlevel_field = \"face\"\n");
	const daemon::ReloadChanges c = daemon::compare_configs(a, b);
	EXPECT_TRUE(has(c.restart, "[eyes]"));
	EXPECT_TRUE(has(c.restart, "[output] results"));
	EXPECT_TRUE(c.gpio);
	EXPECT_TRUE(has(c.live, "[gpio]"));
	EXPECT_FALSE(has(c.restart, "[camera]"));
	const Config inits = parsed("[tracker]\nlandmark_inits = 9\n");
	EXPECT_TRUE(has(daemon::compare_configs(a, inits).restart,
			"[tracker] landmark_inits, landmark_init_spread"));
}

TEST(ReloadChanges, TheCommandLineIsLaidOverAgain)
{
	daemon::CommandLineOverrides o;
	o.camera = "replay:/x.gzrec";
	o.no_eyes = true;
	o.loop = true;
	o.log_level = daemon::LogLevel::Debug;
	Config running = parsed("[daemon]\nlog_level = \"warning\"\n");
	o.apply(running);
	Config fresh = parsed("[daemon]\nlog_level = \"error\"\n[blink]\nenabled = true\n");
	o.apply(fresh);
	EXPECT_EQ(fresh.camera, "replay:/x.gzrec");
	EXPECT_FALSE(fresh.eyes.enabled);
	EXPECT_EQ(fresh.log_level, daemon::LogLevel::Debug);
	const daemon::ReloadChanges c = daemon::compare_configs(running, fresh);
	// The options hold: only [blink] changed.
	EXPECT_TRUE(c.restart.empty()) << daemon::restart_sections(c);
	EXPECT_EQ(daemon::live_sections(c), "[blink]");
}

TEST(ReloadChecks, GazeAttentionNeedsTheRunningEyeStage)
{
	Config running = parsed("");
	running.eyes.enabled = false;   // --no-eyes
	Config fresh = parsed("[attention]\nenabled = true\n");   // gaze source, eyes_open
	fresh.source_path = "/etc/gazed.toml";
	fresh.eyes.enabled = false;
	std::string error;
	EXPECT_FALSE(daemon::check_reload(running, fresh, error));
	EXPECT_NE(error.find("/etc/gazed.toml"), std::string::npos) << error;
	EXPECT_NE(error.find("[attention]"), std::string::npos) << error;
	fresh = parsed("[attention]\nenabled = true\nsource = \"head\"\neyes_open = false\n");
	EXPECT_TRUE(daemon::check_reload(running, fresh, error)) << error;
	running.results = "-";
	fresh = parsed("[attention]\nenabled = true\nsource = \"head\"\neyes_open = false\n"
		       "events = \"-\"\n");
	EXPECT_FALSE(daemon::check_reload(running, fresh, error));
	EXPECT_NE(error.find("attention.events"), std::string::npos) << error;
}

// A closure in progress when the settings change never fires; the count
// goes on.
TEST(BlinkReconfigure, AClosureInProgressIsCancelledAndTheCountKept)
{
	algo::BlinkGestureConfig c;
	c.enabled = true;
	c.hold_ms = 400;
	c.refractory_ms = 100;
	algo::BlinkGestures g;
	g.configure(c);
	std::int64_t t = 0;
	auto step = [&](bool closed) {
		algo::GestureInput in;
		in.t_ns = t;
		in.tracking = true;
		in.right_closed = in.left_closed = closed;
		t += 33333333;
		return g.update(in);
	};
	auto run = [&](int frames, bool closed) {
		algo::Gesture fired = algo::Gesture::None;
		std::uint32_t count = 0;
		for (int i = 0; i < frames; ++i) {
			const algo::GestureResult r = step(closed);
			if (r.fired != algo::Gesture::None)
				fired = r.fired;
			count = r.count;
		}
		return std::pair{ fired, count };
	};
	run(30, false);
	EXPECT_EQ(run(18, true).first, algo::Gesture::None);   // 600 ms closed
	auto [fired, count] = run(10, false);
	EXPECT_EQ(fired, algo::Gesture::Blink);
	EXPECT_EQ(count, 1u);
	// Closed 600 ms, the reload in the middle: the reopening fires nothing.
	run(30, false);
	run(9, true);
	c.hold_ms = 250;
	g.reconfigure(c);
	run(9, true);
	std::tie(fired, count) = run(10, false);
	EXPECT_EQ(fired, algo::Gesture::None);
	EXPECT_EQ(count, 1u);
	// The next one is timed by the new hold: 300 ms is enough now.
	run(10, true);
	std::tie(fired, count) = run(10, false);
	EXPECT_EQ(fired, algo::Gesture::Blink);
	EXPECT_EQ(count, 2u);
}

TEST(BlinkReconfigure, TheSwitchTurnsOnAndOff)
{
	daemon::BlinkSwitch sw;
	algo::BlinkGestureConfig c;
	sw.configure(c);
	EXPECT_FALSE(sw.active());
	c.enabled = true;
	sw.reconfigure(c);
	EXPECT_TRUE(sw.active());
	algo::FrameResult r = frame(0, true);
	r.head.valid = true;
	sw.update(r);
	EXPECT_NE(r.gestures.state, algo::GestureState::Off);
	c.enabled = false;
	sw.reconfigure(c);
	EXPECT_FALSE(sw.active());
}

// New rules end the look in progress, with its end; numbering goes on.
TEST(AttentionReconfigure, ALookInProgressEndsAndTheNumberingGoesOn)
{
	algo::Attention a;
	const algo::ScreenGeometry screen;
	a.configure(head_rules(), screen);
	algo::AttentionResult out;
	std::int64_t i = 0;
	for (; i < 20; ++i)
		a.update(frame(i, true), out);
	ASSERT_TRUE(out.active);
	EXPECT_EQ(out.look, 1u);
	const algo::FrameResult last = frame(i - 1, true);
	algo::AttentionConfig rules = head_rules();
	rules.margin_mm = 10.0;
	ASSERT_TRUE(a.reconfigure(rules, screen, last.t_ns, last.frame, out));
	EXPECT_TRUE(out.ended);
	EXPECT_EQ(out.look, 1u);
	EXPECT_EQ(out.start_frame, 0u);
	EXPECT_EQ(out.end_frame, last.frame);
	EXPECT_EQ(out.end_t_ns, last.t_ns);
	EXPECT_NEAR(out.duration_ms, double(last.t_ns - frame(0, true).t_ns) * 1e-6, 1e-6);
	EXPECT_EQ(out.total_looks, 1u);
	// Still looking: a new look, number 2, after min_look_ms under the new rules.
	bool started = false;
	for (int k = 0; k < 20; ++k, ++i) {
		a.update(frame(i, true), out);
		started = started || out.started;
	}
	EXPECT_TRUE(started);
	EXPECT_EQ(out.look, 2u);
	// Nothing active: nothing to end.
	for (int k = 0; k < 20; ++k, ++i)
		a.update(frame(i, false), out);
	ASSERT_FALSE(out.active);
	EXPECT_FALSE(a.reconfigure(rules, screen, frame(i, false).t_ns, std::uint64_t(i), out));
	EXPECT_FALSE(out.ended);
	EXPECT_EQ(out.total_looks, 2u);
}

TEST(AttentionReconfigure, TheDaemonWritesTheEndAndKeepsALookWhenTheRulesStay)
{
	const std::string dir = test::make_temp_dir();
	daemon::AttentionSettings s;
	s.enabled = true;
	s.algo = head_rules();
	s.events = dir + "/a.jsonl";
	s.mqtt = false;
	const algo::ScreenGeometry screen;
	daemon::AttentionEvents events;
	std::string error;
	ASSERT_TRUE(events.open(s, screen, nullptr, error)) << error;
	std::int64_t i = 0;
	for (; i < 20; ++i) {
		algo::FrameResult f = frame(i, true);
		events.update(f);
	}
	// Only the file changes: the look goes on, no end, later events go there.
	daemon::AttentionSettings moved = s;
	moved.events = dir + "/b.jsonl";
	ASSERT_TRUE(events.reconfigure(moved, screen, nullptr, error)) << error;
	std::string a = test::read_file(dir + "/a.jsonl");
	EXPECT_NE(a.find("attention_start"), std::string::npos) << a;
	EXPECT_EQ(a.find("attention_end"), std::string::npos) << a;
	// A file that cannot be opened: refused, nothing changes.
	daemon::AttentionSettings bad = moved;
	bad.events = dir + "/no/such/dir/c.jsonl";
	EXPECT_FALSE(events.reconfigure(bad, screen, nullptr, error));
	EXPECT_NE(error.find("attention.events"), std::string::npos) << error;
	// New rules: the look ends now, its end in b.jsonl.
	daemon::AttentionSettings stricter = moved;
	stricter.algo.min_look_ms = 1000;
	ASSERT_TRUE(events.reconfigure(stricter, screen, nullptr, error)) << error;
	const std::string b = test::read_file(dir + "/b.jsonl");
	EXPECT_NE(b.find("\"type\":\"attention_end\",\"look\":1"), std::string::npos) << b;
	EXPECT_NE(b.find("\"frame\":19"), std::string::npos) << b;
	// Off: closed.
	daemon::AttentionSettings off = stricter;
	off.enabled = false;
	ASSERT_TRUE(events.reconfigure(off, screen, nullptr, error));
	EXPECT_FALSE(events.active());
	std::filesystem::remove_all(dir);
}

TEST(PointerReconfigure, TheCalibrationStaysWhileTheScreenDoes)
{
	const std::string dir = test::make_temp_dir();
	algo::PointerFit fit;
	fit.valid = true;
	fit.source = algo::PointerSource::Head;
	fit.targets = 5;
	fit.yaw = { 0.01, 1.02, 0.0 };
	std::string error;
	const std::string file = dir + "/p.calibration";
	ASSERT_TRUE(daemon::PointerOutput::save_fit(file, fit, error)) << error;
	daemon::PointerSettings s;
	s.enabled = true;
	s.pointer.source = algo::PointerSource::Head;
	s.calibration_file = file;
	algo::ScreenGeometry screen;
	daemon::PointerOutput pointer;
	ASSERT_TRUE(pointer.configure(s, screen, error)) << error;
	ASSERT_TRUE(pointer.fit().valid);
	// The file goes; a change that keeps the screen keeps the fit in use.
	std::filesystem::remove(file);
	s.pointer.dwell_s = 0.8;
	ASSERT_TRUE(pointer.reconfigure(s, screen, error)) << error;
	EXPECT_TRUE(pointer.fit().valid);
	EXPECT_DOUBLE_EQ(pointer.fit().yaw[1], 1.02);
	// A calibration running is cancelled by new settings.
	pointer.start_calibration();
	algo::FrameResult f = frame(0, true);
	pointer.update(f, 0);
	ASSERT_EQ(pointer.calibration_status().state, algo::CalibrationState::Running);
	s.pointer.dwell_s = 0.5;
	ASSERT_TRUE(pointer.reconfigure(s, screen, error)) << error;
	EXPECT_NE(pointer.calibration_status().state, algo::CalibrationState::Running);
	EXPECT_TRUE(pointer.fit().valid);
	// Another screen: the fit is dropped (and no file to load).
	screen.width_mm = 600.0;
	ASSERT_TRUE(pointer.reconfigure(s, screen, error)) << error;
	EXPECT_FALSE(pointer.fit().valid);
	// A bad calibrate_field: refused, nothing changed.
	s.calibrate_field = "no.such.field";
	s.enabled = false;
	EXPECT_FALSE(pointer.reconfigure(s, screen, error));
	EXPECT_NE(error.find("pointer.calibrate_field"), std::string::npos) << error;
	EXPECT_TRUE(pointer.enabled());
	// A bad drift_field: the same.
	s.calibrate_field.clear();
	s.drift_field = "gesture.nothing";
	EXPECT_FALSE(pointer.reconfigure(s, screen, error));
	EXPECT_NE(error.find("pointer.drift_field"), std::string::npos) << error;
	EXPECT_NE(error.find("gesture.nothing"), std::string::npos) << error;
	EXPECT_TRUE(pointer.enabled());
	std::filesystem::remove_all(dir);
}

// Reconfiguring may allocate; the frames after it must not (the steady-state
// rule, docs/ARCHITECTURE.md), for the three modes' per-frame steps.
TEST(ReloadAllocations, FramesAfterAReconfigureAllocateNothing)
{
	const std::string dir = test::make_temp_dir();
	std::string error;
	daemon::AttentionSettings as;
	as.enabled = true;
	as.algo = head_rules();
	as.algo.period_s = 1.0;
	as.events = dir + "/a.jsonl";
	as.mqtt = false;
	const algo::ScreenGeometry screen;
	daemon::AttentionEvents attention;
	ASSERT_TRUE(attention.open(as, screen, nullptr, error)) << error;
	algo::BlinkGestureConfig bc;
	bc.enabled = true;
	daemon::BlinkSwitch blink;
	blink.configure(bc);
	daemon::PointerSettings ps;
	ps.enabled = true;
	ps.pointer.source = algo::PointerSource::Head;
	daemon::PointerOutput pointer;
	ASSERT_TRUE(pointer.configure(ps, screen, error)) << error;

	std::int64_t i = 0;
	auto frames = [&](int n) {
		std::uint64_t allocations = 0;
		for (int k = 0; k < n; ++k, ++i) {
			algo::FrameResult f = frame(i, (i / 30) % 2 == 0);
			test::AllocationScope scope;
			blink.update(f);
			pointer.update(f, 0);
			attention.update(f);
			allocations += scope.count();
		}
		return allocations;
	};
	EXPECT_EQ(frames(100), 0u);
	// Mid-look: new rules for all three, then more frames.
	as.algo.min_look_ms = 200;
	as.events = dir + "/b.jsonl";
	ASSERT_TRUE(attention.reconfigure(as, screen, nullptr, error)) << error;
	bc.hold_ms = 300;
	blink.reconfigure(bc);
	ps.pointer.dwell_s = 0.5;
	ASSERT_TRUE(pointer.reconfigure(ps, screen, error)) << error;
	EXPECT_EQ(frames(200), 0u);
	EXPECT_NE(test::read_file(dir + "/b.jsonl").find("attention_start"), std::string::npos);
	std::filesystem::remove_all(dir);
}
