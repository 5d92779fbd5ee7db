// The control socket end to end: the real gazed runs on the bundled replay
// (looped, at its frame rate) with a socket in a temporary folder, and the
// real gazectl drives it: status, profiles, reload, record, calibrate, bad
// clients, and gazectl's own errors.
#include <algorithm>
#include <chrono>
#include <csignal>
#include <filesystem>
#include <fstream>
#include <string>
#include <thread>

#include <poll.h>
#include <spawn.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <sys/wait.h>
#include <unistd.h>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "hal/replay/recording.h"
#include "tests/support/control_client.h"
#include "tests/support/run_command.h"

extern char **environ;

using gazed::test::CommandResult;
using gazed::test::run_command;

namespace {

const std::string kGazed = GAZED_BIN;
const std::string kGazectl = GAZECTL_BIN;
const std::string kReplay = GAZED_BUNDLED_REPLAY;

void write_text(const std::string &path, const std::string &text)
{
	std::ofstream(path, std::ios::binary) << text;
}

std::string raw_exchange(const std::string &path, const std::string &bytes)
{
	return gazed::test::control_exchange(path, bytes);
}

// The line of gazectl's text that starts with prefix ("" if none).
std::string line_starting(const std::string &text, const std::string &prefix)
{
	const std::size_t at = text.find(prefix);
	return at == std::string::npos ? "" : text.substr(at, text.find('\n', at) - at);
}

// A gazed of its own on DIR/gazed.toml and the looped bundled replay, its
// log in DIR/gazed.log; -1 if it could not be started.
pid_t spawn_gazed(const std::string &dir)
{
	const std::string command = "exec " + kGazed + " --config " + dir + "/gazed.toml --camera replay:" +
				    kReplay + " --loop --realtime --no-eyes >" + dir + "/gazed.log 2>&1";
	const char *argv[] = { "/bin/sh", "-c", command.c_str(), nullptr };
	pid_t pid = -1;
	if (posix_spawn(&pid, "/bin/sh", nullptr, nullptr, const_cast<char **>(argv), environ) != 0)
		return -1;
	return pid;
}

class ControlDaemon : public ::testing::Test {
protected:
	static void SetUpTestSuite()
	{
		if (kReplay.empty() || !std::filesystem::exists(kReplay))
			return;
		dir_ = gazed::test::make_temp_dir();
		std::filesystem::create_directories(dir_ + "/run");
		std::filesystem::create_directories(dir_ + "/profiles");
		socket_ = dir_ + "/run/control.sock";
		write_main_config("");
		write_text(dir_ + "/profiles/strict.toml",
			   "# a stricter tracker\n[tracker]\nmin_fit_quality = 0.77\nmin_face_px = 41\n");
		write_text(dir_ + "/profiles/lamp.toml", "[gpio]\nlevel_line = \"sim:" + dir_ +
							     "/level.txt\"\nlevel_field = \"face\"\n");
		write_text(dir_ + "/profiles/pointer.toml", "[pointer]\nenabled = true\nsource = \"head\"\n");
		write_text(dir_ + "/profiles/blinky.toml", "[blink]\nenabled = true\nhold_ms = 350\n");
		write_text(dir_ + "/profiles/broken.toml", "[tracker]\nmin_fit_quality = 0.5\nmin_face_pix = 41\n");
		// A stale socket file, as a killed gazed leaves it: replaced at start.
		{
			sockaddr_un address = {};
			address.sun_family = AF_UNIX;
			std::snprintf(address.sun_path, sizeof(address.sun_path), "%s", socket_.c_str());
			const int fd = ::socket(AF_UNIX, SOCK_STREAM, 0);
			stale_made_ = ::bind(fd, reinterpret_cast<sockaddr *>(&address), sizeof(address)) == 0;
			::close(fd);
		}
		const std::string command = "exec " + kGazed + " --config " + dir_ +
					    "/gazed.toml --camera replay:" + kReplay +
					    " --loop --realtime --no-eyes >" + dir_ + "/gazed.log 2>&1";
		const char *argv[] = { "/bin/sh", "-c", command.c_str(), nullptr };
		if (posix_spawn(&pid_, "/bin/sh", nullptr, nullptr, const_cast<char **>(argv), environ) != 0)
			pid_ = -1;
		// The model loads first; then the socket appears (the stale one
		// refuses connections until then).
		for (int i = 0; i < 1200 && pid_ > 0; ++i) {
			if (raw_exchange(socket_, "status\n").find("\"ok\":true") != std::string::npos)
				break;
			if (::waitpid(pid_, nullptr, WNOHANG) != 0)
				break;
			std::this_thread::sleep_for(std::chrono::milliseconds(100));
		}
	}
	static void TearDownTestSuite()
	{
		if (pid_ > 0) {
			::kill(pid_, SIGTERM);
			int status = 0;
			::waitpid(pid_, &status, 0);
			exit_status_ok_ = WIFEXITED(status) && WEXITSTATUS(status) == 0;
			if (!exit_status_ok_)
				std::fprintf(stderr, "gazed exited with %d:\n%s\n", status,
					     gazed::test::read_file(dir_ + "/gazed.log").c_str());
			EXPECT_TRUE(exit_status_ok_);
			EXPECT_FALSE(std::filesystem::exists(socket_)) << "the socket outlived gazed";
		}
		if (!dir_.empty())
			std::filesystem::remove_all(dir_);
	}
	static void write_main_config(const std::string &extra)
	{
		write_text(dir_ + "/gazed.toml", "[control]\nsocket = \"" + socket_ +
							 "\"\nmode = \"0640\"\nallow_record = true\nrecord_dir = \"" +
							 dir_ + "/rec\"\nmax_record_seconds = 10\n[profiles]\ndir = \"" +
							 dir_ + "/profiles\"\n" + extra);
	}
	void SetUp() override
	{
		if (kReplay.empty() || !std::filesystem::exists(kReplay))
			GTEST_SKIP() << "no bundled replay";
		ASSERT_GT(pid_, 0);
		ASSERT_TRUE(std::filesystem::exists(socket_))
			<< "gazed made no socket:\n" << gazed::test::read_file(dir_ + "/gazed.log");
		ASSERT_EQ(::waitpid(pid_, nullptr, WNOHANG), 0)
			<< "gazed is not running:\n" << gazed::test::read_file(dir_ + "/gazed.log");
	}
	static CommandResult ctl(const std::string &args)
	{
		return run_command(kGazectl + " --socket " + socket_ + " " + args);
	}
	static nlohmann::json status()
	{
		const CommandResult r = ctl("--json status");
		EXPECT_EQ(r.exit_code, 0) << r.err;
		return nlohmann::json::parse(r.out, nullptr, false);
	}

