// gazed: watches a face through one camera and reports landmarks and head
// pose per frame. See README.md and `gazed --help`.
#include <sys/stat.h>

#include <cerrno>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <string>
#include <string_view>

#include "daemon/config.h"
#include "daemon/daemon.h"
#include "daemon/log.h"
#include "daemon/mqtt_publisher.h"
#include "daemon/profiles.h"

using namespace gazed::daemon;

namespace {

void usage(std::FILE *out)
{
	std::fprintf(out,
		"usage: gazed [options]\n"
		"  --config FILE       TOML config (see config/gazed.toml for every key)\n"
		"  --camera SPEC       auto | replay:PATH (video, image, folder, glob, .gzrec)\n"
		"  --frames N          stop after N frames (0: until the source ends)\n"
		"  --results PATH|-    JSON Lines results, one object per frame (- = stdout)\n"
		"  --record PATH       write a gazed recording (.gzrec) of frames and results\n"
		"  --annotate DIR      write annotated PNG frames into DIR\n"
		"  --annotate-every N  annotate every Nth frame\n"
		"  --realtime          replay at the file's frame rate (default: as fast as possible)\n"
		"  --loop              replay again from the start at the end\n"
		"  --no-eyes           run without the eye stage (no eye models needed)\n"
		"  --log-level LEVEL   error | warning | info | debug\n"
		"  --check-config      check the config file, profile and options, print ok, exit\n"
		"  --version, --help\n"
		"options override the config file, also after a reload.\n"
		"config sections (config/gazed.toml; a profile may set all but [control], [profiles]):\n"
		"  [camera]     source, size, rate, replay pacing, timeout_ms\n"
		"  [tracker]    landmark model, face detector, fit thresholds\n"
		"  [head_pose]  focal length, principal point, priors\n"
		"  [eyes]       eye stage models and thresholds\n"
		"  [output]     results, recording, annotated frames\n"
		"  [hid]        USB HID joystick and pointer reports (docs/HID_REPORTS.md)\n"
		"  [gpio]       pulse, level and button lines (docs/WIRING.md)\n"
		"  [mqtt]       broker for attention events (docs/MQTT.md)\n"
		"  [screen]     where the screen is relative to the camera\n"
		"  [pointer]    gaze/head pointer and its calibration (docs/POINTER.md)\n"
		"  [blink]      the blink switch's gestures (docs/BLINK_SWITCH.md)\n"
		"  [attention]  kiosk attention events (docs/ATTENTION.md)\n"
		"  [control]    the control socket for gazectl (docs/CONTROL.md)\n"
		"  [profiles]   user profiles layered over the file\n"
		"  [daemon]     frame limit, log level\n"
		"reload (SIGHUP, gazectl reload, gazectl profile NAME): the file is read again and\n"
		"  checked (a bad value refuses the whole reload); applied live: [blink], [pointer],\n"
		"  [attention], [screen], [hid], [gpio], [tracker] min_fit_quality/min_face_px/\n"
		"  box_hold_px/reframe_iou, log_level, annotate_every, timeout_ms, [control] record\n"
		"  keys; [camera], models, [head_pose], [eyes], [output] files, [mqtt], [control]\n"
		"  socket need a restart (named in the log and the reply)\n"
		"exit codes: 0 done, 1 a file source failed mid-stream, 2 usage, 3 config, 4 model,\n"
		"  5 input, 6 output; a live camera that fails is reopened until it is back\n");
}

void on_stop(int) { request_stop(); }
void on_reload(int) { request_reload(); }

void install_signals()
{
	struct sigaction action = {};
	sigemptyset(&action.sa_mask);
	action.sa_handler = on_stop;
	sigaction(SIGTERM, &action, nullptr);
	sigaction(SIGINT, &action, nullptr);
	action.sa_handler = on_reload;
	sigaction(SIGHUP, &action, nullptr);
	signal(SIGPIPE, SIG_IGN);
}

bool parse_int(const char *text, long long min, long long &value)
{
	char *end = nullptr;
	errno = 0;
	value = std::strtoll(text, &end, 10);
	return errno == 0 && end && *end == '\0' && end != text && value >= min;
}

} // namespace

