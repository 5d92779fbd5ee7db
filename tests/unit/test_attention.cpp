// Kiosk attention logic (algo/attention.h) on scripted FrameResults: min look
// time, a blink inside the grace, a lost face, period counts, the head source,
// the margin; and the [attention] config through the real parser.
#include <cmath>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "algo/attention.h"
#include "daemon/config.h"
#include "daemon/result_fields.h"

using namespace gazed::algo;

namespace {

constexpr std::int64_t kFrameNs = 33333334;   // 30 fps, rounded up: 15 frames reach 500 ms

enum class Kind { Screen, Away, Blink, Lost, Margin, Outside };

// One frame at index i: face 600 mm in front of the camera, looking at the
// default screen's centre (Screen), 40 deg to the side (Away), with both
// eyes closed (Blink), no face (Lost), 30 mm below the screen's bottom edge
// (Margin), 200 mm below it (Outside).
FrameResult frame(std::int64_t i, Kind kind)
{
	FrameResult f;
	f.frame = std::uint64_t(i);
	f.t_ns = 1000000000 + i * kFrameNs;
	if (kind == Kind::Lost)
		return f;
	f.face = true;
	f.state = TrackState::Tracked;
	for (EyeResult &eye : f.eyes) {
		eye.observed = true;
		eye.valid = true;
		eye.open = kind == Kind::Blink ? 0.1f : 0.9f;
		eye.closed = kind == Kind::Blink;
	}
	f.gaze.valid = true;
	f.gaze.origin_mm = { 0.0, 0.0, 600.0 };
	ScreenGeometry screen;
	std::array<double, 3> target = screen.centre_mm;
	if (kind == Kind::Margin)
		target[1] = screen.centre_mm[1] + 0.5 * screen.height_mm + 30.0;
	if (kind == Kind::Outside)
		target[1] = screen.centre_mm[1] + 0.5 * screen.height_mm + 200.0;
	std::array<double, 3> d = { target[0] - f.gaze.origin_mm[0], target[1] - f.gaze.origin_mm[1],
				    target[2] - f.gaze.origin_mm[2] };
	if (kind == Kind::Away)
		d = { std::sin(40.0 * M_PI / 180.0), 0.0, -std::cos(40.0 * M_PI / 180.0) };
	const double n = std::sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
	f.gaze.dir = { d[0] / n, d[1] / n, d[2] / n };
	// A head facing the camera: camera_from_head = identity (face along -z).
	f.head.valid = true;
	f.head.t_mm = { 0.0, 0.0, 600.0 };
	f.head.rotation = { 1, 0, 0, 0, 1, 0, 0, 0, 1 };
	return f;
}

struct Trace {
	std::vector<AttentionResult> out;
	std::vector<std::int64_t> t;
};

// Feeds segments of (kind, frames) through a fresh Attention.
Trace run(const AttentionConfig &config, const std::vector<std::pair<Kind, int>> &segments,
	const ScreenGeometry &screen = {})
{
	Attention attention;
	attention.configure(config, screen);
	Trace r;
	std::int64_t i = 0;
	for (const auto &[kind, n] : segments) {
		for (int k = 0; k < n; ++k, ++i) {
			const FrameResult f = frame(i, kind);
			AttentionResult a;
			attention.update(f, a);
			r.out.push_back(a);
			r.t.push_back(f.t_ns);
		}
	}
	return r;
}

std::vector<int> frames_where(const Trace &r, bool AttentionResult::*flag)
{
	std::vector<int> v;
	for (std::size_t i = 0; i < r.out.size(); ++i)
		if (r.out[i].*flag)
			v.push_back(int(i));
	return v;
}

AttentionConfig base()
{
	AttentionConfig c;
	c.min_look_ms = 500;
	c.end_grace_ms = 400;
	c.period_s = 0.0;
	return c;
}

} // namespace

