// Kiosk attention in the daemon (docs/ATTENTION.md): runs algo::Attention on
// each frame and turns its start, end and counts events into JSON lines (a
// file or stdout) and MQTT messages (PREFIX/DEVICE/event/attention/...).
// Events are rare: a frame without one formats nothing; a frame with one
// formats into a fixed buffer and hands it to write() and to the MQTT
// publisher's ring (never waits for the network). No allocation per frame.
#pragma once

#include <cstdint>
#include <string>

#include "algo/attention.h"
#include "algo/frame_result.h"

namespace gazed::daemon {

class MqttPublisher;

// [attention] (config/gazed.toml)
struct AttentionSettings {
	bool enabled = false;
	algo::AttentionConfig algo;
	std::string events;                   // JSON Lines of events: path, "-" stdout, "" none
	bool mqtt = true;                     // publish events when [mqtt] is enabled
	// Count the other faces in view too (algo/people_count.h): their head
	// pose on each face-verifier pass ([tracker] verify_interval).
	bool count_others = true;
};

// The event line (no newline) for a frame whose attention has started,
// ended or counts set, or 0 when it has none of which. which: 0 start, 1 end,
// 2 counts. seq is the event number; unix_ms the wall time of the frame.
std::size_t format_attention_event(const algo::FrameResult &frame, int which, std::uint64_t seq,
				   std::int64_t frame_unix_ms, algo::AttentionSource source,
				   char *out, std::size_t capacity);
// MQTT topic suffix of an event kind: "event/attention/start", ".../end", ".../counts".
const char *attention_event_subtopic(int which);

class AttentionEvents {
public:
	~AttentionEvents();
	// mqtt may be null (no [mqtt] or attention.mqtt = false).
	bool open(const AttentionSettings &settings, const algo::ScreenGeometry &screen,
		  MqttPublisher *mqtt, std::string &error);
	void close();
	// A reload's or a profile's new [attention]/[screen] (docs/ATTENTION.md
	// "Reload"). Look rules (source, margin, eyes_open, min_look_ms,
	// end_grace_ms, period_s) and screen unchanged: a look in progress goes
	// on, only the events file or the MQTT choice change. Changed, or
	// attention turned off: a look in progress ends at the last frame with
	// its end event (to the outputs its start went to); the look numbers,
	// totals and counts period go on. Turned on: as open(). A new events
	// file that cannot be opened: false with the error, nothing changed.
	bool reconfigure(const AttentionSettings &settings, const algo::ScreenGeometry &screen,
			 MqttPublisher *mqtt, std::string &error);
	bool active() const { return open_; }
	// Fills result.attention and emits its events.
	void update(algo::FrameResult &result);
	std::string summary() const;

	std::uint64_t events() const { return seq_; }
	std::uint64_t write_errors() const { return write_errors_; }
	std::uint64_t mqtt_refused() const { return mqtt_refused_; }

private:
	void emit(const algo::FrameResult &result, int which);
	// "-": stdout; "": none; else the file, created or truncated.
	static bool open_events(const std::string &events, int &fd, bool &own, std::string &error);

	bool open_ = false;
	AttentionSettings settings_;
	algo::ScreenGeometry screen_;
	algo::Attention attention_;
	std::int64_t last_t_ns_ = 0;          // the last frame update() saw
	std::uint64_t last_frame_ = 0;
	MqttPublisher *mqtt_ = nullptr;
	int fd_ = -1;
	bool own_fd_ = false;
	std::uint64_t seq_ = 0;
	std::uint64_t starts_ = 0, ends_ = 0, counts_ = 0;
	std::uint64_t write_errors_ = 0;
	std::uint64_t mqtt_refused_ = 0;      // refused or pushed out an older event
	char line_[1024];
};

} // namespace gazed::daemon
