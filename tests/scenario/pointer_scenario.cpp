// Pointer scenario (issue 5): a gazed-make-sequence recording whose head and
// gaze follow the calibration procedure's targets at its timing, then test
// fixations; the real gazed runs it with calibrate_on_start and this checks
// the calibration residual it reports, the pointer's accuracy on the test
// fixations, its jitter during fixations and its lag after target changes.
//
//   pointer_scenario make DIR [SEED [still|moved|follow-moved|moved-sweep [YAW PITCH]]]
//                                        write DIR/pointer.gzrec (+ truth) for the
//                                        head and DIR/pointer-gaze.gzrec for the
//                                        gaze; the sensor noise's seed, 5 by
//                                        default (the ctest recordings), others
//                                        for tools/eval-pointer-seeds.sh. still:
//                                        the head does not follow the targets
//                                        (a user who cannot move it), gaze only;
//                                        moved: still for the calibration, then
//                                        turned by YAW, PITCH deg (10, -6) and held
//                                        for the test fixations (a user who settles
//                                        differently after calibrating), gaze only;
//                                        follow-moved: the same after a calibration
//                                        the head follows; moved-sweep: moved, with a
//                                        head sweep at the centre after the
//                                        validation targets; follow-sweep: the head
//                                        following the targets, with the sweep
//   pointer_scenario wiring DIR          calibration shown, saved, reloaded
//   pointer_scenario run DIR head|gaze|gaze-drift|gaze-sweep|gaze-sweep-drift
//                        [calibration|pointing|fixations]
//                                        run gazed on it and check the limits:
//                                        the calibration's (it completed, its
//                                        validation error), the pointing's
//                                        (test fixation error, jitter, lag),
//                                        the test fixations' error alone, or
//                                        the first two (the default); gaze-drift
//                                        (after make ... moved): the gaze run's
//                                        calibration re-centred (drift_on_start) on
//                                        DIR/pointer-gaze-drift.gzrec, whose test
//                                        fixations are checked; gaze-sweep and
//                                        gaze-sweep-drift (after make ... moved-sweep):
//                                        the same with head_sweep_ms (the head
//                                        compensation)
//
// Exit 0 pass, 1 a limit missed or a step failed, 77 skipped (no photo or
// model). Every figure is printed. For experiments, GAZED_SCENARIO_TRACKER_KEYS,
// GAZED_SCENARIO_POINTER_KEYS and GAZED_SCENARIO_EYES_KEYS add lines to the
// run's [tracker], [pointer] and [eyes]; a head-run setting they name is left
// to them.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "algo/pointer.h"
#include "algo/screen_geometry.h"
#include "tests/support/run_command.h"

using namespace gazed;

