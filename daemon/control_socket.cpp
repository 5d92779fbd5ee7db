#include "daemon/control_socket.h"

#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <vector>

#include <fcntl.h>
#include <grp.h>
#include <poll.h>
#include <sys/eventfd.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <time.h>
#include <unistd.h>

#include "daemon/log.h"
#include "daemon/tls_certificate.h"

namespace gazed::daemon {

namespace {

// A client has this long to send its line and take the reply.
constexpr int kClientTimeoutMs = 2000;

std::int64_t monotonic_ns()
{
	timespec ts;
	clock_gettime(CLOCK_MONOTONIC, &ts);
	return static_cast<std::int64_t>(ts.tv_sec) * 1000000000 + ts.tv_nsec;
}

const char *kKnownCommands = "status, calibrate, profile NAME, reload, record SECONDS [PATH]";

std::vector<std::string_view> split_words(std::string_view line)
{
	std::vector<std::string_view> words;
	std::size_t i = 0;
	while (i < line.size()) {
		while (i < line.size() && (line[i] == ' ' || line[i] == '\t'))
			++i;
		std::size_t end = i;
		while (end < line.size() && line[end] != ' ' && line[end] != '\t')
			++end;
		if (end > i)
			words.push_back(line.substr(i, end - i));
		i = end;
	}
	return words;
}

const char *track_state_name(algo::TrackState state)
{
	switch (state) {
	case algo::TrackState::NoFace: return "no_face";
	case algo::TrackState::Acquired: return "acquired";
	case algo::TrackState::Tracked: return "tracked";
	}
	return "?";
}

// Appends "key":value pieces of one JSON object.
class JsonObject {
public:
	explicit JsonObject(std::string &out) : out_(out) { out_ += '{'; }
	void key(const char *name)
	{
		if (!first_)
			out_ += ',';
		first_ = false;
		out_ += '"';
		out_ += name;
		out_ += "\":";
	}
	void add(const char *name, bool value)
	{
		key(name);
		out_ += value ? "true" : "false";
	}
	void add(const char *name, std::uint64_t value)
	{
		key(name);
		out_ += std::to_string(value);
	}
	void add(const char *name, int value)
	{
		key(name);
		out_ += std::to_string(value);
	}
	void add(const char *name, double value, int decimals = 3)
	{
		key(name);
		if (!std::isfinite(value)) {
			out_ += "null";
			return;
		}
		char text[64];
		std::snprintf(text, sizeof(text), "%.*f", decimals, value);
		out_ += text;
	}
	void add(const char *name, const char *value) { add(name, std::string_view(value)); }
	void add(const char *name, std::string_view value)
	{
		key(name);
		out_ += '"';
		out_ += json_escape(value);
		out_ += '"';
	}
	void add_null(const char *name)
	{
		key(name);
		out_ += "null";
	}
	void close() { out_ += '}'; }

private:
	std::string &out_;
	bool first_ = true;
};

} // namespace

bool parse_control_request(std::string_view line, ControlRequest &request, std::string &error)
{
	if (!line.empty() && line.back() == '\r')
		line.remove_suffix(1);
	for (char c : line)
		if (static_cast<unsigned char>(c) < 0x20 && c != '\t') {
			error = "the request is not a line of text";
			return false;
		}
	const std::vector<std::string_view> words = split_words(line);
	if (words.empty()) {
		error = std::string("empty request (known: ") + kKnownCommands + ")";
		return false;
	}
	const std::string_view command = words[0];
	request = ControlRequest{};
	auto arguments = [&](std::size_t min, std::size_t max, const char *usage) {
		if (words.size() - 1 < min || words.size() - 1 > max) {
			error = std::string("usage: ") + usage;
			return false;
		}
		return true;
	};
	if (command == "status") {
		request.command = ControlCommand::Status;
		return arguments(0, 0, "status");
	}
	if (command == "reload") {
		request.command = ControlCommand::Reload;
		return arguments(0, 0, "reload");
	}
	if (command == "calibrate") {
		request.command = ControlCommand::Calibrate;
		const std::size_t at = line.find("calibrate") + 9;
		std::string_view rest = line.substr(at);
		while (!rest.empty() && (rest.front() == ' ' || rest.front() == '\t'))
			rest.remove_prefix(1);
		while (!rest.empty() && (rest.back() == ' ' || rest.back() == '\t'))
			rest.remove_suffix(1);
		request.argument = std::string(rest);
		return true;
	}
	if (command == "profile") {
		request.command = ControlCommand::Profile;
		if (!arguments(1, 1, "profile NAME"))
			return false;
		request.argument = std::string(words[1]);
		return true;
	}
	if (command == "record") {
		request.command = ControlCommand::Record;
		if (!arguments(1, 2, "record SECONDS [PATH]"))
			return false;
		const std::string_view text = words[1];
		long long seconds = 0;
		bool digits = !text.empty() && text.size() <= 9;
		for (char c : text) {
			if (c < '0' || c > '9')
				digits = false;
			else
				seconds = seconds * 10 + (c - '0');
		}
		if (!digits || seconds < 1) {
			error = "record: SECONDS must be a whole number >= 1, not \"" + std::string(text) +
				"\"";
			return false;
		}
		request.seconds = static_cast<int>(seconds);
		if (words.size() == 3)
			request.argument = std::string(words[2]);
		return true;
	}
	error = "unknown command \"" + std::string(command.substr(0, 64)) + "\" (known: " +
		kKnownCommands + ")";
	return false;
}

std::string json_escape(std::string_view text)
{
	std::string out;
	out.reserve(text.size());
	for (char c : text) {
		const unsigned char u = static_cast<unsigned char>(c);
		if (c == '"' || c == '\\') {
			out += '\\';
			out += c;
		} else if (c == '\n') {
			out += "\\n";
		} else if (u < 0x20 || u == 0x7f) {
			char hex[8];
			std::snprintf(hex, sizeof(hex), "\\u%04x", u);
			out += hex;
		} else {
			out += c;
		}
	}
	return out;
}

std::string control_error_reply(std::string_view message)
{
	return "{\"ok\":false,\"error\":\"" + json_escape(message) + "\"}";
}

std::string format_status_reply(const ControlStatus &s, std::int64_t now_ns)
{
	std::string out;
	JsonObject o(out);
	o.add("ok", true);
	o.add("command", "status");
	o.add("uptime_s", s.uptime_s, 1);
	o.add("profile", s.profile);
	o.add("camera", s.camera);
	o.add("camera_live", s.camera_live);
	o.add("last_frame_age_s", s.published_ns ? double(now_ns - s.published_ns) * 1e-9 : NAN, 3);
	o.add("fps", s.fps, 2);
	o.key("latency_ms");
	{
		JsonObject l(out);
		l.add("process_mean", s.process_ms_mean);
		l.add("process_max", s.process_ms_max);
		if (s.capture_latency_valid) {
			l.add("capture_to_result_mean", s.capture_latency_ms_mean);
			l.add("capture_to_result_max", s.capture_latency_ms_max);
		} else {
			l.add_null("capture_to_result_mean");
			l.add_null("capture_to_result_max");
		}
		l.add("process_mean_since_start", s.process_ms_mean_total);
		l.add("process_max_since_start", s.process_ms_max_total);
		l.close();
	}
	o.add("frames", s.frames);
	o.add("frames_with_face", s.frames_with_face);
	o.add("dropped_frames", s.dropped_frames);
	o.add("skipped_frames", s.skipped_frames);
	o.key("tracking");
	{
		JsonObject t(out);
		t.add("state", track_state_name(s.state));
		t.add("face", s.face);
		t.add("fit_quality", double(s.fit_quality));
		t.add("acquisitions", s.acquisitions);
		t.add("losses", s.losses);
		t.close();
	}
	o.key("eyes");
	{
		JsonObject e(out);
		e.add("enabled", s.eyes_enabled);
		const char *names[2] = { "right", "left" };
		for (int i = 0; i < 2; ++i) {
			e.key(names[i]);
			JsonObject eye(out);
			eye.add("observed", s.eye_observed[i]);
			eye.add("closed", s.eye_closed[i]);
			eye.add("open", double(s.eye_open[i]));
			eye.close();
		}
		e.add("gaze_valid", s.gaze_valid);
		e.add("gaze_held", s.gaze_held);
		e.add("gaze_calibrated", s.gaze_calibrated);
		e.add("gaze_yaw_deg", s.gaze_yaw_deg, 2);
		e.add("gaze_pitch_deg", s.gaze_pitch_deg, 2);
		e.close();
	}
	o.key("attention");
	{
		JsonObject a(out);
		a.add("looking", s.attention_looking);
		a.add("active", s.attention_active);
		a.add("looks", s.attention_looks);
		a.add("people_in_view", s.people_in_view);
		a.add("people_looking", s.people_looking);
		a.close();
	}
	o.key("calibration");
	{
		JsonObject c(out);
		c.add("state", s.calibration.state);
		c.add("residual_deg", s.calibration.residual_deg >= 0.0 ? s.calibration.residual_deg : NAN);
		c.add("residual_px", s.calibration.residual_px >= 0.0 ? s.calibration.residual_px : NAN);
		c.add("head_compensated", s.calibration.head_compensated);
		c.close();
	}
	o.key("hid");
	{
		JsonObject h(out);
		h.add("active", s.hid_active);
		h.add("reports_sent", s.hid_sent);
		h.add("reports_dropped", s.hid_dropped);
		h.add("reopens", s.hid_reopens);
		h.close();
	}
	o.key("gpio");
	{
		JsonObject g(out);
		g.add("active", s.gpio_active);
		g.add("pulses", s.gpio_pulses);
		g.add("suppressed", s.gpio_suppressed);
		g.add("button_presses", s.gpio_button_presses);
		g.close();
	}
	o.key("mqtt");
	{
		JsonObject m(out);
		m.add("enabled", s.mqtt_enabled);
		m.add("connected", s.mqtt.connected);
		m.add("queued", s.mqtt.queued);
		m.add("acknowledged", s.mqtt.acknowledged);
		m.add("buffered", std::uint64_t(s.mqtt.buffered));
		m.add("dropped", s.mqtt.dropped);
		m.add("connects", s.mqtt.connects);
		m.add("connect_failures", s.mqtt.connect_failures);
		m.add("last_error", s.mqtt.last_error);
		// ISO 8601, "" without TLS.
		std::string expires;
		if (s.mqtt.tls_expires != 0) {
			expires = format_utc(s.mqtt.tls_expires);   // "YYYY-MM-DD HH:MM:SS UTC"
			expires[10] = 'T';
			expires.resize(19);
			expires += 'Z';
		}
		m.add("tls_expires", std::string_view(expires));
		m.close();
	}
	o.key("recording");
	{
		JsonObject r(out);
		r.add("active", s.recording);
		if (s.recording) {
			r.add("path", s.record_path);
			r.add("frames", s.record_frames);
			r.add("seconds_left", s.record_seconds_left, 1);
		}
		r.add("last_path", s.last_record_path);
		r.add("last_frames", s.last_record_frames);
		r.add("last_error", s.last_record_error);
		r.close();
	}
	o.key("settings");
	{
		JsonObject c(out);
		c.add("log_level", s.log_level);
		c.add("min_fit_quality", double(s.min_fit_quality));
		c.add("min_face_px", s.min_face_px);
		c.key("blink");
		{
			JsonObject b(out);
			b.add("enabled", s.blink_enabled);
			b.add("hold_ms", s.blink_hold_ms);
			b.add("max_ms", s.blink_max_ms);
			b.add("wink", s.blink_wink);
			b.add("double_blink", s.blink_double_blink);
			b.add("eyes_open", s.blink_eyes_open);
			b.add("refractory_ms", s.blink_refractory_ms);
			b.add("press_ms", s.blink_press_ms);
			b.close();
		}
		c.key("attention");
		{
			JsonObject a(out);
			a.add("enabled", s.attention_enabled);
			a.add("source", s.attention_source);
			a.add("margin_mm", s.attention_margin_mm, 1);
			a.add("min_look_ms", s.attention_min_look_ms);
			a.add("end_grace_ms", s.attention_end_grace_ms);
			a.close();
		}
		c.key("pointer");
		{
			JsonObject p(out);
			p.add("enabled", s.pointer_enabled);
			p.add("source", s.pointer_source);
			p.close();
		}
		c.close();
	}
	o.key("last_reload");
	{
		JsonObject r(out);
		r.add("count", s.reloads);
		r.add("ok", s.reload_ok);
		r.add("message", s.reload_message);
		r.close();
	}
	o.close();
	return out;
}

ControlServer::~ControlServer() { close(); }

bool ControlServer::open(const ControlConfig &config, std::string &error)
{
	close();
	const std::string &path = config.socket;
	sockaddr_un address = {};
	address.sun_family = AF_UNIX;
	if (path.empty() || path.size() >= sizeof(address.sun_path)) {
		error = "control socket \"" + path + "\": not a usable Unix socket path";
		return false;
	}
	std::memcpy(address.sun_path, path.c_str(), path.size() + 1);
	const std::string dir = std::filesystem::path(path).parent_path().string();
	struct stat dir_stat;
	if (::stat(dir.c_str(), &dir_stat) != 0 || !S_ISDIR(dir_stat.st_mode)) {
		error = "control socket " + path + ": directory " + dir + " does not exist";
		return false;
	}
	if (::access(dir.c_str(), W_OK | X_OK) != 0) {
		error = "control socket " + path + ": directory " + dir + " is not writable: " +
			std::strerror(errno);
		return false;
	}
	gid_t gid = gid_t(-1);
	if (!config.group.empty()) {
		group entry, *found = nullptr;
		char buffer[4096];
		if (getgrnam_r(config.group.c_str(), &entry, buffer, sizeof(buffer), &found) != 0 ||
		    !found) {
			error = "control socket " + path + ": group \"" + config.group + "\" does not exist";
			return false;
		}
		gid = found->gr_gid;
	}

	const int fd = ::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC | SOCK_NONBLOCK, 0);
	if (fd < 0) {
		error = "control socket " + path + ": socket(): " + std::strerror(errno);
		return false;
	}
	struct stat existing;
	if (::lstat(path.c_str(), &existing) == 0) {
		if (!S_ISSOCK(existing.st_mode)) {
			error = "control socket " + path + ": exists and is not a socket; not replacing it";
			::close(fd);
			return false;
		}
		// Someone answering on it is a running gazed; nobody: a stale file.
		const int probe = ::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
		const bool live = probe >= 0 &&
				  ::connect(probe, reinterpret_cast<sockaddr *>(&address), sizeof(address)) == 0;
		if (probe >= 0)
			::close(probe);
		if (live) {
			error = "control socket " + path + ": another process is listening on it "
							   "(is gazed already running?)";
			::close(fd);
			return false;
		}
		if (::unlink(path.c_str()) != 0) {
			error = "control socket " + path + ": cannot remove the stale socket: " +
				std::strerror(errno);
			::close(fd);
			return false;
		}
		GAZED_LOG_INFO("control socket %s: replaced a stale socket file", path.c_str());
	}
	if (::bind(fd, reinterpret_cast<sockaddr *>(&address), sizeof(address)) != 0) {
		error = "control socket " + path + ": bind(): " + std::strerror(errno);
		::close(fd);
		return false;
	}
	auto fail = [&](const std::string &what) {
		error = "control socket " + path + ": " + what + ": " + std::strerror(errno);
		::close(fd);
		::unlink(path.c_str());
		return false;
	};
	if (gid != gid_t(-1) && ::chown(path.c_str(), uid_t(-1), gid) != 0)
		return fail("cannot give it to group " + config.group);
	if (::chmod(path.c_str(), config.mode) != 0)
		return fail("cannot set its mode");
	if (::listen(fd, 8) != 0)
		return fail("listen()");
	struct stat bound;
	if (::stat(path.c_str(), &bound) != 0)
		return fail("stat()");
	wake_fd_ = ::eventfd(0, EFD_CLOEXEC | EFD_NONBLOCK);
	if (wake_fd_ < 0)
		return fail("eventfd()");
	socket_dev_ = bound.st_dev;
	socket_ino_ = bound.st_ino;
	listen_fd_ = fd;
	path_ = path;
	stopping_ = false;
	thread_ = std::thread([this] { serve(); });
	return true;
}

