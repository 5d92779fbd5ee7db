// GPIO logic on the simulated backend: debouncing, the sim input's file and
// FIFO formats, the sim output's record, and the daemon's pulse, level and
// button outputs end to end (measured pulse widths, the minimum interval).
#include <gtest/gtest.h>

#include <chrono>
#include <cstdio>
#include <fcntl.h>
#include <fstream>
#include <poll.h>
#include <sstream>
#include <string>
#include <sys/stat.h>
#include <thread>
#include <unistd.h>
#include <vector>

#include "daemon/config.h"
#include "daemon/gpio_output.h"
#include "hal/gpio.h"

using namespace gazed;

namespace {

constexpr std::int64_t kMs = 1000000;

std::string temp_dir()
{
	char pattern[] = "/tmp/gazed-gpio-test.XXXXXX";
	const char *dir = mkdtemp(pattern);
	return dir ? dir : "/tmp";
}

void write_file(const std::string &path, const std::string &text)
{
	std::ofstream(path) << text;
}

struct Edge {
	std::int64_t t_ns;
	int level;
};

std::vector<Edge> read_record(const std::string &path)
{
	std::vector<Edge> edges;
	std::ifstream file(path);
	long long t;
	int level;
	while (file >> t >> level)
		edges.push_back({ t, level });
	return edges;
}

void sleep_ms(int ms) { std::this_thread::sleep_for(std::chrono::milliseconds(ms)); }

} // namespace

TEST(GpioDebouncer, AcceptsOnlyLevelsThatHold)
{
	hal::GpioDebouncer d;
	hal::GpioEvent e;
	d.reset(false, 20 * kMs);
	EXPECT_FALSE(d.raw(true, 0, e));          // pending
	EXPECT_FALSE(d.raw(false, 5 * kMs, e));   // bounced back: nothing
	EXPECT_FALSE(d.pending());
	EXPECT_FALSE(d.raw(true, 10 * kMs, e));
	EXPECT_FALSE(d.advance(29 * kMs, e));
	ASSERT_TRUE(d.advance(30 * kMs, e));
	EXPECT_TRUE(e.active);
	EXPECT_EQ(e.t_ns, 10 * kMs);               // the time it started to hold
	EXPECT_TRUE(d.stable());
	// An edge read late still counts by its time: held 50 ms before the release.
	EXPECT_FALSE(d.raw(false, 100 * kMs, e));
	ASSERT_TRUE(d.raw(true, 150 * kMs, e));
	EXPECT_FALSE(e.active);
	EXPECT_EQ(e.t_ns, 100 * kMs);
}

TEST(GpioDebouncer, NoDebounceAcceptsAtOnce)
{
	hal::GpioDebouncer d;
	hal::GpioEvent e;
	d.reset(false, 0);
	ASSERT_TRUE(d.raw(true, 7, e));
	EXPECT_TRUE(e.active);
	EXPECT_FALSE(d.raw(true, 8, e));           // no change
	ASSERT_TRUE(d.raw(false, 9, e));
	EXPECT_FALSE(e.active);
}

TEST(GpioSim, OutputRecordsEdgesWithMonotonicTimes)
{
	const std::string path = temp_dir() + "/out.txt";
	std::string error;
	hal::GpioLineOptions options;
	options.active_low = true;
	auto line = hal::create_gpio_output("sim:" + path, options, error);
	ASSERT_TRUE(line) << error;
	EXPECT_TRUE(line->set(true));
	EXPECT_TRUE(line->set(true));   // no change, no record
	EXPECT_TRUE(line->set(false));
	const auto edges = read_record(path);
	ASSERT_EQ(edges.size(), 3u);
	EXPECT_EQ(edges[0].level, 1);   // inactive, active-low: electrically high
	EXPECT_EQ(edges[1].level, 0);
	EXPECT_EQ(edges[2].level, 1);
	EXPECT_LE(edges[0].t_ns, edges[1].t_ns);
	EXPECT_LE(edges[1].t_ns, edges[2].t_ns);
	EXPECT_NE(line->describe().find(path), std::string::npos);
}