namespace {

// The head pointer's face. Its eyes are slits (about 23 x 6 px at 640x480,
// behind glasses): with the lids following the gaze their iris still fills
// the aperture and its centre is not observable (docs/POINTER.md), so the
// gaze pointer's recording is of a real photo with open eyes, read in place
// from ../shared/data (absent: the gaze tests are skipped).
const char *kPhoto = "/usr/share/matplotlib/mpl-data/sample_data/grace_hopper.jpg";
const char *kGazePhoto = "/pupils-dev/0040.jpg";
// Real lids ride on the eye (docs/SYNTHETIC_SEQUENCES.md): the upper lid
// follows all of the iris centre's vertical travel, the lower lid 0.3 of it.
// Without it the truth itself had both iris centres under a lid on 96 % of
// the head recording's frames: the screen is below the camera.
const char *kLidsFollow = "lids_follow 1.0 0.3";

// The procedure's timing (config below) and the scripted user's.
constexpr double kSettle = 0.6, kCollect = 0.8;      // per calibration target
constexpr double kHeadRamp = 0.25;                   // head turn to a new target
constexpr double kTestHold = 1.5;                    // per test fixation
// The procedure's most targets: with 5 the head pointer's bilinear fit
// misses the test fixations' limits on every seed (docs/POINTER.md).
constexpr int kTargets = 9, kValidation = 4;
// Of a 24-frame window the eye stage holds about 40 % (two-eye outliers) and
// its frame-to-frame noise puts a quarter over saccade_deg_s: about 11 left.
// A retry would put the daemon out of step with the script, so 5 suffice.
constexpr int kMinSamples = 5;
// A replay cannot look at a target again: a retry would put gazed out of
// step with the script for the rest of the run (every later target
// collected while the eyes are on another), so a target short of samples
// is left out instead, up to this many.
constexpr int kMaxSkipped = 2;
// The user's head-pointer gain: head offset (deg) per screen fraction. Not
// the geometric one: the calibration has to find it.
constexpr double kYawPerScreen = -28.0, kPitchPerScreen = 18.0;
// The moved-head recording's head pose for its test fixations by default
// (deg, from the calibration's).
constexpr double kMovedYaw = 10.0, kMovedPitch = -6.0;
// The drift recording's centre fixation before its test fixations: the
// wait for a settled gaze (drift_on_start starts then: about 60 frames with
// two_eye_disparity_frames = 50), one target's settle and collect, and a margin.
constexpr double kDriftWait = 2.2;
constexpr double kDriftHold = kDriftWait + kSettle + kCollect + 0.2;
// The head sweep of a moved-sweep recording (docs/POINTER.md, "Head
// compensation"): after the validation targets the user looks at the centre
// and, after the settle, turns the head (deg from the calibration's pose,
// ramp s) left and right, up and down, then round. [pointer] head_sweep_ms
// of its runs is kHeadSweep: the last pose is held until it ends.
struct SweepStep {
	double yaw, pitch, ramp;
};
const std::vector<SweepStep> kSweepSteps = {
	{ -10, 0, 0.8 },   { 10, 0, 1.6 },	{ 0, 0, 0.8 },	   { 0, -6, 0.6 },   { 0, 6, 1.2 },
	{ 0, 0, 0.6 },	   { 10, 0, 0.8 },	{ 7.1, 4.2, 0.5 }, { 0, 6, 0.5 },    { -7.1, 4.2, 0.5 },
	{ -10, 0, 0.5 },   { -7.1, -4.2, 0.5 }, { 0, -6, 0.5 },	   { 7.1, -4.2, 0.5 }, { 10, 0, 0.5 },
	{ 0, 0, 0.8 },
};
constexpr double kHeadSweep = 12.0;
// The script's marker of a recording with the sweep (its runs' timing).
const char *kSweepMarker = "# head sweep";
// [tracker] landmark_inits of the head run: 9 averaged landmark predictions.
constexpr int kHeadLandmarkInits = 9;
// [pointer] fixation_radius_px of the head run, as README's head pointer
// example: about three times the unstabilised pointer's jitter.
constexpr int kHeadFixationRadius = 150;
// [tracker] box_hold_px and [pointer] calibration_model of the head run, as
// README's example (docs/POINTER.md says on which seeds they were chosen).
constexpr int kHeadBoxHold = 3;
constexpr const char *kHeadCalibrationModel = "bilinear";

const std::vector<std::array<double, 2>> kTests = {
	{ 0.25, 0.5 }, { 0.75, 0.5 }, { 0.5, 0.2 }, { 0.5, 0.8 }, { 0.2, 0.25 }, { 0.8, 0.75 },
};

algo::ScreenGeometry screen() { return algo::ScreenGeometry(); }

algo::CalibrationConfig calibration()
{
	algo::CalibrationConfig c;
	c.targets = kTargets;
	c.validation_targets = kValidation;
	return c;
}

enum class Head { Following, Still, Moved };

// What the head does during the calibration and during the test fixations.
struct HeadScript {
	Head calibration = Head::Following;
	Head tests = Head::Following;
	double moved_yaw = kMovedYaw, moved_pitch = kMovedPitch;   // Head::Moved, deg
	bool sweep = false;        // a head sweep after the validation targets
};

// The sweep: the eyes on the centre target, the head still for the settle,
// then kSweepSteps, held to kHeadSweep.
std::string head_sweep()
{
	const algo::ScreenGeometry s = screen();
	const auto p = algo::screen_pixel_to_camera(s, 0.5 * s.width_px, 0.5 * s.height_px);
	char text[200];
	std::snprintf(text, sizeof(text), "%s\nsaccade x=%.1f y=%.1f z=%.1f dur=0.05\nfixate dur=%.3f\n",
		      kSweepMarker, p[0], p[1], p[2], kSettle - 0.05);
	std::string out = text;
	double t = 0.0;
	for (const SweepStep &step : kSweepSteps) {
		std::snprintf(text, sizeof(text), "head yaw=%.2f pitch=%.2f dur=%.2f\n", step.yaw,
			      step.pitch, step.ramp);
		out += text;
		t += step.ramp;
	}
	std::snprintf(text, sizeof(text), "fixate dur=%.3f\n", kHeadSweep - t);
	return out + text;
}

// One step of the script: look (eyes) at a screen fraction and point the
// head there, keep it still, or hold it at the moved pose.
std::string move_to(const std::array<double, 2> &f, double hold, Head head, const HeadScript &script)
{
	const algo::ScreenGeometry s = screen();
	const auto p = algo::screen_pixel_to_camera(s, f[0] * s.width_px, f[1] * s.height_px);
	const double yaw = head == Head::Following ? kYawPerScreen * (f[0] - 0.5)
			   : head == Head::Moved   ? script.moved_yaw
						   : 0.0;
	const double pitch = head == Head::Following ? kPitchPerScreen * (f[1] - 0.5)
			     : head == Head::Moved   ? script.moved_pitch
						     : 0.0;
	char text[300];
	std::snprintf(text, sizeof(text),
		      "saccade x=%.1f y=%.1f z=%.1f dur=0.05\nhead yaw=%.2f pitch=%.2f dur=%.2f\n"
		      "fixate dur=%.3f\n",
		      p[0], p[1], p[2], yaw, pitch, kHeadRamp, hold - 0.05 - kHeadRamp);
	return text;
}

// One recording of the script (OUT.script, OUT.gzrec) with the photo's face.
int make_recording(const std::string &tool, const std::string &photo, const std::string &script,
		   const std::string &out)
{
	std::ofstream(out + ".script") << script;
	const std::string cmd = std::string(GAZED_TOOL_EMULATOR) + tool + " --photo " + photo +
				" --out " + out + ".gzrec --script " + out + ".script";
	const test::CommandResult r = test::run_command(cmd);
	std::printf("%s\n%s%s", cmd.c_str(), r.out.c_str(), r.err.c_str());
	return r.exit_code == 0 ? 0 : 1;
}

int make(const std::string &dir, int seed, const HeadScript &head)
{
	// The head pointer needs a head that follows the targets throughout.
	const bool still_head = head.calibration != Head::Following || head.tests != Head::Following;
	const std::string tool = std::string(GAZED_BINARY_DIR) + "/tools/gazed-make-sequence";
	if (!std::filesystem::exists(kPhoto) || !std::filesystem::exists(tool)) {
		std::printf("skipped: %s or %s missing\n", kPhoto, tool.c_str());
		return 77;
	}
	std::filesystem::create_directories(dir);
	std::string script = std::string("fps 30\nsize 640 480\n") + kLidsFollow + "\nseed " +
			     std::to_string(seed) + "\n";
	const algo::CalibrationConfig c = calibration();
	for (int i = 0; i < kTargets; ++i)
		script += move_to(algo::calibration_target(c, i), kSettle + kCollect, head.calibration, head);
	for (int i = 0; i < kValidation; ++i)
		script += move_to(algo::validation_target(c, i), kSettle + kCollect, head.calibration, head);
	if (head.sweep)
		script += head_sweep();
	for (const auto &t : kTests)
		script += move_to(t, kTestHold, head.tests, head);
	// The head pointer needs the head to move: no head recording for a still head.
	std::filesystem::remove(dir + "/pointer.gzrec");
	if (!still_head && make_recording(tool, kPhoto, script, dir + "/pointer") != 0)
		return 1;
	const std::string gaze_photo = std::string(GAZED_SHARED_DATA) + kGazePhoto;
	std::filesystem::remove(dir + "/pointer-gaze.gzrec");
	if (!std::filesystem::exists(gaze_photo)) {
		std::printf("the gaze recording is skipped: %s is absent\n", gaze_photo.c_str());
		return 0;
	}
	if (make_recording(tool, gaze_photo, script, dir + "/pointer-gaze") != 0)
		return 1;
	// The moved head's drift recording: turned from the start, the centre
	// target, then the same test fixations.
	std::filesystem::remove(dir + "/pointer-gaze-drift.gzrec");
	if (head.tests != Head::Moved)
		return 0;
	std::string drift = std::string("fps 30\nsize 640 480\n") + kLidsFollow + "\nseed " +
			    std::to_string(seed) + "\n" +
			    move_to({ 0.5, 0.5 }, kDriftHold, Head::Moved, head);
	for (const auto &t : kTests)
		drift += move_to(t, kTestHold, Head::Moved, head);
	return make_recording(tool, gaze_photo, drift, dir + "/pointer-gaze-drift");
}

bool number_after(const std::string &line, const std::string &key, double &value)
{
	const std::size_t p = line.find("\"" + key + "\":");
	if (p == std::string::npos)
		return false;
	value = std::strtod(line.c_str() + p + key.size() + 3, nullptr);
	return true;
}

struct Sample {
	double t = 0.0;
	bool valid = false, calibrating = false, calibrated = false;
	double x = 0.0, y = 0.0;
};

int check(bool ok, const char *what, double value, double limit, const char *unit)
{
	std::printf("%-46s %8.2f %-4s limit %7.2f  %s\n", what, value, unit, limit,
		    ok ? "ok" : "MISSED");
	return ok ? 0 : 1;
}

// gaze-drift: the gaze run, then a second gazed on DIR/pointer-gaze-drift.gzrec
// that starts with the first one's calibration and a drift correction
// (drift_on_start); its test fixations are checked.
int run(const std::string &dir, const std::string &run_source, const std::string &checks)
{
	const bool drift = run_source == "gaze-drift" || run_source == "gaze-sweep-drift";
	const bool sweep = run_source == "gaze-sweep" || run_source == "gaze-sweep-drift";
	const std::string source = run_source == "head" ? "head" : "gaze";
	const std::string rec = dir + (source == "head" ? "/pointer.gzrec" : "/pointer-gaze.gzrec");
	// The sweep moves the test fixations in time: a run and its recording
	// agree on it.
	const bool has_sweep = test::read_file(dir + "/pointer-gaze.script").find(kSweepMarker) !=
			       std::string::npos;
	if (source == "gaze" && std::filesystem::exists(rec) && sweep != has_sweep) {
		std::printf("FAIL: %s %s a head sweep: run it with %s\n", rec.c_str(),
			    has_sweep ? "has" : "has no",
			    has_sweep ? "gaze-sweep or gaze-sweep-drift" : "gaze or gaze-drift (or make DIR SEED moved-sweep)");
		return 2;
	}
	if (drift && !std::filesystem::exists(dir + "/pointer-gaze-drift.gzrec")) {
		std::printf("skipped: %s/pointer-gaze-drift.gzrec missing (make DIR SEED moved)\n",
			    dir.c_str());
		return 77;
	}
	if (!std::filesystem::exists(rec)) {
		std::printf("skipped: %s missing (the make step was skipped, or for the gaze "
			    "%s%s is absent)\n", rec.c_str(), GAZED_SHARED_DATA, kGazePhoto);
		return 77;
	}
	// Its own folder per check set: ctest may run two at once.
	const std::string out = dir + "/" + run_source + (checks == "all" ? "" : "-" + checks);
	std::filesystem::create_directories(out);
	std::filesystem::remove(out + "/calibration.txt");
	// A head pointer is set up with the averaged landmarks held on one box
	// (docs/POINTER.md: the landmarks' jitter is the pointer's), the fixation
	// stabiliser and the bilinear calibration.
	const bool head = source == "head";
	const char *tracker_keys = std::getenv("GAZED_SCENARIO_TRACKER_KEYS");
	const char *pointer_keys = std::getenv("GAZED_SCENARIO_POINTER_KEYS");
	const char *eyes_keys = std::getenv("GAZED_SCENARIO_EYES_KEYS");
	// The config of one gazed run in out; start: how its pointer begins.
	const auto write_config = [&](const std::string &out, const char *start) {
		std::ofstream config(out + "/gazed.toml");
		// A head setting that the experiment's keys give is theirs.
		auto unless_given = [](const char *keys, const std::string &line) {
			const std::string key = line.substr(0, line.find(' '));
			return keys && std::string(keys).find(key) != std::string::npos ? std::string()
											  : line + "\n";
		};
		config << "[tracker]\n";
		if (head)
			config << unless_given(tracker_keys,
					       "landmark_inits = " + std::to_string(kHeadLandmarkInits))
			       << unless_given(tracker_keys, "box_hold_px = " + std::to_string(kHeadBoxHold));
		config << (tracker_keys ? tracker_keys : "") << "\n[pointer]\nenabled = true\nsource = \""
		       << source << "\"\n" << start << "\ncalibration_file = \"" << out
		       << "/calibration.txt\"\ntargets = " << kTargets << "\nvalidation_targets = "
		       << kValidation << "\nsettle_ms = " << int(kSettle * 1000) << "\ncollect_ms = "
		       << int(kCollect * 1000) << "\nmin_samples = " << kMinSamples
		       << "\nmax_retries = 0\nmax_skipped = " << kMaxSkipped << "\n";
		if (sweep)
			config << "head_sweep_ms = " << int(kHeadSweep * 1000) << "\n";
		if (head)
			config << unless_given(pointer_keys, "fixation_radius_px = " +
								     std::to_string(kHeadFixationRadius))
			       << unless_given(pointer_keys, std::string("calibration_model = \"") +
								     kHeadCalibrationModel + "\"");
		config << (pointer_keys ? pointer_keys : "") << "\n";
		if (eyes_keys)
			config << "[eyes]\n" << eyes_keys << "\n";
	};
	const auto run_gazed = [&](const std::string &out, const std::string &rec) {
		const std::string cmd = std::string(GAZED_TOOL_EMULATOR) + GAZED_BIN + " --config " +
					out + "/gazed.toml --camera replay:" + rec + " --results " +
					out + "/results.jsonl";
		const test::CommandResult r = test::run_command(cmd);
		std::printf("%s: exit %d\n", cmd.c_str(), r.exit_code);
		for (std::size_t p = 0; (p = r.err.find("pointer:", p)) != std::string::npos; ++p)
			std::printf("  %s\n", r.err.substr(p, r.err.find('\n', p) - p).c_str());
		if (r.exit_code != 0)
			std::printf("%s", r.err.c_str());
		return r.exit_code == 0;
	};
	write_config(out, "calibrate_on_start = true");
	if (!run_gazed(out, rec))
		return 1;
	algo::PointerFit fit;
	std::string error;
	if (!algo::parse_pointer_fit(test::read_file(out + "/calibration.txt"), fit, error)) {
		std::printf("FAIL: no calibration saved: %s/calibration.txt: %s\n", out.c_str(),
			    error.c_str());
		return 1;
	}

	// The drift run: the calibration above, loaded and re-centred.
	std::string results = out + "/results.jsonl";
	if (drift) {
		const std::string drift_out = out + "/drift";
		std::filesystem::create_directories(drift_out);
		std::filesystem::copy_file(out + "/calibration.txt", drift_out + "/calibration.txt",
					   std::filesystem::copy_options::overwrite_existing);
		write_config(drift_out, "drift_on_start = true");
		if (!run_gazed(drift_out, dir + "/pointer-gaze-drift.gzrec"))
			return 1;
		results = drift_out + "/results.jsonl";
	}
	std::vector<Sample> samples;
	std::ifstream in(results);
	for (std::string line; std::getline(in, line);) {
		Sample s;
		double t_ns = 0.0;
		number_after(line, "t_ns", t_ns);
		s.t = t_ns * 1e-9;
		const std::size_t p = line.find("\"pointer\":{");
		if (p != std::string::npos) {
			const std::string obj = line.substr(p);
			s.valid = obj.find("\"valid\":true") != std::string::npos;
			s.calibrating = obj.find("\"calibrating\":true") != std::string::npos;
			s.calibrated = obj.find("\"calibrated\":true") != std::string::npos;
			number_after(obj, "x_px", s.x);
			number_after(obj, "y_px", s.y);
		}
		samples.push_back(s);
	}
	const double test_start = drift ? kDriftHold
				  : (kTargets + kValidation) * (kSettle + kCollect) +
					    (sweep ? kSettle + kHeadSweep : 0.0);
	const algo::ScreenGeometry s = screen();

	// Per test fixation: accuracy and jitter over its still part (the last
	// 0.8 s), lag = time from the end of the head ramp (the target reached)
	// until the pointer is within kNear px of that still part's mean.
	constexpr double kNear = 50.0;
	double err_sum = 0.0, err_max = 0.0, jitter_sq = 0.0, lag_max = 0.0, lag_sum = 0.0;
	int jitter_n = 0, fixations = 0, uncalibrated = 0;
	for (std::size_t k = 0; k < kTests.size(); ++k) {
		const double t0 = test_start + k * kTestHold;
		const double reached_at = t0 + 0.05 + (source == "head" ? kHeadRamp : 0.0);
		const double still = t0 + kTestHold - 0.8, end = t0 + kTestHold;
		double mx = 0.0, my = 0.0;
		int n = 0;
		for (const Sample &p : samples)
			if (p.t >= still && p.t < end && p.valid) {
				mx += p.x;
				my += p.y;
				++n;
				uncalibrated += !p.calibrated;
			}
		if (n < 10) {
			std::printf("FAIL: test fixation %zu: %d pointer samples\n", k, n);
			return 1;
		}
		mx /= n;
		my /= n;
		for (const Sample &p : samples)
			if (p.t >= still && p.t < end && p.valid) {
				jitter_sq += (p.x - mx) * (p.x - mx) + (p.y - my) * (p.y - my);
				++jitter_n;
			}
		const double err = std::hypot(mx - kTests[k][0] * s.width_px,
					      my - kTests[k][1] * s.height_px);
		double lag = kTestHold;
		// The eyes are there after the 50 ms saccade, the head after its ramp.
		const double reached = t0 + 0.05 + (source == "head" ? kHeadRamp : 0.0);
		for (const Sample &p : samples)
			if (p.t >= reached_at && p.t < end && p.valid &&
			    std::hypot(p.x - mx, p.y - my) < kNear) {
				lag = p.t - reached;
				break;
			}
		std::printf("test %zu at (%4.0f,%4.0f) px: pointer (%6.1f,%6.1f), error %6.1f px, "
			    "lag %4.0f ms\n", k, kTests[k][0] * s.width_px, kTests[k][1] * s.height_px,
			    mx, my, err, lag * 1000.0);
		err_sum += err;
		err_max = std::max(err_max, err);
		lag_sum += lag;
		lag_max = std::max(lag_max, lag);
		++fixations;
	}
	const double jitter = std::sqrt(jitter_sq / jitter_n);
	const double px_per_deg = s.width_px / s.width_mm * 600.0 * M_PI / 180.0;
	std::printf("source %s: calibration fit %.2f deg RMS, validation %.2f deg / %.1f px "
		    "(about %.0f px per degree at 600 mm)\n", source.c_str(), fit.fit_rms_deg,
		    fit.validation_deg, fit.validation_px, px_per_deg);
	// Limits: an on-screen AAC key is ~150 px (4 deg) wide; a usable pointer
	// lands well inside one (accuracy, validation), holds still to a few px
	// on a fixation (jitter) and arrives within a few frames of the target
	// (lag: the filter and the 30 fps pipeline, not the user's head ramp).
	// Every figure is printed; the exit code is the checks asked for.
	const bool calibration = checks == "all" || checks == "calibration";
	const bool pointing = checks == "all" || checks == "pointing";
	int failed[2] = { 0, 0 };
	failed[0] += check(uncalibrated == 0, "test samples without the calibration", uncalibrated, 0, "");
	failed[0] += check(fit.validation_deg <= 2.0, "calibration validation error (deg)",
			   fit.validation_deg, 2.0, "deg");
	failed[0] += check(fit.validation_px <= 75.0, "calibration validation error (px)",
			   fit.validation_px, 75.0, "px");
	int fixations_failed = check(err_sum / fixations <= 60.0, "test fixation error, mean",
				     err_sum / fixations, 60.0, "px");
	fixations_failed += check(err_max <= 100.0, "test fixation error, max", err_max, 100.0, "px");
	failed[1] += fixations_failed;
	failed[1] += check(jitter <= 8.0, "pointer jitter during fixations (RMS)", jitter, 8.0, "px");
	failed[1] += check(lag_max <= 0.25, "lag after a target change, max (s)", lag_max, 0.25, "s");
	std::printf("lag mean %.0f ms (to within %.0f px of the fixation's mean)\n",
		    lag_sum / fixations * 1000.0, kNear);
	std::printf("checked: %s\n", checks.c_str());
	return (calibration && failed[0]) || (pointing && failed[1]) ||
			       (checks == "fixations" && fixations_failed)
		       ? 1
		       : 0;
}

// The daemon's wiring, whatever the pipeline's accuracy: with
// calibrate_on_start the pointer output is each target in turn (the host
// cursor shows it), the fit is saved, and a second run loads it and starts
// calibrated without calibrating again. The head source: its recording has
// no ../shared/data photo, and with one sample a target its ray only needs
// a face (the gaze's can be held or an outlier for a whole window).
int wiring(const std::string &dir)
{
	const std::string rec = dir + "/pointer.gzrec";
	if (!std::filesystem::exists(rec)) {
		std::printf("skipped: %s missing (the make step was skipped)\n", rec.c_str());
		return 77;
	}
	const std::string out = dir + "/wiring";
	std::filesystem::create_directories(out);
	std::filesystem::remove(out + "/calibration.txt");
	const auto config = [&](bool calibrate) {
		std::ofstream(out + "/gazed.toml")
			<< "[pointer]\nenabled = true\nsource = \"head\"\ncalibrate_on_start = "
			<< (calibrate ? "true" : "false") << "\ncalibration_file = \"" << out
			<< "/calibration.txt\"\ntargets = " << kTargets
			<< "\nmin_samples = 1\nmax_retries = 0\n";
	};
	const std::string cmd = std::string(GAZED_TOOL_EMULATOR) + GAZED_BIN + " --config " + out +
				"/gazed.toml --camera replay:" + rec + " --results " + out +
				"/results.jsonl";
	int failed = 0;
	config(true);
	test::CommandResult r = test::run_command(cmd);
	std::printf("%s: exit %d\n", cmd.c_str(), r.exit_code);
	for (std::size_t p = 0; (p = r.err.find("pointer:", p)) != std::string::npos; ++p)
		std::printf("  %s\n", r.err.substr(p, r.err.find('\n', p) - p).c_str());
	const bool done = r.err.find("pointer: calibration done") != std::string::npos;
	std::printf("calibration completed: %s\n", done ? "yes" : "NO");
	failed += !done || r.exit_code != 0;
	const algo::CalibrationConfig c = calibration();
	const algo::ScreenGeometry s = screen();
	int shown = 0, wrong = 0, after = 0, after_calibrated = 0;
	std::ifstream in(out + "/results.jsonl");
	for (std::string line; std::getline(in, line);) {
		const std::size_t p = line.find("\"pointer\":{");
		if (p == std::string::npos)
			continue;
		const std::string obj = line.substr(p);
		double target = -1, x = 0, y = 0;
		if (obj.find("\"calibrating\":true") != std::string::npos) {
			number_after(obj, "target", target);
			number_after(obj, "x_px", x);
			number_after(obj, "y_px", y);
			const int i = int(target);
			const auto f = i < c.targets ? algo::calibration_target(c, i)
						     : algo::validation_target(c, i - c.targets);
			++shown;
			wrong += std::hypot(x - f[0] * s.width_px, y - f[1] * s.height_px) > 0.5;
		} else if (shown > 0) {
			++after;
			after_calibrated += obj.find("\"calibrated\":true") != std::string::npos;
		}
	}
	std::printf("frames showing a target: %d (%d not at their target), after: %d (%d "
		    "calibrated)\n", shown, wrong, after, after_calibrated);
	failed += shown < (kTargets + kValidation) * 30 * (kSettle + kCollect) - 1 || wrong > 0 ||
		  after == 0 || after_calibrated != after;
	algo::PointerFit fit;
	std::string error;
	const bool saved = algo::parse_pointer_fit(test::read_file(out + "/calibration.txt"), fit, error);
	std::printf("saved calibration: %s %s\n", saved ? "ok" : "FAILED", error.c_str());
	failed += !saved;

	config(false);
	r = test::run_command(cmd + " --frames 30");
	const bool loaded = r.err.find("pointer: calibration " + out + "/calibration.txt loaded") !=
			    std::string::npos;
	int frames = 0, calibrated = 0, calibrating = 0;
	std::ifstream again(out + "/results.jsonl");
	for (std::string line; std::getline(again, line);) {
		++frames;
		const std::size_t p = line.find("\"pointer\":{");
		const std::string obj = p == std::string::npos ? "" : line.substr(p);
		calibrated += obj.find("\"calibrated\":true") != std::string::npos;
		calibrating += obj.find("\"calibrating\":true") != std::string::npos;
	}
	std::printf("second run: loaded %s, %d frames, %d calibrated, %d calibrating\n",
		    loaded ? "yes" : "NO", frames, calibrated, calibrating);
	failed += r.exit_code != 0 || !loaded || frames != 30 || calibrated != 30 || calibrating != 0;
	return failed ? 1 : 0;
}

} // namespace

