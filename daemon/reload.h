// Live reload (SIGHUP, `gazectl reload`, `gazectl profile NAME`; docs/CONTROL.md
// "Reload"): the config file is read again with the real parser, the active
// (or the new) profile layered over it and the command-line options over
// that; then what differs from the running config is either applied live or
// named as needing a restart. Nothing here runs per frame.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "daemon/config.h"

namespace gazed::daemon {

// The command-line options that override the config file (gazed --help),
// kept so that a reload lays them over the re-read file again: a reload
// never undoes --camera, --no-eyes, --results, ...
struct CommandLineOverrides {
	std::optional<std::string> camera;
	std::optional<std::int64_t> max_frames;
	std::optional<std::string> results;
	std::optional<std::string> record;
	std::optional<std::string> annotate_dir;
	std::optional<int> annotate_every;
	bool realtime = false;
	bool loop = false;
	bool no_eyes = false;
	std::optional<LogLevel> log_level;

	void apply(Config &config) const;
};

// What a fresh config changes against the running one.
struct ReloadChanges {
	// Applied live.
	bool thresholds = false;        // [tracker] min_fit_quality, min_face_px, box_hold_px, reframe_iou
	bool log_level = false;         // [daemon] log_level
	bool blink = false;             // any [blink] key
	bool attention = false;         // any [attention] key or [screen]
	bool attention_rules = false;   // the look rules or [screen]: a look in progress ends
	bool pointer = false;           // any [pointer] key (calibration file included) or [screen]
	bool screen = false;            // [screen]
	bool hid = false;               // [hid]: the HID devices are reopened
	bool gpio = false;              // [gpio]: the GPIO lines are reopened
	bool other_live = false;        // annotate_every, camera timeout_ms, [control] record keys
	// What changed, as sections or keys: live ("[blink]", "[tracker]
	// min_fit_quality", ...) and not applied until a restart ("[camera]",
	// "[tracker] landmark_model", "[mqtt]", ...).
	std::vector<std::string> live;
	std::vector<std::string> restart;

	bool any_live() const { return !live.empty(); }
};

ReloadChanges compare_configs(const Config &running, const Config &fresh);

// Checks of a fresh config against the running daemon that the parser
// cannot make on the file alone: [attention] with source "gaze" or
// eyes_open needs the eye stage as it runs (--no-eyes or eyes.enabled =
// false at start keep it off until a restart); attention.events and the
// running results cannot both be stdout. False with error naming the keys
// and the file.
bool check_reload(const Config &running, const Config &fresh, std::string &error);

// "[blink], [pointer]" for the live part ("" when nothing changed) and
// "[camera], [mqtt]" for the restart part ("" when none).
std::string live_sections(const ReloadChanges &changes);
std::string restart_sections(const ReloadChanges &changes);

} // namespace gazed::daemon