void ControlServer::close()
{
	if (listen_fd_ < 0)
		return;
	{
		std::lock_guard<std::mutex> lock(mutex_);
		stopping_ = true;
	}
	answered_cv_.notify_all();
	const std::uint64_t one = 1;
	if (::write(wake_fd_, &one, sizeof(one)) < 0)
		GAZED_LOG_WARN("control socket: cannot wake its thread: %s", std::strerror(errno));
	if (thread_.joinable())
		thread_.join();
	::close(listen_fd_);
	::close(wake_fd_);
	listen_fd_ = wake_fd_ = -1;
	// Only our own socket: a newer gazed may have replaced it meanwhile.
	struct stat now;
	if (::lstat(path_.c_str(), &now) == 0 && now.st_dev == socket_dev_ && now.st_ino == socket_ino_)
		::unlink(path_.c_str());
}

void ControlServer::publish(const ControlStatus &status)
{
	std::lock_guard<std::mutex> lock(mutex_);
	snapshot_ = status;
}

bool ControlServer::take(ControlRequest &request)
{
	std::lock_guard<std::mutex> lock(mutex_);
	if (!has_request_)
		return false;
	request = std::move(request_);
	has_request_ = false;
	taken_id_ = queued_id_;
	pending_.store(false, std::memory_order_release);
	return true;
}

