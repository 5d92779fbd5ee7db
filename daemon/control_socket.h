// The local control socket (docs/CONTROL.md): a Unix stream socket served by
// a thread of its own. One request line in, one JSON line out, then the
// connection closes. `status` is answered on that thread from the snapshot
// the frame loop publishes; every other command is handed to the loop, which
// applies it between frames (ControlServer::take/answer) and replies.
// Loop side: publish(), pending(), take() and answer() are its only calls;
// with no client talking, publish() and pending() allocate nothing.
#pragma once

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <limits>
#include <mutex>
#include <string>
#include <string_view>
#include <thread>
#include <sys/types.h>

#include "algo/frame_result.h"
#include "daemon/control_config.h"
#include "daemon/mqtt_publisher.h"

namespace gazed::daemon {

enum class ControlCommand { Status, Calibrate, Profile, Reload, Record };

struct ControlRequest {
	ControlCommand command = ControlCommand::Status;
	std::string argument;      // profile: NAME; calibrate: the rest of the line; record: PATH or ""
	int seconds = 0;           // record
};

// Longest request line accepted, without its '\n'.
inline constexpr std::size_t kControlMaxRequest = 1024;

// Parses one request line (without '\n'; a trailing '\r' is ignored). False
// with error saying what was wrong and what is known.
bool parse_control_request(std::string_view line, ControlRequest &request, std::string &error);

// JSON string contents for text (quotes not included).
std::string json_escape(std::string_view text);
// {"ok":false,"error":"..."}
std::string control_error_reply(std::string_view message);

// Filled by the pointer calibration (the `calibrate` handler's owner):
// state is "none" until a calibration exists; residuals NaN (null) if unknown.
struct CalibrationStatus {
	char state[24] = "none";
	double residual_deg = -1.0;   // < 0: not measured
	double residual_px = -1.0;
	bool head_compensated = false; // the fit carries a head sweep's compensation
};

// What `status` reports; fixed size so the loop copies it without allocating.
struct ControlStatus {
	std::int64_t published_ns = 0;        // monotonic time of this snapshot
	double uptime_s = 0.0;
	char profile[65] = "default";
	char camera[128] = "";
	bool camera_live = false;
	// Over the last complete window of about one second (NaN, null in the
	// reply, until the first one is complete).
	double fps = std::numeric_limits<double>::quiet_NaN();
	double process_ms_mean = std::numeric_limits<double>::quiet_NaN();
	double process_ms_max = std::numeric_limits<double>::quiet_NaN();
	bool capture_latency_valid = false;   // live cameras: monotonic capture time
	double capture_latency_ms_mean = 0.0;
	double capture_latency_ms_max = 0.0;
	// Since start.
	double process_ms_mean_total = 0.0;
	double process_ms_max_total = 0.0;
	std::uint64_t frames = 0;
	std::uint64_t frames_with_face = 0;
	std::uint64_t dropped_frames = 0;
	std::uint64_t skipped_frames = 0;
	std::uint64_t acquisitions = 0;
	std::uint64_t losses = 0;
	// The last frame.
	algo::TrackState state = algo::TrackState::NoFace;
	bool face = false;
	float fit_quality = 0.0f;
	bool eyes_enabled = false;
	bool eye_observed[2] = {};
	bool eye_closed[2] = {};
	float eye_open[2] = {};
	bool gaze_valid = false;
	bool gaze_held = false;
	bool gaze_calibrated = false;
	double gaze_yaw_deg = 0.0;
	double gaze_pitch_deg = 0.0;
	CalibrationStatus calibration;
	// Kiosk attention on the last frame (docs/ATTENTION.md): off unless enabled.
	bool attention_looking = false;       // this frame's condition
	bool attention_active = false;        // a confirmed look in progress
	std::uint64_t attention_looks = 0;    // number of the current or last look
	int people_in_view = 0;               // the face verifier's last pass (or the tracked face)
	int people_looking = 0;               // the tracked face's look plus the others'
	// Sinks.
	bool hid_active = false;
	std::uint64_t hid_sent = 0;
	std::uint64_t hid_dropped = 0;
	std::uint64_t hid_reopens = 0;
	bool gpio_active = false;
	std::uint64_t gpio_pulses = 0;
	std::uint64_t gpio_suppressed = 0;
	std::uint64_t gpio_button_presses = 0;
	bool mqtt_enabled = false;            // the loop copies the publisher's counts
	MqttStats mqtt;
	// A `record` in progress and the last one finished.
	bool recording = false;
	char record_path[256] = "";
	std::uint64_t record_frames = 0;
	double record_seconds_left = 0.0;
	char last_record_path[256] = "";
	std::uint64_t last_record_frames = 0;
	char last_record_error[192] = "";
	// Live settings (what reload and profiles change).
	char log_level[12] = "info";
	float min_fit_quality = 0.0f;
	int min_face_px = 0;
	bool blink_enabled = false;           // [blink]
	int blink_hold_ms = 0;
	int blink_max_ms = 0;
	bool blink_wink = false;
	bool blink_double_blink = false;
	bool blink_eyes_open = false;
	int blink_refractory_ms = 0;
	int blink_press_ms = 0;
	bool attention_enabled = false;       // [attention]
	char attention_source[8] = "";
	double attention_margin_mm = 0.0;
	int attention_min_look_ms = 0;
	int attention_end_grace_ms = 0;
	bool pointer_enabled = false;         // [pointer]
	char pointer_source[8] = "";
	// The last reload (SIGHUP, `reload`, `profile`): how many, its outcome
	// and message (what was applied, what needs a restart, or why refused).
	std::uint64_t reloads = 0;
	bool reload_ok = true;
	char reload_message[640] = "";
};

// The status reply: {"ok":true,"command":"status",...}. now_ns: monotonic.
std::string format_status_reply(const ControlStatus &status, std::int64_t now_ns);

class ControlServer {
public:
	ControlServer() = default;
	ControlServer(const ControlServer &) = delete;
	ControlServer &operator=(const ControlServer &) = delete;
	~ControlServer();

