#include "daemon/mqtt_publisher.h"

#include <mosquitto.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <fstream>
#include <tuple>

#include "daemon/log.h"
#include "daemon/tls_certificate.h"

namespace gazed::daemon {

namespace {

// Events in flight (sent, not yet acknowledged) on one connection: bounds the
// linear search for a PUBACK's slot and what one reconnect sends again.
constexpr int kMaxInflight = 32;

std::once_flag g_lib_init;

bool readable(const std::string &path)
{
	return access(path.c_str(), R_OK) == 0;
}

// libmosquitto loads PEM only; a file without the marker is the wrong file
// (a key for a certificate, DER), said now rather than at every connect.
bool has_pem(const std::string &path, const char *marker)
{
	std::ifstream in(path);
	std::string line;
	while (std::getline(in, line))
		if (line.rfind("-----BEGIN ", 0) == 0 && line.find(marker) != std::string::npos)
			return true;
	return false;
}

std::string host_name()
{
	char name[256] = {};
	if (gethostname(name, sizeof(name) - 1) != 0 || name[0] == '\0')
		return "gazed";
	return name;
}

// MQTT topic levels must not hold wildcards or separators.
bool valid_topic_level(std::string_view s)
{
	if (s.empty())
		return false;
	for (char c : s)
		if (c == '+' || c == '#' || c == '/' || c == '\0')
			return false;
	return true;
}

bool valid_subtopic(std::string_view s)
{
	if (s.empty() || s.front() == '/' || s.back() == '/')
		return false;
	for (char c : s)
		if (c == '+' || c == '#' || c == '\0')
			return false;
	return true;
}

} // namespace

MqttPublisher::MqttPublisher() = default;

MqttPublisher::~MqttPublisher()
{
	stop(0);
}

bool MqttPublisher::check(MqttConfig &config, std::string &error)
{
	if (config.device_id.empty())
		config.device_id = host_name();
	if (!valid_topic_level(config.device_id)) {
		error = "mqtt.device_id '" + config.device_id +
			"': must be one topic level (no '/', '+', '#')";
		return false;
	}
	if (!valid_subtopic(config.topic_prefix)) {
		error = "mqtt.topic_prefix '" + config.topic_prefix +
			"': must be a topic without wildcards or a leading/trailing '/'";
		return false;
	}
	if (config.host.empty()) {
		error = "mqtt.host: empty";
		return false;
	}
	if (config.port < 1 || config.port > 65535) {
		error = "mqtt.port " + std::to_string(config.port) + ": not in 1..65535";
		return false;
	}
	// libmosquitto refuses keepalives under 5 s.
	if (config.keepalive_s < 5 || config.keepalive_s > 65535) {
		error = "mqtt.keepalive_s " + std::to_string(config.keepalive_s) + ": not in 5..65535";
		return false;
	}
	if (config.buffer_events < 1 || config.buffer_events > 1000000) {
		error = "mqtt.buffer_events " + std::to_string(config.buffer_events) +
			": not in 1..1000000";
		return false;
	}
	if (!(config.reconnect_min_s > 0.0) || config.reconnect_max_s < config.reconnect_min_s) {
		error = "mqtt.reconnect_min_s/reconnect_max_s: need 0 < min <= max";
		return false;
	}
	if (!config.password_file.empty()) {
		std::ifstream in(config.password_file);
		if (!in) {
			error = "mqtt.password_file '" + config.password_file + "': cannot be read";
			return false;
		}
		std::getline(in, config.password);
	}
	if (!config.password.empty() && config.username.empty()) {
		error = "mqtt.password given without mqtt.username";
		return false;
	}
	for (const auto &[key, path] : { std::pair<const char *, const std::string &>{ "tls_ca_file", config.tls_ca_file },
					{ "tls_cert_file", config.tls_cert_file },
					{ "tls_key_file", config.tls_key_file } }) {
		if (!path.empty() && !readable(path)) {
			error = std::string("mqtt.") + key + " '" + path + "': cannot be read";
			return false;
		}
	}
	for (const auto &[key, path, marker] :
	     { std::tuple<const char *, const std::string &, const char *>{ "tls_ca_file", config.tls_ca_file, "CERTIFICATE-----" },
	       { "tls_cert_file", config.tls_cert_file, "CERTIFICATE-----" },
	       { "tls_key_file", config.tls_key_file, "PRIVATE KEY-----" } }) {
		if (!path.empty() && !has_pem(path, marker)) {
			error = std::string("mqtt.") + key + " '" + path + "': no PEM '-----BEGIN ..." +
				marker + "' line (libmosquitto reads PEM files only)";
			return false;
		}
	}
	// The certificates themselves: a file cut short or not base64 would
	// otherwise be found only at the first connect, as OpenSSL's bare
	// "Unable to load" line.
	for (const auto &[key, path] : { std::pair<const char *, const std::string &>{ "tls_ca_file", config.tls_ca_file },
					{ "tls_cert_file", config.tls_cert_file } }) {
		std::vector<CertificateValidity> certificates;
		std::string why;
		if (!path.empty() && !read_pem_certificates(path, certificates, why)) {
			error = std::string("mqtt.") + key + " '" + path + "': " + why;
			return false;
		}
	}
	if (config.tls_cert_file.empty() != config.tls_key_file.empty()) {
		error = "mqtt.tls_cert_file and mqtt.tls_key_file: give both or neither";
		return false;
	}
	if (!config.tls_cert_file.empty() && config.tls_ca_file.empty()) {
		error = "mqtt.tls_cert_file needs mqtt.tls_ca_file (TLS is on only with a CA)";
		return false;
	}
	return true;
}

std::vector<std::string> MqttPublisher::secret_file_problems(const MqttConfig &config)
{
	std::vector<std::string> lines;
	for (const auto &[key, path] : { std::pair<const char *, const std::string &>{ "password_file", config.password_file },
					{ "tls_key_file", config.tls_key_file } }) {
		struct stat st {};
		if (path.empty() || ::stat(path.c_str(), &st) != 0 || (st.st_mode & 077) == 0)
			continue;
		char mode[8];
		std::snprintf(mode, sizeof(mode), "%04o", static_cast<unsigned>(st.st_mode & 07777));
		lines.push_back(std::string("mqtt.") + key + " '" + path + "': mode " + mode +
				" lets the group or others read this secret; chmod 600 it (owned by the gazed user)");
	}
	return lines;
}

std::vector<std::string> MqttPublisher::tls_date_problems(const MqttConfig &config, std::int64_t now,
							   std::int64_t &expires)
{
	std::vector<std::string> lines;
	expires = 0;
	for (const auto &[key, path] : { std::pair<const char *, const std::string &>{ "tls_cert_file", config.tls_cert_file },
					{ "tls_ca_file", config.tls_ca_file } }) {
		std::vector<CertificateValidity> certificates;
		std::string why;
		if (path.empty())
			continue;
		if (!read_pem_certificates(path, certificates, why)) {
			// At start check() has refused it; this is a file changed since.
			lines.push_back(std::string("mqtt.") + key + " '" + path + "': " + why +
					" (the next connect reads it)");
			continue;
		}
		if (expires == 0)
			expires = certificates.front().not_after;
		int said = 0, more = 0;
		for (std::size_t i = 0; i < certificates.size(); ++i) {
			const std::string problem = certificate_date_problem(certificates[i], now, kTlsWarnDays);
			if (problem.empty())
				continue;
			if (said == 3) {
				++more;
				continue;
			}
			++said;
			lines.push_back(std::string("mqtt.") + key + " '" + path + "'" +
					(certificates.size() > 1 ? ", certificate " + std::to_string(i + 1) : std::string()) +
					": " + problem);
		}
		if (more > 0)
			lines.push_back(std::string("mqtt.") + key + " '" + path + "': and " + std::to_string(more) +
					" more certificates with a date problem");
	}
	return lines;
}

std::vector<std::string> MqttPublisher::start_warnings(const MqttConfig &config, std::int64_t now,
							std::int64_t &expires)
{
	std::vector<std::string> lines = secret_file_problems(config);
	for (std::string &line : tls_date_problems(config, now, expires))
		lines.push_back(std::move(line));
	return lines;
}

bool MqttPublisher::start(const MqttConfig &config, std::string &error)
{
	if (mosq_) {
		error = "mqtt: already started";
		return false;
	}
	config_ = config;
	if (!check(config_, error))
		return false;

	// Not an error: the other outputs go on, and the broker's refusal is
	// said again at the connect.
	std::int64_t expires = 0;
	for (const std::string &line : start_warnings(config_, static_cast<std::int64_t>(std::time(nullptr)), expires))
		GAZED_LOG_WARN("%s", line.c_str());
	stats_.tls_expires = expires;

	topic_base_ = config_.topic_prefix + "/" + config_.device_id;
	status_topic_ = topic_base_ + "/status";
	ring_.assign(static_cast<std::size_t>(config_.buffer_events), Slot{});

	std::call_once(g_lib_init, [] { mosquitto_lib_init(); });
	const std::string client_id = "gazed-" + config_.device_id;
	mosq_ = mosquitto_new(client_id.c_str(), true, this);
	if (!mosq_) {
		error = "mqtt: cannot create a client (out of memory?)";
		return false;
	}
	mosquitto_int_option(mosq_, MOSQ_OPT_PROTOCOL_VERSION, MQTT_PROTOCOL_V311);
	mosquitto_connect_callback_set(mosq_, &MqttPublisher::on_connect);
	mosquitto_disconnect_callback_set(mosq_, &MqttPublisher::on_disconnect);
	mosquitto_publish_callback_set(mosq_, &MqttPublisher::on_publish);
	mosquitto_log_callback_set(mosq_, &MqttPublisher::on_log);
	const std::string will = "{\"state\":\"offline\",\"reason\":\"connection lost\"}";
	int rc = mosquitto_will_set(mosq_, status_topic_.c_str(), static_cast<int>(will.size()),
				    will.data(), 1, true);
	if (rc == MOSQ_ERR_SUCCESS && !config_.username.empty())
		rc = mosquitto_username_pw_set(mosq_, config_.username.c_str(),
					       config_.password.empty() ? nullptr : config_.password.c_str());
	if (rc == MOSQ_ERR_SUCCESS && !config_.tls_ca_file.empty())
		rc = mosquitto_tls_set(mosq_, config_.tls_ca_file.c_str(), nullptr,
				       config_.tls_cert_file.empty() ? nullptr : config_.tls_cert_file.c_str(),
				       config_.tls_key_file.empty() ? nullptr : config_.tls_key_file.c_str(),
				       nullptr);
	if (rc != MOSQ_ERR_SUCCESS) {
		error = std::string("mqtt: client setup failed: ") + mosquitto_strerror(rc);
		mosquitto_destroy(mosq_);
		mosq_ = nullptr;
		return false;
	}
	stop_ = false;
	thread_ = std::thread(&MqttPublisher::run, this);
	GAZED_LOG_INFO("mqtt: publishing to %s:%d as %s (buffer %d events%s)", config_.host.c_str(),
		       config_.port, topic_base_.c_str(), config_.buffer_events,
		       config_.tls_ca_file.empty() ? "" : ", TLS");
	return true;
}

void MqttPublisher::stop(int timeout_ms)
{
	if (!mosq_)
		return;
	if (timeout_ms > 0)
		wait_all_acknowledged(timeout_ms);
	stop_ = true;
	if (thread_.joinable())
		thread_.join();
	mosquitto_destroy(mosq_);
	mosq_ = nullptr;
}

bool MqttPublisher::publish(std::string_view subtopic, std::string_view payload)
{
	if (!mosq_ || subtopic.size() > kMaxSubtopic || payload.size() > kMaxPayload ||
	    !valid_subtopic(subtopic))
		return false;
	std::lock_guard lock(mutex_);
	bool kept_all = true;
	if (tail_ - head_ == ring_.size()) {
		// Full: the oldest goes. If it was in flight its PUBACK finds no slot.
		Slot &oldest = ring_[head_ % ring_.size()];
		if (oldest.mid >= 0)
			--inflight_;
		++head_;
		if (next_send_ < head_)
			next_send_ = head_;
		++stats_.dropped;
		kept_all = false;
	}
	Slot &slot = ring_[tail_ % ring_.size()];
	slot.seq = tail_;
	slot.mid = -1;
	slot.acked = false;
	slot.subtopic_len = static_cast<std::uint16_t>(subtopic.size());
	slot.payload_len = static_cast<std::uint16_t>(payload.size());
	std::memcpy(slot.subtopic, subtopic.data(), subtopic.size());
	std::memcpy(slot.payload, payload.data(), payload.size());
	++tail_;
	++stats_.queued;
	return kept_all;
}

MqttStats MqttPublisher::stats() const
{
	std::lock_guard lock(mutex_);
	MqttStats s = stats_;
	s.connected = session_up_.load();
	s.buffered = static_cast<std::size_t>(tail_ - head_);
	return s;
}

bool MqttPublisher::wait_all_acknowledged(int timeout_ms)
{
	std::unique_lock lock(mutex_);
	return acked_cv_.wait_for(lock, std::chrono::milliseconds(timeout_ms),
				  [this] { return head_ == tail_; });
}

bool MqttPublisher::try_connect()
{
	// The first connect sets host and port; later ones reuse them.
	library_error_[0] = '\0';
	answered_ = false;
	const int rc = socket_open_ ? mosquitto_reconnect(mosq_)
				    : mosquitto_connect(mosq_, config_.host.c_str(), config_.port,
							config_.keepalive_s);
	if (rc != MOSQ_ERR_SUCCESS) {
		connect_failed("cannot connect",
			       rc == MOSQ_ERR_ERRNO ? std::strerror(errno) : mosquitto_strerror(rc));
		return false;
	}
	socket_open_ = true;
	return true;
}

void MqttPublisher::connect_failed(const char *what, const char *reason)
{
	// libmosquitto's messages end in a full stop; one goes before the detail.
	int reason_len = static_cast<int>(std::strlen(reason));
	if (reason_len > 0 && reason[reason_len - 1] == '.')
		--reason_len;
	char line[sizeof(MqttStats::last_error)];
	std::snprintf(line, sizeof(line), "%s: %.*s%s%s", what, reason_len, reason,
		      library_error_[0] ? ": " : "", library_error_);
	std::size_t buffered;
	{
		std::lock_guard lock(mutex_);
		++stats_.connect_failures;
		std::memcpy(stats_.last_error, line, sizeof(line));
		buffered = static_cast<std::size_t>(tail_ - head_);
	}
	for (int i = 0; i < reported_n_; ++i)
		if (std::strcmp(line, reported_[i].data()) == 0) {
			GAZED_LOG_DEBUG("mqtt: %s:%d %s", config_.host.c_str(), config_.port, line);
			return;
		}
	// The oldest reason goes when the slots are full.
	std::memcpy(reported_[reported_next_].data(), line, sizeof(line));
	reported_next_ = (reported_next_ + 1) % kReportedReasons;
	reported_n_ = std::min(reported_n_ + 1, kReportedReasons);
	GAZED_LOG_WARN("mqtt: %s:%d %s; retrying, backoff up to %g s; %zu events buffered",
		       config_.host.c_str(), config_.port, line, config_.reconnect_max_s, buffered);
}

void MqttPublisher::on_disconnected()
{
	session_up_ = false;
	std::lock_guard lock(mutex_);
	// Whatever was in flight is sent again on the next connection.
	for (std::uint64_t i = head_; i < next_send_; ++i)
		ring_[i % ring_.size()].mid = -1;
	next_send_ = head_;
	inflight_ = 0;
}

void MqttPublisher::send_pending()
{
	char topic[256];
	for (;;) {
		Slot copy;
		std::uint64_t index;
		{
			std::lock_guard lock(mutex_);
			while (next_send_ < tail_ && ring_[next_send_ % ring_.size()].acked)
				++next_send_;
			if (next_send_ >= tail_ || inflight_ >= kMaxInflight)
				return;
			index = next_send_;
			const Slot &slot = ring_[index % ring_.size()];
			copy.seq = slot.seq;
			copy.subtopic_len = slot.subtopic_len;
			copy.payload_len = slot.payload_len;
			std::memcpy(copy.subtopic, slot.subtopic, slot.subtopic_len);
			std::memcpy(copy.payload, slot.payload, slot.payload_len);
		}
		std::snprintf(topic, sizeof(topic), "%s/%.*s", topic_base_.c_str(),
			      int(copy.subtopic_len), copy.subtopic);
		int mid = -1;
		const int rc = mosquitto_publish(mosq_, &mid, topic, copy.payload_len, copy.payload, 1, false);
		if (rc != MOSQ_ERR_SUCCESS) {
			GAZED_LOG_DEBUG("mqtt: publish failed: %s", mosquitto_strerror(rc));
			return;  // the loop notices a dead connection
		}
		std::lock_guard lock(mutex_);
		++stats_.sent;
		// The event may have been dropped from a full ring meanwhile.
		if (index >= head_ && index < tail_ && ring_[index % ring_.size()].seq == copy.seq) {
			ring_[index % ring_.size()].mid = mid;
			++inflight_;
		}
		if (next_send_ == index)
			++next_send_;
	}
}

void MqttPublisher::publish_status(bool online)
{
	char payload[160];
	const int n = online ? std::snprintf(payload, sizeof(payload),
					     "{\"state\":\"online\",\"version\":\"%s\"}", GAZED_VERSION)
			     : std::snprintf(payload, sizeof(payload), "{\"state\":\"offline\",\"reason\":\"stopped\"}");
	status_acked_ = false;
	const int rc = mosquitto_publish(mosq_, &status_mid_, status_topic_.c_str(), n, payload, 1, true);
	if (rc != MOSQ_ERR_SUCCESS)
		GAZED_LOG_WARN("mqtt: status publish failed: %s", mosquitto_strerror(rc));
}

void MqttPublisher::run()
{
	using clock = std::chrono::steady_clock;
	double backoff_s = config_.reconnect_min_s;
	auto next_attempt = clock::now();
	bool need_connect = true;
	bool was_up = false;
	const auto schedule_retry = [&] {
		next_attempt = clock::now() + std::chrono::duration_cast<clock::duration>(
						      std::chrono::duration<double>(backoff_s));
		backoff_s = std::min(backoff_s * 2.0, config_.reconnect_max_s);
	};
	const auto recheck = std::chrono::duration_cast<clock::duration>(
		std::chrono::duration<double>(config_.tls_recheck_s));
	auto next_date_check = clock::now() + recheck;   // start() said them first
	while (!stop_) {
		if (!config_.tls_ca_file.empty() && clock::now() >= next_date_check) {
			next_date_check = clock::now() + recheck;
			std::int64_t expires = 0;
			for (const std::string &line :
			     tls_date_problems(config_, static_cast<std::int64_t>(std::time(nullptr)), expires))
				GAZED_LOG_WARN("%s", line.c_str());
			if (expires != 0) {
				std::lock_guard lock(mutex_);
				stats_.tls_expires = expires;
			}
		}
		if (need_connect) {
			if (clock::now() < next_attempt) {
				std::this_thread::sleep_for(std::chrono::milliseconds(20));
				continue;
			}
			if (!try_connect()) {
				schedule_retry();
				continue;
			}
			need_connect = false;
		}
		const int rc = mosquitto_loop(mosq_, 20, 1);
		if (rc != MOSQ_ERR_SUCCESS) {
			if (was_up)
				GAZED_LOG_WARN("mqtt: connection to %s:%d lost (%s); %zu events buffered",
					       config_.host.c_str(), config_.port, mosquitto_strerror(rc),
					       stats().buffered);
			else if (!answered_)
				// Closed before a CONNACK: a TLS handshake that failed
				// (TLS 1.3 refuses a missing client certificate here).
				connect_failed("cannot connect", mosquitto_strerror(rc));
			was_up = false;
			on_disconnected();
			need_connect = true;
			schedule_retry();
			continue;
		}
		if (session_up_) {
			if (!was_up) {
				was_up = true;
				backoff_s = config_.reconnect_min_s;
			}
			send_pending();
		}
	}
	if (session_up_) {
		publish_status(false);
		const auto deadline = clock::now() + std::chrono::milliseconds(1000);
		while (!status_acked_ && clock::now() < deadline &&
		       mosquitto_loop(mosq_, 20, 1) == MOSQ_ERR_SUCCESS) {
		}
		mosquitto_disconnect(mosq_);
		mosquitto_loop(mosq_, 20, 1);
	}
	session_up_ = false;
}

void MqttPublisher::on_connect(struct mosquitto *, void *self_ptr, int rc)
{
	auto *self = static_cast<MqttPublisher *>(self_ptr);
	self->answered_ = true;
	if (rc != 0) {
		self->connect_failed("refused the connection", mosquitto_connack_string(rc));
		return;
	}
	self->reported_n_ = 0;
	{
		std::lock_guard lock(self->mutex_);
		++self->stats_.connects;
		self->stats_.last_error[0] = '\0';
		GAZED_LOG_INFO("mqtt: connected to %s:%d (%llu events buffered)", self->config_.host.c_str(),
			       self->config_.port,
			       static_cast<unsigned long long>(self->tail_ - self->head_));
	}
	self->session_up_ = true;
	self->publish_status(true);
}

void MqttPublisher::on_disconnect(struct mosquitto *, void *self_ptr, int)
{
	static_cast<MqttPublisher *>(self_ptr)->session_up_ = false;
}

void MqttPublisher::on_log(struct mosquitto *, void *self_ptr, int level, const char *line)
{
	// Kept for the next failure's message: libmosquitto's and OpenSSL's
	// reasons for a TLS error, in the order given.
	if (level == MOSQ_LOG_ERR && line) {
		auto *self = static_cast<MqttPublisher *>(self_ptr);
		const std::size_t used = std::strlen(self->library_error_);
		std::snprintf(self->library_error_ + used, sizeof(self->library_error_) - used, "%s%s",
			      used ? "; " : "", line);
	}
}

void MqttPublisher::on_publish(struct mosquitto *, void *self_ptr, int mid)
{
	auto *self = static_cast<MqttPublisher *>(self_ptr);
	if (mid == self->status_mid_) {
		self->status_acked_ = true;
		return;
	}
	std::lock_guard lock(self->mutex_);
	for (std::uint64_t i = self->head_; i < self->next_send_; ++i) {
		Slot &slot = self->ring_[i % self->ring_.size()];
		if (slot.mid == mid && !slot.acked) {
			slot.acked = true;
			slot.mid = -1;
			--self->inflight_;
			++self->stats_.acknowledged;
			break;
		}
	}
	while (self->head_ < self->tail_ && self->ring_[self->head_ % self->ring_.size()].acked)
		++self->head_;
	if (self->next_send_ < self->head_)
		self->next_send_ = self->head_;
	if (self->head_ == self->tail_)
		self->acked_cv_.notify_all();
}

} // namespace gazed::daemon
