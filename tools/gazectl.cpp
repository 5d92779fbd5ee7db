// gazectl: sends one command to gazed's control socket and prints the reply
// (docs/CONTROL.md). Exit codes: 0 done, 1 gazed answered with an error, 2
// usage, 3 gazed cannot be reached (no socket, refused, no permission), 4 no
// or a malformed reply.
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <string_view>
#include <vector>

#include <poll.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <time.h>
#include <unistd.h>

#include <nlohmann/json.hpp>

namespace {

enum Exit { kOk = 0, kReplyError = 1, kUsage = 2, kUnreachable = 3, kBadReply = 4 };

constexpr const char *kDefaultSocket = "/run/gazed/control.sock";

void usage(std::FILE *out)
{
	std::fprintf(out,
		"usage: gazectl [--socket PATH] [--json] [--timeout SECONDS] COMMAND\n"
		"commands:\n"
		"  status                  frame rate, latency, tracking, calibration, counters\n"
		"  calibrate [drift]       start the pointer calibration; drift: re-centre the one in use\n"
		"  profile NAME            switch to the user profile NAME (PROFILES_DIR/NAME.toml),\n"
		"                          applied as a reload is\n"
		"  reload                  reload the config file and the active profile (as SIGHUP):\n"
		"                          [blink], [pointer], [attention], [screen], [hid], [gpio],\n"
		"                          thresholds and log level change live; the reply names\n"
		"                          changed sections that need a restart ([camera], models,\n"
		"                          [mqtt], ...); a bad value refuses it, naming key and file\n"
		"  record SECONDS [PATH]   record the next SECONDS of frames and results (.gzrec);\n"
		"                          the file contains camera images; needs [control] allow_record\n"
		"options:\n"
		"  --socket PATH   control socket (default $GAZED_CONTROL_SOCKET or %s)\n"
		"  --json          print gazed's JSON reply as it is\n"
		"  --timeout S     wait this long for the reply (default 10)\n"
		"exit codes: 0 done, 1 gazed answered with an error, 2 usage, 3 gazed not reachable\n"
		"  (socket missing, connection refused, permission denied), 4 no or a bad reply\n",
		kDefaultSocket);
}

std::int64_t monotonic_ms()
{
	timespec ts;
	clock_gettime(CLOCK_MONOTONIC, &ts);
	return std::int64_t(ts.tv_sec) * 1000 + ts.tv_nsec / 1000000;
}

int connect_to(const std::string &path)
{
	sockaddr_un address = {};
	address.sun_family = AF_UNIX;
	if (path.empty() || path.size() >= sizeof(address.sun_path)) {
		std::fprintf(stderr, "gazectl: error: \"%s\" is not a usable socket path\n", path.c_str());
		return -1;
	}
	std::memcpy(address.sun_path, path.c_str(), path.size() + 1);
	const int fd = ::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
	if (fd < 0) {
		std::fprintf(stderr, "gazectl: error: socket(): %s\n", std::strerror(errno));
		return -1;
	}
	if (::connect(fd, reinterpret_cast<sockaddr *>(&address), sizeof(address)) == 0)
		return fd;
	const int e = errno;
	::close(fd);
	if (e == ENOENT)
		std::fprintf(stderr, "gazectl: error: %s does not exist: is gazed running with a "
				     "control socket ([control] socket)?\n", path.c_str());
	else if (e == ECONNREFUSED)
		std::fprintf(stderr, "gazectl: error: %s: connection refused: gazed is not running "
				     "(a stale socket file)\n", path.c_str());
	else if (e == EACCES || e == EPERM)
		std::fprintf(stderr, "gazectl: error: %s: permission denied: the socket's mode and "
				     "group ([control] mode, group) do not let this user in\n",
			     path.c_str());
	else
		std::fprintf(stderr, "gazectl: error: %s: cannot connect: %s\n", path.c_str(),
			     std::strerror(e));
	return -1;
}

// Sends line, reads one reply line; false with a message on stderr.
bool exchange(int fd, const std::string &line, int timeout_ms, std::string &reply)
{
	const std::string request = line + "\n";
	if (::send(fd, request.data(), request.size(), MSG_NOSIGNAL) != ssize_t(request.size())) {
		std::fprintf(stderr, "gazectl: error: cannot send the request: %s\n", std::strerror(errno));
		return false;
	}
	const std::int64_t deadline = monotonic_ms() + timeout_ms;
	char buffer[4096];
	while (reply.find('\n') == std::string::npos) {
		const std::int64_t left = deadline - monotonic_ms();
		pollfd in = { fd, POLLIN, 0 };
		if (left <= 0 || ::poll(&in, 1, int(left)) == 0) {
			std::fprintf(stderr, "gazectl: error: no reply from gazed within %d ms\n", timeout_ms);
			return false;
		}
		const ssize_t got = ::recv(fd, buffer, sizeof(buffer), 0);
		if (got < 0 && errno == EINTR)
			continue;
		if (got <= 0) {
			std::fprintf(stderr, "gazectl: error: gazed closed the connection without a "
					     "complete reply\n");
			return false;
		}
		reply.append(buffer, std::size_t(got));
	}
	reply.resize(reply.find('\n'));
	return true;
}

std::string number(const nlohmann::json &value, int decimals, const char *unit = "")
{
	if (!value.is_number())
		return "n/a";
	char text[64];
	std::snprintf(text, sizeof(text), "%.*f%s", decimals, value.get<double>(), unit);
	return text;
}

std::string text_of(const nlohmann::json &value)
{
	if (value.is_string())
		return value.get<std::string>();
	if (value.is_boolean())
		return value.get<bool>() ? "yes" : "no";
	if (value.is_null())
		return "n/a";
	return value.dump();
}

void print_status(const nlohmann::json &s)
{
	const auto &lat = s.value("latency_ms", nlohmann::json::object());
	const auto &tr = s.value("tracking", nlohmann::json::object());
	const auto &eyes = s.value("eyes", nlohmann::json::object());
	const auto &cal = s.value("calibration", nlohmann::json::object());
	const auto &hid = s.value("hid", nlohmann::json::object());
	const auto &gpio = s.value("gpio", nlohmann::json::object());
	const auto &rec = s.value("recording", nlohmann::json::object());
	const auto &mqtt = s.value("mqtt", nlohmann::json::object());
	const auto &set = s.value("settings", nlohmann::json::object());
	std::printf("gazed       up %s s, profile %s, camera %s%s\n", number(s["uptime_s"], 1).c_str(),
		    text_of(s["profile"]).c_str(), text_of(s["camera"]).c_str(),
		    s.value("camera_live", false) ? " (live)" : "");
	std::printf("frames      %s (face in %s), %s fps over the last second, %s dropped, %s skipped, "
		    "last %s s ago\n",
		    text_of(s["frames"]).c_str(), text_of(s["frames_with_face"]).c_str(),
		    number(s["fps"], 1).c_str(), text_of(s["dropped_frames"]).c_str(),
		    text_of(s["skipped_frames"]).c_str(), number(s["last_frame_age_s"], 2).c_str());
	std::printf("latency     processing %s mean, %s max; capture to result %s mean, %s max\n",
		    number(lat["process_mean"], 2, " ms").c_str(),
		    number(lat["process_max"], 2, " ms").c_str(),
		    number(lat["capture_to_result_mean"], 2, " ms").c_str(),
		    number(lat["capture_to_result_max"], 2, " ms").c_str());
	std::printf("tracking    %s, face %s, fit quality %s, %s acquisitions, %s losses\n",
		    text_of(tr["state"]).c_str(), text_of(tr["face"]).c_str(),
		    number(tr["fit_quality"], 2).c_str(), text_of(tr["acquisitions"]).c_str(),
		    text_of(tr["losses"]).c_str());
	if (eyes.value("enabled", false)) {
		std::string line;
		for (const char *side : { "right", "left" }) {
			const auto &eye = eyes.value(side, nlohmann::json::object());
			line += std::string(line.empty() ? "" : ", ") + side + " " +
				(!eye.value("observed", false) ? "not observed"
				 : eye.value("closed", false)  ? "closed"
							       : "open") +
				" (P(open) " + number(eye["open"], 2) + ")";
		}
		std::printf("eyes        %s; gaze %s%s, yaw %s, pitch %s, iris %s\n", line.c_str(),
			    eyes.value("gaze_valid", false) ? "valid" : "not valid",
			    eyes.value("gaze_held", false) ? " (held)" : "",
			    number(eyes["gaze_yaw_deg"], 1, " deg").c_str(),
			    number(eyes["gaze_pitch_deg"], 1, " deg").c_str(),
			    eyes.value("gaze_calibrated", false) ? "calibrated" : "population value");
	} else {
		std::printf("eyes        eye stage off\n");
	}
	std::printf("calibration %s, residual %s, %s\n", text_of(cal["state"]).c_str(),
		    number(cal["residual_deg"], 2, " deg").c_str(),
		    number(cal["residual_px"], 1, " px").c_str());
	std::printf("hid         %s: %s reports sent, %s dropped, %s reopens\n",
		    hid.value("active", false) ? "on" : "off", text_of(hid["reports_sent"]).c_str(),
		    text_of(hid["reports_dropped"]).c_str(), text_of(hid["reopens"]).c_str());
	std::printf("gpio        %s: %s pulses, %s suppressed, %s button presses\n",
		    gpio.value("active", false) ? "on" : "off", text_of(gpio["pulses"]).c_str(),
		    text_of(gpio["suppressed"]).c_str(), text_of(gpio["button_presses"]).c_str());
	if (mqtt.value("enabled", false)) {
		const std::string last_error = mqtt.value("last_error", std::string());
		const std::string tls_expires = mqtt.value("tls_expires", std::string());
		std::printf("mqtt        %s: %s queued, %s acknowledged, %s buffered, %s dropped, "
			    "%s connects, %s failed%s%s%s%s\n",
			    mqtt.value("connected", false) ? "connected" : "not connected",
			    text_of(mqtt["queued"]).c_str(), text_of(mqtt["acknowledged"]).c_str(),
			    text_of(mqtt["buffered"]).c_str(), text_of(mqtt["dropped"]).c_str(),
			    text_of(mqtt["connects"]).c_str(), text_of(mqtt["connect_failures"]).c_str(),
			    tls_expires.empty() ? "" : "; TLS certificate until ", tls_expires.c_str(),
			    last_error.empty() ? "" : "; last: ", last_error.c_str());
	} else {
		std::printf("mqtt        off\n");
	}
	if (rec.value("active", false))
		std::printf("recording   %s: %s frames, %s s left (camera images)\n",
			    text_of(rec["path"]).c_str(), text_of(rec["frames"]).c_str(),
			    number(rec["seconds_left"], 1).c_str());
	else if (!rec.value("last_path", std::string()).empty())
		std::printf("recording   none; last %s: %s frames%s%s\n",
			    text_of(rec["last_path"]).c_str(), text_of(rec["last_frames"]).c_str(),
			    rec.value("last_error", std::string()).empty() ? "" : ", ",
			    rec.value("last_error", std::string()).c_str());
	else
		std::printf("recording   none\n");
	std::printf("settings    log_level %s, min_fit_quality %s, min_face_px %s\n",
		    text_of(set["log_level"]).c_str(), number(set["min_fit_quality"], 2).c_str(),
		    text_of(set["min_face_px"]).c_str());
	const auto &blink = set.value("blink", nlohmann::json::object());
	if (blink.value("enabled", false))
		std::printf("blink       on: blink %s ms hold (max %s), wink %s, double blink %s, eyes "
			    "open %s, refractory %s ms, press %s ms\n",
			    text_of(blink["hold_ms"]).c_str(), text_of(blink["max_ms"]).c_str(),
			    blink.value("wink", false) ? "on" : "off",
			    blink.value("double_blink", false) ? "on" : "off",
			    blink.value("eyes_open", false) ? "on" : "off",
			    text_of(blink["refractory_ms"]).c_str(), text_of(blink["press_ms"]).c_str());
	else
		std::printf("blink       off\n");
	const auto &att = set.value("attention", nlohmann::json::object());
	const auto &now = s.value("attention", nlohmann::json::object());
	if (att.value("enabled", false))
		std::printf("attention   on: source %s, margin %s mm, min look %s ms, end grace %s ms; "
			    "now %s, %s looks, %s people in view, %s looking\n",
			    text_of(att["source"]).c_str(), number(att["margin_mm"], 0).c_str(),
			    text_of(att["min_look_ms"]).c_str(), text_of(att["end_grace_ms"]).c_str(),
			    now.value("active", false) ? "in a look" : now.value("looking", false) ? "looking" : "not looking",
			    text_of(now["looks"]).c_str(), text_of(now["people_in_view"]).c_str(),
			    text_of(now["people_looking"]).c_str());
	else
		std::printf("attention   off\n");
	const auto &ptr = set.value("pointer", nlohmann::json::object());
	std::printf("pointer     %s%s%s\n", ptr.value("enabled", false) ? "on, source " : "off",
		    ptr.value("enabled", false) ? text_of(ptr["source"]).c_str() : "", "");
	const auto &rel = s.value("last_reload", nlohmann::json::object());
	if (rel.value("count", 0) > 0)
		std::printf("reload      %s reloads; last %s: %s\n", text_of(rel["count"]).c_str(),
			    rel.value("ok", false) ? "ok" : "FAILED", text_of(rel["message"]).c_str());
}

} // namespace

