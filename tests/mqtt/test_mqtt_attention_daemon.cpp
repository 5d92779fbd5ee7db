// The real gazed publishing kiosk attention events to a real mosquitto on
// loopback (label mqtt): the events of a gazed-make-sequence recording
// arrive with the documented topics and payloads (the same bytes as the
// event file); a broker stopped and started again mid-stream loses none of
// them within the buffer bound; beyond the bound the drops are counted.
// Skipped when mosquitto, the photo, the dlib model or the tool is missing.
#include <mosquitto.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <map>
#include <mutex>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "tests/support/attention_scenario.h"
#include "tests/support/control_client.h"
#include "tests/support/mosquitto_broker.h"
#include "tests/support/mqtt_subscriber.h"

namespace {

using namespace std::chrono_literals;
using namespace gazed::test;

using Message = MqttMessage;

// Persistent: the broker keeps its queue across its own restart.
struct Subscriber : MqttSubscriber {
	Subscriber(int port, const std::string &id) : MqttSubscriber(port, id, true) {}
};

// An event line of the file and the topic it must arrive on.
struct Expected {
	int seq = -1;
	std::string topic;
	std::string payload;
};

std::vector<Expected> expected_events(const std::string &events, const std::string &base)
{
	std::vector<Expected> out;
	std::ifstream in(events);
	for (std::string line; std::getline(in, line);) {
		Expected e;
		std::sscanf(line.c_str(), "{\"seq\":%d", &e.seq);
		const char *kind = line.find("\"attention_start\"") != std::string::npos ? "start"
				   : line.find("\"attention_end\"") != std::string::npos ? "end"
											  : "counts";
		e.topic = base + "/event/attention/" + kind;
		e.payload = line;
		out.push_back(e);
	}
	return out;
}

int file_lines(const std::string &path)
{
	std::ifstream in(path);
	int n = 0;
	for (std::string line; std::getline(in, line);)
		++n;
	return n;
}

class MqttAttentionDaemon : public ::testing::Test {
protected:
	void SetUp() override
	{
		if (MosquittoBroker::binary().empty())
			GTEST_SKIP() << "mosquitto is not installed";
		std::string error;
		if (!make_attention_sequence(std::string(GAZED_BINARY_DIR) + "/test_attention_scenario", rec_,
					     truth_path_, error))
			GTEST_SKIP() << error;
		ASSERT_TRUE(read_truth(truth_path_, truth_, error)) << error;
		char tmpl[] = "/tmp/gazed-mqtt-att-XXXXXX";
		ASSERT_NE(::mkdtemp(tmpl), nullptr);
		dir_ = tmpl;
		ASSERT_TRUE(broker_.start(dir_)) << "mosquitto did not start; see " << dir_;
	}
	void TearDown() override { broker_.stop(); }

	// Writes the config for device and starts gazed; returns its pid.
	pid_t start_gazed(const std::string &device, int buffer, double period_s, bool realtime)
	{
		gazed::algo::AttentionConfig a = scenario_config(gazed::algo::AttentionSource::Head);
		a.period_s = period_s;
		const std::string mqtt = "[mqtt]\nenabled = true\nhost = \"127.0.0.1\"\nport = " +
					 std::to_string(broker_.port()) + "\ndevice_id = \"" + device +
					 "\"\nkeepalive_s = 5\nbuffer_events = " + std::to_string(buffer) +
					 "\nreconnect_min_s = 0.1\nreconnect_max_s = 0.4\n"
					 "[control]\nsocket = \"" + control_path(device) + "\"\n";
		events_ = dir_ + "/" + device + ".events.jsonl";
		write_attention_config(dir_ + "/" + device + ".toml", a, head_screen(truth_), events_, mqtt);
		log_ = dir_ + "/" + device + ".log";
		const std::string cmd = std::string(GAZED_TOOL_EMULATOR) + GAZED_BIN + " --config " + dir_ + "/" +
					device + ".toml --camera replay:" + rec_ + (realtime ? " --realtime" : "") +
					" > " + log_ + " 2>&1";
		const pid_t pid = ::fork();
		if (pid == 0) {
			::execl("/bin/sh", "sh", "-c", cmd.c_str(), static_cast<char *>(nullptr));
			::_exit(127);
		}
		return pid;
	}
	std::string control_path(const std::string &device) const { return dir_ + "/" + device + ".sock"; }
	// The "mqtt" object of gazed's `status` reply.
	std::string mqtt_status(const std::string &device) const
	{
		const std::string reply = control_exchange(control_path(device), "status\n");
		const std::size_t at = reply.find("\"mqtt\":{");
		return at == std::string::npos ? reply : reply.substr(at, reply.find('}', at) - at + 1);
	}
	static int wait_exit(pid_t pid)
	{
		int status = 0;
		::waitpid(pid, &status, 0);
		return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
	}
	std::string log_line(const std::string &needle)
	{
		std::ifstream in(log_);
		for (std::string line; std::getline(in, line);)
			if (line.find(needle) != std::string::npos)
				return line;
		return "";
	}

