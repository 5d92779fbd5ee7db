// [control] (the local control socket, docs/CONTROL.md) and [profiles] (user
// profiles layered over the config file) as parsed from the config.
#pragma once

#include <string>

namespace gazed::daemon {

inline constexpr const char *kDefaultControlSocket = "/run/gazed/control.sock";

struct ControlConfig {
	// Unix stream socket, "" disables it. The built-in default lives in the
	// unit's RuntimeDirectory: when that directory is absent (gazed run by
	// hand) the daemon runs without a socket and says so; a path set in a
	// config file must work or gazed stops (exit 6).
	std::string socket = kDefaultControlSocket;
	bool socket_set = false;             // socket came from a config file
	unsigned mode = 0660;                // permission bits of the socket file
	std::string group;                   // group owning the socket, "" unchanged
	// `record` writes camera images of the person in view: off unless the
	// administrator allows it.
	bool allow_record = false;
	std::string record_dir = "/var/lib/gazed/recordings";
	int max_record_seconds = 300;
};

struct ProfilesConfig {
	std::string dir = "/var/lib/gazed/profiles";
	std::string active = "default";
	// A `profile NAME` switch is stored in DIR/active and used at the next
	// start instead of `active`.
	bool remember = true;
};

} // namespace gazed::daemon
