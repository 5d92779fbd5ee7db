// The frame loop's side of the control socket (docs/CONTROL.md): publishes
// the status snapshot after every frame, applies queued commands between
// frames (profile, reload, calibrate, record) and writes `record` files.
// Per frame it only copies fixed-size values: nothing is allocated until a
// client sends a command.
#pragma once

#include <cstdint>
#include <functional>
#include <string>

#include "daemon/control_socket.h"
#include "algo/tracker.h"
#include "daemon/results_json.h"
#include "hal/frame.h"
#include "hal/replay/recording.h"

namespace gazed::daemon {

struct Config;
struct RunSummary;
class HidOutput;
class GpioOutputs;

// Reopens the HID devices and GPIO lines of fresh where they differ from
// active's, and takes them into active. False with error when one fails to
// open (that output is then off).
bool switch_outputs(const Config &fresh, Config &active, HidOutput &hid, GpioOutputs &gpio,
		    std::string &error);

// Refused: nothing changed (a bad value, a missing profile). Applied: all
// of it. Partly: validated and applied, but an output failed to (re)open.
enum class ReloadOutcome { Refused, Applied, Partly };

class ControlSession {
public:
	// The pointer calibration's hook: called on the loop thread between
	// frames for `calibrate [ARGS]`; true with a message when started or
	// done, false with the reason. None registered: `calibrate` answers that
	// calibration is not available.
	using CalibrateHandler = std::function<bool(const std::string &arguments, std::string &message)>;
	// The daemon's one reload path (reload_config in daemon/daemon.cpp):
	// the config file with profile (the active one, or the one switched to)
	// applied to the running daemon; message says what was applied, what
	// needs a restart, or why it was refused or partly failed.
	using ReloadHandler = std::function<ReloadOutcome(const std::string &profile,
							  std::string &message)>;

	// Opens the socket of config.control (no-op when it is ""). config must
	// outlive the session: reload and profile switches change it in place.
	bool open(Config &config, const std::string &camera, bool camera_live, int width, int height,
		  double fps, std::string &error);
	void close();
	bool is_open() const { return server_.is_open(); }

	void set_reload_handler(ReloadHandler handler) { reload_ = std::move(handler); }
	// SIGHUP (between frames): the reload handler with the active profile,
	// logged and shown by `status` as last_reload. Works without a socket.
	void reload_from_signal();
	// Acquisition and loss counts for `status`.
	void set_tracker(const algo::Tracker *tracker) { tracker_ = tracker; }
	void set_calibrate_handler(CalibrateHandler handler) { calibrate_ = std::move(handler); }
	// The calibration quality slot of `status` (loop thread).
	void set_calibration(const CalibrationStatus &calibration) { status_.calibration = calibration; }
	// The loop's copy of the publisher's counts, taken before after_frame().
	void set_mqtt(const MqttStats &mqtt)
	{
		status_.mqtt_enabled = true;
		status_.mqtt = mqtt;
	}

	// Between frames: applies a queued command, if any.
	void poll()
	{
		if (server_.is_open() && server_.pending())
			apply_command();
	}
	// After a frame is processed, before it is released.
	void after_frame(const hal::FrameView &frame, const algo::FrameResult &result,
			 double process_ms, const RunSummary &summary, const HidOutput &hid,
			 const GpioOutputs &gpio, std::uint64_t skipped_frames);

	ControlServer &server() { return server_; }

private:
	void apply_command();
	std::string apply_profile_command(const std::string &name);
	std::string apply_reload_command();
	ReloadOutcome reload(const std::string &profile, std::string &message);
	std::string apply_record_command(int seconds, const std::string &path);
	void finish_recording(const char *error);
	void copy_settings();

	ControlServer server_;
	Config *config_ = nullptr;
	ReloadHandler reload_;
	CalibrateHandler calibrate_;
	// The outputs after_frame last saw: a reply to `profile` shows whether
	// they are on now, not one frame later.
	const HidOutput *hid_ = nullptr;
	const GpioOutputs *gpio_ = nullptr;
	const algo::Tracker *tracker_ = nullptr;
	ControlStatus status_;
	std::int64_t start_ns_ = 0;
	int width_ = 0;
	int height_ = 0;
	double fps_ = 0.0;
	// The current window of about one second.
	std::int64_t window_start_ns_ = 0;
	std::uint64_t window_frames_ = 0;
	double window_process_sum_ = 0.0;
	double window_process_max_ = 0.0;
	double window_latency_sum_ = 0.0;
	double window_latency_max_ = 0.0;
	std::uint64_t window_latency_frames_ = 0;
	double process_sum_ = 0.0;
	std::uint64_t processed_ = 0;
	// `record`
	hal::RecordingWriter recording_;
	std::int64_t record_end_ns_ = 0;
	char record_line_[kResultLineCapacity];
};

} // namespace gazed::daemon
