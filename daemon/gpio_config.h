// The [gpio] section of the config: a pulse line, a level line and an input
// button (daemon/gpio_output.h). Documented key by key in config/gazed.toml.
#pragma once

#include <string>

#include "hal/gpio.h"

namespace gazed::daemon {

struct GpioConfig {
	// Line specs (hal/gpio.h): "gpiod:CHIP:LINE", "gpiod:LINE", "sim:PATH"; "" none.
	std::string pulse_line;
	bool pulse_active_low = false;
	int pulse_width_ms = 100;
	int pulse_min_interval_ms = 1000;   // between pulse starts
	std::string pulse_field = "face";   // a pulse each time it becomes true (>= 0.5)

	std::string level_line;
	bool level_active_low = false;
	std::string level_field = "face";   // active while true (>= 0.5)

	std::string button_line;
	bool button_active_low = false;
	int button_debounce_ms = 30;
	hal::GpioBias button_bias = hal::GpioBias::AsIs;

	// A profile switch reopens the lines when this changes.
	bool operator==(const GpioConfig &) const = default;
};

} // namespace gazed::daemon