	static inline std::string dir_;
	static inline std::string socket_;
	static inline pid_t pid_ = -1;
	static inline bool exit_status_ok_ = false;
	static inline bool stale_made_ = false;
};

} // namespace

TEST_F(ControlDaemon, SocketHasTheConfiguredMode)
{
	struct stat st;
	ASSERT_EQ(::stat(socket_.c_str(), &st), 0);
	EXPECT_TRUE(S_ISSOCK(st.st_mode));
	EXPECT_EQ(st.st_mode & 07777, 0640u);
	EXPECT_TRUE(stale_made_);
	EXPECT_NE(gazed::test::read_file(dir_ + "/gazed.log").find("replaced a stale socket file"),
		  std::string::npos);
}

// The mode is what keeps others out: another user (nobody, not in the
// socket's group) gets "permission denied" from gazectl. Needs root to
// become that user.
TEST_F(ControlDaemon, AnotherUserIsKeptOutByTheSocketMode)
{
	if (getuid() != 0 || !std::filesystem::exists("/usr/bin/setpriv"))
		GTEST_SKIP() << "needs root and setpriv to run gazectl as another user";
	// The folders may be entered; the socket itself (0640) is not writable.
	::chmod(dir_.c_str(), 0755);
	::chmod((dir_ + "/run").c_str(), 0755);
	const CommandResult r = run_command("/usr/bin/setpriv --reuid=65534 --regid=65534 --clear-groups " +
					    kGazectl + " --socket " + socket_ + " status");
	::chmod((dir_ + "/run").c_str(), 0700);
	::chmod(dir_.c_str(), 0700);
	EXPECT_EQ(r.exit_code, 3) << r.out << r.err;
	EXPECT_NE(r.err.find("permission denied"), std::string::npos) << r.err;
	// The owner gets in.
	EXPECT_EQ(ctl("status").exit_code, 0);
}

TEST_F(ControlDaemon, StatusFieldsArePresentAndFramesIncrease)
{
	// The first window of a second must be complete for fps.
	std::this_thread::sleep_for(std::chrono::milliseconds(1500));
	const nlohmann::json a = status();
	ASSERT_TRUE(a.is_object());
	std::this_thread::sleep_for(std::chrono::milliseconds(1200));
	const nlohmann::json b = status();
	ASSERT_TRUE(b.is_object());
	std::printf("status: %s\n", b.dump().c_str());
	EXPECT_TRUE(b["ok"].get<bool>());
	EXPECT_GT(b["frames"].get<std::uint64_t>(), a["frames"].get<std::uint64_t>());
	// --realtime on a 30 fps replay.
	EXPECT_GT(b["fps"].get<double>(), 10.0);
	EXPECT_LT(b["fps"].get<double>(), 45.0);
	EXPECT_GT(b["latency_ms"]["process_mean"].get<double>(), 0.0);
	EXPECT_GE(b["latency_ms"]["process_max"].get<double>(),
		  b["latency_ms"]["process_mean"].get<double>());
	EXPECT_TRUE(b["latency_ms"]["capture_to_result_mean"].is_null()); // a replay: not measurable
	EXPECT_GT(b["uptime_s"].get<double>(), a["uptime_s"].get<double>());
	EXPECT_LT(b["last_frame_age_s"].get<double>(), 1.0);
	EXPECT_EQ(b["profile"].get<std::string>(), "default");
	EXPECT_NE(b["camera"].get<std::string>().find("replay:"), std::string::npos);
	const std::string state = b["tracking"]["state"].get<std::string>();
	EXPECT_TRUE(state == "tracked" || state == "acquired" || state == "no_face") << state;
	EXPECT_GT(b["frames_with_face"].get<std::uint64_t>(), 0u);
	EXPECT_FALSE(b["eyes"]["enabled"].get<bool>());
	EXPECT_EQ(b["calibration"]["state"].get<std::string>(), "none");
	EXPECT_EQ(b["dropped_frames"].get<std::uint64_t>(), 0u);
	EXPECT_FALSE(b["hid"]["active"].get<bool>());
	EXPECT_EQ(b["hid"]["reports_dropped"].get<std::uint64_t>(), 0u);
	EXPECT_EQ(b["gpio"]["pulses"].get<std::uint64_t>(), 0u);
	EXPECT_FALSE(b["mqtt"]["enabled"].get<bool>());
	// The human-readable form.
	const CommandResult text = ctl("status");
	EXPECT_EQ(text.exit_code, 0) << text.err;
	for (const char *word : { "frames", "fps", "latency", "tracking", "calibration", "hid", "mqtt        off",
				  "profile default" })
		EXPECT_NE(text.out.find(word), std::string::npos) << word << " in\n" << text.out;
}