	MosquittoBroker broker_;
	std::string dir_, rec_, truth_path_, events_, log_;
	Truth truth_;
};

} // namespace

TEST_F(MqttAttentionDaemon, EventsArriveWithTheDocumentedTopicsAndPayloads)
{
	Subscriber sub(broker_.port(), "att-sub-topics");
	ASSERT_TRUE(sub.start());
	const pid_t gazed = start_gazed("kiosk-att", 1000, 3.0, false);
	ASSERT_EQ(wait_exit(gazed), 0) << "see " << log_;
	const std::vector<Expected> expected = expected_events(events_, "gazed/kiosk-att");
	ASSERT_GE(expected.size(), 6u) << "events in " << events_;
	std::set<std::string> kinds;
	for (const Expected &e : expected)
		kinds.insert(e.topic);
	EXPECT_EQ(kinds.size(), 3u) << "start, end and counts";
	ASSERT_TRUE(wait_until([&] { return sub.messages().size() >= expected.size() + 2; }, 10s));
	const std::vector<Message> got = sub.messages();
	for (const Expected &e : expected) {
		bool found = false;
		for (const Message &m : got)
			found |= m.topic == e.topic && m.payload == e.payload && !m.retained;
		EXPECT_TRUE(found) << "not received on " << e.topic << ": " << e.payload;
	}
	// Online after connecting, offline on the clean stop, both retained.
	EXPECT_TRUE(sub.has("gazed/kiosk-att/status", "\"state\":\"online\""));
	EXPECT_TRUE(wait_until([&] { return sub.has("gazed/kiosk-att/status", "\"reason\":\"stopped\""); }, 5s));
	// Payloads: the seq first, in order, from 0.
	for (std::size_t i = 0; i < expected.size(); ++i)
		EXPECT_EQ(expected[i].seq, int(i));
	EXPECT_NE(expected[0].payload.find("\"type\":\"attention_"), std::string::npos);
	std::printf("mqtt topics: %zu events in the file, %zu messages received (with status)\n",
		    expected.size(), got.size());
}

