#include "daemon/config.h"

#include <algorithm>
#include <fstream>
#include <functional>
#include <sstream>
#include <vector>

#include <toml++/toml.h>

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

		{ "head_pose", "focal_px", number(0.0, 100000.0, [](Config &c, double v) { c.tracker.head_pose.focal_px = v; }) },
		{ "head_pose", "principal_x", number(-1.0, 100000.0, [](Config &c, double v) { c.principal_x = v; }) },
		{ "head_pose", "principal_y", number(-1.0, 100000.0, [](Config &c, double v) { c.principal_y = v; }) },
		{ "head_pose", "identity_prior", number(0.0, 1e6, [](Config &c, double v) { c.tracker.head_pose.w_identity = v; }) },
		{ "head_pose", "focal_prior", number(0.0, 1e6, [](Config &c, double v) { c.tracker.head_pose.w_focal = v; }) },
		{ "head_pose", "calibration_frames", integer(1, 200, [](Config &c, std::int64_t v) { c.tracker.head_pose.calibration_frames = int(v); }) },

		{ "output", "results", string([](Config &c, const std::string &v, std::string &) { c.results = v; return true; }) },
		{ "output", "record", string([](Config &c, const std::string &v, std::string &) { c.record = v; return true; }) },
		{ "output", "annotate_dir", string([](Config &c, const std::string &v, std::string &) { c.annotate_dir = v; return true; }) },
		{ "output", "annotate_every", integer(1, 100000, [](Config &c, std::int64_t v) { c.annotate_every = int(v); }) },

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
				"' must be a [section]; known sections: camera, tracker, head_pose, output, daemon";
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