TEST_F(ControlDaemon, ProfileSwitchChangesTheRunningSettings)
{
	const nlohmann::json before = status();
	EXPECT_NEAR(before["settings"]["min_fit_quality"].get<double>(), 0.35, 1e-6);
	CommandResult r = ctl("profile strict");
	ASSERT_EQ(r.exit_code, 0) << r.err << r.out;
	EXPECT_NE(r.out.find("profile strict (was default"), std::string::npos) << r.out;
	nlohmann::json s = status();
	EXPECT_EQ(s["profile"].get<std::string>(), "strict");
	EXPECT_NEAR(s["settings"]["min_fit_quality"].get<double>(), 0.77, 1e-6);
	EXPECT_EQ(s["settings"]["min_face_px"].get<int>(), 41);
	EXPECT_EQ(gazed::test::read_file(dir_ + "/profiles/active"), "strict\n");

	// An unknown profile: an error, and the running one stays.
	r = ctl("profile nobody");
	EXPECT_EQ(r.exit_code, 1);
	EXPECT_NE(r.err.find("unknown profile \"nobody\""), std::string::npos) << r.err;
	r = ctl("profile ../etc");
	EXPECT_EQ(r.exit_code, 1);
	EXPECT_NE(r.err.find("not a profile name"), std::string::npos) << r.err;
	// A profile with a bad key names its file, line and key.
	r = ctl("profile broken");
	EXPECT_EQ(r.exit_code, 1);
	EXPECT_NE(r.err.find(dir_ + "/profiles/broken.toml:3: unknown key 'tracker.min_face_pix'"),
		  std::string::npos)
		<< r.err;
	s = status();
	EXPECT_EQ(s["profile"].get<std::string>(), "strict");
	EXPECT_NEAR(s["settings"]["min_fit_quality"].get<double>(), 0.77, 1e-6);

	// Back; "default" has no file: no overrides.
	r = ctl("profile default");
	ASSERT_EQ(r.exit_code, 0) << r.err;
	s = status();
	EXPECT_EQ(s["profile"].get<std::string>(), "default");
	EXPECT_NEAR(s["settings"]["min_fit_quality"].get<double>(), 0.35, 1e-6);
	EXPECT_EQ(s["settings"]["min_face_px"].get<int>(), 30);
}

// Switching to a profile with other outputs reopens them while gazed runs.
TEST_F(ControlDaemon, ProfileSwitchReopensTheOutputs)
{
	EXPECT_FALSE(status()["gpio"]["active"].get<bool>());
	CommandResult r = ctl("profile lamp");
	ASSERT_EQ(r.exit_code, 0) << r.err;
	nlohmann::json s = status();
	EXPECT_EQ(s["profile"].get<std::string>(), "lamp");
	EXPECT_TRUE(s["gpio"]["active"].get<bool>());
	// The face is there: the simulated line goes high ("T_NS 1").
	std::string edges;
	for (int i = 0; i < 50 && edges.find(" 1") == std::string::npos; ++i) {
		std::this_thread::sleep_for(std::chrono::milliseconds(100));
		edges = gazed::test::read_file(dir_ + "/level.txt");
	}
	EXPECT_NE(edges.find(" 1"), std::string::npos) << edges;
	r = ctl("profile default");
	ASSERT_EQ(r.exit_code, 0) << r.err;
	EXPECT_FALSE(status()["gpio"]["active"].get<bool>());
	// Closing the line let it go low again.
	edges = gazed::test::read_file(dir_ + "/level.txt");
	EXPECT_EQ(edges.substr(edges.rfind(' ', edges.size() - 2) + 1), "0\n") << edges;
}

TEST_F(ControlDaemon, ReloadAppliesTheEditedConfigAndRefusesABrokenOne)
{
	write_main_config("[tracker]\nmin_face_px = 33\n");
	CommandResult r = ctl("reload");
	ASSERT_EQ(r.exit_code, 0) << r.err;
	EXPECT_NE(r.out.find("reloaded"), std::string::npos) << r.out;
	EXPECT_EQ(status()["settings"]["min_face_px"].get<int>(), 33);
	write_main_config("[tracker]\nmin_face_px = \"big\"\n");
	r = ctl("reload");
	EXPECT_EQ(r.exit_code, 1);
	EXPECT_NE(r.err.find(dir_ + "/gazed.toml:"), std::string::npos) << r.err;
	EXPECT_NE(r.err.find("tracker.min_face_px"), std::string::npos) << r.err;
	EXPECT_EQ(status()["settings"]["min_face_px"].get<int>(), 33);
	// SIGHUP goes the same way.
	write_main_config("[tracker]\nmin_face_px = 35\n");
	::kill(pid_, SIGHUP);
	int seen = 0;
	for (int i = 0; i < 50 && seen != 35; ++i) {
		std::this_thread::sleep_for(std::chrono::milliseconds(100));
		seen = status()["settings"]["min_face_px"].get<int>();
	}
	EXPECT_EQ(seen, 35);
	write_main_config("");
	ASSERT_EQ(ctl("reload").exit_code, 0);
}