TEST(Attention, FrameConditions)
{
	Attention attention;
	attention.configure(base(), ScreenGeometry{});
	ScreenPoint p;
	EXPECT_TRUE(attention.looking(frame(0, Kind::Screen), p));
	EXPECT_TRUE(p.inside);
	EXPECT_NEAR(p.x_mm, 260.0, 1e-6);
	EXPECT_NEAR(p.y_mm, 145.0, 1e-6);
	EXPECT_FALSE(attention.looking(frame(0, Kind::Away), p));
	EXPECT_FALSE(attention.looking(frame(0, Kind::Blink), p));
	EXPECT_FALSE(attention.looking(frame(0, Kind::Lost), p));
	EXPECT_TRUE(attention.looking(frame(0, Kind::Margin), p));   // 30 mm out, margin 50
	EXPECT_FALSE(p.inside);
	EXPECT_FALSE(attention.looking(frame(0, Kind::Outside), p));
	FrameResult one_eye = frame(0, Kind::Screen);
	one_eye.eyes[kEyeLeft].observed = false;
	EXPECT_FALSE(attention.looking(one_eye, p));
	FrameResult no_gaze = frame(0, Kind::Screen);
	no_gaze.gaze.valid = false;
	EXPECT_FALSE(attention.looking(no_gaze, p));
}

TEST(Attention, ShortLookIsNoLookAndStartCarriesTheFirstFrame)
{
	// 12 frames = 367 ms < 500: nothing; then 30 frames: confirmed at the
	// 16th looking frame (15 * 33.3 = 500 ms after the first).
	const Trace r = run(base(), { { Kind::Away, 5 }, { Kind::Screen, 12 }, { Kind::Away, 20 },
				   { Kind::Screen, 30 }, { Kind::Away, 20 } });
	const std::vector<int> starts = frames_where(r, &AttentionResult::started);
	ASSERT_EQ(starts.size(), 1u);
	const int first = 5 + 12 + 20;
	EXPECT_EQ(starts[0], first + 15);
	EXPECT_EQ(r.out[starts[0]].start_t_ns, r.t[first]);
	EXPECT_EQ(r.out[starts[0]].look, 1u);
	EXPECT_FALSE(r.out[starts[0] - 1].active);
	EXPECT_TRUE(r.out[starts[0]].active);
	// End: the first away frame, reported when 400 ms of away have passed.
	const std::vector<int> ends = frames_where(r, &AttentionResult::ended);
	ASSERT_EQ(ends.size(), 1u);
	const int away = first + 30;
	EXPECT_EQ(ends[0], away + 12);   // 12 * 33.3 = 400 ms
	EXPECT_EQ(r.out[ends[0]].end_t_ns, r.t[away]);
	EXPECT_NEAR(r.out[ends[0]].duration_ms, 30 * kFrameNs * 1e-6, 1e-6);
	EXPECT_FALSE(r.out[ends[0]].active);
}

TEST(Attention, BlinkInsideTheGraceDoesNotEndALook)
{
	const Trace r = run(base(), { { Kind::Screen, 30 }, { Kind::Blink, 6 }, { Kind::Screen, 30 },
				   { Kind::Away, 20 } });
	EXPECT_EQ(frames_where(r, &AttentionResult::started).size(), 1u);
	const std::vector<int> ends = frames_where(r, &AttentionResult::ended);
	ASSERT_EQ(ends.size(), 1u);
	EXPECT_EQ(r.out[ends[0]].end_t_ns, r.t[66]);
	EXPECT_NEAR(r.out[ends[0]].duration_ms, 66 * kFrameNs * 1e-6, 1e-6);
	for (int i = 15; i < 66 + 12; ++i)
		EXPECT_TRUE(r.out[i].active) << i;
	// Closed eyes are not looking, even inside the look.
	EXPECT_FALSE(r.out[32].looking);
}

TEST(Attention, LongerClosureThanTheGraceEndsTheLook)
{
	const Trace r = run(base(), { { Kind::Screen, 30 }, { Kind::Blink, 20 }, { Kind::Screen, 30 },
				   { Kind::Away, 20 } });
	EXPECT_EQ(frames_where(r, &AttentionResult::started).size(), 2u);
	const std::vector<int> ends = frames_where(r, &AttentionResult::ended);
	ASSERT_EQ(ends.size(), 2u);
	EXPECT_EQ(r.out[ends[0]].end_t_ns, r.t[30]);
}

