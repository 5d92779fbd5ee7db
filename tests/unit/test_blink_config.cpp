// The [blink] keys through the real config parser: defaults, every key, the
// range checks and the keys that bound each other, with messages naming them.
#include <string>

#include <gtest/gtest.h>

#include "daemon/config.h"

using gazed::daemon::Config;
using gazed::daemon::load_config_file;
using gazed::daemon::parse_config;

namespace {

bool parse(const std::string &text, Config &config, std::string &error)
{
	return parse_config(text, "blink.toml", config, error);
}

} // namespace

TEST(BlinkConfig, ShippedFileHasTheBuiltInDefaults)
{
	Config from_file;
	std::string error;
	ASSERT_TRUE(load_config_file(GAZED_SOURCE_DIR "/config/gazed.toml", from_file, error)) << error;
	const gazed::algo::BlinkGestureConfig d;
	const auto &b = from_file.blink;
	EXPECT_EQ(b.enabled, d.enabled);
	EXPECT_EQ(b.blink, d.blink);
	EXPECT_EQ(b.hold_ms, d.hold_ms);
	EXPECT_EQ(b.max_ms, d.max_ms);
	EXPECT_EQ(b.wink, d.wink);
	EXPECT_EQ(b.wink_hold_ms, d.wink_hold_ms);
	EXPECT_EQ(b.wink_max_ms, d.wink_max_ms);
	EXPECT_EQ(b.double_blink, d.double_blink);
	EXPECT_EQ(b.double_window_ms, d.double_window_ms);
	EXPECT_EQ(b.eyes_open, d.eyes_open);
	EXPECT_EQ(b.eyes_open_rest_ms, d.eyes_open_rest_ms);
	EXPECT_EQ(b.eyes_open_hold_ms, d.eyes_open_hold_ms);
	EXPECT_EQ(b.flicker_frames, d.flicker_frames);
	EXPECT_EQ(b.refractory_ms, d.refractory_ms);
	EXPECT_EQ(b.press_ms, d.press_ms);
	EXPECT_EQ(d.hold_ms, 400);
	EXPECT_FALSE(d.enabled);
}

TEST(BlinkConfig, EveryKeyIsRead)
{
	Config c;
	std::string error;
	ASSERT_TRUE(parse("[blink]\nenabled = true\nblink = false\nhold_ms = 500\nmax_ms = 1500\n"
			  "wink = true\nwink_hold_ms = 300\nwink_max_ms = 900\ndouble_blink = true\n"
			  "double_window_ms = 600\neyes_open = true\neyes_open_rest_ms = 1000\n"
			  "eyes_open_hold_ms = 250\nflicker_frames = 3\nrefractory_ms = 800\n"
			  "press_ms = 150\n",
			  c, error))
		<< error;
	EXPECT_TRUE(c.blink.enabled);
	EXPECT_FALSE(c.blink.blink);
	EXPECT_EQ(c.blink.hold_ms, 500);
	EXPECT_EQ(c.blink.max_ms, 1500);
	EXPECT_TRUE(c.blink.wink);
	EXPECT_EQ(c.blink.wink_hold_ms, 300);
	EXPECT_EQ(c.blink.wink_max_ms, 900);
	EXPECT_TRUE(c.blink.double_blink);
	EXPECT_EQ(c.blink.double_window_ms, 600);
	EXPECT_TRUE(c.blink.eyes_open);
	// blink is off, so a rest shorter than max_ms is fine.
	EXPECT_EQ(c.blink.eyes_open_rest_ms, 1000);
	EXPECT_EQ(c.blink.eyes_open_hold_ms, 250);
	EXPECT_EQ(c.blink.flicker_frames, 3);
	EXPECT_EQ(c.blink.refractory_ms, 800);
	EXPECT_EQ(c.blink.press_ms, 150);
}

TEST(BlinkConfig, BadValuesNameFileLineAndKey)
{
	struct Case {
		const char *text;
		const char *expect;
	};
	const Case cases[] = {
		{ "[blink]\nhold_ms = 10\n", "blink.toml:2: key 'blink.hold_ms' must be between 50 and 10000, not 10" },
		{ "[blink]\nenabled = 1\n", "blink.toml:2: key 'blink.enabled' must be true or false" },
		{ "[blink]\nflicker_frames = 9\n", "key 'blink.flicker_frames' must be between 0 and 5, not 9" },
		{ "[blink]\nmax_ms = \"2s\"\n", "key 'blink.max_ms' must be an integer" },
		{ "[blink]\npress = 100\n", "unknown key 'blink.press' (known keys in [blink]: enabled, blink, hold_ms" },
		{ "[blink]\nhold_ms = 900\nmax_ms = 800\n",
		  "blink.toml: keys 'blink.hold_ms' (900) and 'blink.max_ms' (800): hold_ms must be at most max_ms" },
		{ "[blink]\nwink_hold_ms = 3000\n",
		  "keys 'blink.wink_hold_ms' (3000) and 'blink.wink_max_ms' (2000)" },
		{ "[blink]\npress_ms = 800\n",
		  "keys 'blink.press_ms' (800) and 'blink.refractory_ms' (700): press_ms must be at most refractory_ms" },
		{ "[blink]\neyes_open = true\neyes_open_rest_ms = 1500\n",
		  "keys 'blink.eyes_open_rest_ms' (1500) and 'blink.max_ms' (2000): eyes_open_rest_ms must be more than max_ms" },
	};
	for (const Case &c : cases) {
		Config config;
		std::string error;
		EXPECT_FALSE(parse(c.text, config, error)) << c.text;
		EXPECT_NE(error.find(c.expect), std::string::npos) << c.text << " -> " << error;
	}
}

TEST(BlinkConfig, GestureFieldsAreKnownToTheSinks)
{
	Config c;
	std::string error;
	ASSERT_TRUE(parse("[gpio]\npulse_field = \"gesture.blink\"\nlevel_field = \"gesture.armed\"\n"
			  "[hid]\njoystick_button_1 = \"gesture.blink\"\njoystick_button_2 = \"gesture.wink_left\"\n"
			  "joystick_button_3 = \"gesture.wink_right\"\njoystick_button_4 = \"gesture.double_blink\"\n"
			  "joystick_button_5 = \"gesture.eyes_open\"\njoystick_button_6 = \"gesture.any\"\n",
			  c, error))
		<< error;
	EXPECT_EQ(c.gpio.pulse_field, "gesture.blink");
	EXPECT_EQ(c.hid.joystick_buttons[1], "gesture.wink_left");
	EXPECT_FALSE(parse("[gpio]\npulse_field = \"gesture.wink\"\n", c, error));
	EXPECT_NE(error.find("gesture.blink, gesture.wink_left"), std::string::npos) << error;
}