// [blink] through a reload: applied live (status shows it), a bad value
// refused naming the file and key while the running settings stay.
TEST_F(ControlDaemon, ReloadAppliesBlinkLiveAndRefusesABadValue)
{
	EXPECT_FALSE(status()["settings"]["blink"]["enabled"].get<bool>());
	write_main_config("[blink]\nenabled = true\nhold_ms = 300\nmax_ms = 1500\n");
	CommandResult r = ctl("reload");
	ASSERT_EQ(r.exit_code, 0) << r.err;
	EXPECT_NE(r.out.find("applied live: [blink]"), std::string::npos) << r.out;
	EXPECT_EQ(r.out.find("restart"), std::string::npos) << r.out;
	nlohmann::json s = status();
	EXPECT_TRUE(s["settings"]["blink"]["enabled"].get<bool>());
	EXPECT_EQ(s["settings"]["blink"]["hold_ms"].get<int>(), 300);
	EXPECT_EQ(s["settings"]["blink"]["max_ms"].get<int>(), 1500);
	EXPECT_TRUE(s["last_reload"]["ok"].get<bool>());
	const CommandResult text = ctl("status");
	EXPECT_NE(text.out.find("blink       on: blink 300 ms hold"), std::string::npos) << text.out;
	std::this_thread::sleep_for(std::chrono::milliseconds(300));
	ASSERT_EQ(::waitpid(pid_, nullptr, WNOHANG), 0);

	// Out of range: the key, file and line; nothing changes.
	write_main_config("[blink]\nenabled = true\nhold_ms = 5\n");
	r = ctl("reload");
	EXPECT_EQ(r.exit_code, 1);
	EXPECT_NE(r.err.find("reload refused"), std::string::npos) << r.err;
	EXPECT_NE(r.err.find(dir_ + "/gazed.toml:"), std::string::npos) << r.err;
	EXPECT_NE(r.err.find("'blink.hold_ms'"), std::string::npos) << r.err;
	// Two keys that bound each other.
	write_main_config("[blink]\nenabled = true\nhold_ms = 3000\nmax_ms = 2000\n");
	r = ctl("reload");
	EXPECT_EQ(r.exit_code, 1);
	EXPECT_NE(r.err.find("'blink.hold_ms' (3000) and 'blink.max_ms' (2000)"), std::string::npos)
		<< r.err;
	s = status();
	EXPECT_TRUE(s["settings"]["blink"]["enabled"].get<bool>());
	EXPECT_EQ(s["settings"]["blink"]["hold_ms"].get<int>(), 300);
	EXPECT_FALSE(s["last_reload"]["ok"].get<bool>());
	EXPECT_NE(s["last_reload"]["message"].get<std::string>().find("blink.hold_ms"), std::string::npos);
	// Still running on the old settings, frames flowing.
	const std::uint64_t frames = s["frames"].get<std::uint64_t>();
	std::this_thread::sleep_for(std::chrono::milliseconds(300));
	EXPECT_GT(status()["frames"].get<std::uint64_t>(), frames);

	// A profile switch is the same path: the profile's [blink] over the file.
	write_main_config("");
	r = ctl("profile blinky");
	ASSERT_EQ(r.exit_code, 0) << r.err;
	EXPECT_NE(r.out.find("[blink]"), std::string::npos) << r.out;
	EXPECT_EQ(status()["settings"]["blink"]["hold_ms"].get<int>(), 350);
	ASSERT_EQ(ctl("profile default").exit_code, 0);
	EXPECT_FALSE(status()["settings"]["blink"]["enabled"].get<bool>());
}

// [attention] through a reload: turned on live (its counts and looks reach
// the events file), a look in progress ended by new rules, a bad value and
// a source the running daemon cannot serve refused with the old settings
// still at work.
TEST_F(ControlDaemon, ReloadAppliesAttentionLiveAndRefusesABadValue)
{
	const std::string events = dir_ + "/attention.jsonl";
	// A margin this wide takes any face turned roughly to the camera.
	const std::string on = "[attention]\nenabled = true\nsource = \"head\"\neyes_open = false\n"
			       "margin_mm = 3000.0\nmin_look_ms = 200\nend_grace_ms = 300\n"
			       "period_s = 1.0\nevents = \"" + events + "\"\n";
	write_main_config(on);
	CommandResult r = ctl("reload");
	ASSERT_EQ(r.exit_code, 0) << r.err;
	EXPECT_NE(r.out.find("[attention]"), std::string::npos) << r.out;
	nlohmann::json s = status();
	EXPECT_TRUE(s["settings"]["attention"]["enabled"].get<bool>());
	EXPECT_EQ(s["settings"]["attention"]["min_look_ms"].get<int>(), 200);
	auto lines_with = [&](const char *type) {
		const std::string text = gazed::test::read_file(events);
		std::size_t n = 0;
		for (std::size_t at = text.find(type); at != std::string::npos; at = text.find(type, at + 1))
			++n;
		return n;
	};
	for (int i = 0; i < 60 && lines_with("attention_start") == 0; ++i)
		std::this_thread::sleep_for(std::chrono::milliseconds(100));
	ASSERT_GE(lines_with("attention_start"), 1u) << gazed::test::read_file(events);
	// gazectl's line reads the state the socket gives: in a look, once the
	// verifier's pass has counted the one face in view.
	std::string line;
	for (int i = 0; i < 60; ++i) {
		line = line_starting(ctl("status").out, "attention   ");
		if (line.find("1 people in view") != std::string::npos)
			break;
		std::this_thread::sleep_for(std::chrono::milliseconds(100));
	}
	EXPECT_EQ(line.rfind("attention   on: source head, margin 3000 mm, min look 200 ms, end grace 300 ms; "
			     "now in a look, ", 0),
		  0u)
		<< line;
	EXPECT_NE(line.find(" looks, 1 people in view, 1 looking"), std::string::npos) << line;
	std::printf("gazectl: %s\n", line.c_str());

	// Bad values: refused, naming the key; the attention keeps running.
	std::string bad = on;
	bad.replace(bad.find("min_look_ms = 200"), 17, "min_look_ms = -5");
	write_main_config(bad);
	r = ctl("reload");
	EXPECT_EQ(r.exit_code, 1);
	EXPECT_NE(r.err.find("attention.min_look_ms"), std::string::npos) << r.err;
	write_main_config("[attention]\nenabled = true\nsource = \"gaze\"\n");
	r = ctl("reload");
	EXPECT_EQ(r.exit_code, 1);
	EXPECT_NE(r.err.find("eye stage"), std::string::npos) << r.err;
	EXPECT_NE(r.err.find(dir_ + "/gazed.toml"), std::string::npos) << r.err;
	EXPECT_EQ(status()["settings"]["attention"]["min_look_ms"].get<int>(), 200);
	const std::size_t counts = lines_with("attention_counts");
	std::this_thread::sleep_for(std::chrono::milliseconds(2200));
	EXPECT_GT(lines_with("attention_counts"), counts) << "the running attention stopped";

	// New rules: a look in progress ends at once, with its end event.
	const std::size_t starts = lines_with("attention_start"), ends = lines_with("attention_end");
	const bool looking = starts > ends;
	std::string stricter = on;
	stricter.replace(stricter.find("min_look_ms = 200"), 17, "min_look_ms = 250");
	write_main_config(stricter);
	r = ctl("reload");
	ASSERT_EQ(r.exit_code, 0) << r.err;
	EXPECT_EQ(status()["settings"]["attention"]["min_look_ms"].get<int>(), 250);
	if (looking)
		EXPECT_EQ(lines_with("attention_end"), ends + 1) << gazed::test::read_file(events);
	else
		std::printf("no look in progress at the reload (%zu starts, %zu ends)\n", starts, ends);

	write_main_config("");
	ASSERT_EQ(ctl("reload").exit_code, 0);
	EXPECT_FALSE(status()["settings"]["attention"]["enabled"].get<bool>());
}

