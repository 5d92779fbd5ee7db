// A test subscriber to gazed/# on its own libmosquitto network thread, for
// the mqtt tests. persistent: the broker keeps its session and queue across
// the broker's own restart (clean_session false).
#pragma once

#include <mosquitto.h>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

namespace gazed::test {

struct MqttMessage {
	std::string topic;
	std::string payload;
	bool retained = false;
};

// Polls pred every 10 ms until it holds or timeout passes; its last answer.
template <typename Pred>
bool wait_until(Pred pred, std::chrono::milliseconds timeout)
{
	const auto deadline = std::chrono::steady_clock::now() + timeout;
	while (std::chrono::steady_clock::now() < deadline) {
		if (pred())
			return true;
		std::this_thread::sleep_for(std::chrono::milliseconds(10));
	}
	return pred();
}

class MqttSubscriber {
public:
	MqttSubscriber(int port, const std::string &id, bool persistent) : port_(port)
	{
		mosquitto_lib_init();
		mosq_ = mosquitto_new(id.c_str(), !persistent, this);
		mosquitto_int_option(mosq_, MOSQ_OPT_PROTOCOL_VERSION, MQTT_PROTOCOL_V311);
		mosquitto_reconnect_delay_set(mosq_, 1, 1, false);
		mosquitto_connect_callback_set(mosq_, [](mosquitto *m, void *, int rc) {
			if (rc == 0)
				mosquitto_subscribe(m, nullptr, "gazed/#", 1);
		});
		mosquitto_subscribe_callback_set(mosq_, [](mosquitto *, void *self, int, int, const int *) {
			static_cast<MqttSubscriber *>(self)->subscribed_ = true;
		});
		mosquitto_message_callback_set(mosq_, [](mosquitto *, void *self, const mosquitto_message *m) {
			auto *s = static_cast<MqttSubscriber *>(self);
			std::lock_guard lock(s->mutex_);
			s->messages_.push_back({ m->topic,
						 std::string(static_cast<const char *>(m->payload),
							     static_cast<std::size_t>(m->payloadlen)),
						 m->retain });
		});
	}
	~MqttSubscriber()
	{
		mosquitto_disconnect(mosq_);
		mosquitto_loop_stop(mosq_, true);
		mosquitto_destroy(mosq_);
	}
	MqttSubscriber(const MqttSubscriber &) = delete;
	MqttSubscriber &operator=(const MqttSubscriber &) = delete;

	// Connects and waits for the subscription to be acknowledged.
	bool start()
	{
		if (mosquitto_connect(mosq_, "127.0.0.1", port_, 5) != MOSQ_ERR_SUCCESS)
			return false;
		mosquitto_loop_start(mosq_);
		return wait_until([this] { return subscribed_.load(); }, std::chrono::seconds(5));
	}

	std::vector<MqttMessage> messages()
	{
		std::lock_guard lock(mutex_);
		return messages_;
	}

	// A message on topic whose payload contains needle (retained only, if asked).
	bool has(const std::string &topic, const std::string &needle, bool retained_only = false)
	{
		for (const MqttMessage &m : messages())
			if (m.topic == topic && m.payload.find(needle) != std::string::npos &&
			    (!retained_only || m.retained))
				return true;
		return false;
	}

	// Sequence numbers ({"seq":N,...}) of the messages on topic, in arrival order.
	std::vector<int> seqs(const std::string &topic)
	{
		std::vector<int> out;
		for (const MqttMessage &m : messages()) {
			int seq = -1;
			if (m.topic == topic && std::sscanf(m.payload.c_str(), "{\"seq\":%d", &seq) == 1)
				out.push_back(seq);
		}
		return out;
	}

private:
	int port_;
	mosquitto *mosq_ = nullptr;
	std::atomic<bool> subscribed_{ false };
	std::mutex mutex_;
	std::vector<MqttMessage> messages_;
};

} // namespace gazed::test
