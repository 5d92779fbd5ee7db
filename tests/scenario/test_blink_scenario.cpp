// The blink switch end to end (ctest label "scenario"): semi-synthetic
// sequences with scripted blinks, winks, double blinks and face-lost
// segments (gazed-make-sequence on Debian's Grace Hopper photo, made at test
// time in the build dir), the real gazed binary replaying them with [blink]
// on, the GPIO pulse line on the simulated backend (edges with monotonic
// times) and the results JSON, compared with the ground-truth file.
// Each TEST is its own ctest entry (tests/scenario_blink.cmake). Skipped (77)
// when the photo, the dlib model or the tools are missing.
#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

namespace {

const char *kPhoto = "/usr/share/matplotlib/mpl-data/sample_data/grace_hopper.jpg";

std::string dir() { return std::string(GAZED_BINARY_DIR) + "/test_blink_scenario"; }

void skip_unless_ready()
{
	if (!std::filesystem::exists(kPhoto) || !std::filesystem::exists(GAZED_MAKE_SEQUENCE) ||
	    !std::filesystem::exists(GAZED_DLIB_LANDMARK_MODEL)) {
		std::printf("skipped: %s, %s or the dlib model missing\n", kPhoto, GAZED_MAKE_SEQUENCE);
		std::exit(77);
	}
}

std::vector<std::string> read_lines(const std::string &path)
{
	std::vector<std::string> lines;
	std::ifstream in(path);
	for (std::string l; std::getline(in, l);)
		lines.push_back(l);
	return lines;
}

long long json_int(const std::string &line, const std::string &key, std::size_t from = 0)
{
	const std::size_t p = line.find("\"" + key + "\":", from);
	return p == std::string::npos ? -1 : std::atoll(line.c_str() + p + key.size() + 3);
}

std::string json_string(const std::string &line, const std::string &key, std::size_t from = 0)
{
	std::size_t p = line.find("\"" + key + "\":\"", from);
	if (p == std::string::npos)
		return "";
	p += key.size() + 4;
	return line.substr(p, line.find('"', p) - p);
}

// The sequence once per build dir and gazed-make-sequence build (it is
// deterministic; about 10 s to make): remade when the scenario or the tool
// changed.
std::string make_sequence(const std::string &name, const std::string &scenario)
{
	std::filesystem::create_directories(dir());
	const std::string out = dir() + "/" + name + ".gzrec";
	const std::string script = dir() + "/" + name + ".scenario";
	const std::string key = scenario + " | tool " +
				std::to_string(std::filesystem::last_write_time(GAZED_MAKE_SEQUENCE)
						       .time_since_epoch()
						       .count());
	std::string old;
	if (std::filesystem::exists(script))
		std::getline(std::ifstream(script), old);
	if (old == key && std::filesystem::exists(out + ".truth.jsonl"))
		return out;
	const std::string cmd = std::string(GAZED_TOOL_EMULATOR) + GAZED_MAKE_SEQUENCE + " --photo " +
				kPhoto + " --out " + out + " --fps 30 --seed 5 --scenario '" + scenario +
				"' > " + dir() + "/" + name + ".make.log 2>&1";
	EXPECT_EQ(std::system(cmd.c_str()), 0) << cmd;
	std::ofstream(script) << key << "\n";
	return out;
}

struct Truth {
	std::string event;          // blink_deliberate, blink_ordinary, wink_left, ... face_lost
	long long start_ns, end_ns; // first and last frame labelled with it
};

// Labelled segments of the truth file, in order.
std::vector<Truth> truth_segments(const std::string &path)
{
	std::vector<Truth> out;
	const auto lines = read_lines(path);
	const char *events[] = { "blink_deliberate", "blink_ordinary", "wink_left", "wink_right",
				 "double_blink", "face_lost" };
	std::vector<bool> was(6, false);
	for (std::size_t i = 1; i < lines.size(); ++i) {
		const std::string &l = lines[i];
		const long long t = json_int(l, "t_ns");
		const std::size_t ev = l.find("\"events\":[");
		const std::string list = l.substr(ev, l.find(']', ev) - ev);
		for (int e = 0; e < 6; ++e) {
			const bool on = list.find(std::string("\"") + events[e] + "\"") != std::string::npos;
			if (on && !was[e])
				out.push_back({ events[e], t, t });
			if (on)
				for (auto it = out.rbegin(); it != out.rend(); ++it)
					if (it->event == events[e]) {
						it->end_ns = t;
						break;
					}
			was[e] = on;
		}
	}
	return out;
}

struct Fired {
	std::string gesture;
	long long t_ns;
	long long frame;
};

struct GazedRun {
	std::vector<Fired> fired;        // from the results JSON
	std::vector<long long> rises;    // GPIO pulse starts (monotonic ns)
	std::vector<long long> processed_ns;   // from the log, per fired gesture
	std::vector<long long> arrival_ns;
	int exit_code = -1;
	int frames = 0;
	// How the eye stage's closed flags follow the truth, per eye.
	int eye_frames = 0, right_agree = 0, left_agree = 0, truth_both_closed = 0,
	    seen_both_closed = 0;
};

GazedRun run_gazed(const std::string &name, const std::string &recording, const std::string &blink_keys,
	      const std::string &pulse_field, const std::string &gazed_args = "")
{
	GazedRun run;
	const std::string base = dir() + "/" + name;
	const std::string config = base + ".toml", pulse = base + ".pulse.txt",
			  results = base + ".results.jsonl", log = base + ".log";
	std::filesystem::remove(pulse);
	std::ofstream(config) << "[blink]\nenabled = true\n" << blink_keys << "\n[gpio]\npulse_line = \"sim:"
			      << pulse << "\"\npulse_field = \"" << pulse_field
			      << "\"\npulse_width_ms = 20\npulse_min_interval_ms = 0\n";
	const std::string cmd = std::string(GAZED_TOOL_EMULATOR) + GAZED_BIN + " --config " + config +
				" --camera replay:" + recording + " " + gazed_args + " --results " + results + " > " + log +
				" 2>&1";
	const int rc = std::system(cmd.c_str());
	run.exit_code = WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;

	const auto res = read_lines(results);
	const auto truth = read_lines(recording + ".truth.jsonl");
	run.frames = int(res.size());
	for (std::size_t i = 0; i < res.size(); ++i) {
		const std::string &l = res[i];
		const std::size_t g = l.find("\"gestures\":{");
		const std::string fired = g == std::string::npos ? "" : json_string(l, "fired", g);
		if (!fired.empty() && fired != "none")
			run.fired.push_back({ fired, json_int(l, "t_ns"), json_int(l, "frame") });
		if (i + 1 >= truth.size())
			continue;
		const std::string &t = truth[i + 1];
		const std::size_t er = l.find("\"eyes\":{");
		if (t.find("\"face\":true") == std::string::npos || er == std::string::npos)
			continue;
		auto closed = [](const std::string &s, const char *eye) {
			const std::size_t at = s.find(std::string("\"") + eye + "\":{");
			return at != std::string::npos && s.find("\"closed\":true", at) < s.find('}', at);
		};
		const bool tr = closed(t, "right"), tl = closed(t, "left");
		const bool rr = closed(l.substr(er), "right"), rl = closed(l.substr(er), "left");
		++run.eye_frames;
		run.right_agree += tr == rr;
		run.left_agree += tl == rl;
		run.truth_both_closed += tr && tl;
		run.seen_both_closed += rr && rl;
	}
	for (const std::string &l : read_lines(pulse)) {
		long long t = 0;
		int level = 0;
		if (std::sscanf(l.c_str(), "%lld %d", &t, &level) == 2 && level == 1)
			run.rises.push_back(t);
	}
	for (const std::string &l : read_lines(log)) {
		const std::size_t p = l.find("arrival_ns ");
		if (l.find("blink: gesture") == std::string::npos || p == std::string::npos)
			continue;
		long long arrival = 0, processed = 0;
		if (std::sscanf(l.c_str() + p, "arrival_ns %lld processed_ns %lld", &arrival,
				&processed) == 2) {
			run.arrival_ns.push_back(arrival);
			run.processed_ns.push_back(processed);
		}
	}
	std::printf("%s: %d frames, exit %d; eye stage vs truth on %d frames: right closed flag "
		    "agrees %.1f %%, left %.1f %%; both closed: truth %d frames, seen %d\n",
		    name.c_str(), run.frames, run.exit_code, run.eye_frames,
		    run.eye_frames ? 100.0 * run.right_agree / run.eye_frames : 0.0,
		    run.eye_frames ? 100.0 * run.left_agree / run.eye_frames : 0.0,
		    run.truth_both_closed, run.seen_both_closed);
	for (const Fired &f : run.fired)
		std::printf("  fired %s at frame %lld (t %.3f s)\n", f.gesture.c_str(), f.frame,
			    double(f.t_ns) * 1e-9);
	std::printf("  %zu GPIO pulses\n", run.rises.size());
	return run;
}

// The truth segment a fired gesture belongs to: it fires when the eyes have
// reopened, up to flicker_frames + 1 frames after the labelled segment ends.
bool matches(const Fired &f, const Truth &t)
{
	return f.t_ns >= t.start_ns && f.t_ns <= t.end_ns + 200000000LL;
}

int count(const std::vector<Fired> &fired, const std::string &g)
{
	return int(std::count_if(fired.begin(), fired.end(), [&](const Fired &f) { return f.gesture == g; }));
}

} // namespace