// What cannot change live is named, on `reload` and on SIGHUP alike.
TEST_F(ControlDaemon, ReloadNamesTheSectionsThatNeedARestart)
{
	write_main_config("[camera]\nwidth = 320\n[tracker]\nmin_face_px = 36\n");
	CommandResult r = ctl("reload");
	ASSERT_EQ(r.exit_code, 0) << r.err;
	EXPECT_NE(r.out.find("applied live: [tracker] min_face_px"), std::string::npos) << r.out;
	EXPECT_NE(r.out.find("needing a restart: [camera]"), std::string::npos) << r.out;
	// Only what changed: the command line's --camera, --loop, --no-eyes hold.
	EXPECT_EQ(r.out.find("[eyes]"), std::string::npos) << r.out;
	EXPECT_EQ(r.out.find("[mqtt]"), std::string::npos) << r.out;
	EXPECT_EQ(status()["settings"]["min_face_px"].get<int>(), 36);
	const std::uint64_t reloads = status()["last_reload"]["count"].get<std::uint64_t>();
	write_main_config("[camera]\nwidth = 320\n[mqtt]\nport = 1884\n");
	::kill(pid_, SIGHUP);
	nlohmann::json s;
	for (int i = 0; i < 50; ++i) {
		std::this_thread::sleep_for(std::chrono::milliseconds(100));
		s = status();
		if (s["last_reload"]["count"].get<std::uint64_t>() > reloads)
			break;
	}
	EXPECT_EQ(s["last_reload"]["count"].get<std::uint64_t>(), reloads + 1);
	EXPECT_NE(s["last_reload"]["message"].get<std::string>().find("needing a restart: [camera], [mqtt]"),
		  std::string::npos)
		<< s["last_reload"].dump();
	EXPECT_EQ(s["settings"]["min_face_px"].get<int>(), 30);
	EXPECT_NE(gazed::test::read_file(dir_ + "/gazed.log").find("reload: changed but needing a restart: [camera], [mqtt]"),
		  std::string::npos);
	write_main_config("");
	ASSERT_EQ(ctl("reload").exit_code, 0);
}

// [pointer] and [gpio] through a plain reload: the pointer turned on live, a
// calibration in progress cancelled by a [pointer] change, a GPIO line
// opened (as a profile switch does).
TEST_F(ControlDaemon, ReloadTurnsThePointerOnAndReopensOutputs)
{
	const std::string level = dir_ + "/reload-level.txt";
	const std::string pointer = "[pointer]\nenabled = true\nsource = \"head\"\n";
	write_main_config(pointer + "[gpio]\nlevel_line = \"sim:" + level + "\"\nlevel_field = \"face\"\n");
	CommandResult r = ctl("reload");
	ASSERT_EQ(r.exit_code, 0) << r.err;
	EXPECT_NE(r.out.find("[pointer], [gpio]"), std::string::npos) << r.out;
	nlohmann::json s = status();
	EXPECT_TRUE(s["settings"]["pointer"]["enabled"].get<bool>());
	EXPECT_EQ(s["settings"]["pointer"]["source"].get<std::string>(), "head");
	EXPECT_TRUE(s["gpio"]["active"].get<bool>());
	ASSERT_EQ(ctl("calibrate").exit_code, 0);
	std::string state;
	for (int i = 0; i < 50 && state != "running"; ++i) {
		std::this_thread::sleep_for(std::chrono::milliseconds(100));
		state = status()["calibration"]["state"].get<std::string>();
	}
	ASSERT_EQ(state, "running");
	write_main_config(pointer + "dwell_ms = 800\n");
	r = ctl("reload");
	ASSERT_EQ(r.exit_code, 0) << r.err;
	std::this_thread::sleep_for(std::chrono::milliseconds(300));
	s = status();
	EXPECT_NE(s["calibration"]["state"].get<std::string>(), "running");
	EXPECT_FALSE(s["gpio"]["active"].get<bool>());
	EXPECT_NE(gazed::test::read_file(dir_ + "/gazed.log").find("calibration in progress is cancelled"),
		  std::string::npos);
	write_main_config("");
	ASSERT_EQ(ctl("reload").exit_code, 0);
	EXPECT_FALSE(status()["settings"]["pointer"]["enabled"].get<bool>());
}