int main(int argc, char **argv)
{
	const std::string mode = argc > 1 ? argv[1] : "";
	if (mode == "make" && argc >= 3 && argc <= 7 && argc != 6) {
		const std::string kind = argc >= 5 ? argv[4] : "";
		HeadScript head;
		if (kind == "still")
			head = { Head::Still, Head::Still };
		else if (kind == "moved")
			head = { Head::Still, Head::Moved };
		else if (kind == "follow-moved")
			head = { Head::Following, Head::Moved };
		else if (kind == "moved-sweep")
			head = { Head::Still, Head::Moved, kMovedYaw, kMovedPitch, true };
		else if (kind == "follow-sweep")
			head = { Head::Following, Head::Following, kMovedYaw, kMovedPitch, true };
		else if (!kind.empty())
			argc = 0;   // usage
		if (argc == 7 && head.tests == Head::Moved) {
			head.moved_yaw = std::atof(argv[5]);
			head.moved_pitch = std::atof(argv[6]);
		} else if (argc == 7) {
			argc = 0;
		}
		if (argc != 0)
			return make(argv[2], argc >= 4 ? std::atoi(argv[3]) : 5, head);
	}
	if (mode == "wiring" && argc == 3)
		return wiring(argv[2]);
	const std::string source = argc > 3 ? argv[3] : "", checks = argc > 4 ? argv[4] : "all";
	if (mode == "run" && (argc == 4 || argc == 5) &&
	    (source == "head" || source == "gaze" || source == "gaze-drift" ||
	     source == "gaze-sweep" || source == "gaze-sweep-drift") &&
	    (checks == "all" || checks == "calibration" || checks == "pointing" ||
	     checks == "fixations"))
		return run(argv[2], source, checks);
	std::fprintf(stderr, "usage: pointer_scenario make DIR [SEED [still|moved|follow-moved|"
			     "moved-sweep|follow-sweep [YAW PITCH]]] | wiring DIR | "
			     "run DIR head|gaze|gaze-drift|gaze-sweep|gaze-sweep-drift "
			     "[calibration|pointing|fixations]\n");
	return 2;
}
