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
	bool active() const { return open_; }
	// Fills result.attention and emits its events.
	void update(algo::FrameResult &result);
	std::string summary() const;

	std::uint64_t events() const { return seq_; }
	std::uint64_t write_errors() const { return write_errors_; }
	std::uint64_t mqtt_refused() const { return mqtt_refused_; }

private:
	void emit(const algo::FrameResult &result, int which);

	bool open_ = false;
	AttentionSettings settings_;
	algo::Attention attention_;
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