// Three deliberate blinks (600 ms), with ordinary blinks between them: exactly
// three "blink" gestures, each during its deliberate blink's reopening, and
// exactly three GPIO pulses, each at most 5 ms after the completing frame's
// result (and the figure from the frame's arrival printed).
TEST(BlinkScenario, DeliberateBlinksTriggerOnceEach)
{
	skip_unless_ready();
	const std::string rec = make_sequence(
		"deliberate", "fixate x=0 y=0 z=0 dur=1.2; blink dur=0.6; fixate dur=0.9; blink dur=0.2; "
			      "fixate dur=0.9; blink dur=0.6; fixate dur=1.2; blink dur=0.15; fixate dur=0.9; "
			      "blink dur=0.7; fixate dur=1.2");
	const GazedRun run = run_gazed("deliberate", rec, "", "gesture.blink");
	ASSERT_EQ(run.exit_code, 0);
	std::vector<Truth> deliberate;
	for (const Truth &t : truth_segments(rec + ".truth.jsonl"))
		if (t.event == "blink_deliberate")
			deliberate.push_back(t);
	ASSERT_EQ(deliberate.size(), 3u);
	EXPECT_EQ(count(run.fired, "blink"), 3);
	EXPECT_EQ(run.fired.size(), 3u) << "nothing but the three blinks";
	for (std::size_t i = 0; i < std::min(run.fired.size(), deliberate.size()); ++i)
		EXPECT_TRUE(matches(run.fired[i], deliberate[i])) << "gesture " << i;
	EXPECT_EQ(run.rises.size(), 3u) << "one pulse per deliberate blink";
	for (std::size_t i = 0; i < std::min(run.rises.size(), run.processed_ns.size()); ++i) {
		const double after_result = double(run.rises[i] - run.processed_ns[i]) * 1e-6;
		const double after_arrival = double(run.rises[i] - run.arrival_ns[i]) * 1e-6;
		std::printf("  pulse %zu: %.3f ms after the result, %.3f ms after the frame arrived\n", i,
			    after_result, after_arrival);
		EXPECT_LE(after_result, 5.0);
	}
}

