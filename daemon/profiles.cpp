#include "daemon/profiles.h"

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <toml++/toml.h>

#include "daemon/config.h"
#include "daemon/log.h"

namespace gazed::daemon {

namespace {

std::string remembered_file(const Config &config) { return config.profiles.dir + "/active"; }

enum class ReadStatus { Ok, Missing, Error };

ReadStatus read_text(const std::string &path, std::string &text, std::string &error)
{
	std::ifstream file(path, std::ios::binary);
	if (!file) {
		if (errno == ENOENT)
			return ReadStatus::Missing;
		error = path + ": cannot open: " + std::strerror(errno);
		return ReadStatus::Error;
	}
	std::ostringstream s;
	s << file.rdbuf();
	if (file.bad()) {
		error = path + ": cannot read";
		return ReadStatus::Error;
	}
	text = s.str();
	return ReadStatus::Ok;
}

} // namespace

bool valid_profile_name(const std::string &name, std::string &why)
{
	bool ok = !name.empty() && name.size() <= 64 && name.front() != '.';
	for (char c : name)
		ok = ok && ((c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') ||
			    c == '-' || c == '_' || c == '.');
	if (!ok)
		why = "is not a profile name (1-64 letters, digits, '-', '_', '.', not starting "
		      "with '.'): \"" + name + "\"";
	return ok;
}

std::string profile_file(const Config &config, const std::string &name)
{
	return config.profiles.dir + "/" + name + ".toml";
}

std::string profile_state_path(const Config &config, const char *suffix)
{
	return config.profiles.dir + "/" + config.profiles.active + "." + suffix;
}

bool apply_profile(const std::string &name, Config &config, std::string &error)
{
	std::string why;
	if (!valid_profile_name(name, why)) {
		error = "profile " + why;
		return false;
	}
	const std::string path = profile_file(config, name);
	std::string text;
	switch (read_text(path, text, error)) {
	case ReadStatus::Error:
		return false;
	case ReadStatus::Missing:
		if (name != "default") {
			error = "unknown profile \"" + name + "\": " + path + " does not exist";
			return false;
		}
		config.profiles.active = name;
		return true;
	case ReadStatus::Ok:
		break;
	}
	// A profile is about the user, not about where the daemon listens or
	// where profiles live.
	try {
		const toml::table root = toml::parse(text, path);
		for (const auto &[section, node] : root)
			if (section.str() == "control" || section.str() == "profiles") {
				error = path + ":" + std::to_string(node.source().begin.line) + ": section [" +
					std::string(section.str()) + "] cannot be set in a profile";
				return false;
			}
	} catch (const toml::parse_error &e) {
		error = path + ":" + std::to_string(e.source().begin.line) + ": " +
			std::string(e.description());
		return false;
	}
	Config layered = config;
	if (!parse_config(text, path, layered, error))
		return false;
	layered.source_path = config.source_path;
	layered.profiles.active = name;
	config = std::move(layered);
	return true;
}

bool apply_start_profile(Config &config, std::string &error)
{
	std::string name = config.profiles.active;
	if (config.profiles.remember) {
		std::string text, read_error, why;
		if (read_text(remembered_file(config), text, read_error) == ReadStatus::Ok) {
			while (!text.empty() && (text.back() == '\n' || text.back() == ' '))
				text.pop_back();
			if (!valid_profile_name(text, why))
				GAZED_LOG_WARN("%s: ignored: %s", remembered_file(config).c_str(), why.c_str());
			else if (text != name && !std::filesystem::exists(profile_file(config, text)) &&
				 text != "default")
				GAZED_LOG_WARN("%s: remembered profile \"%s\" is gone; using \"%s\"",
					       remembered_file(config).c_str(), text.c_str(), name.c_str());
			else
				name = text;
		}
	}
	return apply_profile(name, config, error);
}

bool remember_profile(const Config &config, std::string &error)
{
	if (!config.profiles.remember)
		return true;
	std::error_code ec;
	std::filesystem::create_directories(config.profiles.dir, ec);
	if (ec) {
		error = config.profiles.dir + ": cannot create directory: " + ec.message();
		return false;
	}
	const std::string path = remembered_file(config), temp = path + ".tmp";
	std::FILE *file = std::fopen(temp.c_str(), "w");
	if (!file) {
		error = temp + ": cannot write: " + std::strerror(errno);
		return false;
	}
	const bool written = std::fprintf(file, "%s\n", config.profiles.active.c_str()) > 0;
	if (std::fclose(file) != 0 || !written || std::rename(temp.c_str(), path.c_str()) != 0) {
		error = path + ": cannot write: " + std::strerror(errno);
		std::remove(temp.c_str());
		return false;
	}
	return true;
}

} // namespace gazed::daemon