TEST(GpioSim, BadSpecsNameWhatIsWrong)
{
	std::string error;
	hal::GpioLineOptions options;
	EXPECT_FALSE(hal::create_gpio_output("blink:1", options, error));
	EXPECT_NE(error.find("unknown backend 'blink'"), std::string::npos) << error;
	EXPECT_FALSE(hal::create_gpio_input("sim:/nonexistent/levels", options, error));
	EXPECT_NE(error.find("/nonexistent/levels"), std::string::npos) << error;
	const std::string bad = temp_dir() + "/bad.txt";
	write_file(bad, "0\n10 1\n5 2\n");
	EXPECT_FALSE(hal::create_gpio_input("sim:" + bad, options, error));
	EXPECT_NE(error.find(bad + ":3: level must be 0 or 1, not 2"), std::string::npos) << error;
	write_file(bad, "10 x\n");
	EXPECT_FALSE(hal::create_gpio_input("sim:" + bad, options, error));
	EXPECT_NE(error.find(bad + ":1:"), std::string::npos) << error;
#if !GAZED_WITH_GPIOD
	EXPECT_FALSE(hal::create_gpio_output("gpiod:gpiochip0:1", options, error));
	EXPECT_NE(error.find("no gpiod backend"), std::string::npos) << error;
#endif
}

TEST(GpioSim, FileInputIsDebouncedInTime)
{
	const std::string path = temp_dir() + "/levels.txt";
	// A bouncy press (3 ms bounces), a 5 ms glitch, a clean release.
	write_file(path, "# press\n1\n3 0\n3 1\n3 0\n3 1\n100 0 # release\n100 1\n5 0 # glitch\n");
	hal::GpioLineOptions options;
	options.debounce_ms = 20;
	std::string error;
	auto input = hal::create_gpio_input("sim:" + path, options, error);
	ASSERT_TRUE(input) << error;
	EXPECT_FALSE(input->active());
	std::vector<hal::GpioEvent> events;
	hal::GpioEvent e;
	hal::GpioWaitStatus status;
	while ((status = input->wait(e, 400)) == hal::GpioWaitStatus::Event)
		events.push_back(e);
	EXPECT_EQ(status, hal::GpioWaitStatus::Timeout);
	ASSERT_EQ(events.size(), 2u);
	EXPECT_TRUE(events[0].active);
	EXPECT_FALSE(events[1].active);
	// Press held from the last bounce (12 ms in) until the release 100 ms later.
	EXPECT_NEAR(double(events[1].t_ns - events[0].t_ns) / kMs, 100.0, 1.0);
	EXPECT_EQ(input->raw_edges(), 8u);
	EXPECT_FALSE(input->active());
}

