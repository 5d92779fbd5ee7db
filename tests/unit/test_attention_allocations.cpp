// The daemon's attention step allocates nothing per frame, also on the frames
// that emit events (a JSON line written to a file and handed to the MQTT
// publisher, here with no broker listening), and neither does the results
// line with its attention object.
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>

#include <gtest/gtest.h>

#include "daemon/attention_events.h"
#include "daemon/mqtt_publisher.h"
#include "daemon/results_json.h"
#include "tests/support/alloc_counter.h"
#include "tests/support/mosquitto_broker.h"

using namespace gazed;

namespace {

// Looking at the default screen's centre from 600 mm, or 40 deg aside.
algo::FrameResult frame(std::int64_t i, bool on_screen)
{
	algo::FrameResult f;
	f.frame = std::uint64_t(i);
	f.t_ns = i * 33333334;
	f.face = true;
	for (algo::EyeResult &eye : f.eyes) {
		eye.observed = true;
		eye.valid = true;
		eye.open = 0.9f;
	}
	f.gaze.valid = true;
	f.gaze.origin_mm = { 0.0, 0.0, 600.0 };
	const double n = std::sqrt(165.0 * 165.0 + 600.0 * 600.0);
	f.gaze.dir = on_screen ? std::array<double, 3>{ 0.0, 165.0 / n, -600.0 / n }
			       : std::array<double, 3>{ std::sin(0.7), 0.0, -std::cos(0.7) };
	return f;
}

} // namespace

TEST(AttentionAllocations, EventFramesAllocateNothing)
{
	const std::string dir = std::string(GAZED_BINARY_DIR) + "/test_attention_allocations";
	std::filesystem::create_directories(dir);
	daemon::AttentionSettings settings;
	settings.enabled = true;
	settings.algo.period_s = 1.0;
	settings.events = dir + "/events.jsonl";
#if GAZED_WITH_MQTT
	daemon::MqttPublisher mqtt;
	daemon::MqttConfig mc;
	mc.enabled = true;
	mc.host = "127.0.0.1";
	mc.port = test::free_loopback_port();   // nothing listens: events wait in the ring
	mc.device_id = "alloc-test";
	mc.buffer_events = 8;                   // and overflow it
	std::string error;
	ASSERT_TRUE(mqtt.start(mc, error)) << error;
	daemon::MqttPublisher *publisher = &mqtt;
#else
	daemon::MqttPublisher *publisher = nullptr;
	std::string error;
#endif
	daemon::AttentionEvents attention;
	ASSERT_TRUE(attention.open(settings, algo::ScreenGeometry{}, publisher, error)) << error;
	static char line[daemon::kResultLineCapacity];
	std::uint64_t allocations = 0;
	int started = 0, ended = 0, counts = 0;
	for (int i = 0; i < 600; ++i) {
		algo::FrameResult f = frame(i, (i / 40) % 2 == 0);
		std::uint64_t n = 0;
		{
			test::AllocationScope scope;
			attention.update(f);
			const std::size_t len = daemon::format_result_line(f, line, sizeof(line));
			EXPECT_GT(len, 0u);
			n = scope.count();
		}
		allocations += n;
		if (n)
			ADD_FAILURE() << "frame " << i << ": " << n << " allocations";
		started += f.attention.started;
		ended += f.attention.ended;
		counts += f.attention.counts;
	}
	EXPECT_EQ(allocations, 0u);
	EXPECT_GE(started, 7);
	EXPECT_GE(ended, 7);
	EXPECT_GE(counts, 19);
	EXPECT_EQ(attention.events(), std::uint64_t(started + ended + counts));
	attention.close();
#if GAZED_WITH_MQTT
	EXPECT_EQ(mqtt.stats().queued, attention.events());
	EXPECT_GT(mqtt.stats().dropped, 0u);
	mqtt.stop(0);
#endif
	std::ifstream in(settings.events);
	int lines = 0;
	for (std::string l; std::getline(in, l);)
		++lines;
	EXPECT_EQ(std::uint64_t(lines), attention.events());
	std::printf("%d frames, %d starts, %d ends, %d counts, %llu allocations\n", 600, started, ended,
		    counts, (unsigned long long)allocations);
}
