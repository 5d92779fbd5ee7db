// Shared by the attention scenario and MQTT tests: a gazed-make-sequence
// recording with looks at the screen and away, its ground truth turned into
// attention events by the same algo::Attention the daemon runs, and the
// daemon's event lines read back.
#pragma once

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <string>
#include <vector>

#include "algo/attention.h"
#include "algo/frame_result.h"

namespace gazed::test {

inline const char *kAttentionPhoto = "/usr/share/matplotlib/mpl-data/sample_data/grace_hopper.jpg";

// Camera on the screen's top edge (the default [screen]); the face about 0.56 m
// away and 78 mm above the camera (the photo's fitted pose). Looks at the
// screen are at points in its upper part (gazing further down, the renderer's
// lids hide the pupil centre and the truth calls the eye closed); looks away are 40 deg to the
// side (the gaze ray meets the screen plane ~0.4 m beside it). The head
// source has no look away here: our head pose does not follow the
// renderer's head motion as it is scripted (with the former plane warp a
// scripted 18.5 deg yaw read as -4..+1 deg; with the depth warp the yaw
// slope is 0.36-0.38, docs/POINTER.md), so its looks end only at lost faces.
inline const char *kAttentionScript =
	"fixate x=0 y=70 z=0 dur=2.0; "           // look 1
	"blink dur=0.2; "                         // a blink inside look 1
	"fixate dur=1.0; "
	"saccade yaw=40 pitch=0 dur=0.05; "       // gaze away
	"fixate dur=1.5; "
	"saccade x=60 y=50 z=0 dur=0.05; "        // look 2
	"fixate dur=1.5; "
	"lost blank dur=1.0; "                    // the face is lost: the look ends
	"fixate x=0 y=70 z=0 dur=2.0; "           // look 3
	"lost blank dur=0.6; "                    // lost again
	"fixate x=0 y=70 z=0 dur=1.5; "           // look 4