// Ordinary blinks (100..300 ms, 1 s apart), a blank face-lost segment and the
// face sliding out and back: no gesture of any kind with every gesture on,
// and no pulse on "gesture.any".
TEST(BlinkScenario, OrdinaryBlinksAndLostFaceNeverTrigger)
{
	skip_unless_ready();
	const std::string rec = make_sequence(
		"ordinary", "fixate x=0 y=0 z=0 dur=1.2; blink dur=0.1; fixate dur=1; blink dur=0.2; "
			    "fixate dur=1; blink dur=0.3; fixate dur=1; blink dur=0.15; fixate dur=1; "
			    "blink dur=0.25; fixate dur=1; lost blank dur=0.6; fixate dur=1; "
			    "blink dur=0.2; fixate dur=1; lost out dur=1.2; fixate dur=1; blink dur=0.3; "
			    "fixate dur=1");
	const GazedRun run = run_gazed("ordinary", rec,
				  "wink = true\ndouble_blink = true\neyes_open = true\n", "gesture.any");
	ASSERT_EQ(run.exit_code, 0);
	int ordinary = 0, lost = 0;
	for (const Truth &t : truth_segments(rec + ".truth.jsonl")) {
		ordinary += t.event == "blink_ordinary";
		lost += t.event == "face_lost";
	}
	EXPECT_EQ(ordinary, 7);
	EXPECT_EQ(lost, 2);
	EXPECT_EQ(run.fired.size(), 0u) << "false triggers";
	EXPECT_EQ(run.rises.size(), 0u) << "false pulses";
	// The sequence does exercise the eye stage: closures are seen.
	EXPECT_GT(run.eye_frames, run.frames / 2);
}

