// Events and counts to an MQTT broker (libmosquitto), for fleets of kiosks
// reporting to one broker. Only what callers hand to publish() leaves the
// device: events and counts, never images or face data.
//
// Topics (docs/MQTT.md): PREFIX/DEVICE/status (retained, "online"/"offline",
// the offline one also as the last will) and PREFIX/DEVICE/SUBTOPIC for each
// published event, QoS 1.
//
// Delivery: publish() copies the event into a fixed ring sized at start()
// and returns at once; a thread of its own connects, sends and keeps every
// event until the broker has acknowledged it (PUBACK). While the broker is
// away events wait in the ring; when it is full the oldest is dropped and
// counted. After a reconnect unacknowledged events are sent again, so an
// event can arrive twice (at least once): payloads carry a sequence number
// for consumers to drop repeats.
#pragma once

#include <array>
#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <mutex>
#include <string>
#include <string_view>
#include <thread>
#include <vector>

struct mosquitto;

namespace gazed::daemon {

struct MqttConfig {
	bool enabled = false;
	std::string host = "localhost";
	int port = 1883;
	std::string device_id;              // "" : the host name
	std::string topic_prefix = "gazed";
	int keepalive_s = 30;
	std::string username;               // "" : no credentials
	std::string password;
	std::string password_file;          // first line is the password; wins over password
	std::string tls_ca_file;            // "" : no TLS
	std::string tls_cert_file;          // client certificate, optional
	std::string tls_key_file;
	int buffer_events = 1000;           // events kept while the broker is away
	double reconnect_min_s = 0.5;       // backoff doubles up to the max
	double reconnect_max_s = 30.0;
	// While gazed runs, the TLS files' dates are read and said again this
	// often (a kiosk runs for months; a renewed file on disk is picked up).
	// Not a config key; tests shorten it.
	double tls_recheck_s = 86400.0;
};

struct MqttStats {
	std::uint64_t queued = 0;           // accepted by publish()
	std::uint64_t sent = 0;             // handed to the broker connection (repeats too)
	std::uint64_t acknowledged = 0;     // PUBACK received: the broker has it
	std::uint64_t dropped = 0;          // pushed out of a full buffer before acknowledged
	std::uint64_t connects = 0;         // successful connections (1 + reconnects)
	std::uint64_t connect_failures = 0;
	bool connected = false;
	std::size_t buffered = 0;           // not yet acknowledged
	// Why the last attempt failed ("" after a connection): the socket's or
	// the broker's answer, with libmosquitto's own TLS error where it gave one.
	char last_error[384] = {};
	// With TLS: when the client certificate (or, without one, the CA
	// file's first) stops being valid, seconds since 1970 UTC; 0 without TLS.
	std::int64_t tls_expires = 0;
};

class MqttPublisher {
public:
	// Largest topic suffix and payload publish() takes.
	static constexpr std::size_t kMaxSubtopic = 64;
	static constexpr std::size_t kMaxPayload = 1024;

	MqttPublisher();
	~MqttPublisher();
	MqttPublisher(const MqttPublisher &) = delete;
	MqttPublisher &operator=(const MqttPublisher &) = delete;

	// What start() checks first, for `gazed --check-config` too: ranges,
	// topic levels, the password file (read into password) and the TLS
	// files (readable, PEM of their kind). Fills device_id's default.
	static bool check(MqttConfig &config, std::string &error);
	// After check(), what start() warns of and `gazed --check-config`
	// prints, neither refusing it: a secret file (password_file,
	// tls_key_file) the group or others may read (mosquitto checks its own
	// files so too), and each TLS certificate whose dates are wrong at now
	// or end within kTlsWarnDays ("mqtt.tls_cert_file '...': expired on
	// ..."), at most 3 lines a file. expires: the client certificate's end
	// (or the CA file's first one's), seconds since 1970 UTC.
	static constexpr int kTlsWarnDays = 30;
	static std::vector<std::string> start_warnings(const MqttConfig &config, std::int64_t now,
						       std::int64_t &expires);
	// check(), then creates the client and starts its thread. A broker that
	// is not reachable is not an error: the thread keeps trying with backoff.
	bool start(const MqttConfig &config, std::string &error);
	// Publishes the retained "offline" status, waits up to timeout_ms for
	// buffered events to be acknowledged, disconnects and joins.
	void stop(int timeout_ms = 2000);

	// Any thread; never waits for the network. False when the event was
	// refused (too long, not started) or pushed out the oldest one.
	bool publish(std::string_view subtopic, std::string_view payload);

	MqttStats stats() const;
	// PREFIX/DEVICE, fixed after start().
	const std::string &topic_base() const { return topic_base_; }

	// Waits until every accepted event is acknowledged (tests, shutdown).
	bool wait_all_acknowledged(int timeout_ms);

private:
	struct Slot {
		std::uint64_t seq = 0;
		int mid = -1;                   // message id while in flight, -1 otherwise
		bool acked = false;
		std::uint16_t subtopic_len = 0;
		std::uint16_t payload_len = 0;
		char subtopic[kMaxSubtopic];
		char payload[kMaxPayload];
	};

	static std::vector<std::string> secret_file_problems(const MqttConfig &config);
	static std::vector<std::string> tls_date_problems(const MqttConfig &config, std::int64_t now,
							  std::int64_t &expires);
	void run();
	bool try_connect();
	// Logs a failed attempt: a warning when the reason is new in this outage, so a wrong
	// password or certificate is said once, not at every retry.
	void connect_failed(const char *what, const char *reason);
	void on_disconnected();
	void send_pending();
	void publish_status(bool online);

	static void on_connect(struct mosquitto *mosq, void *self, int rc);
	static void on_disconnect(struct mosquitto *mosq, void *self, int rc);
	static void on_publish(struct mosquitto *mosq, void *self, int mid);
	static void on_log(struct mosquitto *mosq, void *self, int level, const char *line);

	MqttConfig config_;
	std::string topic_base_;
	std::string status_topic_;
	struct mosquitto *mosq_ = nullptr;

	mutable std::mutex mutex_;
	std::condition_variable acked_cv_;
	std::vector<Slot> ring_;            // sized in start(), never resized
	std::uint64_t head_ = 0;            // oldest unacknowledged event (absolute index)
	std::uint64_t next_send_ = 0;       // next event not yet sent on this connection
	std::uint64_t tail_ = 0;            // one past the newest event
	int inflight_ = 0;
	MqttStats stats_;

	std::atomic<bool> stop_{ false };
	std::atomic<bool> session_up_{ false };   // CONNACK received
	bool socket_open_ = false;                // connected once: reconnect reuses host/port (thread only)
	bool answered_ = false;                   // a CONNACK came on this connection (thread only)
	char library_error_[256] = {};            // libmosquitto's error lines of this attempt (thread only)
	// The failures warned about since the last connection (thread only):
	// a TLS 1.3 refusal can alternate between two readings (the alert, or a
	// bare protocol error), and each is said once, not at every retry.
	static constexpr int kReportedReasons = 4;
	std::array<std::array<char, sizeof(MqttStats::last_error)>, kReportedReasons> reported_{};
	int reported_n_ = 0, reported_next_ = 0;
	int status_mid_ = -1;
	std::atomic<bool> status_acked_{ false };
	std::thread thread_;
};

} // namespace gazed::daemon