void ControlServer::answer(std::string reply)
{
	{
		std::lock_guard<std::mutex> lock(mutex_);
		answer_ = std::move(reply);
		answered_id_ = taken_id_;
	}
	answered_cv_.notify_all();
}

std::string ControlServer::hand_to_loop(ControlRequest request)
{
	std::unique_lock<std::mutex> lock(mutex_);
	if (stopping_)
		return control_error_reply("gazed is stopping");
	const std::uint64_t id = ++next_id_;
	request_ = std::move(request);
	queued_id_ = id;
	has_request_ = true;
	pending_.store(true, std::memory_order_release);
	const bool answered = answered_cv_.wait_for(lock, std::chrono::milliseconds(loop_timeout_ms_),
						    [&] { return answered_id_ == id || stopping_; });
	if (answered && answered_id_ == id)
		return std::move(answer_);
	if (has_request_ && queued_id_ == id) {
		has_request_ = false;
		pending_.store(false, std::memory_order_release);
		return control_error_reply(stopping_ ? "gazed is stopping"
						     : "the frame loop did not take the command within " +
							       std::to_string(loop_timeout_ms_) +
							       " ms (camera stalled?); not applied");
	}
	return control_error_reply("the frame loop did not answer within " +
				   std::to_string(loop_timeout_ms_) +
				   " ms; the command may still take effect");
}

