// gazed's configuration: a TOML file, then command-line overrides. Every key
// is validated; an unknown key or a bad value is an error naming the file,
// line and key. Defaults and meanings: config/gazed.toml.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>

#include "algo/screen_geometry.h"
#include "algo/blink_gestures.h"
#include "algo/tracker.h"
#include "daemon/control_config.h"
#include "daemon/attention_events.h"
#include "daemon/eye_models.h"
#include "daemon/gpio_config.h"
#include "daemon/hid_config.h"
#include "daemon/mqtt_publisher.h"
#include "daemon/pointer_config.h"
#include "hal/camera.h"

namespace gazed::daemon {

enum class LogLevel { Error = 0, Warning, Info, Debug };

struct Config {
	std::string source_path;              // file the config came from, or "" for defaults

	// [camera]
	std::string camera = "auto";          // "auto" or a backend spec, e.g. "replay:PATH"
	hal::CameraConfig camera_config;

	// [tracker]
	std::string landmark_model = GAZED_DLIB_LANDMARK_MODEL;
	int detector_upsample = 1;
	int verify_interval = 15;             // frames between face verifications, 0: off
	algo::TrackerConfig tracker;

	// [head_pose] principal point; -1 for the image centre. Both or neither.
	double principal_x = -1.0;
	double principal_y = -1.0;

	// [output]
	std::string results;                  // JSON Lines path, "-" for stdout, "" none
	std::string record;                   // gazed recording path, "" none
	std::string annotate_dir;             // annotated PNG frames, "" none
	int annotate_every = 1;

	// [mqtt] events and counts for kiosk fleets (docs/MQTT.md)
	MqttConfig mqtt;

	// [eyes] the eye stage: models, enable (daemon/eye_models.h)
	EyesConfig eyes;

	// [hid] joystick and pointer reports (docs/HID_REPORTS.md)
	HidConfig hid;

	// [gpio] pulse, level and button lines (daemon/gpio_output.h)
	GpioConfig gpio;

	// [screen] where the screen is relative to the camera (pointer, attention)
	algo::ScreenGeometry screen;
	// [control] the local control socket, [profiles] user profiles
	// (daemon/control_config.h, docs/CONTROL.md)
	ControlConfig control;
	ProfilesConfig profiles;

	// [pointer] gaze/head pointer, calibration, joystick (docs/POINTER.md)
	PointerSettings pointer;
	// [blink] the blink switch's gestures (algo/blink_gestures.h, docs/BLINK_SWITCH.md)
	algo::BlinkGestureConfig blink;

	// [attention] kiosk attention: looks at the screen (docs/ATTENTION.md)
	AttentionSettings attention;

	// [daemon]
	std::int64_t max_frames = 0;          // 0: until the source ends or a signal
	LogLevel log_level = LogLevel::Info;
	int camera_timeout_ms = 2000;         // no frame for this long is logged
};

// Parses TOML text; path is only used in messages. Returns false with error
// set to "PATH:LINE: key 'section.key': what is wrong".
bool parse_config(std::string_view text, const std::string &path, Config &config,
		  std::string &error);
bool load_config_file(const std::string &path, Config &config, std::string &error);

bool parse_log_level(std::string_view text, LogLevel &level);
const char *log_level_name(LogLevel level);

} // namespace gazed::daemon