TEST_F(MqttAttentionDaemon, BrokerRestartMidStreamLosesNoEventWithinTheBound)
{
	auto sub = std::make_unique<Subscriber>(broker_.port(), "att-sub-restart");
	ASSERT_TRUE(sub->start());
	// Realtime replay (~14 s) with counts every 0.5 s: events keep coming
	// while the broker is away for 4 s.
	const pid_t gazed = start_gazed("kiosk-restart", 1000, 0.5, true);
	const std::string base = "gazed/kiosk-restart/event/attention/";
	ASSERT_TRUE(wait_until([&] { return sub->has(base + "start", "attention_start"); }, 30s))
		<< "no start event; see " << log_;
	const std::size_t before = sub->messages().size();
	const std::string status_up = mqtt_status("kiosk-restart");
	EXPECT_NE(status_up.find("\"enabled\":true,\"connected\":true"), std::string::npos) << status_up;
	broker_.stop();
	const int written_at_stop = file_lines(events_);
	std::this_thread::sleep_for(4s);
	const int written_while_away = file_lines(events_) - written_at_stop;
	// `gazectl status` shows the broker away and why.
	const std::string status_away = mqtt_status("kiosk-restart");
	EXPECT_NE(status_away.find("\"connected\":false"), std::string::npos) << status_away;
	EXPECT_NE(status_away.find("\"last_error\":\"cannot connect: Connection refused\""), std::string::npos)
		<< status_away;
	ASSERT_TRUE(broker_.start(dir_));
	ASSERT_EQ(wait_exit(gazed), 0) << "see " << log_;
	const std::vector<Expected> expected = expected_events(events_, "gazed/kiosk-restart");
	ASSERT_GE(expected.size(), 20u);
	auto distinct = [&] {
		std::set<int> seqs;
		for (const Message &m : sub->messages()) {
			int seq = -1;
			if (m.topic.rfind(base, 0) == 0 && std::sscanf(m.payload.c_str(), "{\"seq\":%d", &seq) == 1)
				seqs.insert(seq);
		}
		return seqs;
	};
	wait_until([&] { return distinct().size() >= expected.size(); }, 15s);
	const std::set<int> got = distinct();
	int received = 0;
	for (const Message &m : sub->messages())
		received += m.topic.rfind(base, 0) == 0;
	for (const Expected &e : expected)
		EXPECT_TRUE(got.count(e.seq)) << "lost: " << e.payload;
	const std::string summary = log_line(" queued, ");
	EXPECT_NE(summary.find(" 0 dropped"), std::string::npos) << summary;
	EXPECT_GT(written_while_away, 0) << "no event happened while the broker was away";
	std::printf("mqtt restart: %zu events (%zu messages received before the stop, %d events while the "
		    "broker was away), %d received, %zu distinct, %zu lost, %d repeats\ngazed: %s\n"
		    "status while the broker was away: %s\n",
		    expected.size(), before, written_while_away, received, got.size(),
		    expected.size() - got.size(), received - int(got.size()), summary.c_str(),
		    status_away.c_str());
}

TEST_F(MqttAttentionDaemon, BeyondTheBoundDropsAreCounted)
{
	auto sub = std::make_unique<Subscriber>(broker_.port(), "att-sub-bound");
	ASSERT_TRUE(sub->start());
	broker_.stop();
	// Broker away until gazed has written 12 events, a 5-event buffer,
	// counts every 0.5 s: the oldest are dropped and counted, the newest 5
	// and all later ones arrive.
	const pid_t gazed = start_gazed("kiosk-bound", 5, 0.5, true);
	ASSERT_TRUE(wait_until([&] { return file_lines(events_) >= 12; }, 60s)) << "see " << log_;
	const int while_away = file_lines(events_);
	ASSERT_TRUE(broker_.start(dir_));
	ASSERT_EQ(wait_exit(gazed), 0) << "see " << log_;
	const std::vector<Expected> expected = expected_events(events_, "gazed/kiosk-bound");
	const std::string summary = log_line(" queued, ");
	unsigned long long queued = 0, acked = 0, dropped = 0;
	ASSERT_EQ(std::sscanf(summary.c_str() + summary.find("mqtt: "), "mqtt: %llu queued, %llu acknowledged, %llu dropped",
			      &queued, &acked, &dropped), 3) << summary;
	EXPECT_EQ(queued, expected.size());
	EXPECT_GE(dropped, (unsigned long long)(while_away - 5)) << summary;
	EXPECT_EQ(acked + dropped, queued) << summary;
	const std::string base = "gazed/kiosk-bound/event/attention/";
	auto received = [&] {
		std::set<int> got;
		for (const Message &m : sub->messages()) {
			int seq = -1;
			if (m.topic.rfind(base, 0) == 0 && std::sscanf(m.payload.c_str(), "{\"seq\":%d", &seq) == 1)
				got.insert(seq);
		}
		return got;
	};
	wait_until([&] { return received().size() >= acked; }, 10s);
	const std::set<int> got = received();
	// Exactly the oldest `dropped` are missing.
	for (const Expected &e : expected)
		EXPECT_EQ(got.count(e.seq) == 1, e.seq >= int(dropped)) << "seq " << e.seq;
	std::printf("mqtt bound: %zu events, %d written while the broker was away, buffer 5: %llu dropped "
		    "and counted, %zu received\ngazed: %s\n",
		    expected.size(), while_away, dropped, got.size(), summary.c_str());
}