TEST(Attention, LostFaceEndsALookAfterTheGrace)
{
	const Trace r = run(base(), { { Kind::Screen, 30 }, { Kind::Lost, 3 }, { Kind::Screen, 10 },
				   { Kind::Lost, 30 } });
	EXPECT_EQ(frames_where(r, &AttentionResult::started).size(), 1u);   // 3 lost frames bridged
	const std::vector<int> ends = frames_where(r, &AttentionResult::ended);
	ASSERT_EQ(ends.size(), 1u);
	EXPECT_EQ(r.out[ends[0]].end_t_ns, r.t[43]);
	EXPECT_EQ(ends[0], 43 + 12);
}

TEST(Attention, PeriodCounts)
{
	AttentionConfig c = base();
	c.period_s = 2.0;   // 60 frames
	// 0..59: look 30 frames (starts at 15), away; 60..119: look 40 frames from 70.
	const Trace r = run(c, { { Kind::Screen, 30 }, { Kind::Away, 40 }, { Kind::Screen, 40 },
			       { Kind::Away, 80 } });
	const std::vector<int> counts = frames_where(r, &AttentionResult::counts);
	ASSERT_EQ(counts.size(), 3u);
	const AttentionResult &p1 = r.out[counts[0]];
	EXPECT_EQ(counts[0], 60);
	EXPECT_EQ(p1.period_start_t_ns, r.t[0]);
	EXPECT_EQ(p1.period_end_t_ns, r.t[60]);
	EXPECT_EQ(p1.period_started, 1u);
	EXPECT_EQ(p1.period_ended, 1u);
	EXPECT_NEAR(p1.period_dwell_ms, 30 * kFrameNs * 1e-6, 1e-3);
	EXPECT_FALSE(p1.active);
	// Second period 60..120: the look 70..109 started (at 85) and ended (at 122,
	// after the period): started 1, ended 0, dwell 40 frames, active at its end.
	const AttentionResult &p2 = r.out[counts[1]];
	EXPECT_EQ(counts[1], 120);
	EXPECT_EQ(p2.period_started, 1u);
	EXPECT_EQ(p2.period_ended, 0u);
	EXPECT_NEAR(p2.period_dwell_ms, 40 * kFrameNs * 1e-6, 1e-3);
	EXPECT_TRUE(p2.active);
	EXPECT_EQ(p2.total_looks, 2u);
	const AttentionResult &p3 = r.out[counts[2]];
	EXPECT_EQ(p3.period_ended, 1u);
	EXPECT_NEAR(p3.period_dwell_ms, 0.0, 1e-3);
	EXPECT_NEAR(p3.total_dwell_ms, 70 * kFrameNs * 1e-6, 1e-3);
}

TEST(Attention, HeadSourceUsesTheHeadsForwardRay)
{
	AttentionConfig c = base();
	c.source = AttentionSource::Head;
	// The head faces the camera (hits 0,0,0); a screen reaching up to the
	// camera contains that point, the default one (top edge 20 mm below) only
	// with the margin.
	ScreenGeometry screen;
	screen.centre_mm = { 0.0, 100.0, 0.0 };
	Attention attention;
	attention.configure(c, screen);
	ScreenPoint p;
	FrameResult f = frame(0, Kind::Away);    // gaze away: ignored by the head source
	EXPECT_TRUE(attention.looking(f, p));
	EXPECT_TRUE(p.inside);
	f.gaze.valid = false;
	EXPECT_TRUE(attention.looking(f, p));
	// Head turned 40 deg about y: off the screen.
	const double a = 40.0 * M_PI / 180.0;
	f.head.rotation = { std::cos(a), 0, std::sin(a), 0, 1, 0, -std::sin(a), 0, std::cos(a) };
	EXPECT_FALSE(attention.looking(f, p));
	f.head.rotation = { 1, 0, 0, 0, 1, 0, 0, 0, 1 };
	f.head.valid = false;
	EXPECT_FALSE(attention.looking(f, p));
	// Closed eyes count unless eyes_open = false.
	FrameResult closed = frame(0, Kind::Blink);
	EXPECT_FALSE(attention.looking(closed, p));
	c.eyes_open = false;
	attention.configure(c, screen);
	EXPECT_TRUE(attention.looking(closed, p));
}