TEST_F(ControlDaemon, RecordOneSecondMakesAReplayableRecording)
{
	const std::string path = dir_ + "/rec/one.gzrec";
	std::filesystem::create_directories(dir_ + "/rec");
	CommandResult r = ctl("record 1 one.gzrec");
	ASSERT_EQ(r.exit_code, 0) << r.err;
	EXPECT_NE(r.err.find("camera images"), std::string::npos) << r.err;
	EXPECT_NE(r.out.find("camera images"), std::string::npos) << r.out;
	EXPECT_NE(r.out.find(path), std::string::npos) << r.out;
	// A second one while it runs.
	r = ctl("record 1 two.gzrec");
	EXPECT_EQ(r.exit_code, 1);
	EXPECT_NE(r.err.find("already running"), std::string::npos) << r.err;
	nlohmann::json s;
	for (int i = 0; i < 50; ++i) {
		std::this_thread::sleep_for(std::chrono::milliseconds(100));
		s = status();
		if (!s["recording"]["active"].get<bool>())
			break;
	}
	ASSERT_FALSE(s["recording"]["active"].get<bool>());
	EXPECT_EQ(s["recording"]["last_path"].get<std::string>(), path);
	EXPECT_EQ(s["recording"]["last_error"].get<std::string>(), "");
	const std::uint64_t frames = s["recording"]["last_frames"].get<std::uint64_t>();
	std::printf("record 1: %llu frames in %s\n", (unsigned long long)frames, path.c_str());
	// About one second of a 30 fps source (fewer where the machine is busy).
	EXPECT_GE(frames, 5u);
	EXPECT_LE(frames, 40u);

	// The replay backend's reader takes every frame, each with its result line.
	gazed::hal::RecordingReader reader;
	std::string error;
	ASSERT_TRUE(reader.open(path, error)) << error;
	std::vector<std::uint8_t> pixels(std::size_t(reader.header().width) * reader.header().height);
	gazed::hal::RecordedFrame frame;
	std::uint64_t read = 0;
	gazed::hal::RecordingStatus st;
	while ((st = reader.read_next(frame, pixels, error)) == gazed::hal::RecordingStatus::Ok) {
		++read;
		EXPECT_NE(frame.text.find("\"frame\""), std::string::npos);
	}
	EXPECT_EQ(st, gazed::hal::RecordingStatus::EndOfStream) << error;
	EXPECT_EQ(read, frames);
	// And gazed runs on it.
	const CommandResult replay = run_command(kGazed + " --camera replay:" + path +
						 " --no-eyes --results -");
	EXPECT_EQ(replay.exit_code, 0) << replay.err;
	EXPECT_EQ(std::count(replay.out.begin(), replay.out.end(), '\n'), std::ptrdiff_t(frames));
	// Not over an existing file, not out of the folder, not beyond the limit.
	r = ctl("record 1 one.gzrec");
	EXPECT_EQ(r.exit_code, 1);
	EXPECT_NE(r.err.find("exists; not overwriting"), std::string::npos) << r.err;
	r = ctl("record 1 ../escape.gzrec");
	EXPECT_EQ(r.exit_code, 1);
	r = ctl("record 11");
	EXPECT_EQ(r.exit_code, 1);
	EXPECT_NE(r.err.find("max_record_seconds = 10"), std::string::npos) << r.err;
}

// calibrate starts the pointer's calibration; with the pointer off it says
// so, and so does calibrate drift without a calibration to correct.
TEST_F(ControlDaemon, CalibrateStartsThePointerCalibration)
{
	CommandResult r = ctl("calibrate");
	EXPECT_EQ(r.exit_code, 1);
	EXPECT_NE(r.err.find("the pointer is off"), std::string::npos) << r.err;
	EXPECT_EQ(status()["calibration"]["state"].get<std::string>(), "none");

	r = ctl("profile pointer");
	ASSERT_EQ(r.exit_code, 0) << r.err;
	// A drift correction needs a calibration to re-centre; a word other
	// than "drift" is refused by name.
	r = ctl("calibrate drift");
	EXPECT_EQ(r.exit_code, 1);
	EXPECT_NE(r.err.find("no calibration to correct"), std::string::npos) << r.err;
	r = ctl("calibrate 9 points");
	EXPECT_EQ(r.exit_code, 1);
	EXPECT_NE(r.err.find("calibrate takes no argument or \"drift\", not \"9 points\""),
		  std::string::npos)
		<< r.err;
	EXPECT_EQ(status()["calibration"]["state"].get<std::string>(), "none");
	r = ctl("calibrate");
	EXPECT_EQ(r.exit_code, 0) << r.err;
	// The status shows the pointer as of the last frame.
	const auto state_becomes = [&](const std::string &want) {
		std::string state;
		for (int i = 0; i < 50 && state != want; ++i) {
			std::this_thread::sleep_for(std::chrono::milliseconds(100));
			state = status()["calibration"]["state"].get<std::string>();
		}
		return state;
	};
	EXPECT_EQ(state_becomes("running"), "running");

	// A profile NAME whose pointer of source loads the calibration text.
	const auto calibrated_profile = [&](const std::string &name, const std::string &source,
					    const std::string &text) {
		write_text(dir_ + "/" + name + ".cal", text);
		write_text(dir_ + "/profiles/" + name + ".toml",
			   "[pointer]\nenabled = true\nsource = \"" + source +
				   "\"\ncalibration_file = \"" + dir_ + "/" + name + ".cal\"\n");
		return ctl("profile " + name);
	};
	// With a calibration loaded, calibrate drift starts a correction of it.
	r = calibrated_profile("fitted", "head",
			       "gazed-pointer-calibration 1\nsource head\nyaw 0.0123 1.05 0.01\n"
			       "pitch -0.02 0.003 0.97\ntargets 5\nfit_rms_deg 0.4100\n"
			       "validation_deg 0.6200\nvalidation_px 23.10\nend\n");
	ASSERT_EQ(r.exit_code, 0) << r.err;
	EXPECT_EQ(state_becomes("calibrated"), "calibrated");
	EXPECT_FALSE(status()["calibration"]["head_compensated"].get<bool>());
	r = ctl("calibrate drift");
	EXPECT_EQ(r.exit_code, 0) << r.err;
	EXPECT_NE(r.out.find("look at the centre target"), std::string::npos) << r.out;
	EXPECT_EQ(state_becomes("running"), "running");

	// A gaze calibration with a head sweep's compensation says so.
	r = calibrated_profile("compensated", "gaze",
			       "gazed-pointer-calibration 1\nsource gaze\nyaw 0.04 1.14 -0.03\n"
			       "pitch 0.16 -0.16 1.03\ntargets 9\nfit_rms_deg 1.81\n"
			       "validation_deg 1.16\nvalidation_px 45.65\n"
			       "head_reference -0.24 0.14 -0.2 0.2 -0.12 0.1\n"
			       "head_yaw 0.65 -0.02 -0.9 -1.28 -0.59\n"
			       "head_pitch 0.16 0.15 1.1 1.77 0.83\nend\n");
	ASSERT_EQ(r.exit_code, 0) << r.err;
	EXPECT_EQ(state_becomes("calibrated"), "calibrated");
	EXPECT_TRUE(status()["calibration"]["head_compensated"].get<bool>());
	r = ctl("profile default");
	ASSERT_EQ(r.exit_code, 0) << r.err;
}

