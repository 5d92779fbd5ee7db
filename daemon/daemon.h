// The daemon's frame loop: camera -> tracker -> result writers, with
// service notifications, signals and reload. main() only parses arguments.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "daemon/config.h"
#include "daemon/reload.h"

namespace gazed::daemon {

// Process exit codes (documented in README and gazed --help).
enum ExitCode : int {
	kExitOk = 0,          // source ended, frame limit reached, or SIGTERM/SIGINT
	kExitRuntime = 1,     // a file source failed mid-stream (a live camera is reopened)
	kExitUsage = 2,       // bad command line
	kExitConfig = 3,      // bad config file or value
	kExitModel = 4,       // landmark model missing, truncated or invalid
	kExitInput = 5,       // camera source missing or unreadable
	kExitOutput = 6,      // results, recording or annotation output cannot be written
};

struct RunSummary {
	std::uint64_t frames = 0;
	std::uint64_t frames_with_face = 0;
	std::uint64_t acquisitions = 0;
	std::uint64_t losses = 0;
	std::uint64_t skipped_frames = 0;
	std::uint64_t dropped_frames = 0;
	std::uint64_t result_write_errors = 0;
	std::uint64_t camera_reopens = 0;     // a live camera came back after failing
	double mean_process_ms = 0.0;
	double max_process_ms = 0.0;
	double wall_seconds = 0.0;
	std::string camera;
};

// Signal handlers call these; the loop acts on them between frames.
void request_stop();
void request_reload();

// The camera specs to try in order: the spec itself, or for "auto" every
// /dev/video* device (v4l2:, where this build has it) and then the bundled
// replay.
std::vector<std::string> camera_candidates(const std::string &spec);

// overrides: the command-line options, laid over the config file again on
// every reload.
int run_daemon(const Config &config, RunSummary &summary,
	       const CommandLineOverrides &overrides = CommandLineOverrides());

} // namespace gazed::daemon