int main(int argc, char **argv)
{
	Config config;
	std::string config_path;

	// The config file first, so command-line options override it.
	for (int i = 1; i < argc; ++i)
		if (std::string_view(argv[i]) == "--config" && i + 1 < argc)
			config_path = argv[i + 1];
	if (!config_path.empty()) {
		std::string error;
		if (!load_config_file(config_path, config, error)) {
			std::fprintf(stderr, "gazed: error: %s\n", error.c_str());
			return kExitConfig;
		}
	}

	const std::string password_in_file = config.mqtt.password;

	// The user profile ([profiles], daemon/profiles.h) over the file, before
	// the command line.
	{
		std::string error;
		if (!apply_start_profile(config, error)) {
			std::fprintf(stderr, "gazed: error: %s\n", error.c_str());
			return kExitConfig;
		}
	}

	// A password written into a config file others can read (it is usually
	// 0644): said, not refused; password_file is the way (docs/MQTT.md). The
	// file is the start profile's when that sets the password.
	std::string password_warning;
	const std::string password_path = config.mqtt.password != password_in_file
						  ? profile_file(config, config.profiles.active)
						  : config_path;
	if (!password_path.empty() && !config.mqtt.password.empty() && config.mqtt.password_file.empty()) {
		struct stat st {};
		if (::stat(password_path.c_str(), &st) == 0 && (st.st_mode & 044) != 0)
			password_warning = "mqtt.password is written in " + password_path +
					   ", which the group or others can read; put it in mqtt.password_file (chmod 600)";
	}

	// Kept: a reload lays them over the re-read file again.
	CommandLineOverrides overrides;
	bool check_only = false;
	for (int i = 1; i < argc; ++i) {
		const std::string_view arg = argv[i];
		auto value = [&](const char *name) -> const char * {
			if (i + 1 >= argc) {
				std::fprintf(stderr, "gazed: error: %s needs a value\n", name);
				std::exit(kExitUsage);
			}
			return argv[++i];
		};
		long long number = 0;
		if (arg == "--help" || arg == "-h") {
			usage(stdout);
			return kExitOk;
		} else if (arg == "--version") {
			std::printf("gazed %s\n", GAZED_VERSION);
			return kExitOk;
		} else if (arg == "--config") {
			value("--config");
		} else if (arg == "--check-config") {
			check_only = true;
		} else if (arg == "--camera") {
			config.camera = *(overrides.camera = value("--camera"));
		} else if (arg == "--frames") {
			const char *text = value("--frames");
			if (!parse_int(text, 0, number)) {
				std::fprintf(stderr, "gazed: error: --frames: \"%s\" is not a whole number >= 0\n", text);
				return kExitUsage;
			}
			config.max_frames = *(overrides.max_frames = number);
		} else if (arg == "--results") {
			config.results = *(overrides.results = value("--results"));
		} else if (arg == "--record") {
			config.record = *(overrides.record = value("--record"));
		} else if (arg == "--annotate") {
			config.annotate_dir = *(overrides.annotate_dir = value("--annotate"));
		} else if (arg == "--annotate-every") {
			const char *text = value("--annotate-every");
			if (!parse_int(text, 1, number)) {
				std::fprintf(stderr, "gazed: error: --annotate-every: \"%s\" is not a whole number >= 1\n", text);
				return kExitUsage;
			}
			config.annotate_every = *(overrides.annotate_every = static_cast<int>(number));
		} else if (arg == "--realtime") {
			config.camera_config.realtime = overrides.realtime = true;
		} else if (arg == "--loop") {
			config.camera_config.loop = overrides.loop = true;
		} else if (arg == "--no-eyes") {
			overrides.no_eyes = true;
			config.eyes.enabled = false;
		} else if (arg == "--log-level") {
			const char *text = value("--log-level");
			if (!parse_log_level(text, config.log_level)) {
				std::fprintf(stderr, "gazed: error: --log-level: \"%s\" is not error, warning, info or debug\n", text);
				return kExitUsage;
			}
			overrides.log_level = config.log_level;
		} else {
			std::fprintf(stderr, "gazed: error: unknown option \"%s\"\n", argv[i]);
			usage(stderr);
			return kExitUsage;
		}
	}

	if (check_only) {
#if GAZED_WITH_MQTT
		// Its files too: a wrong CA or key file would otherwise show only
		// when the daemon starts.
		if (config.mqtt.enabled) {
			if (!password_warning.empty())
				std::fprintf(stderr, "gazed: warning: %s\n", password_warning.c_str());
			MqttConfig mqtt = config.mqtt;
			std::string error;
			if (!MqttPublisher::check(mqtt, error)) {
				std::fprintf(stderr, "gazed: error: %s: %s\n",
					     config_path.empty() ? "built-in defaults" : config_path.c_str(),
					     error.c_str());
				return kExitConfig;
			}
			// Warnings: the daemon starts with them too.
			std::int64_t expires = 0;
			for (const std::string &line :
			     MqttPublisher::start_warnings(mqtt, static_cast<std::int64_t>(std::time(nullptr)), expires))
				std::fprintf(stderr, "gazed: warning: %s\n", line.c_str());
		}
#endif
		std::printf("gazed: %s: ok (profile %s)\n",
			    config_path.empty() ? "built-in defaults" : config_path.c_str(),
			    config.profiles.active.c_str());
		return kExitOk;
	}

	if (config.mqtt.enabled && !password_warning.empty())
		GAZED_LOG_WARN("%s", password_warning.c_str());
	install_signals();
	RunSummary summary;
	const int code = run_daemon(config, summary, overrides);
	if (summary.frames > 0 || code == kExitOk) {
		GAZED_LOG_INFO("summary: camera %s, %llu frames, face in %llu, %llu acquisitions, "
			       "%llu losses, %llu skipped, %llu dropped, %llu camera reopens, tracker %.2f ms/frame mean "
			       "(max %.2f), %.1f s wall",
			       summary.camera.c_str(), (unsigned long long)summary.frames,
			       (unsigned long long)summary.frames_with_face,
			       (unsigned long long)summary.acquisitions, (unsigned long long)summary.losses,
			       (unsigned long long)summary.skipped_frames,
			       (unsigned long long)summary.dropped_frames,
			       (unsigned long long)summary.camera_reopens, summary.mean_process_ms,
			       summary.max_process_ms, summary.wall_seconds);
	}
	return code;
}