// A left wink, a right wink, a double blink and a deliberate blink, each its
// own gesture, in that order, nothing else.
TEST(BlinkScenario, WinksAndDoubleBlinksToldApart)
{
	skip_unless_ready();
	const std::string rec = make_sequence(
		"gestures", "fixate x=0 y=0 z=0 dur=1.2; wink left dur=0.6; fixate dur=1.2; "
			    "wink right dur=0.6; fixate dur=1.2; double_blink dur=0.15 gap=0.12; "
			    "fixate dur=1.2; blink dur=0.6; fixate dur=1.2");
	const GazedRun run = run_gazed("gestures", rec, "wink = true\ndouble_blink = true\n", "gesture.any");
	ASSERT_EQ(run.exit_code, 0);
	std::vector<Truth> expected;
	for (const Truth &t : truth_segments(rec + ".truth.jsonl"))
		if (t.event != "blink_ordinary" && t.event != "face_lost")
			expected.push_back(t);
	ASSERT_EQ(expected.size(), 4u);
	const char *names[] = { "wink_left", "wink_right", "double_blink", "blink" };
	ASSERT_EQ(run.fired.size(), 4u);
	for (int i = 0; i < 4; ++i) {
		EXPECT_EQ(run.fired[i].gesture, names[i]) << "gesture " << i;
		EXPECT_TRUE(matches(run.fired[i], expected[i])) << "gesture " << i;
	}
	EXPECT_EQ(run.rises.size(), 4u);
}

// The real daemon's output latency on whatever gestures it detects in the
// gestures sequence (pulse on "gesture.any"), replayed at its frame rate as a
// camera delivers it (--realtime: the loop never waits for the face
// verifier, as with a live camera): each GPIO edge (sim: line,
// CLOCK_MONOTONIC) at most 5 ms after the completing frame's result, and at
// most one frame period plus 5 ms after that frame arrived (issue 5). Which
// gestures a paced run detects can vary between runs (the verifier's boxes
// land on other frames); the other blink tests replay as fast as possible
// and are deterministic.
TEST(BlinkScenario, GestureToGpioEdgeLatency)
{
	skip_unless_ready();
	const std::string rec = make_sequence(
		"gestures", "fixate x=0 y=0 z=0 dur=1.2; wink left dur=0.6; fixate dur=1.2; "
			    "wink right dur=0.6; fixate dur=1.2; double_blink dur=0.15 gap=0.12; "
			    "fixate dur=1.2; blink dur=0.6; fixate dur=1.2");
	const GazedRun run =
		run_gazed("latency", rec, "wink = true\ndouble_blink = true\n", "gesture.any", "--realtime");
	ASSERT_EQ(run.exit_code, 0);
	ASSERT_FALSE(run.fired.empty()) << "no gesture detected: nothing to measure";
	ASSERT_EQ(run.rises.size(), run.fired.size()) << "one pulse per gesture";
	ASSERT_EQ(run.processed_ns.size(), run.fired.size()) << "one log line per gesture";
	for (std::size_t i = 0; i < run.rises.size(); ++i) {
		const double after_result = double(run.rises[i] - run.processed_ns[i]) * 1e-6;
		const double after_arrival = double(run.rises[i] - run.arrival_ns[i]) * 1e-6;
		std::printf("  %s: GPIO edge %.3f ms after the result, %.3f ms after the frame arrived "
			    "(frame period 33.3 ms)\n",
			    run.fired[i].gesture.c_str(), after_result, after_arrival);
		EXPECT_GE(after_result, 0.0);
		EXPECT_LE(after_result, 5.0);
		EXPECT_LE(after_arrival, 1000.0 / 30.0 + 5.0) << run.fired[i].gesture;
	}
}