int main(int argc, char **argv)
{
	std::string socket_path = std::getenv("GAZED_CONTROL_SOCKET") ? std::getenv("GAZED_CONTROL_SOCKET")
								       : kDefaultSocket;
	bool json = false;
	int timeout_ms = 10000;
	std::vector<std::string> words;
	for (int i = 1; i < argc; ++i) {
		const std::string_view arg = argv[i];
		if (!words.empty()) {
			words.emplace_back(arg);
		} else if (arg == "--help" || arg == "-h") {
			usage(stdout);
			return kOk;
		} else if (arg == "--json") {
			json = true;
		} else if (arg == "--socket" || arg == "--timeout") {
			if (i + 1 >= argc) {
				std::fprintf(stderr, "gazectl: error: %s needs a value\n", argv[i]);
				return kUsage;
			}
			if (arg == "--socket") {
				socket_path = argv[++i];
			} else {
				char *end = nullptr;
				const double seconds = std::strtod(argv[++i], &end);
				if (!end || *end || !(seconds > 0.0 && seconds <= 3600.0)) {
					std::fprintf(stderr, "gazectl: error: --timeout: \"%s\" is not a "
							     "number of seconds in (0, 3600]\n", argv[i]);
					return kUsage;
				}
				timeout_ms = int(std::lround(seconds * 1000.0));
			}
		} else if (!arg.empty() && arg[0] == '-') {
			std::fprintf(stderr, "gazectl: error: unknown option \"%s\"\n", argv[i]);
			usage(stderr);
			return kUsage;
		} else {
			words.emplace_back(arg);
		}
	}
	if (words.empty()) {
		std::fprintf(stderr, "gazectl: error: no command\n");
		usage(stderr);
		return kUsage;
	}
	const std::string &command = words[0];
	const std::size_t n = words.size() - 1;
	const bool known = (command == "status" && n == 0) || (command == "reload" && n == 0) ||
			   command == "calibrate" || (command == "profile" && n == 1) ||
			   (command == "record" && (n == 1 || n == 2));
	if (!known) {
		std::fprintf(stderr, "gazectl: error: unknown command or wrong arguments: \"%s\"\n",
			     command.c_str());
		usage(stderr);
		return kUsage;
	}
	std::string line;
	for (const std::string &word : words) {
		if (word.find_first_of(" \t\r\n") != std::string::npos) {
			std::fprintf(stderr, "gazectl: error: \"%s\": arguments cannot contain spaces\n",
				     word.c_str());
			return kUsage;
		}
		line += (line.empty() ? "" : " ") + word;
	}
	if (command == "record")
		std::fprintf(stderr, "gazectl: note: a recording contains camera images of whoever is "
				     "in view; handle the file as personal data\n");

	const int fd = connect_to(socket_path);
	if (fd < 0)
		return kUnreachable;
	std::string reply;
	const bool got = exchange(fd, line, timeout_ms, reply);
	::close(fd);
	if (!got)
		return kBadReply;
	nlohmann::json parsed = nlohmann::json::parse(reply, nullptr, false);
	if (parsed.is_discarded() || !parsed.is_object() || !parsed.contains("ok")) {
		std::fprintf(stderr, "gazectl: error: gazed's reply is not a JSON object: %s\n",
			     reply.c_str());
		return kBadReply;
	}
	const bool ok = parsed.value("ok", false);
	if (json)
		std::printf("%s\n", reply.c_str());
	if (!ok) {
		std::fprintf(stderr, "gazectl: gazed: %s\n", parsed.value("error", std::string("?")).c_str());
		return kReplyError;
	}
	if (json)
		return kOk;
	if (command == "status")
		print_status(parsed);
	else if (command == "profile")
		std::printf("profile %s (was %s, %s)\n%s\nnote: %s\n", text_of(parsed["profile"]).c_str(),
			    text_of(parsed["previous"]).c_str(), text_of(parsed["file"]).c_str(),
			    text_of(parsed["message"]).c_str(), text_of(parsed["note"]).c_str());
	else if (command == "record")
		std::printf("recording %s s into %s\nnote: %s\n", text_of(parsed["seconds"]).c_str(),
			    text_of(parsed["path"]).c_str(), text_of(parsed["warning"]).c_str());
	else
		std::printf("%s\n", text_of(parsed["message"]).c_str());
	return kOk;
}
