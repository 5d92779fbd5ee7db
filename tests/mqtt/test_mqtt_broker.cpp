// MqttPublisher against a real mosquitto broker on loopback: topics,
// payloads, the retained status and the last will; a broker restart in the
// middle of a stream loses nothing within the buffer bound; beyond the bound
// the oldest events are dropped and counted.
#include <mosquitto.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <map>
#include <mutex>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "daemon/log.h"
#include "daemon/mqtt_publisher.h"
#include "tests/support/mosquitto_broker.h"
#include "tests/support/mqtt_subscriber.h"
#include "tests/support/run_command.h"

namespace gazed {
namespace {

using namespace std::chrono_literals;

using Message = test::MqttMessage;
using Subscriber = test::MqttSubscriber;

daemon::MqttConfig config_for(int port, const std::string &device, int buffer = 1000)
{
	daemon::MqttConfig c;
	c.enabled = true;
	c.host = "127.0.0.1";
	c.port = port;
	c.device_id = device;
	c.keepalive_s = 5;
	c.buffer_events = buffer;
	c.reconnect_min_s = 0.1;
	c.reconnect_max_s = 0.4;
	return c;
}

std::string event(int seq)
{
	char payload[96];
	std::snprintf(payload, sizeof(payload), "{\"seq\":%d,\"type\":\"attention_start\",\"t_ms\":%d}", seq,
		      seq * 10);
	return payload;
}

class MqttBrokerTest : public ::testing::Test {
protected:
	void SetUp() override
	{
		if (test::MosquittoBroker::binary().empty())
			GTEST_SKIP() << "mosquitto is not installed (apt-get install mosquitto)";
		daemon::set_log_level(getenv("GAZED_TEST_DEBUG") ? daemon::LogLevel::Debug : daemon::LogLevel::Warning);
		dir_ = test::make_temp_dir();
		ASSERT_TRUE(broker_.start(dir_)) << "mosquitto did not start; log: "
						 << test::read_file(dir_ + "/mosquitto.log");
	}
	void TearDown() override
	{
		broker_.stop();
		if (!dir_.empty())
			std::system(("rm -rf " + dir_).c_str());
	}