	"saccade yaw=-40 pitch=0 dur=0.05; "      // gaze away again
	"fixate dur=1.0; "
	"lost blank dur=0.7";

struct TruthFrame {
	std::uint64_t frame = 0;
	std::int64_t t_ns = 0;
	bool face = false;
	bool closed[2] = { false, false };             // kEyeRight, kEyeLeft
	std::array<double, 3> gaze[2]{};
	std::array<double, 3> centre[2]{};
	double yaw = 0, pitch = 0, roll = 0;
	std::array<double, 3> head_t{};
};

struct Truth {
	double focal_px = 0;
	double photo_yaw = 0, photo_pitch = 0, photo_roll = 0;
	std::array<double, 3> photo_t{};
	std::vector<TruthFrame> frames;
};

// The number after "key": (or the numbers of "key":[a,b,c]) from pos on.
inline bool json_numbers(const std::string &line, const std::string &key, std::size_t from,
			 double *out, int n)
{
	std::size_t p = line.find("\"" + key + "\":", from);
	if (p == std::string::npos)
		return false;
	p += key.size() + 3;
	for (int i = 0; i < n; ++i) {
		while (p < line.size() && (line[p] == '[' || line[p] == ' ' || line[p] == ','))
			++p;
		char *end = nullptr;
		out[i] = std::strtod(line.c_str() + p, &end);
		if (end == line.c_str() + p)
			return false;
		p = std::size_t(end - line.c_str());
	}
	return true;
}

inline bool json_bool(const std::string &line, const std::string &key, std::size_t from, bool &v)
{
	std::size_t p = line.find("\"" + key + "\":", from);
	if (p == std::string::npos)
		return false;
	v = line.compare(p + key.size() + 3, 4, "true") == 0;
	return true;
}

inline bool read_truth(const std::string &path, Truth &truth, std::string &error)
{
	std::ifstream in(path);
	std::string line;
	if (!std::getline(in, line) || line.find("\"header\":true") == std::string::npos) {
		error = path + ": no header";
		return false;
	}
	const std::size_t ph = line.find("\"photo_head\"");
	double v[3];
	if (!json_numbers(line, "focal_px", 0, &truth.focal_px, 1) || ph == std::string::npos ||
	    !json_numbers(line, "yaw_deg", ph, &truth.photo_yaw, 1) ||
	    !json_numbers(line, "pitch_deg", ph, &truth.photo_pitch, 1) ||
	    !json_numbers(line, "roll_deg", ph, &truth.photo_roll, 1) || !json_numbers(line, "t_mm", ph, v, 3)) {
		error = path + ": bad header";
		return false;
	}
	truth.photo_t = { v[0], v[1], v[2] };
	while (std::getline(in, line)) {
		TruthFrame f;
		double x;
		if (!json_numbers(line, "frame", 0, &x, 1)) {
			error = path + ": a line without frame";
			return false;
		}
		f.frame = std::uint64_t(x);
		json_numbers(line, "t_ns", 0, &x, 1);
		f.t_ns = std::int64_t(std::llround(x));
		json_bool(line, "face", 0, f.face);
		if (f.face) {
			const std::size_t head = line.find("\"head\":{");
			const std::size_t eye_at[2] = { line.find("\"right\":{"), line.find("\"left\":{") };
			if (head == std::string::npos || eye_at[0] == std::string::npos ||
			    eye_at[1] == std::string::npos) {
				error = path + ": frame " + std::to_string(f.frame) + " without head or eyes";
				return false;
			}
			json_numbers(line, "yaw_deg", head, &f.yaw, 1);
			json_numbers(line, "pitch_deg", head, &f.pitch, 1);
			json_numbers(line, "roll_deg", head, &f.roll, 1);
			json_numbers(line, "t_mm", head, v, 3);
			f.head_t = { v[0], v[1], v[2] };
			for (int e = 0; e < 2; ++e) {
				json_numbers(line, "gaze", eye_at[e], v, 3);
				f.gaze[e] = { v[0], v[1], v[2] };
				json_numbers(line, "eyeball_centre_mm", eye_at[e], v, 3);
				f.centre[e] = { v[0], v[1], v[2] };
				// Closed lids (openness < 0.2), as the eye-close detector
				// means it; the truth's "closed" also counts a pupil
				// hidden by open lids (a gaze far aside or down).
				double openness = 1.0;
				json_numbers(line, "openness", eye_at[e], &openness, 1);
				f.closed[e] = openness < 0.2;
			}
		}
		truth.frames.push_back(f);
	}
	return !truth.frames.empty();
}

// camera_from_head from the angles algo/head_pose.cpp reports (pitch =
// asin r21, yaw = atan2(r20, r22), roll = atan2(-r01, r11)): Rz(roll) Rx(pitch) Ry(-yaw).
inline std::array<double, 9> head_rotation(double yaw_deg, double pitch_deg, double roll_deg)
{
	const double y = -yaw_deg * M_PI / 180, p = pitch_deg * M_PI / 180, r = roll_deg * M_PI / 180;
	const double ry[9] = { std::cos(y), 0, std::sin(y), 0, 1, 0, -std::sin(y), 0, std::cos(y) };
	const double rx[9] = { 1, 0, 0, 0, std::cos(p), -std::sin(p), 0, std::sin(p), std::cos(p) };
	const double rz[9] = { std::cos(r), -std::sin(r), 0, std::sin(r), std::cos(r), 0, 0, 0, 1 };
	auto mul = [](const double *a, const double *b, double *c) {
		for (int i = 0; i < 3; ++i)
			for (int j = 0; j < 3; ++j)
				c[i * 3 + j] = a[i * 3] * b[j] + a[i * 3 + 1] * b[3 + j] + a[i * 3 + 2] * b[6 + j];
	};
	double t[9], out[9];
	mul(rx, ry, t);
	mul(rz, t, out);
	std::array<double, 9> result;
	for (int i = 0; i < 9; ++i)
		result[i] = out[i];
	return result;
}

// The truth frame as the FrameResult a perfect pipeline would give.
inline algo::FrameResult truth_result(const TruthFrame &t)
{
	algo::FrameResult f;
	f.frame = t.frame;
	f.t_ns = t.t_ns;
	f.face = t.face;
	if (!t.face)
		return f;
	f.state = algo::TrackState::Tracked;
	std::array<double, 3> sum{};
	for (int e = 0; e < 2; ++e) {
		algo::EyeResult &eye = f.eyes[e];
		eye.observed = true;
		eye.valid = true;
		eye.closed = t.closed[e];
		eye.open = t.closed[e] ? 0.0f : 1.0f;
		eye.gaze = t.gaze[e];
		for (int i = 0; i < 3; ++i) {
			sum[i] += t.gaze[e][i];
			f.gaze.origin_mm[i] += 0.5 * t.centre[e][i];
		}
	}
	const double n = std::sqrt(sum[0] * sum[0] + sum[1] * sum[1] + sum[2] * sum[2]);
	f.gaze.valid = true;
	f.gaze.dir = { sum[0] / n, sum[1] / n, sum[2] / n };
	f.head.valid = true;
	f.head.yaw_deg = t.yaw;
	f.head.pitch_deg = t.pitch;
	f.head.roll_deg = t.roll;
	f.head.t_mm = t.head_t;
	f.head.rotation = head_rotation(t.yaw, t.pitch, t.roll);
	return f;
}

struct Look {
	long long start_frame = -1;            // first looking frame
	long long end_frame = -1;              // first not-looking frame, -1: never ended
};

// The looks algo::Attention finds in the truth.
inline std::vector<Look> truth_looks(const Truth &truth, const algo::AttentionConfig &config,
				     const algo::ScreenGeometry &screen, std::vector<bool> *looking = nullptr)
{
	algo::Attention attention;
	attention.configure(config, screen);
	std::vector<Look> looks;
	for (const TruthFrame &t : truth.frames) {
		const algo::FrameResult f = truth_result(t);
		algo::AttentionResult a;
		attention.update(f, a);
		if (looking)
			looking->push_back(a.looking);
		if (a.started)
			looks.push_back({ (long long)a.start_frame, -1 });
		if (a.ended && !looks.empty())
			looks.back().end_frame = (long long)a.end_frame;
	}
	return looks;
}

// The looks in a JSON Lines event file the daemon wrote.
inline std::vector<Look> event_looks(const std::string &path, int *lines = nullptr)
{
	std::ifstream in(path);
	std::vector<Look> looks;
	int n = 0;
	for (std::string line; std::getline(in, line); ++n) {
		double f = -1;
		if (line.find("\"type\":\"attention_start\"") != std::string::npos &&
		    json_numbers(line, "frame", 0, &f, 1))
			looks.push_back({ (long long)f, -1 });
		if (line.find("\"type\":\"attention_end\"") != std::string::npos &&
		    json_numbers(line, "frame", 0, &f, 1) && !looks.empty())
			looks.back().end_frame = (long long)f;
	}
	if (lines)
		*lines = n;
	return looks;
}

inline std::string describe(const std::vector<Look> &looks)
{
	std::string s;
	for (const Look &l : looks)
		s += "[" + std::to_string(l.start_frame) + "," + std::to_string(l.end_frame) + ") ";
	return s;
}

// A screen for the head source: centred where the photo's head ray meets the
// camera plane, 120 mm wide (with the 30 mm margin: 90 mm either side), tall.
inline algo::ScreenGeometry head_screen(const Truth &truth)
{
	const std::array<double, 9> r = head_rotation(truth.photo_yaw, truth.photo_pitch, truth.photo_roll);
	const std::array<double, 3> d = { -r[2], -r[5], -r[8] };
	const double s = -truth.photo_t[2] / d[2];
	algo::ScreenGeometry screen;
	screen.centre_mm = { truth.photo_t[0] + s * d[0], truth.photo_t[1] + s * d[1], 0.0 };
	screen.width_mm = 120.0;
	screen.height_mm = 400.0;
	return screen;
}

inline algo::AttentionConfig scenario_config(algo::AttentionSource source)
{
	algo::AttentionConfig a;
	a.source = source;
	a.margin_mm = source == algo::AttentionSource::Head ? 30.0 : 50.0;
	a.min_look_ms = 500;
	a.end_grace_ms = 400;
	a.period_s = 5.0;
	return a;
}

// A gazed config with [screen] and [attention]; extra is more TOML (sections).
inline void write_attention_config(const std::string &path, const algo::AttentionConfig &a,
				   const algo::ScreenGeometry &screen, const std::string &events,
				   const std::string &extra)
{
	std::ofstream toml(path);
	toml << "[screen]\nwidth_mm = " << screen.width_mm << "\nheight_mm = " << screen.height_mm
	     << "\ncentre_mm = [" << screen.centre_mm[0] << ", " << screen.centre_mm[1] << ", "
	     << screen.centre_mm[2] << "]\n"
	     << "[attention]\nenabled = true\nsource = \""
	     << (a.source == algo::AttentionSource::Head ? "head" : "gaze") << "\"\nmargin_mm = " << a.margin_mm
	     << "\nmin_look_ms = " << a.min_look_ms << "\nend_grace_ms = " << a.end_grace_ms
	     << "\nperiod_s = " << a.period_s << "\nevents = \"" << events << "\"\n"
	     << extra;
}

// Makes the recording (once per directory): false when the tool or the
// photo is missing (the caller skips).
inline bool make_attention_sequence(const std::string &dir, std::string &rec, std::string &truth,
				    std::string &error)
{
	const std::string tool = std::string(GAZED_BINARY_DIR) + "/tools/gazed-make-sequence";
	if (!std::filesystem::exists(kAttentionPhoto) || !std::filesystem::exists(tool) ||
	    !std::filesystem::exists(GAZED_DLIB_LANDMARK_MODEL)) {
		error = std::string(kAttentionPhoto) + ", the dlib model or " + tool + " missing";
		return false;
	}
	std::filesystem::create_directories(dir);
	// Named by the script, made once: the scenario and MQTT tests share it.
	const std::string name = "/attention_" + std::to_string(std::hash<std::string>{}(kAttentionScript) % 1000000);
	rec = dir + name + ".gzrec";
	truth = dir + name + ".truth.jsonl";
	if (std::filesystem::exists(rec) && std::filesystem::exists(truth) &&
	    std::filesystem::file_size(truth) > 0)
		return true;
	const std::string cmd = std::string(GAZED_TOOL_EMULATOR) + tool + " --photo " + kAttentionPhoto +
				" --out " + rec + " --truth " + truth +
				" --size 640 480 --fps 30 --seed 5 --scenario '" + kAttentionScript + "' > " +
				dir + "/make_sequence.log 2>&1";
	if (std::system(cmd.c_str()) != 0) {
		std::filesystem::remove(truth);
		error = "failed: " + cmd;
		return false;
	}
	return true;
}

} // namespace gazed::test