std::string ControlServer::handle(std::string_view line)
{
	ControlRequest request;
	std::string error;
	if (!parse_control_request(line, request, error)) {
		++bad_requests_;
		return control_error_reply(error);
	}
	if (request.command == ControlCommand::Status) {
		ControlStatus copy;
		{
			std::lock_guard<std::mutex> lock(mutex_);
			copy = snapshot_;
		}
		return format_status_reply(copy, monotonic_ns());
	}
	return hand_to_loop(std::move(request));
}

void ControlServer::serve_client(int fd)
{
	char buffer[kControlMaxRequest + 2];
	std::size_t length = 0;
	const std::int64_t deadline = monotonic_ns() + std::int64_t(kClientTimeoutMs) * 1000000;
	std::string reply;
	bool have_line = false;
	while (!have_line && !stopping_) {
		const int left_ms = int((deadline - monotonic_ns()) / 1000000);
		if (left_ms <= 0) {
			GAZED_LOG_DEBUG("control socket: a client sent no complete line in %d ms; dropped",
					kClientTimeoutMs);
			++bad_requests_;
			reply = control_error_reply("no request line within 2 s");
			break;
		}
		pollfd fds[2] = { { fd, POLLIN, 0 }, { wake_fd_, POLLIN, 0 } };
		if (::poll(fds, 2, left_ms) < 0 && errno != EINTR)
			return;
		if (fds[1].revents)
			return;
		if (!(fds[0].revents & (POLLIN | POLLHUP | POLLERR)))
			continue;
		const ssize_t got = ::recv(fd, buffer + length, sizeof(buffer) - length, 0);
		if (got < 0 && (errno == EAGAIN || errno == EINTR))
			continue;
		if (got <= 0) {
			// Gone before a whole line: nobody to answer.
			if (length)
				++bad_requests_;
			return;
		}
		length += std::size_t(got);
		const void *newline = std::memchr(buffer, '\n', length);
		if (newline) {
			have_line = true;
			length = static_cast<const char *>(newline) - buffer;
		} else if (length > kControlMaxRequest) {
			++bad_requests_;
			reply = control_error_reply("request line longer than " +
						    std::to_string(kControlMaxRequest) + " bytes");
			break;
		}
	}
	if (have_line) {
		++requests_;
		reply = handle(std::string_view(buffer, length));
	}
	if (reply.empty())
		return;
	reply += '\n';
	std::size_t sent = 0;
	const std::int64_t send_deadline = monotonic_ns() + std::int64_t(kClientTimeoutMs) * 1000000;
	while (sent < reply.size() && monotonic_ns() < send_deadline) {
		const ssize_t n = ::send(fd, reply.data() + sent, reply.size() - sent, MSG_NOSIGNAL);
		if (n > 0) {
			sent += std::size_t(n);
			continue;
		}
		if (n < 0 && errno != EAGAIN && errno != EINTR)
			return;
		pollfd out = { fd, POLLOUT, 0 };
		::poll(&out, 1, 100);
	}
}

void ControlServer::serve()
{
	while (!stopping_) {
		pollfd fds[2] = { { listen_fd_, POLLIN, 0 }, { wake_fd_, POLLIN, 0 } };
		if (::poll(fds, 2, -1) < 0) {
			if (errno == EINTR)
				continue;
			GAZED_LOG_ERROR("control socket %s: poll(): %s", path_.c_str(), std::strerror(errno));
			return;
		}
		if (fds[1].revents)
			return;
		if (!(fds[0].revents & POLLIN))
			continue;
		const int client = ::accept4(listen_fd_, nullptr, nullptr, SOCK_CLOEXEC | SOCK_NONBLOCK);
		if (client < 0)
			continue;
		serve_client(client);
		::close(client);
	}
}

} // namespace gazed::daemon
