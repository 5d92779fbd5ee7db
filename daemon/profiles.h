// User profiles: DIR/NAME.toml holds any sections of the main config (except
// [control] and [profiles]) and is layered over it, every key validated with
// the profile's file and line. Applied at start, on `profile NAME` and on
// reload. Per-profile state (calibrations) lives next to it:
// profile_state_path(config, "calibration") is DIR/NAME.calibration.
#pragma once

#include <string>

namespace gazed::daemon {

struct Config;

// Letters, digits, '-', '_' and '.', 1..64 characters, not starting with
// '.': no '/', no "..", so a name never leaves the profile folder.
bool valid_profile_name(const std::string &name, std::string &why);

// DIR/NAME.toml
std::string profile_file(const Config &config, const std::string &name);
// DIR/ACTIVE.SUFFIX for the active profile, e.g. suffix "calibration".
std::string profile_state_path(const Config &config, const char *suffix);

// Layers profile NAME over config and makes it the active one. A missing
// file is no overrides for "default" and an error for any other name. On
// error config is left as it was.
bool apply_profile(const std::string &name, Config &config, std::string &error);

// At start: the remembered profile (DIR/active, [profiles] remember) when it
// is there and valid, else [profiles] active.
bool apply_start_profile(Config &config, std::string &error);

// Stores the active profile in DIR/active for the next start (when
// [profiles] remember); creates DIR if needed.
bool remember_profile(const Config &config, std::string &error);

} // namespace gazed::daemon