	std::string dir_;
	test::MosquittoBroker broker_;
};

TEST_F(MqttBrokerTest, EventsArriveWithDocumentedTopicsPayloadsAndStatus)
{
	Subscriber sub(broker_.port(), "test-sub-topics", false);
	ASSERT_TRUE(sub.start());

	daemon::MqttPublisher publisher;
	std::string error;
	ASSERT_TRUE(publisher.start(config_for(broker_.port(), "kiosk-7"), error)) << error;
	EXPECT_EQ(publisher.topic_base(), "gazed/kiosk-7");
	ASSERT_TRUE(test::wait_until([&] { return sub.has("gazed/kiosk-7/status", "\"online\""); }, 5s));

	constexpr int kEvents = 50;
	for (int i = 0; i < kEvents; ++i)
		ASSERT_TRUE(publisher.publish("event/attention", event(i)));
	ASSERT_TRUE(publisher.wait_all_acknowledged(5000));
	ASSERT_TRUE(test::wait_until([&] { return sub.seqs("gazed/kiosk-7/event/attention").size() >= kEvents; }, 5s));

	// Every event exactly once, in order, byte for byte.
	std::vector<std::string> payloads;
	for (const Message &m : sub.messages())
		if (m.topic == "gazed/kiosk-7/event/attention")
			payloads.push_back(m.payload);
	ASSERT_EQ(payloads.size(), std::size_t(kEvents));
	for (int i = 0; i < kEvents; ++i)
		EXPECT_EQ(payloads[i], event(i));
	const daemon::MqttStats stats = publisher.stats();
	EXPECT_EQ(stats.queued, std::uint64_t(kEvents));
	EXPECT_EQ(stats.acknowledged, std::uint64_t(kEvents));
	EXPECT_EQ(stats.dropped, 0u);
	EXPECT_EQ(stats.connects, 1u);

	// The status is retained: a client that comes later sees it.
	{
		Subscriber late(broker_.port(), "test-sub-late", false);
		ASSERT_TRUE(late.start());
		EXPECT_TRUE(test::wait_until([&] { return late.has("gazed/kiosk-7/status", "\"online\"", true); }, 3s));
	}

	// A clean stop says offline, retained too.
	publisher.stop();
	EXPECT_TRUE(test::wait_until([&] { return sub.has("gazed/kiosk-7/status", "\"stopped\""); }, 3s));
	Subscriber later(broker_.port(), "test-sub-later", false);
	ASSERT_TRUE(later.start());
	EXPECT_TRUE(test::wait_until([&] { return later.has("gazed/kiosk-7/status", "\"offline\"", true); }, 3s));

	// Nothing but status and events was published.
	for (const Message &m : sub.messages())
		EXPECT_TRUE(m.topic == "gazed/kiosk-7/status" || m.topic == "gazed/kiosk-7/event/attention")
			<< m.topic;
}

TEST_F(MqttBrokerTest, LastWillSaysOfflineWhenTheDeviceDies)
{
	int go[2];
	ASSERT_EQ(::pipe(go), 0);
	// Forked before any thread of this process exists.
	const pid_t child = ::fork();
	if (child == 0) {
		char c;
		if (::read(go[0], &c, 1) != 1)
			::_exit(2);
		daemon::MqttPublisher publisher;
		std::string error;
		if (!publisher.start(config_for(broker_.port(), "kiosk-dies"), error))
			::_exit(3);
		for (;;)
			::pause();
	}
	Subscriber sub(broker_.port(), "test-sub-will", false);
	ASSERT_TRUE(sub.start());
	ASSERT_EQ(::write(go[1], "x", 1), 1);
	const bool online = test::wait_until([&] { return sub.has("gazed/kiosk-dies/status", "\"online\""); }, 5s);
	::kill(child, SIGKILL);
	int status = 0;
	::waitpid(child, &status, 0);
	ASSERT_TRUE(online);
	EXPECT_TRUE(test::wait_until([&] { return sub.has("gazed/kiosk-dies/status", "\"connection lost\""); }, 6s));
	::close(go[0]);
	::close(go[1]);
}

TEST_F(MqttBrokerTest, BrokerRestartMidStreamLosesNothingWithinTheBound)
{
	// A persistent session: the broker keeps the subscriber's queue across
	// its own restart (SIGTERM saves it).
	auto sub = std::make_unique<Subscriber>(broker_.port(), "test-sub-restart", true);
	ASSERT_TRUE(sub->start());

	daemon::MqttPublisher publisher;
	std::string error;
	ASSERT_TRUE(publisher.start(config_for(broker_.port(), "kiosk-restart"), error)) << error;
	ASSERT_TRUE(test::wait_until([&] { return publisher.stats().connected; }, 5s));

	constexpr int kEvents = 300;
	for (int i = 0; i < kEvents; ++i) {
		ASSERT_TRUE(publisher.publish("event/attention", event(i)));
		if (i == 100) {
			broker_.stop();
		}
		if (i == 200) {
			ASSERT_TRUE(broker_.start(dir_));
		}
		std::this_thread::sleep_for(5ms);
	}
	ASSERT_TRUE(publisher.wait_all_acknowledged(20000)) << "buffered: " << publisher.stats().buffered;
	ASSERT_TRUE(test::wait_until(
		[&] {
			const std::vector<int> got = sub->seqs("gazed/kiosk-restart/event/attention");
			return std::set<int>(got.begin(), got.end()).size() >= kEvents;
		},
		20s));
	const std::vector<int> got = sub->seqs("gazed/kiosk-restart/event/attention");
	const std::set<int> distinct(got.begin(), got.end());
	for (int i = 0; i < kEvents; ++i)
		EXPECT_TRUE(distinct.count(i)) << "event " << i << " lost";
	const daemon::MqttStats stats = publisher.stats();
	EXPECT_EQ(stats.dropped, 0u);
	EXPECT_GE(stats.connects, 2u);
	std::printf("mqtt restart: %d events, %zu received, %zu distinct, %zu repeats, dropped %llu, "
		    "connects %llu, connect failures %llu\n",
		    kEvents, got.size(), distinct.size(), got.size() - distinct.size(),
		    static_cast<unsigned long long>(stats.dropped),
		    static_cast<unsigned long long>(stats.connects),
		    static_cast<unsigned long long>(stats.connect_failures));
}

TEST_F(MqttBrokerTest, BeyondTheBoundTheOldestAreDroppedAndCounted)
{
	auto sub = std::make_unique<Subscriber>(broker_.port(), "test-sub-bound", true);
	ASSERT_TRUE(sub->start());
	daemon::MqttPublisher publisher;
	std::string error;
	constexpr int kBuffer = 20;
	ASSERT_TRUE(publisher.start(config_for(broker_.port(), "kiosk-bound", kBuffer), error)) << error;
	ASSERT_TRUE(test::wait_until([&] { return publisher.stats().connected; }, 5s));

	broker_.stop();
	ASSERT_TRUE(test::wait_until([&] { return !publisher.stats().connected; }, 5s));
	constexpr int kEvents = 50;
	int refused = 0;
	for (int i = 0; i < kEvents; ++i)
		refused += publisher.publish("event/attention", event(i)) ? 0 : 1;
	EXPECT_EQ(refused, kEvents - kBuffer);
	EXPECT_EQ(publisher.stats().dropped, std::uint64_t(kEvents - kBuffer));
	EXPECT_EQ(publisher.stats().buffered, std::size_t(kBuffer));

	ASSERT_TRUE(broker_.start(dir_));
	ASSERT_TRUE(publisher.wait_all_acknowledged(20000));
	ASSERT_TRUE(test::wait_until(
		[&] { return sub->seqs("gazed/kiosk-bound/event/attention").size() >= std::size_t(kBuffer); }, 20s));
	const std::vector<int> got = sub->seqs("gazed/kiosk-bound/event/attention");
	const std::set<int> distinct(got.begin(), got.end());
	std::set<int> expected;
	for (int i = kEvents - kBuffer; i < kEvents; ++i)
		expected.insert(i);
	EXPECT_EQ(distinct, expected);
}

TEST(MqttConfigTest, BadValuesAreClearErrors)
{
	daemon::MqttPublisher publisher;
	std::string error;
	daemon::MqttConfig c = config_for(1883, "a/b");
	EXPECT_FALSE(publisher.start(c, error));
	EXPECT_NE(error.find("mqtt.device_id"), std::string::npos) << error;
	c = config_for(70000, "kiosk");
	EXPECT_FALSE(publisher.start(c, error));
	EXPECT_NE(error.find("mqtt.port"), std::string::npos) << error;
	c = config_for(1883, "kiosk");
	c.tls_ca_file = "/nonexistent/ca.pem";
	EXPECT_FALSE(publisher.start(c, error));
	EXPECT_NE(error.find("mqtt.tls_ca_file '/nonexistent/ca.pem'"), std::string::npos) << error;
	c = config_for(1883, "kiosk");
	c.password = "secret";
	EXPECT_FALSE(publisher.start(c, error));
	EXPECT_NE(error.find("mqtt.username"), std::string::npos) << error;
	c = config_for(1883, "kiosk", 0);
	EXPECT_FALSE(publisher.start(c, error));
	EXPECT_NE(error.find("mqtt.buffer_events"), std::string::npos) << error;
}

} // namespace
} // namespace gazed