TEST_F(ControlDaemon, GarbageIsAnsweredWithAnErrorAndGazedRunsOn)
{
	const std::uint64_t before = status()["frames"].get<std::uint64_t>();
	auto reply = nlohmann::json::parse(raw_exchange(socket_, "xyzzy\n"), nullptr, false);
	ASSERT_TRUE(reply.is_object());
	EXPECT_FALSE(reply["ok"].get<bool>());
	EXPECT_NE(reply["error"].get<std::string>().find("unknown command"), std::string::npos);
	reply = nlohmann::json::parse(raw_exchange(socket_, std::string("\x00\xff\xfe\n", 4)), nullptr, false);
	ASSERT_TRUE(reply.is_object());
	EXPECT_FALSE(reply["ok"].get<bool>());
	reply = nlohmann::json::parse(raw_exchange(socket_, std::string(5000, 'A')), nullptr, false);
	ASSERT_TRUE(reply.is_object());
	EXPECT_FALSE(reply["ok"].get<bool>());
	// Half a line, then gone.
	{
		sockaddr_un address = {};
		address.sun_family = AF_UNIX;
		std::snprintf(address.sun_path, sizeof(address.sun_path), "%s", socket_.c_str());
		const int fd = ::socket(AF_UNIX, SOCK_STREAM, 0);
		ASSERT_EQ(::connect(fd, reinterpret_cast<sockaddr *>(&address), sizeof(address)), 0);
		::send(fd, "prof", 4, MSG_NOSIGNAL);
		::close(fd);
	}
	std::this_thread::sleep_for(std::chrono::milliseconds(300));
	EXPECT_EQ(::waitpid(pid_, nullptr, WNOHANG), 0);
	EXPECT_GT(status()["frames"].get<std::uint64_t>(), before);
}

TEST_F(ControlDaemon, GazectlErrorsWhenGazedIsNotThere)
{
	CommandResult r = run_command(kGazectl + " --socket " + dir_ + "/run/none.sock status");
	EXPECT_EQ(r.exit_code, 3);
	EXPECT_NE(r.err.find("does not exist"), std::string::npos) << r.err;
	// A stale socket file: nobody listens.
	const std::string stale = dir_ + "/run/stale.sock";
	{
		sockaddr_un address = {};
		address.sun_family = AF_UNIX;
		std::snprintf(address.sun_path, sizeof(address.sun_path), "%s", stale.c_str());
		const int fd = ::socket(AF_UNIX, SOCK_STREAM, 0);
		ASSERT_EQ(::bind(fd, reinterpret_cast<sockaddr *>(&address), sizeof(address)), 0);
		::close(fd);
	}
	r = run_command(kGazectl + " --socket " + stale + " status");
	EXPECT_EQ(r.exit_code, 3);
	EXPECT_NE(r.err.find("connection refused"), std::string::npos) << r.err;
	if (getuid() != 0) {
		::chmod(stale.c_str(), 0);
		const std::string locked = dir_ + "/locked";
		std::filesystem::create_directories(locked);
		const std::string inside = locked + "/x.sock";
		::chmod(locked.c_str(), 0);
		r = run_command(kGazectl + " --socket " + inside + " status");
		EXPECT_EQ(r.exit_code, 3);
		EXPECT_NE(r.err.find("permission denied"), std::string::npos) << r.err;
		::chmod(locked.c_str(), 0755);
	}
	r = run_command(kGazectl);
	EXPECT_EQ(r.exit_code, 2);
	r = run_command(kGazectl + " --socket " + socket_ + " frobnicate");
	EXPECT_EQ(r.exit_code, 2);
	EXPECT_NE(r.err.find("unknown command"), std::string::npos) << r.err;
}