TEST(Attention, ConfigThroughTheParser)
{
	using gazed::daemon::Config;
	Config config;
	std::string error;
	ASSERT_TRUE(gazed::daemon::parse_config(
		"[attention]\nenabled = true\nsource = \"head\"\nmargin_mm = 80.0\n"
		"min_look_ms = 700\nend_grace_ms = 300\nperiod_s = 10.0\nevents = \"/tmp/x.jsonl\"\n"
		"mqtt = false\neyes_open = false\ncount_others = false\n",
		"a.toml", config, error))
		<< error;
	EXPECT_TRUE(config.attention.enabled);
	EXPECT_EQ(config.attention.algo.source, AttentionSource::Head);
	EXPECT_EQ(config.attention.algo.margin_mm, 80.0);
	EXPECT_EQ(config.attention.algo.min_look_ms, 700);
	EXPECT_EQ(config.attention.algo.end_grace_ms, 300);
	EXPECT_EQ(config.attention.algo.period_s, 10.0);
	EXPECT_FALSE(config.attention.algo.eyes_open);
	EXPECT_EQ(config.attention.events, "/tmp/x.jsonl");
	EXPECT_FALSE(config.attention.mqtt);
	EXPECT_FALSE(config.attention.count_others);
	EXPECT_TRUE(gazed::daemon::Config{}.attention.count_others);

	Config bad;
	EXPECT_FALSE(gazed::daemon::parse_config("[attention]\nsource = \"nose\"\n", "b.toml", bad, error));
	EXPECT_NE(error.find("attention.source"), std::string::npos) << error;
	EXPECT_NE(error.find("b.toml:2"), std::string::npos) << error;
	EXPECT_FALSE(gazed::daemon::parse_config("[attention]\nmin_look_ms = -1\n", "b.toml", bad, error));
	EXPECT_NE(error.find("attention.min_look_ms"), std::string::npos) << error;
	EXPECT_FALSE(gazed::daemon::parse_config("[attention]\nmargin_mm = \"x\"\n", "b.toml", bad, error));
	EXPECT_NE(error.find("attention.margin_mm"), std::string::npos) << error;
	// The gaze source needs the eye stage.
	EXPECT_FALSE(gazed::daemon::parse_config(
		"[eyes]\nenabled = false\n[attention]\nenabled = true\n", "c.toml", bad, error));
	EXPECT_NE(error.find("attention"), std::string::npos) << error;
	EXPECT_NE(error.find("eyes.enabled"), std::string::npos) << error;
	EXPECT_FALSE(gazed::daemon::parse_config("[attention]\nbogus = 1\n", "b.toml", bad, error));
	EXPECT_NE(error.find("known keys in [attention]"), std::string::npos) << error;
}

TEST(Attention, ResultFields)
{
	using namespace gazed::daemon;
	ResultField field;
	ASSERT_TRUE(parse_result_field("attention.active", field));
	FrameResult f;
	bool valid = false;
	EXPECT_EQ(result_field_value(f, field, valid), 0.0);
	f.attention.enabled = true;
	f.attention.active = true;
	EXPECT_EQ(result_field_value(f, field, valid), 1.0);
	EXPECT_TRUE(valid);
	ASSERT_TRUE(parse_result_field("attention.looking", field));
	EXPECT_EQ(result_field_value(f, field, valid), 0.0);
	ASSERT_TRUE(parse_result_field("attention.screen_x", field));
	result_field_value(f, field, valid);
	EXPECT_FALSE(valid);
}
