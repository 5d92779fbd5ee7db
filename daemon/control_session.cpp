#include "daemon/control_session.h"

#include <algorithm>
#include <cstring>
#include <filesystem>
#include <time.h>

#include "daemon/config.h"
#include "daemon/daemon.h"
#include "daemon/gpio_output.h"
#include "daemon/hid_output.h"
#include "daemon/log.h"
#include "daemon/profiles.h"

namespace gazed::daemon {

namespace {

constexpr const char *kImagesWarning =
	"the recording contains camera images of whoever is in view; handle it as personal data";

std::int64_t monotonic_ns()
{
	timespec ts;
	clock_gettime(CLOCK_MONOTONIC, &ts);
	return static_cast<std::int64_t>(ts.tv_sec) * 1000000000 + ts.tv_nsec;
}

template <std::size_t N> void copy_text(char (&out)[N], const char *text)
{
	const std::size_t length = strnlen(text, N - 1);
	std::memmove(out, text, length);
	out[length] = '\0';
}

std::string ok_reply(const char *command, const std::string &message)
{
	return std::string("{\"ok\":true,\"command\":\"") + command + "\",\"message\":\"" +
	       json_escape(message) + "\"}";
}

} // namespace

bool switch_outputs(const Config &fresh, Config &active, HidOutput &hid, GpioOutputs &gpio,
		    std::string &error)
{
	bool ok = true;
	if (!(fresh.gpio == active.gpio)) {
		active.gpio = fresh.gpio;
		if (!gpio.open(active.gpio, error)) {
			gpio.close();
			error = "gpio: " + error + " (GPIO outputs off)";
			ok = false;
		} else {
			GAZED_LOG_INFO("reload: GPIO lines reopened%s", gpio.active() ? "" : " (none)");
		}
	}
	if (!(fresh.hid == active.hid)) {
		hid.close();
		active.hid = fresh.hid;
		std::string hid_error;
		if (!hid.open(active.hid, hid_error)) {
			hid.close();
			error += (ok ? "" : "; ") + std::string("hid: ") + hid_error + " (HID outputs off)";
			ok = false;
		} else {
			GAZED_LOG_INFO("reload: HID devices reopened%s", hid.active() ? "" : " (none)");
		}
	}
	return ok;
}

bool ControlSession::open(Config &config, const std::string &camera, bool camera_live, int width,
			  int height, double fps, std::string &error)
{
	config_ = &config;
	width_ = width;
	height_ = height;
	fps_ = fps;
	start_ns_ = window_start_ns_ = monotonic_ns();
	copy_text(status_.camera, camera.c_str());
	status_.camera_live = camera_live;
	copy_settings();
	if (config.control.socket.empty())
		return true;
	// The built-in default path lives in the unit's RuntimeDirectory; run by
	// hand without it, gazed simply has no socket.
	if (!config.control.socket_set &&
	    !std::filesystem::is_directory(std::filesystem::path(config.control.socket).parent_path())) {
		GAZED_LOG_INFO("control socket off: %s does not exist (set [control] socket)",
			       std::filesystem::path(config.control.socket).parent_path().c_str());
		return true;
	}
	if (!server_.open(config.control, error))
		return false;
	server_.publish(status_);
	GAZED_LOG_INFO("control socket %s (mode %04o%s%s)", server_.path().c_str(), config.control.mode,
		       config.control.group.empty() ? "" : ", group ", config.control.group.c_str());
	return true;
}

void ControlSession::close()
{
	if (recording_.is_open())
		finish_recording("gazed stopped before the recording's end");
	server_.close();
}

void ControlSession::copy_settings()
{
	const Config &c = *config_;
	copy_text(status_.profile, c.profiles.active.c_str());
	copy_text(status_.log_level, log_level_name(c.log_level));
	status_.min_fit_quality = c.tracker.min_fit_quality;
	status_.min_face_px = c.tracker.min_face_px;
	status_.eyes_enabled = c.eyes.enabled;
	status_.blink_enabled = c.blink.enabled;
	status_.blink_hold_ms = c.blink.hold_ms;
	status_.blink_max_ms = c.blink.max_ms;
	status_.blink_wink = c.blink.wink;
	status_.blink_double_blink = c.blink.double_blink;
	status_.blink_eyes_open = c.blink.eyes_open;
	status_.blink_refractory_ms = c.blink.refractory_ms;
	status_.blink_press_ms = c.blink.press_ms;
	status_.attention_enabled = c.attention.enabled;
	copy_text(status_.attention_source, algo::attention_source_name(c.attention.algo.source));
	status_.attention_margin_mm = c.attention.algo.margin_mm;
	status_.attention_min_look_ms = c.attention.algo.min_look_ms;
	status_.attention_end_grace_ms = c.attention.algo.end_grace_ms;
	status_.pointer_enabled = c.pointer.enabled;
	copy_text(status_.pointer_source, algo::pointer_source_name(c.pointer.pointer.source));
}

ReloadOutcome ControlSession::reload(const std::string &profile, std::string &message)
{
	ReloadOutcome outcome = ReloadOutcome::Refused;
	if (!reload_)
		message = "reload is not available";
	else
		outcome = reload_(profile, message);
	if (outcome == ReloadOutcome::Refused) {
		message = "reload refused, the running configuration stays: " + message;
		GAZED_LOG_ERROR("%s", message.c_str());
	} else if (outcome == ReloadOutcome::Partly) {
		GAZED_LOG_ERROR("%s", message.c_str());
	} else {
		GAZED_LOG_INFO("%s", message.c_str());
	}
	// The parts that need a restart, once more as a warning of their own.
	const std::size_t restart = message.find("; changed but needing a restart: ");
	if (restart != std::string::npos)
		GAZED_LOG_WARN("reload: %s", message.c_str() + restart + 2);
	++status_.reloads;
	status_.reload_ok = outcome == ReloadOutcome::Applied;
	copy_text(status_.reload_message, message.c_str());
	copy_settings();
	return outcome;
}

void ControlSession::reload_from_signal()
{
	std::string message;
	reload(config_->profiles.active, message);
	if (server_.is_open())
		server_.publish(status_);
}

void ControlSession::after_frame(const hal::FrameView &frame, const algo::FrameResult &result,
				 double process_ms, const RunSummary &summary, const HidOutput &hid,
				 const GpioOutputs &gpio, std::uint64_t skipped_frames)
{
	const std::int64_t now = monotonic_ns();
	hid_ = &hid;
	gpio_ = &gpio;
	if (recording_.is_open()) {
		const std::size_t length = format_result_line(result, record_line_, sizeof(record_line_));
		std::string error;
		if (!recording_.write_frame(frame, std::string_view(record_line_, length), error)) {
			GAZED_LOG_ERROR("record: %s", error.c_str());
			finish_recording(error.c_str());
		} else if (now >= record_end_ns_) {
			finish_recording("");
		}
	}
	if (!server_.is_open())
		return;

	// SIGHUP reloads without telling the session: take the settings as
	// they are now (fixed-size copies).
	copy_settings();
	++window_frames_;
	window_process_sum_ += process_ms;
	window_process_max_ = std::max(window_process_max_, process_ms);
	process_sum_ += process_ms;
	++processed_;
	status_.process_ms_max_total = std::max(status_.process_ms_max_total, process_ms);
	// A live camera's t_ns is CLOCK_MONOTONIC at capture; a replay's is the
	// file's own time and says nothing about latency.
	if (status_.camera_live && frame.t_ns > 0 && now >= frame.t_ns) {
		const double latency_ms = double(now - frame.t_ns) * 1e-6;
		window_latency_sum_ += latency_ms;
		window_latency_max_ = std::max(window_latency_max_, latency_ms);
		++window_latency_frames_;
	}
	const std::int64_t window_ns = now - window_start_ns_;
	if (window_ns >= 1000000000) {
		status_.fps = double(window_frames_) / (double(window_ns) * 1e-9);
		status_.process_ms_mean = window_process_sum_ / double(window_frames_);
		status_.process_ms_max = window_process_max_;
		status_.capture_latency_valid = window_latency_frames_ > 0;
		status_.capture_latency_ms_mean =
			window_latency_frames_ ? window_latency_sum_ / double(window_latency_frames_) : 0.0;
		status_.capture_latency_ms_max = window_latency_max_;
		window_start_ns_ = now;
		window_frames_ = window_latency_frames_ = 0;
		window_process_sum_ = window_process_max_ = 0.0;
		window_latency_sum_ = window_latency_max_ = 0.0;
	}
	status_.process_ms_mean_total = process_sum_ / double(processed_);
	status_.published_ns = now;
	status_.uptime_s = double(now - start_ns_) * 1e-9;
	// The loop counts this frame after it is released.
	status_.frames = summary.frames + 1;
	status_.frames_with_face = summary.frames_with_face + (result.face ? 1 : 0);
	status_.dropped_frames = frame.dropped;
	status_.skipped_frames = skipped_frames;
	if (tracker_) {
		status_.acquisitions = tracker_->acquisitions();
		status_.losses = tracker_->losses();
	}
	status_.state = result.state;
	status_.face = result.face;
	status_.fit_quality = result.fit_quality;
	for (int i = 0; i < 2; ++i) {
		status_.eye_observed[i] = result.eyes[i].observed;
		status_.eye_closed[i] = result.eyes[i].closed;
		status_.eye_open[i] = result.eyes[i].open;
	}
	status_.gaze_valid = result.gaze.valid;
	status_.gaze_held = result.gaze.held;
	status_.gaze_calibrated = result.gaze.calibrated;
	status_.gaze_yaw_deg = result.gaze.yaw_deg;
	status_.gaze_pitch_deg = result.gaze.pitch_deg;
	status_.attention_looking = result.attention.looking;
	status_.attention_active = result.attention.active;
	status_.attention_looks = result.attention.look;
	status_.people_in_view = algo::people_in_view(result);
	status_.people_looking = algo::people_looking(result);
	status_.hid_active = hid.active();
	status_.hid_sent = status_.hid_dropped = 0;
	for (const hal::HidDevice *device : { hid.joystick_device(), hid.pointer_device() })
		if (device) {
			status_.hid_sent += device->sent_reports();
			status_.hid_dropped += device->dropped_reports();
		}
	status_.hid_reopens = hid.reopens();
	status_.gpio_active = gpio.active();
	if (gpio.active()) {
		const GpioStats stats = gpio.stats();
		status_.gpio_pulses = stats.pulses;
		status_.gpio_suppressed = stats.suppressed;
		status_.gpio_button_presses = stats.button_presses;
	}
	status_.recording = recording_.is_open();
	status_.record_frames = recording_.frames_written();
	status_.record_seconds_left =
		recording_.is_open() ? std::max(0.0, double(record_end_ns_ - now) * 1e-9) : 0.0;
	server_.publish(status_);
}

void ControlSession::apply_command()
{
	ControlRequest request;
	if (!server_.take(request))
		return;
	std::string reply;
	switch (request.command) {
	case ControlCommand::Status: // answered by the server thread
		reply = control_error_reply("status is not a loop command");
		break;
	case ControlCommand::Reload:
		reply = apply_reload_command();
		break;
	case ControlCommand::Profile:
		reply = apply_profile_command(request.argument);
		break;
	case ControlCommand::Record:
		reply = apply_record_command(request.seconds, request.argument);
		break;
	case ControlCommand::Calibrate:
		if (!calibrate_) {
			reply = control_error_reply("calibration not available in this build/config");
		} else {
			std::string message;
			reply = calibrate_(request.argument, message) ? ok_reply("calibrate", message)
								      : control_error_reply(message);
		}
		break;
	}
	copy_settings();
	if (hid_)
		status_.hid_active = hid_->active();
	if (gpio_)
		status_.gpio_active = gpio_->active();
	server_.publish(status_);
	server_.answer(std::move(reply));
}

// Reload: config file + active profile, one path with SIGHUP and profile.
std::string ControlSession::apply_reload_command()
{
	std::string message;
	const ReloadOutcome outcome = reload(config_->profiles.active, message);
	if (outcome != ReloadOutcome::Applied)
		return control_error_reply(message);
	return ok_reply("reload", message);
}

std::string ControlSession::apply_profile_command(const std::string &name)
{
	std::string error, why;
	if (!valid_profile_name(name, why))
		return control_error_reply("profile " + why);
	// Switching is a reload with another profile: it needs the config file.
	if (config_->source_path.empty())
		return control_error_reply("profile switching needs a config file (gazed --config FILE); "
					   "profile " + config_->profiles.active + " stays");
	const std::string previous = config_->profiles.active;
	std::string message;
	const ReloadOutcome outcome = reload(name, message);
	if (outcome == ReloadOutcome::Refused)
		return control_error_reply(message + "; profile " + previous + " stays");
	if (!remember_profile(*config_, error))
		GAZED_LOG_WARN("profile %s: not remembered for the next start: %s", name.c_str(),
			       error.c_str());
	GAZED_LOG_INFO("profile %s -> %s", previous.c_str(), name.c_str());
	if (outcome == ReloadOutcome::Partly)
		return control_error_reply("profile " + name + " is active, but: " + message);
	return std::string("{\"ok\":true,\"command\":\"profile\",\"profile\":\"") + json_escape(name) +
	       "\",\"previous\":\"" + json_escape(previous) + "\",\"file\":\"" +
	       json_escape(profile_file(*config_, name)) + "\",\"message\":\"" + json_escape(message) +
	       "\",\"note\":\"applied live as a reload is: [blink], [pointer], [attention], [screen], "
	       "[hid], [gpio], tracker thresholds, log level; camera, models, [mqtt] and result "
	       "outputs change at the next start\"}";
}

std::string ControlSession::apply_record_command(int seconds, const std::string &requested)
{
	const ControlConfig &control = config_->control;
	if (!control.allow_record)
		return control_error_reply("recording is off: [control] allow_record = false in " +
					   (config_->source_path.empty() ? std::string("the built-in config")
									  : config_->source_path));
	if (recording_.is_open())
		return control_error_reply("a recording is already running (" +
					   std::string(status_.record_path) + "); wait for it to end");
	if (seconds > control.max_record_seconds)
		return control_error_reply("record: " + std::to_string(seconds) + " s is more than " +
					   "[control] max_record_seconds = " +
					   std::to_string(control.max_record_seconds));
	if (width_ <= 0 || height_ <= 0)
		return control_error_reply("record: the camera's frame size is unknown");
	std::string path = requested;
	std::error_code ec;
	if (path.empty()) {
		char name[64];
		const time_t now = time(nullptr);
		tm local;
		localtime_r(&now, &local);
		strftime(name, sizeof(name), "gazed-%Y%m%d-%H%M%S.gzrec", &local);
		path = control.record_dir + "/" + name;
		std::filesystem::create_directories(control.record_dir, ec);
		if (ec)
			return control_error_reply("record: cannot create " + control.record_dir + ": " +
						   ec.message());
	} else if (path.front() != '/') {
		// Relative names are inside record_dir and stay there.
		for (const auto &part : std::filesystem::path(path))
			if (part == "..")
				return control_error_reply("record: a relative PATH must not contain \"..\": " +
							   path);
		path = control.record_dir + "/" + path;
	}
	if (std::filesystem::exists(path, ec))
		return control_error_reply("record: " + path + " exists; not overwriting it");
	std::string error;
	if (!recording_.open(path, width_, height_, hal::PixelFormat::Gray8, fps_, error))
		return control_error_reply("record: " + error);
	record_end_ns_ = monotonic_ns() + std::int64_t(seconds) * 1000000000;
	copy_text(status_.record_path, path.c_str());
	status_.recording = true;
	status_.record_frames = 0;
	status_.record_seconds_left = seconds;
	GAZED_LOG_INFO("record: %d s into %s (camera images)", seconds, path.c_str());
	return std::string("{\"ok\":true,\"command\":\"record\",\"path\":\"") + json_escape(path) +
	       "\",\"seconds\":" + std::to_string(seconds) + ",\"contains_images\":true,\"warning\":\"" +
	       kImagesWarning + "\"}";
}

void ControlSession::finish_recording(const char *failure)
{
	std::string error;
	const std::uint64_t frames = recording_.frames_written();
	const bool closed = recording_.close(error);
	copy_text(status_.last_record_path, status_.record_path);
	status_.last_record_frames = frames;
	copy_text(status_.last_record_error, failure[0] ? failure : closed ? "" : error.c_str());
	status_.recording = false;
	status_.record_path[0] = '\0';
	GAZED_LOG_INFO("record: %s: %llu frames%s%s", status_.last_record_path,
		       (unsigned long long)frames, status_.last_record_error[0] ? ": " : "",
		       status_.last_record_error);
}

} // namespace gazed::daemon
