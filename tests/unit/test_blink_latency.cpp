// The blink switch's output path at frame rate, with the real sinks: the
// gesture detector (daemon/blink_switch), the GPIO sink on a simulated line
// whose edges carry CLOCK_MONOTONIC times (hal/gpiosim) and the HID sink on a
// device that times each report. From the moment the completing frame's
// result is ready to the GPIO edge and to the HID report with the button
// pressed: at most 5 ms (issue 5 allows one frame period plus 5 ms from the
// frame; the frame period is the processing budget). Prints the figures.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <thread>
#include <vector>

#include <gtest/gtest.h>
#include <time.h>

#include "daemon/blink_switch.h"
#include "daemon/gpio_output.h"
#include "daemon/hid_output.h"

using namespace gazed;
using namespace gazed::daemon;

namespace {

std::int64_t now_ns()
{
	timespec ts;
	clock_gettime(CLOCK_MONOTONIC, &ts);
	return std::int64_t(ts.tv_sec) * 1000000000 + ts.tv_nsec;
}

// Records when each report was written and whether button 1 was pressed.
class TimedHid : public hal::HidDevice {
public:
	struct Write {
		std::int64_t t_ns;
		std::uint8_t buttons;
	};
	explicit TimedHid(std::vector<Write> &log) : log_(log) {}
	bool open(std::span<const std::uint8_t>, const hal::HidOpenOptions &) override { return open_ = true; }
	void close() override { open_ = false; }
	bool is_open() const override { return open_; }
	bool reopen() override { return open_ = true; }
	hal::HidWriteStatus write(std::span<const std::uint8_t> report) override
	{
		count_sent();
		// The buttons byte follows the report ID and four 16-bit axes.
		log_.push_back({ now_ns(), report.size() > 9 ? report[9] : std::uint8_t(0) });
		return hal::HidWriteStatus::Sent;
	}
	std::string describe() const override { return "timed"; }

private:
	std::vector<Write> &log_;
	bool open_ = false;
};

struct Edge {
	std::int64_t t_ns;
	int level;
};

std::vector<Edge> read_edges(const std::string &path)
{
	std::vector<Edge> edges;
	std::ifstream in(path);
	long long t;
	int level;
	while (in >> t >> level)
		edges.push_back({ t, level });
	return edges;
}

} // namespace

TEST(BlinkLatency, CompletingFrameToGpioEdgeAndHidReport)
{
	const std::string dir = std::string(GAZED_BINARY_DIR) + "/test_blink_latency";
	std::filesystem::create_directories(dir);
	const std::string pulse_path = dir + "/pulse.txt";
	std::filesystem::remove(pulse_path);

	algo::BlinkGestureConfig blink;
	blink.enabled = true;
	BlinkSwitch blink_switch;
	blink_switch.configure(blink);

	GpioConfig gpio_config;
	gpio_config.pulse_line = "sim:" + pulse_path;
	gpio_config.pulse_field = "gesture.blink";
	gpio_config.pulse_width_ms = 50;
	gpio_config.pulse_min_interval_ms = 500;
	GpioOutputs gpio;
	std::string error;
	ASSERT_TRUE(gpio.open(gpio_config, error)) << error;

	std::vector<TimedHid::Write> hid_log;
	hid_log.reserve(1000);
	HidConfig hid_config;
	hid_config.joystick = "";
	hid_config.joystick_buttons = { "gesture.blink" };
	HidOutput hid;
	ASSERT_TRUE(hid.open_with(hid_config, std::make_unique<TimedHid>(hid_log), nullptr, error))
		<< error;

	// 30 fps in real time: 1 s open, then three times 500 ms shut, 1 s open.
	const double fps = 30.0;
	const std::int64_t period_ns = std::int64_t(1e9 / fps);
	const int frames = 30 + 3 * 45;
	std::vector<std::int64_t> fired_processed_ns;
	std::vector<std::size_t> fired_hid_index;
	const std::int64_t start = now_ns();
	for (int i = 0; i < frames; ++i) {
		const std::int64_t due = start + i * period_ns;
		while (now_ns() < due)
			std::this_thread::sleep_for(std::chrono::microseconds(200));
		algo::FrameResult result;
		result.frame = std::uint64_t(i);
		result.t_ns = std::int64_t(i) * period_ns;
		result.face = true;
		result.state = algo::TrackState::Tracked;
		result.head.valid = true;
		result.eyes[0].observed = result.eyes[1].observed = true;
		const int k = i - 30;
		const bool closed = k >= 0 && k % 45 < 15;
		result.eyes[0].closed = result.eyes[1].closed = closed;
		const std::int64_t arrival = now_ns();
		const std::int64_t processed = now_ns();
		blink_switch.update(result);
		hid.write(result, now_ns());
		gpio.update(result, now_ns());
		if (result.gestures.fired != algo::Gesture::None) {
			blink_switch.outputs_written(result, arrival, processed, now_ns());
			fired_processed_ns.push_back(processed);
			fired_hid_index.push_back(hid_log.size() - 1);
		}
	}
	std::this_thread::sleep_for(std::chrono::milliseconds(120));   // the last pulse ends
	gpio.close();

	ASSERT_EQ(fired_processed_ns.size(), 3u);
	EXPECT_EQ(blink_switch.stats().fired[std::size_t(algo::Gesture::Blink)], 3u);
	const std::vector<Edge> edges = read_edges(pulse_path);
	std::vector<std::int64_t> rises;
	for (std::size_t i = 1; i < edges.size(); ++i)
		if (edges[i].level == 1 && edges[i - 1].level == 0)
			rises.push_back(edges[i].t_ns);
	ASSERT_EQ(rises.size(), 3u) << "one pulse per deliberate blink";
	double gpio_max_ms = 0.0, hid_max_ms = 0.0;
	for (std::size_t g = 0; g < 3; ++g) {
		const double gpio_ms = double(rises[g] - fired_processed_ns[g]) * 1e-6;
		const TimedHid::Write &w = hid_log[fired_hid_index[g]];
		const double hid_ms = double(w.t_ns - fired_processed_ns[g]) * 1e-6;
		EXPECT_EQ(w.buttons & 1, 1) << "the completing frame's report presses button 1";
		EXPECT_GE(gpio_ms, 0.0);
		EXPECT_LE(gpio_ms, 5.0) << "gesture " << g;
		EXPECT_LE(hid_ms, 5.0) << "gesture " << g;
		gpio_max_ms = std::max(gpio_max_ms, gpio_ms);
		hid_max_ms = std::max(hid_max_ms, hid_ms);
		std::printf("gesture %zu: gpio edge %.3f ms, hid report %.3f ms after the result\n", g,
			    gpio_ms, hid_ms);
	}
	// Pressed for press_ms (100 ms: 3 or 4 reports at 30 fps), then released.
	int pressed = 0;
	for (std::size_t j = fired_hid_index[0]; j < fired_hid_index[0] + 10; ++j)
		pressed += hid_log[j].buttons & 1;
	EXPECT_GE(pressed, 3);
	EXPECT_LE(pressed, 4);
	std::printf("latency after the completing frame's result: gpio edge max %.3f ms, hid "
		    "report max %.3f ms (limit 5 ms; frame period %.1f ms)\n",
		    gpio_max_ms, hid_max_ms, 1000.0 / fps);
}
