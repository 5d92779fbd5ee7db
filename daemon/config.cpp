#include "daemon/config.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <functional>
#include <sstream>
#include <vector>

#include <toml++/toml.h>
#include <grp.h>

#include "daemon/profiles.h"
#include "daemon/result_fields.h"
#include "hal/hid.h"

namespace gazed::daemon {

namespace {

using Apply = std::function<bool(const toml::node &, Config &, std::string &)>;

struct Key {
	const char *section;
	const char *name;
	Apply apply;
};

Apply integer(std::int64_t min, std::int64_t max, std::function<void(Config &, std::int64_t)> set)
{
	return [=](const toml::node &node, Config &config, std::string &why) {
		const auto value = node.value<std::int64_t>();
		if (!node.is_integer() || !value) {
			why = "must be an integer";
			return false;
		}
		if (*value < min || *value > max) {
			why = "must be between " + std::to_string(min) + " and " + std::to_string(max) +
			      ", not " + std::to_string(*value);
			return false;
		}
		set(config, *value);
		return true;
	};
}

Apply number(double min, double max, std::function<void(Config &, double)> set)
{
	return [=](const toml::node &node, Config &config, std::string &why) {
		if (!node.is_number()) {
			why = "must be a number";
			return false;
		}
		const double value = *node.value<double>();
		if (!(value >= min && value <= max)) {
			std::ostringstream s;
			s << "must be between " << min << " and " << max << ", not " << value;
			why = s.str();
			return false;
		}
		set(config, value);
		return true;
	};
}

Apply boolean(std::function<void(Config &, bool)> set)
{
	return [=](const toml::node &node, Config &config, std::string &why) {
		if (!node.is_boolean()) {
			why = "must be true or false";
			return false;
		}
		set(config, *node.value<bool>());
		return true;
	};
}

Apply string(std::function<bool(Config &, const std::string &, std::string &)> set)
{
	return [=](const toml::node &node, Config &config, std::string &why) {
		if (!node.is_string()) {
			why = "must be a string";
			return false;
		}
		return set(config, *node.value<std::string>(), why);
	};
}

// [hid]: a result field name (daemon/result_fields.h), "" for none.
Apply field_name(std::function<void(Config &, const std::string &)> set)
{
	return string([=](Config &c, const std::string &v, std::string &why) {
		ResultField field;
		if (!v.empty() && !parse_result_field(v, field)) {
			std::string known;
			for (const ResultFieldInfo &info : result_fields())
				known += (known.empty() ? "" : ", ") + std::string(info.name);
			why = "names no result field: \"" + v + "\" (known: " + known + ")";
			return false;
		}
		set(c, v);
		return true;
	});
}

// [hid]: [from, to], the field values mapped to an axis's two ends.
Apply axis_range(std::function<void(Config &, double, double)> set)
{
	return [=](const toml::node &node, Config &config, std::string &why) {
		const toml::array *array = node.as_array();
		if (!array || array->size() != 2 || !(*array)[0].is_number() ||
		    !(*array)[1].is_number()) {
			why = "must be [from, to], two numbers";
			return false;
		}
		const double from = *(*array)[0].value<double>();
		const double to = *(*array)[1].value<double>();
		if (!std::isfinite(from) || !std::isfinite(to) || from == to) {
			why = "must be two different finite numbers";
			return false;
		}
		set(config, from, to);
		return true;
	};
}

// [hid]: a HID device spec (hal/hid.h), "" for none.
Apply hid_device(std::function<void(Config &, const std::string &)> set)
{
	return string([=](Config &c, const std::string &v, std::string &why) {
		if (!v.empty() && !hal::create_hid_device(v, why))
			return false;
		set(c, v);
		return true;
	});
}

// [gpio]: "high" or "low", the electrical level that means active.
Apply active_level(std::function<void(Config &, bool)> set_low)
{
	return string([=](Config &c, const std::string &v, std::string &why) {
		if (v != "high" && v != "low") {
			why = "must be \"high\" or \"low\", not \"" + v + "\"";
			return false;
		}
		set_low(c, v == "low");
		return true;
	});
}

const std::vector<Key> &keys()
{
	static const std::vector<Key> table = {
		{ "camera", "source", string([](Config &c, const std::string &v, std::string &why) {
			  if (v.empty()) {
				  why = "must not be empty (use \"auto\" or a backend spec such as \"replay:PATH\")";
				  return false;
			  }
			  c.camera = v;
			  return true;
		  }) },
		{ "camera", "width", integer(0, 8192, [](Config &c, std::int64_t v) { c.camera_config.width = int(v); }) },
		{ "camera", "height", integer(0, 8192, [](Config &c, std::int64_t v) { c.camera_config.height = int(v); }) },
		{ "camera", "fps", number(0.0, 1000.0, [](Config &c, double v) { c.camera_config.fps = v; }) },
		{ "camera", "buffers", integer(2, 32, [](Config &c, std::int64_t v) { c.camera_config.buffer_count = int(v); }) },
		{ "camera", "realtime", boolean([](Config &c, bool v) { c.camera_config.realtime = v; }) },
		{ "camera", "loop", boolean([](Config &c, bool v) { c.camera_config.loop = v; }) },
		{ "camera", "timeout_ms", integer(10, 600000, [](Config &c, std::int64_t v) { c.camera_timeout_ms = int(v); }) },

		{ "tracker", "landmark_model", string([](Config &c, const std::string &v, std::string &why) {
			  if (v.empty()) {
				  why = "must name the dlib 68-point model file";
				  return false;
			  }
			  c.landmark_model = v;
			  return true;
		  }) },
		{ "tracker", "detector_upsample", integer(0, 2, [](Config &c, std::int64_t v) { c.detector_upsample = int(v); }) },
		{ "tracker", "verify_interval", integer(0, 100000, [](Config &c, std::int64_t v) { c.verify_interval = int(v); }) },
		{ "tracker", "min_fit_quality", number(0.0, 1.0, [](Config &c, double v) { c.tracker.min_fit_quality = float(v); }) },
		{ "tracker", "min_face_px", integer(8, 4096, [](Config &c, std::int64_t v) { c.tracker.min_face_px = int(v); }) },
		{ "tracker", "landmark_inits", integer(1, 9, [](Config &c, std::int64_t v) { c.tracker.landmark_inits = int(v); }) },
		{ "tracker", "landmark_init_spread", number(0.0, 0.2, [](Config &c, double v) { c.tracker.landmark_init_spread = v; }) },
		{ "tracker", "box_hold_px", integer(0, 20, [](Config &c, std::int64_t v) { c.tracker.box_hold_px = int(v); }) },
		{ "tracker", "reframe_iou", number(0.3, 1.0, [](Config &c, double v) { c.tracker.reframe_iou = v; }) },

		{ "head_pose", "focal_px", number(0.0, 100000.0, [](Config &c, double v) { c.tracker.head_pose.focal_px = v; }) },
		{ "head_pose", "principal_x", number(-1.0, 100000.0, [](Config &c, double v) { c.principal_x = v; }) },
		{ "head_pose", "principal_y", number(-1.0, 100000.0, [](Config &c, double v) { c.principal_y = v; }) },
		{ "head_pose", "identity_prior", number(0.0, 1e6, [](Config &c, double v) { c.tracker.head_pose.w_identity = v; }) },
		{ "head_pose", "focal_prior", number(0.0, 1e6, [](Config &c, double v) { c.tracker.head_pose.w_focal = v; }) },
		{ "head_pose", "rotation_smoothing", number(0.0, 1e6, [](Config &c, double v) { c.tracker.head_pose.w_rotation_smooth = v; }) },
		{ "head_pose", "translation_smoothing", number(0.0, 1e6, [](Config &c, double v) { c.tracker.head_pose.w_translation_smooth = v; }) },
		{ "head_pose", "calibration_frames", integer(1, 200, [](Config &c, std::int64_t v) { c.tracker.head_pose.calibration_frames = int(v); }) },

		{ "output", "results", string([](Config &c, const std::string &v, std::string &) { c.results = v; return true; }) },
		{ "output", "record", string([](Config &c, const std::string &v, std::string &) { c.record = v; return true; }) },
		{ "output", "annotate_dir", string([](Config &c, const std::string &v, std::string &) { c.annotate_dir = v; return true; }) },
		{ "output", "annotate_every", integer(1, 100000, [](Config &c, std::int64_t v) { c.annotate_every = int(v); }) },

		{ "mqtt", "enabled", boolean([](Config &c, bool v) { c.mqtt.enabled = v; }) },
		{ "mqtt", "host", string([](Config &c, const std::string &v, std::string &why) {
			  if (v.empty()) {
				  why = "must name the broker's host";
				  return false;
			  }
			  c.mqtt.host = v;
			  return true;
		  }) },
		{ "mqtt", "port", integer(1, 65535, [](Config &c, std::int64_t v) { c.mqtt.port = int(v); }) },
		{ "mqtt", "device_id", string([](Config &c, const std::string &v, std::string &why) {
			  if (v.find_first_of("/+#") != std::string::npos) {
				  why = "must be one topic level, without '/', '+' or '#'";
				  return false;
			  }
			  c.mqtt.device_id = v;
			  return true;
		  }) },
		{ "mqtt", "topic_prefix", string([](Config &c, const std::string &v, std::string &why) {
			  if (v.empty() || v.find_first_of("+#") != std::string::npos || v.front() == '/' || v.back() == '/') {
				  why = "must be a topic without wildcards or a leading or trailing '/'";
				  return false;
			  }
			  c.mqtt.topic_prefix = v;
			  return true;
		  }) },
		{ "mqtt", "keepalive_s", integer(5, 65535, [](Config &c, std::int64_t v) { c.mqtt.keepalive_s = int(v); }) },
		{ "mqtt", "username", string([](Config &c, const std::string &v, std::string &) { c.mqtt.username = v; return true; }) },
		{ "mqtt", "password", string([](Config &c, const std::string &v, std::string &) { c.mqtt.password = v; return true; }) },
		{ "mqtt", "password_file", string([](Config &c, const std::string &v, std::string &) { c.mqtt.password_file = v; return true; }) },
		{ "mqtt", "tls_ca_file", string([](Config &c, const std::string &v, std::string &) { c.mqtt.tls_ca_file = v; return true; }) },
		{ "mqtt", "tls_cert_file", string([](Config &c, const std::string &v, std::string &) { c.mqtt.tls_cert_file = v; return true; }) },
		{ "mqtt", "tls_key_file", string([](Config &c, const std::string &v, std::string &) { c.mqtt.tls_key_file = v; return true; }) },
		{ "mqtt", "buffer_events", integer(1, 1000000, [](Config &c, std::int64_t v) { c.mqtt.buffer_events = int(v); }) },
		{ "mqtt", "reconnect_min_s", number(0.01, 3600.0, [](Config &c, double v) { c.mqtt.reconnect_min_s = v; }) },
		{ "mqtt", "reconnect_max_s", number(0.01, 3600.0, [](Config &c, double v) { c.mqtt.reconnect_max_s = v; }) },

		{ "hid", "joystick", hid_device([](Config &c, const std::string &v) { c.hid.joystick = v; }) },
		{ "hid", "joystick_x", field_name([](Config &c, const std::string &v) { c.hid.joystick_axes[0].field = v; }) },
		{ "hid", "joystick_x_range", axis_range([](Config &c, double a, double b) { c.hid.joystick_axes[0].from = a; c.hid.joystick_axes[0].to = b; }) },
		{ "hid", "joystick_y", field_name([](Config &c, const std::string &v) { c.hid.joystick_axes[1].field = v; }) },
		{ "hid", "joystick_y_range", axis_range([](Config &c, double a, double b) { c.hid.joystick_axes[1].from = a; c.hid.joystick_axes[1].to = b; }) },
		{ "hid", "joystick_rx", field_name([](Config &c, const std::string &v) { c.hid.joystick_axes[2].field = v; }) },
		{ "hid", "joystick_rx_range", axis_range([](Config &c, double a, double b) { c.hid.joystick_axes[2].from = a; c.hid.joystick_axes[2].to = b; }) },
		{ "hid", "joystick_ry", field_name([](Config &c, const std::string &v) { c.hid.joystick_axes[3].field = v; }) },
		{ "hid", "joystick_ry_range", axis_range([](Config &c, double a, double b) { c.hid.joystick_axes[3].from = a; c.hid.joystick_axes[3].to = b; }) },
		{ "hid", "joystick_button_1", field_name([](Config &c, const std::string &v) { c.hid.joystick_buttons[0] = v; }) },
		{ "hid", "joystick_button_2", field_name([](Config &c, const std::string &v) { c.hid.joystick_buttons[1] = v; }) },
		{ "hid", "joystick_button_3", field_name([](Config &c, const std::string &v) { c.hid.joystick_buttons[2] = v; }) },
		{ "hid", "joystick_button_4", field_name([](Config &c, const std::string &v) { c.hid.joystick_buttons[3] = v; }) },
		{ "hid", "joystick_button_5", field_name([](Config &c, const std::string &v) { c.hid.joystick_buttons[4] = v; }) },
		{ "hid", "joystick_button_6", field_name([](Config &c, const std::string &v) { c.hid.joystick_buttons[5] = v; }) },
		{ "hid", "joystick_button_7", field_name([](Config &c, const std::string &v) { c.hid.joystick_buttons[6] = v; }) },
		{ "hid", "joystick_button_8", field_name([](Config &c, const std::string &v) { c.hid.joystick_buttons[7] = v; }) },
		{ "hid", "pointer", hid_device([](Config &c, const std::string &v) { c.hid.pointer = v; }) },
		{ "hid", "pointer_x", field_name([](Config &c, const std::string &v) { c.hid.pointer_axes[0].field = v; }) },
		{ "hid", "pointer_x_range", axis_range([](Config &c, double a, double b) { c.hid.pointer_axes[0].from = a; c.hid.pointer_axes[0].to = b; }) },
		{ "hid", "pointer_y", field_name([](Config &c, const std::string &v) { c.hid.pointer_axes[1].field = v; }) },
		{ "hid", "pointer_y_range", axis_range([](Config &c, double a, double b) { c.hid.pointer_axes[1].from = a; c.hid.pointer_axes[1].to = b; }) },
		{ "hid", "pointer_button_1", field_name([](Config &c, const std::string &v) { c.hid.pointer_buttons[0] = v; }) },
		{ "hid", "pointer_button_2", field_name([](Config &c, const std::string &v) { c.hid.pointer_buttons[1] = v; }) },
		{ "hid", "pointer_button_3", field_name([](Config &c, const std::string &v) { c.hid.pointer_buttons[2] = v; }) },
		{ "hid", "button_threshold", number(-1e9, 1e9, [](Config &c, double v) { c.hid.button_threshold = v; }) },

		{ "gpio", "pulse_line", string([](Config &c, const std::string &v, std::string &) { c.gpio.pulse_line = v; return true; }) },
		{ "gpio", "pulse_active", active_level([](Config &c, bool low) { c.gpio.pulse_active_low = low; }) },
		{ "gpio", "pulse_width_ms", integer(1, 60000, [](Config &c, std::int64_t v) { c.gpio.pulse_width_ms = int(v); }) },
		{ "gpio", "pulse_min_interval_ms", integer(0, 3600000, [](Config &c, std::int64_t v) { c.gpio.pulse_min_interval_ms = int(v); }) },
		{ "gpio", "pulse_field", field_name([](Config &c, const std::string &v) { c.gpio.pulse_field = v; }) },
		{ "gpio", "level_line", string([](Config &c, const std::string &v, std::string &) { c.gpio.level_line = v; return true; }) },
		{ "gpio", "level_active", active_level([](Config &c, bool low) { c.gpio.level_active_low = low; }) },
		{ "gpio", "level_field", field_name([](Config &c, const std::string &v) { c.gpio.level_field = v; }) },
		{ "gpio", "button_line", string([](Config &c, const std::string &v, std::string &) { c.gpio.button_line = v; return true; }) },
		{ "gpio", "button_active", active_level([](Config &c, bool low) { c.gpio.button_active_low = low; }) },
		{ "gpio", "button_debounce_ms", integer(0, 10000, [](Config &c, std::int64_t v) { c.gpio.button_debounce_ms = int(v); }) },
		{ "gpio", "button_bias", string([](Config &c, const std::string &v, std::string &why) {
			  const hal::GpioBias biases[] = { hal::GpioBias::AsIs, hal::GpioBias::Disable, hal::GpioBias::PullUp, hal::GpioBias::PullDown };
			  const char *names[] = { "as-is", "disable", "pull-up", "pull-down" };
			  for (int i = 0; i < 4; ++i)
				  if (v == names[i]) {
					  c.gpio.button_bias = biases[i];
					  return true;
				  }
			  why = "must be one of as-is, disable, pull-up, pull-down, not \"" + v + "\"";
			  return false;
		  }) },

		{ "eyes", "enabled", boolean([](Config &c, bool v) { c.eyes.enabled = v; }) },
		{ "eyes", "iris_model", string([](Config &c, const std::string &v, std::string &why) {
			  if (v.empty()) {
				  why = "must name the iris model file (or set eyes.enabled = false)";
				  return false;
			  }
			  c.eyes.iris_model = v;
			  return true;
		  }) },
		{ "eyes", "eye_close_model", string([](Config &c, const std::string &v, std::string &why) {
			  if (v.empty()) {
				  why = "must name the eye-close model file (or set eyes.enabled = false)";
				  return false;
			  }
			  c.eyes.eye_close_model = v;
			  return true;
		  }) },
		{ "eyes", "binocular_model", string([](Config &c, const std::string &v, std::string &why) {
			  if (v.empty()) {
				  why = "must name the two-eye k-means file (or set eyes.enabled = false)";
				  return false;
			  }
			  c.eyes.binocular_model = v;
			  return true;
		  }) },
		{ "eyes", "closed_threshold", number(0.0, 1.0, [](Config &c, double v) { c.eyes.closed_threshold = float(v); }) },
		{ "eyes", "ear_fusion", boolean([](Config &c, bool v) { c.eyes.ear_fusion = v; }) },
		{ "eyes", "ear_closed_ratio", number(0.05, 0.95, [](Config &c, double v) { c.eyes.ear_closed_ratio = float(v); }) },
		{ "eyes", "ear_baseline_frames", integer(10, algo::kOpenBaselineCapacity, [](Config &c, std::int64_t v) { c.eyes.ear_baseline_frames = int(v); }) },
		{ "eyes", "iris_fusion", boolean([](Config &c, bool v) { c.eyes.iris_fusion = v; }) },
		{ "eyes", "iris_closed_ratio", number(0.05, 0.95, [](Config &c, double v) { c.eyes.iris_closed_ratio = float(v); }) },
		{ "eyes", "iris_open_ratio", number(0.05, 2.0, [](Config &c, double v) { c.eyes.iris_open_ratio = float(v); }) },
		{ "eyes", "failure_handling", boolean([](Config &c, bool v) { c.eyes.failure_handling = v; }) },
		{ "eyes", "calibration_frames", integer(1, 200, [](Config &c, std::int64_t v) { c.eyes.calibration_frames = int(v); }) },
		{ "eyes", "eyeball_corner_anchor", number(0.0, 1.0, [](Config &c, double v) { c.eyes.eyeball_corner_anchor = v; }) },
		{ "eyes", "eyeball_depth_mm", number(-algo::kMaxEyeballDepthMm, algo::kMaxEyeballDepthMm, [](Config &c, double v) { c.eyes.eyeball_depth_mm = v; }) },
		{ "eyes", "gaze_edge_weight", number(0.0, 20.0, [](Config &c, double v) { c.eyes.gaze_edge_weight = v; }) },
		{ "eyes", "gaze_centre", string([](Config &c, const std::string &v, std::string &why) {
			  if (v == "mean_shift")
				  c.eyes.gaze_centre = algo::GazeCentre::MeanShift;
			  else if (v == "limbus_height")
				  c.eyes.gaze_centre = algo::GazeCentre::LimbusHeight;
			  else {
				  why = "must be \"mean_shift\" or \"limbus_height\", not \"" + v + "\"";
				  return false;
			  }
			  return true;
		  }) },
		{ "eyes", "two_eye_disparity_frames", integer(0, 10000, [](Config &c, std::int64_t v) { c.eyes.two_eye_disparity_frames = int(v); }) },

		// [screen]: algo/screen_geometry.h
		{ "screen", "width_mm", number(10.0, 10000.0, [](Config &c, double v) { c.screen.width_mm = v; }) },
		{ "screen", "height_mm", number(10.0, 10000.0, [](Config &c, double v) { c.screen.height_mm = v; }) },
		{ "screen", "width_px", integer(16, 65535, [](Config &c, std::int64_t v) { c.screen.width_px = int(v); }) },
		{ "screen", "height_px", integer(16, 65535, [](Config &c, std::int64_t v) { c.screen.height_px = int(v); }) },
		{ "screen", "centre_mm", [](const toml::node &node, Config &c, std::string &why) {
			  const toml::array *a = node.as_array();
			  if (!a || a->size() != 3 || !(*a)[0].is_number() || !(*a)[1].is_number() ||
			      !(*a)[2].is_number()) {
				  why = "must be [x, y, z], three numbers (mm, camera coordinates)";
				  return false;
			  }
			  for (int i = 0; i < 3; ++i) {
				  const double v = *(*a)[i].value<double>();
				  if (!(std::fabs(v) <= 10000.0)) {
					  why = "must hold coordinates within 10 m of the camera";
					  return false;
				  }
				  c.screen.centre_mm[i] = v;
			  }
			  return true;
		  } },
		{ "screen", "tilt_deg", number(-80.0, 80.0, [](Config &c, double v) { c.screen.tilt_deg = v; }) },
		{ "control", "socket", string([](Config &c, const std::string &v, std::string &why) {
			  if (!v.empty() && v.front() != '/') {
				  why = "must be an absolute path (or \"\" for no socket), not \"" + v + "\"";
				  return false;
			  }
			  if (v.size() >= 108) {
				  why = "is longer than a Unix socket path may be (107 bytes)";
				  return false;
			  }
			  c.control.socket = v;
			  c.control.socket_set = true;
			  return true;
		  }) },
		{ "control", "mode", string([](Config &c, const std::string &v, std::string &why) {
			  unsigned mode = 0;
			  bool octal = v.size() >= 3 && v.size() <= 4;
			  for (char ch : v) {
				  if (ch < '0' || ch > '7')
					  octal = false;
				  else
					  mode = mode * 8 + unsigned(ch - '0');
			  }
			  if (!octal || mode > 0777) {
				  why = "must be octal permission bits such as \"0660\", not \"" + v + "\"";
				  return false;
			  }
			  // Anyone may otherwise switch profiles and record camera images.
			  if (mode & 0002) {
				  why = "must not let every user write (\"" + v + "\" has o+w); use a group";
				  return false;
			  }
			  c.control.mode = mode;
			  return true;
		  }) },
		{ "control", "group", string([](Config &c, const std::string &v, std::string &why) {
			  if (!v.empty()) {
				  group entry, *found = nullptr;
				  char buffer[4096];
				  if (getgrnam_r(v.c_str(), &entry, buffer, sizeof(buffer), &found) != 0 || !found) {
					  why = "names no group on this system: \"" + v + "\"";
					  return false;
				  }
			  }
			  c.control.group = v;
			  return true;
		  }) },
		{ "control", "allow_record", boolean([](Config &c, bool v) { c.control.allow_record = v; }) },
		{ "control", "record_dir", string([](Config &c, const std::string &v, std::string &why) {
			  if (v.empty() || v.front() != '/') {
				  why = "must be an absolute directory path, not \"" + v + "\"";
				  return false;
			  }
			  c.control.record_dir = v;
			  return true;
		  }) },
		{ "control", "max_record_seconds", integer(1, 86400, [](Config &c, std::int64_t v) { c.control.max_record_seconds = int(v); }) },
		{ "profiles", "dir", string([](Config &c, const std::string &v, std::string &why) {
			  if (v.empty() || v.front() != '/') {
				  why = "must be an absolute directory path, not \"" + v + "\"";
				  return false;
			  }
			  c.profiles.dir = v;
			  return true;
		  }) },
		{ "profiles", "active", string([](Config &c, const std::string &v, std::string &why) {
			  if (!valid_profile_name(v, why))
				  return false;
			  c.profiles.active = v;
			  return true;
		  }) },
		{ "profiles", "remember", boolean([](Config &c, bool v) { c.profiles.remember = v; }) },

		// [pointer]: daemon/pointer_config.h, docs/POINTER.md
		{ "pointer", "enabled", boolean([](Config &c, bool v) { c.pointer.enabled = v; }) },
		{ "pointer", "source", string([](Config &c, const std::string &v, std::string &why) {
			  if (!algo::parse_pointer_source(v, c.pointer.pointer.source)) {
				  why = "must be \"gaze\" or \"head\", not \"" + v + "\"";
				  return false;
			  }
			  return true;
		  }) },
		{ "pointer", "calibration_file", string([](Config &c, const std::string &v, std::string &) { c.pointer.calibration_file = v; return true; }) },
		{ "pointer", "calibrate_on_start", boolean([](Config &c, bool v) { c.pointer.calibrate_on_start = v; }) },
		{ "pointer", "calibrate_field", field_name([](Config &c, const std::string &v) { c.pointer.calibrate_field = v; }) },
		{ "pointer", "calibrate_on_button", boolean([](Config &c, bool v) { c.pointer.calibrate_on_button = v; }) },
		{ "pointer", "drift_on_start", boolean([](Config &c, bool v) { c.pointer.drift_on_start = v; }) },
		{ "pointer", "drift_field", field_name([](Config &c, const std::string &v) { c.pointer.drift_field = v; }) },
		{ "pointer", "calibration_model", string([](Config &c, const std::string &v, std::string &why) {
			  if (!algo::parse_calibration_model(v, c.pointer.calibration.model)) {
				  why = "must be \"affine\" or \"bilinear\", not \"" + v + "\"";
				  return false;
			  }
			  return true;
		  }) },
		{ "pointer", "targets", integer(5, algo::kMaxCalibrationTargets, [](Config &c, std::int64_t v) { c.pointer.calibration.targets = int(v); }) },
		{ "pointer", "validation_targets", integer(0, algo::kMaxValidationTargets, [](Config &c, std::int64_t v) { c.pointer.calibration.validation_targets = int(v); }) },
		{ "pointer", "target_margin", number(0.0, 0.4, [](Config &c, double v) { c.pointer.calibration.margin = v; }) },
		{ "pointer", "settle_ms", integer(0, 10000, [](Config &c, std::int64_t v) { c.pointer.calibration.settle_s = double(v) * 1e-3; }) },
		{ "pointer", "collect_ms", integer(100, 10000, [](Config &c, std::int64_t v) { c.pointer.calibration.collect_s = double(v) * 1e-3; }) },
		{ "pointer", "head_sweep_ms", integer(0, 30000, [](Config &c, std::int64_t v) { c.pointer.calibration.head_sweep_s = double(v) * 1e-3; }) },
		{ "pointer", "min_samples", integer(1, 1000, [](Config &c, std::int64_t v) { c.pointer.calibration.min_samples = int(v); }) },
		{ "pointer", "max_retries", integer(0, 10, [](Config &c, std::int64_t v) { c.pointer.calibration.max_retries = int(v); }) },
		{ "pointer", "max_skipped", integer(0, algo::kMaxCalibrationTargets + algo::kMaxValidationTargets, [](Config &c, std::int64_t v) { c.pointer.calibration.max_skipped = int(v); }) },
		{ "pointer", "saccade_deg_s", number(1.0, 1000.0, [](Config &c, double v) { c.pointer.calibration.saccade_deg_s = v; }) },
		{ "pointer", "good_deg", number(0.1, 45.0, [](Config &c, double v) { c.pointer.calibration.good_deg = v; }) },
		{ "pointer", "outlier_factor", number(0.0, 100.0, [](Config &c, double v) { c.pointer.calibration.outlier_factor = v; }) },
		{ "pointer", "min_cutoff_hz", number(0.01, 100.0, [](Config &c, double v) { c.pointer.pointer.filter.min_cutoff_hz = v; }) },
		{ "pointer", "beta", number(0.0, 10.0, [](Config &c, double v) { c.pointer.pointer.filter.beta = v; }) },
		{ "pointer", "d_cutoff_hz", number(0.01, 100.0, [](Config &c, double v) { c.pointer.pointer.filter.d_cutoff_hz = v; }) },
		{ "pointer", "fixation_radius_px", number(0.0, 2000.0, [](Config &c, double v) { c.pointer.pointer.fixation_radius_px = v; }) },
		{ "pointer", "fixation_frames", integer(1, 30, [](Config &c, std::int64_t v) { c.pointer.pointer.fixation_frames = int(v); }) },
		{ "pointer", "dead_zone_px", number(0.0, 1000.0, [](Config &c, double v) { c.pointer.pointer.dead_zone_px = v; }) },
		{ "pointer", "dwell_ms", integer(0, 60000, [](Config &c, std::int64_t v) { c.pointer.pointer.dwell_s = double(v) * 1e-3; }) },
		{ "pointer", "dwell_radius_px", number(1.0, 5000.0, [](Config &c, double v) { c.pointer.pointer.dwell_radius_px = v; }) },
		{ "pointer", "click_ms", integer(10, 5000, [](Config &c, std::int64_t v) { c.pointer.pointer.click_s = double(v) * 1e-3; }) },
		{ "pointer", "joystick_source", string([](Config &c, const std::string &v, std::string &why) {
			  if (!algo::parse_pointer_source(v, c.pointer.pointer.joystick_source)) {
				  why = "must be \"gaze\" or \"head\", not \"" + v + "\"";
				  return false;
			  }
			  return true;
		  }) },
		{ "pointer", "joystick_gain", number(0.001, 10.0, [](Config &c, double v) { c.pointer.pointer.joystick_gain = v; }) },
		{ "pointer", "joystick_dead_zone_deg", number(0.0, 45.0, [](Config &c, double v) { c.pointer.pointer.joystick_dead_zone_deg = v; }) },
		{ "blink", "enabled", boolean([](Config &c, bool v) { c.blink.enabled = v; }) },
		{ "blink", "blink", boolean([](Config &c, bool v) { c.blink.blink = v; }) },
		{ "blink", "hold_ms", integer(50, 10000, [](Config &c, std::int64_t v) { c.blink.hold_ms = int(v); }) },
		{ "blink", "max_ms", integer(50, 60000, [](Config &c, std::int64_t v) { c.blink.max_ms = int(v); }) },
		{ "blink", "wink", boolean([](Config &c, bool v) { c.blink.wink = v; }) },
		{ "blink", "wink_hold_ms", integer(50, 10000, [](Config &c, std::int64_t v) { c.blink.wink_hold_ms = int(v); }) },
		{ "blink", "wink_max_ms", integer(50, 60000, [](Config &c, std::int64_t v) { c.blink.wink_max_ms = int(v); }) },
		{ "blink", "double_blink", boolean([](Config &c, bool v) { c.blink.double_blink = v; }) },
		{ "blink", "double_window_ms", integer(100, 5000, [](Config &c, std::int64_t v) { c.blink.double_window_ms = int(v); }) },
		{ "blink", "eyes_open", boolean([](Config &c, bool v) { c.blink.eyes_open = v; }) },
		{ "blink", "eyes_open_rest_ms", integer(100, 600000, [](Config &c, std::int64_t v) { c.blink.eyes_open_rest_ms = int(v); }) },
		{ "blink", "eyes_open_hold_ms", integer(0, 60000, [](Config &c, std::int64_t v) { c.blink.eyes_open_hold_ms = int(v); }) },
		{ "blink", "flicker_frames", integer(0, 5, [](Config &c, std::int64_t v) { c.blink.flicker_frames = int(v); }) },
		{ "blink", "refractory_ms", integer(0, 60000, [](Config &c, std::int64_t v) { c.blink.refractory_ms = int(v); }) },
		{ "blink", "press_ms", integer(1, 10000, [](Config &c, std::int64_t v) { c.blink.press_ms = int(v); }) },

		// [attention]: algo/attention.h, docs/ATTENTION.md
		{ "attention", "enabled", boolean([](Config &c, bool v) { c.attention.enabled = v; }) },
		{ "attention", "source", string([](Config &c, const std::string &v, std::string &why) {
			  if (v == "gaze")
				  c.attention.algo.source = algo::AttentionSource::Gaze;
			  else if (v == "head")
				  c.attention.algo.source = algo::AttentionSource::Head;
			  else {
				  why = "must be \"gaze\" or \"head\", not \"" + v + "\"";
				  return false;
			  }
			  return true;
		  }) },
		{ "attention", "margin_mm", number(0.0, 5000.0, [](Config &c, double v) { c.attention.algo.margin_mm = v; }) },
		{ "attention", "eyes_open", boolean([](Config &c, bool v) { c.attention.algo.eyes_open = v; }) },
		{ "attention", "min_look_ms", integer(0, 600000, [](Config &c, std::int64_t v) { c.attention.algo.min_look_ms = int(v); }) },
		{ "attention", "end_grace_ms", integer(0, 600000, [](Config &c, std::int64_t v) { c.attention.algo.end_grace_ms = int(v); }) },
		{ "attention", "period_s", number(0.0, 86400.0, [](Config &c, double v) { c.attention.algo.period_s = v; }) },
		{ "attention", "events", string([](Config &c, const std::string &v, std::string &) { c.attention.events = v; return true; }) },
		{ "attention", "mqtt", boolean([](Config &c, bool v) { c.attention.mqtt = v; }) },
		{ "attention", "count_others", boolean([](Config &c, bool v) { c.attention.count_others = v; }) },

		{ "daemon", "max_frames", integer(0, INT64_MAX, [](Config &c, std::int64_t v) { c.max_frames = v; }) },
		{ "daemon", "log_level", string([](Config &c, const std::string &v, std::string &why) {
			  if (!parse_log_level(v, c.log_level)) {
				  why = "must be one of error, warning, info, debug, not \"" + v + "\"";
				  return false;
			  }
			  return true;
		  }) },
	};
	return table;
}

// [blink]: the keys that bound each other. Checked even with the switch off,
// so a config that turns it on later is already known to be sound.
bool check_blink(const algo::BlinkGestureConfig &b, const std::string &path, std::string &error)
{
	auto fail = [&](const char *a, int va, const char *rel, const char *k, int vk, const char *why) {
		error = path + ": keys 'blink." + a + "' (" + std::to_string(va) + ") and 'blink." + k +
			"' (" + std::to_string(vk) + "): " + a + " must be " + rel + " " + k + why;
		return false;
	};
	if (b.hold_ms > b.max_ms)
		return fail("hold_ms", b.hold_ms, "at most", "max_ms", b.max_ms, "");
	if (b.wink_hold_ms > b.wink_max_ms)
		return fail("wink_hold_ms", b.wink_hold_ms, "at most", "wink_max_ms", b.wink_max_ms, "");
	if (b.press_ms > b.refractory_ms)
		return fail("press_ms", b.press_ms, "at most", "refractory_ms", b.refractory_ms,
			    " (a press must end before the next gesture can start)");
	if (b.blink && b.eyes_open && b.eyes_open_rest_ms <= b.max_ms)
		return fail("eyes_open_rest_ms", b.eyes_open_rest_ms, "more than", "max_ms", b.max_ms,
			    " (else one closure is both a blink and a rest)");
	return true;
}

std::string where(const std::string &path, const toml::source_region &region)
{
	return path + ":" + std::to_string(region.begin.line);
}

} // namespace

bool parse_log_level(std::string_view text, LogLevel &level)
{
	if (text == "error")
		level = LogLevel::Error;
	else if (text == "warning")
		level = LogLevel::Warning;
	else if (text == "info")
		level = LogLevel::Info;
	else if (text == "debug")
		level = LogLevel::Debug;
	else
		return false;
	return true;
}

const char *log_level_name(LogLevel level)
{
	switch (level) {
	case LogLevel::Error: return "error";
	case LogLevel::Warning: return "warning";
	case LogLevel::Info: return "info";
	case LogLevel::Debug: return "debug";
	}
	return "?";
}

bool parse_config(std::string_view text, const std::string &path, Config &config,
		  std::string &error)
{
	toml::table root;
	try {
		root = toml::parse(text, path);
	} catch (const toml::parse_error &e) {
		error = where(path, e.source()) + ": " + std::string(e.description());
		return false;
	}

	Config parsed = config;
	parsed.source_path = path;
	for (const auto &[section_key, section_node] : root) {
		const std::string section(section_key.str());
		const toml::table *section_table = section_node.as_table();
		if (!section_table) {
			error = where(path, section_node.source()) + ": '" + section +
				"' must be a [section]; known sections: camera, tracker, head_pose, eyes, output, hid, gpio, mqtt, screen, pointer, blink, attention, control, profiles, daemon";
			return false;
		}
		for (const auto &[key, node] : *section_table) {
			const std::string name(key.str());
			const Key *known = nullptr;
			for (const Key &k : keys())
				if (section == k.section && name == k.name)
					known = &k;
			if (!known) {
				std::string valid;
				for (const Key &k : keys())
					if (section == k.section)
						valid += (valid.empty() ? "" : ", ") + std::string(k.name);
				error = where(path, node.source()) + ": unknown key '" + section + "." +
					name + "'" +
					(valid.empty() ? std::string(" (unknown section '") + section + "')"
						       : " (known keys in [" + section + "]: " + valid + ")");
				return false;
			}
			std::string why;
			if (!known->apply(node, parsed, why)) {
				error = where(path, node.source()) + ": key '" + section + "." + name +
					"' " + why;
				return false;
			}
		}
	}
	if ((parsed.principal_x >= 0.0) != (parsed.principal_y >= 0.0)) {
		error = path + ": keys 'head_pose.principal_x' and 'head_pose.principal_y' must be set "
			       "together (or both -1 for the image centre)";
		return false;
	}
	if (!check_blink(parsed.blink, path, error))
		return false;
	// [attention] gaze or open eyes need the eye stage; one stdout stream.
	if (parsed.attention.enabled && !parsed.eyes.enabled &&
	    (parsed.attention.algo.source == algo::AttentionSource::Gaze || parsed.attention.algo.eyes_open)) {
		error = path + ": [attention] with source = \"gaze\" or eyes_open = true needs the eye stage "
			       "(eyes.enabled = true); use source = \"head\" and eyes_open = false without it";
		return false;
	}
	if (parsed.attention.enabled && parsed.attention.events == "-" && parsed.results == "-") {
		error = path + ": keys 'attention.events' and 'output.results' cannot both be \"-\" (stdout)";
		return false;
	}
	parsed.tracker.head_pose.has_principal_point = parsed.principal_x >= 0.0;
	parsed.tracker.head_pose.cx = std::max(parsed.principal_x, 0.0);
	parsed.tracker.head_pose.cy = std::max(parsed.principal_y, 0.0);
	config = std::move(parsed);
	return true;
}

bool load_config_file(const std::string &path, Config &config, std::string &error)
{
	std::ifstream file(path, std::ios::binary);
	if (!file) {
		error = path + ": cannot open config file";
		return false;
	}
	std::ostringstream text;
	text << file.rdbuf();
	if (file.bad()) {
		error = path + ": cannot read config file";
		return false;
	}
	return parse_config(text.str(), path, config, error);
}

} // namespace gazed::daemon