TEST(GpioSim, FifoInputWithFdPollAndActiveLow)
{
	const std::string path = temp_dir() + "/levels.fifo";
	ASSERT_EQ(mkfifo(path.c_str(), 0600), 0);
	hal::GpioLineOptions options;
	options.debounce_ms = 10;
	options.active_low = true;      // the wire idles low: active
	std::string error;
	auto input = hal::create_gpio_input("sim:" + path, options, error);
	ASSERT_TRUE(input) << error;
	EXPECT_TRUE(input->active());
	hal::GpioEvent e;
	EXPECT_EQ(input->wait(e, 0), hal::GpioWaitStatus::Timeout);
	const int writer = open(path.c_str(), O_WRONLY | O_NONBLOCK);
	ASSERT_GE(writer, 0);
	ASSERT_EQ(write(writer, "1\n", 2), 2);   // high: inactive
	// The fd wakes a poller for the edge and again when the debounce ran out.
	int wakes = 0;
	bool got = false;
	for (int i = 0; i < 10 && !got; ++i) {
		pollfd pfd{ input->fd(), POLLIN, 0 };
		ASSERT_EQ(poll(&pfd, 1, 1000), 1);
		++wakes;
		got = input->wait(e, 0) == hal::GpioWaitStatus::Event;
	}
	ASSERT_TRUE(got);
	EXPECT_FALSE(e.active);
	EXPECT_GE(wakes, 2);
	// A partial line waits for its newline.
	ASSERT_EQ(write(writer, "0", 1), 1);
	EXPECT_EQ(input->wait(e, 50), hal::GpioWaitStatus::Timeout);
	ASSERT_EQ(write(writer, "\n", 1), 1);
	ASSERT_EQ(input->wait(e, 1000), hal::GpioWaitStatus::Event);
	EXPECT_TRUE(e.active);
	ASSERT_EQ(write(writer, "junk\n", 5), 5);
	EXPECT_EQ(input->wait(e, 1000), hal::GpioWaitStatus::Error);
	EXPECT_NE(input->last_error().find(path + ":3:"), std::string::npos) << input->last_error();
	close(writer);
}

TEST(GpioConfig, KeysParseAndBadValuesNameTheKey)
{
	daemon::Config config;
	std::string error;
	ASSERT_TRUE(daemon::parse_config("[gpio]\npulse_line = \"sim\"\npulse_active = \"low\"\n"
					 "pulse_width_ms = 25\npulse_min_interval_ms = 200\n"
					 "pulse_field = \"head.valid\"\nbutton_line = \"sim:/x\"\n"
					 "button_debounce_ms = 5\nbutton_bias = \"pull-up\"\n",
					 "t.toml", config, error))
		<< error;
	EXPECT_EQ(config.gpio.pulse_line, "sim");
	EXPECT_TRUE(config.gpio.pulse_active_low);
	EXPECT_EQ(config.gpio.pulse_width_ms, 25);
	EXPECT_EQ(config.gpio.pulse_min_interval_ms, 200);
	EXPECT_EQ(config.gpio.pulse_field, "head.valid");
	EXPECT_EQ(config.gpio.button_debounce_ms, 5);
	EXPECT_EQ(config.gpio.button_bias, hal::GpioBias::PullUp);
	EXPECT_FALSE(daemon::parse_config("[gpio]\npulse_active = \"up\"\n", "t.toml", config, error));
	EXPECT_NE(error.find("t.toml:2: key 'gpio.pulse_active'"), std::string::npos) << error;
	EXPECT_FALSE(daemon::parse_config("[gpio]\npulse_field = \"nose\"\n", "t.toml", config, error));
	EXPECT_NE(error.find("gpio.pulse_field"), std::string::npos) << error;
	EXPECT_FALSE(daemon::parse_config("[gpio]\npulse_width_ms = 0\n", "t.toml", config, error));
	EXPECT_NE(error.find("gpio.pulse_width_ms"), std::string::npos) << error;
}