	// Binds the socket (a stale socket file is replaced, a live one or a
	// file that is no socket is an error), applies mode and group, and
	// starts the thread. False with error naming the path and the cause.
	bool open(const ControlConfig &config, std::string &error);
	// Stops the thread and removes the socket file.
	void close();
	bool is_open() const { return listen_fd_ >= 0; }
	const std::string &path() const { return path_; }

	// Loop side.
	void publish(const ControlStatus &status);
	bool pending() const { return pending_.load(std::memory_order_acquire); }
	bool take(ControlRequest &request);
	void answer(std::string reply);

	// How long a client waits for the loop to take and answer a command.
	void set_loop_timeout_ms(int ms) { loop_timeout_ms_ = ms; }
	std::uint64_t requests() const { return requests_.load(); }
	std::uint64_t bad_requests() const { return bad_requests_.load(); }

private:
	void serve();
	void serve_client(int fd);
	std::string handle(std::string_view line);
	std::string hand_to_loop(ControlRequest request);

	std::string path_;
	int listen_fd_ = -1;
	int wake_fd_ = -1;
	dev_t socket_dev_ = 0;
	ino_t socket_ino_ = 0;
	std::thread thread_;
	std::atomic<bool> stopping_{ false };
	int loop_timeout_ms_ = 5000;

	std::mutex mutex_;
	std::condition_variable answered_cv_;
	ControlStatus snapshot_;
	bool has_request_ = false;
	ControlRequest request_;
	std::uint64_t next_id_ = 0;
	std::uint64_t queued_id_ = 0;
	std::uint64_t taken_id_ = 0;
	std::uint64_t answered_id_ = 0;
	std::string answer_;
	std::atomic<bool> pending_{ false };
	std::atomic<std::uint64_t> requests_{ 0 };
	std::atomic<std::uint64_t> bad_requests_{ 0 };
};

} // namespace gazed::daemon