// Without a usable socket directory gazed stops with exit 6 and says why.
TEST_F(ControlDaemon, ASocketInAMissingFolderStopsGazed)
{
	const std::string config = dir_ + "/missing.toml";
	write_text(config, "[control]\nsocket = \"" + dir_ + "/no/such/dir/c.sock\"\n");
	const CommandResult r = run_command(kGazed + " --config " + config + " --camera replay:" + kReplay +
					    " --no-eyes --frames 1");
	EXPECT_EQ(r.exit_code, 6) << r.err;
	EXPECT_NE(r.err.find(dir_ + "/no/such/dir does not exist"), std::string::npos) << r.err;
}

// gazectl's mqtt line with TLS: when the certificate ends (the CA's here, as
// there is no client certificate), as openssl reads it, and why it is not
// connected (nothing listens on the port).
TEST(ControlMqtt, StatusTextShowsWhenTheTlsCertificateEnds)
{
	if (kReplay.empty() || !std::filesystem::exists(kReplay))
		GTEST_SKIP() << "no bundled replay";
	if (run_command("command -v openssl").exit_code != 0)
		GTEST_SKIP() << "openssl is not installed (apt-get install openssl)";
	const std::string dir = gazed::test::make_temp_dir();
	const std::string sock = dir + "/c.sock";
	const CommandResult made = run_command(
		"(cd " + dir + " && openssl req -x509 -newkey ec -pkeyopt ec_paramgen_curve:prime256v1 -nodes"
		" -keyout ca.key -out ca.pem -days 100 -subj /CN=gazed-status-ca)");
	ASSERT_EQ(made.exit_code, 0) << made.err;
	// "notAfter=2027-04-04 10:00:00Z" -> "2027-04-04T10:00:00Z"
	std::string ends = run_command("openssl x509 -in " + dir + "/ca.pem -noout -enddate -dateopt iso_8601").out;
	ASSERT_EQ(ends.rfind("notAfter=", 0), 0u) << ends;
	ends = ends.substr(9, ends.find('\n') - 9);
	ASSERT_EQ(ends.size(), 20u) << ends;
	ends[10] = 'T';
	// Port 1 on loopback: refused at once.
	write_text(dir + "/gazed.toml", "[control]\nsocket = \"" + sock + "\"\n[mqtt]\nenabled = true\n"
				       "host = \"127.0.0.1\"\nport = 1\nreconnect_min_s = 0.1\n"
				       "reconnect_max_s = 0.4\ntls_ca_file = \"" + dir + "/ca.pem\"\n");
	const pid_t pid = spawn_gazed(dir);
	ASSERT_GT(pid, 0);
	std::string line;
	for (int i = 0; i < 1200; ++i) {
		line = line_starting(run_command(kGazectl + " --socket " + sock + " status").out, "mqtt        ");
		if (line.find("; last: ") != std::string::npos || ::waitpid(pid, nullptr, WNOHANG) != 0)
			break;
		std::this_thread::sleep_for(std::chrono::milliseconds(100));
	}
	::kill(pid, SIGTERM);
	::waitpid(pid, nullptr, 0);
	EXPECT_EQ(line.rfind("mqtt        not connected: ", 0), 0u) << line << "\n"
								<< gazed::test::read_file(dir + "/gazed.log");
	EXPECT_NE(line.find(" 0 connects, "), std::string::npos) << line;
	EXPECT_NE(line.find("; TLS certificate until " + ends + "; last: cannot connect: Connection refused"),
		  std::string::npos)
		<< line;
	std::printf("gazectl: %s\n", line.c_str());
	std::filesystem::remove_all(dir);
}

// A profile chooses the outputs too: started with profile "lamp", whose file
// drives a (simulated) GPIO level line from face presence, gazed really
// drives it, and status says so.
TEST(ControlProfiles, TheStartProfileConfiguresTheOutputs)
{
	if (kReplay.empty() || !std::filesystem::exists(kReplay))
		GTEST_SKIP() << "no bundled replay";
	const std::string dir = gazed::test::make_temp_dir();
	const std::string sock = dir + "/c.sock", level = dir + "/level.txt";
	std::filesystem::create_directories(dir + "/profiles");
	write_text(dir + "/profiles/lamp.toml",
		   "[gpio]\nlevel_line = \"sim:" + level + "\"\nlevel_field = \"face\"\n");
	write_text(dir + "/gazed.toml", "[control]\nsocket = \"" + sock + "\"\n[profiles]\ndir = \"" + dir +
						"/profiles\"\nactive = \"lamp\"\nremember = false\n");
	const pid_t pid = spawn_gazed(dir);
	ASSERT_GT(pid, 0);
	nlohmann::json s;
	for (int i = 0; i < 1200; ++i) {
		s = nlohmann::json::parse(raw_exchange(sock, "status\n"), nullptr, false);
		if ((s.is_object() && s.value("frames", 0) > 5) || ::waitpid(pid, nullptr, WNOHANG) != 0)
			break;
		std::this_thread::sleep_for(std::chrono::milliseconds(100));
	}
	::kill(pid, SIGTERM);
	::waitpid(pid, nullptr, 0);
	ASSERT_TRUE(s.is_object()) << gazed::test::read_file(dir + "/gazed.log");
	EXPECT_EQ(s["profile"].get<std::string>(), "lamp");
	EXPECT_TRUE(s["gpio"]["active"].get<bool>());
	EXPECT_GT(s["frames_with_face"].get<std::uint64_t>(), 0u);
	// The face was there: the line went high ("T_NS 1").
	const std::string edges = gazed::test::read_file(level);
	EXPECT_NE(edges.find(" 1"), std::string::npos) << edges;
	std::filesystem::remove_all(dir);
}