TEST(GpioOutputs, PulsesOnRisingFieldWithMinimumInterval)
{
	const std::string dir = temp_dir();
	daemon::GpioConfig config;
	config.pulse_line = "sim:" + dir + "/pulse.txt";
	config.pulse_width_ms = 40;
	config.pulse_min_interval_ms = 300;
	config.level_line = "sim:" + dir + "/level.txt";
	daemon::GpioOutputs gpio;
	std::string error;
	ASSERT_TRUE(gpio.open(config, error)) << error;
	algo::FrameResult face, none;
	face.face = true;
	none.face = false;
	const auto t0 = std::chrono::steady_clock::now();
	auto now = [&] {
		return std::int64_t(std::chrono::duration_cast<std::chrono::nanoseconds>(
			std::chrono::steady_clock::now().time_since_epoch()).count());
	};
	// Rising at 0 ms: pulse. Rising again at 100 ms: inside the interval.
	// Rising at 400 ms: pulse. Staying true: no more.
	gpio.update(face, now());
	sleep_ms(60);
	gpio.update(none, now());
	sleep_ms(40);
	gpio.update(face, now());
	sleep_ms(10);
	gpio.update(none, now());
	sleep_ms(290);
	gpio.update(face, now());
	sleep_ms(20);
	gpio.update(face, now());
	sleep_ms(100);
	(void)t0;
	gpio.close();
	const daemon::GpioStats stats = gpio.stats();
	EXPECT_EQ(stats.pulses, 2u);
	EXPECT_EQ(stats.suppressed, 1u);
	// A timer never ends a pulse early; late by a scheduling delay at most
	// (generous: this machine is shared and loaded).
	EXPECT_GE(stats.width_min_ms, 40.0);
	EXPECT_LE(stats.width_max_ms, 40.0 + 25.0);
	const auto pulse = read_record(dir + "/pulse.txt");
	ASSERT_EQ(pulse.size(), 5u);   // initial 0, then 1 0 1 0
	double recorded_sum = 0.0;
	for (std::size_t i = 1; i < pulse.size(); i += 2) {
		EXPECT_EQ(pulse[i].level, 1);
		EXPECT_EQ(pulse[i + 1].level, 0);
		recorded_sum += double(pulse[i + 1].t_ns - pulse[i].t_ns) / kMs;
	}
	// What the record shows is what gazed measured: the sim backend stamps
	// the record inside set(), gazed times the call's midpoint, so each edge
	// differs by up to half the longest call.
	EXPECT_GT(stats.set_max_ms, 0.0);
	EXPECT_NEAR(recorded_sum / 2.0, stats.width_mean_ms, 1.0 + stats.set_max_ms);
	EXPECT_GE(double(pulse[3].t_ns - pulse[1].t_ns) / kMs, 300.0);
	// The level line followed face: up, down, up, down, up, then inactive at close.
	const auto level = read_record(dir + "/level.txt");
	ASSERT_EQ(level.size(), 7u);
	EXPECT_EQ(level[1].level, 1);
	EXPECT_EQ(level[2].level, 0);
	EXPECT_EQ(level[6].level, 0);
	EXPECT_EQ(stats.level_changes, 5u);
	EXPECT_NE(gpio.summary().find("2 pulses"), std::string::npos) << gpio.summary();
	EXPECT_NE(gpio.summary().find("set() up to "), std::string::npos) << gpio.summary();
}

TEST(GpioOutputs, ButtonPressesAreDebouncedAndCounted)
{
	const std::string dir = temp_dir();
	// Two bouncy presses and a 4 ms glitch that must not count.
	write_file(dir + "/button.txt", "1\n2 0\n2 1\n80 0\n60 1\n4 0\n60 1\n2 0\n2 1\n80 0\n");
	daemon::GpioConfig config;
	config.button_line = "sim:" + dir + "/button.txt";
	config.button_debounce_ms = 15;
	daemon::GpioOutputs gpio;
	std::string error;
	ASSERT_TRUE(gpio.open(config, error)) << error;
	sleep_ms(500);
	gpio.close();
	const daemon::GpioStats stats = gpio.stats();
	EXPECT_EQ(stats.button_presses, 2u);
	EXPECT_EQ(stats.button_releases, 2u);
	EXPECT_EQ(stats.button_raw_edges, 10u);
}

TEST(GpioOutputs, BadLineIsAnErrorNamingTheKey)
{
	daemon::GpioConfig config;
	config.button_line = "sim:/nonexistent/button";
	daemon::GpioOutputs gpio;
	std::string error;
	EXPECT_FALSE(gpio.open(config, error));
	EXPECT_NE(error.find("gpio.button_line"), std::string::npos) << error;
	EXPECT_NE(error.find("/nonexistent/button"), std::string::npos) << error;
	EXPECT_FALSE(gpio.active());
}
