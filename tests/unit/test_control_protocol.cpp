// The control protocol's request parsing and replies, the [control] and
// [profiles] keys, and user profiles layered over the config.
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>

#include <grp.h>
#include <unistd.h>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "daemon/config.h"
#include "daemon/control_socket.h"
#include "daemon/profiles.h"
#include "tests/support/run_command.h"

using namespace gazed::daemon;

namespace {

void write_text(const std::string &path, const std::string &text)
{
	std::ofstream(path, std::ios::binary) << text;
}

} // namespace

TEST(ControlRequest, KnownCommandsParse)
{
	ControlRequest r;
	std::string error;
	ASSERT_TRUE(parse_control_request("status", r, error)) << error;
	EXPECT_EQ(r.command, ControlCommand::Status);
	ASSERT_TRUE(parse_control_request("  reload\r", r, error)) << error;
	EXPECT_EQ(r.command, ControlCommand::Reload);
	ASSERT_TRUE(parse_control_request("profile reading", r, error)) << error;
	EXPECT_EQ(r.command, ControlCommand::Profile);
	EXPECT_EQ(r.argument, "reading");
	ASSERT_TRUE(parse_control_request("record 12", r, error)) << error;
	EXPECT_EQ(r.command, ControlCommand::Record);
	EXPECT_EQ(r.seconds, 12);
	EXPECT_EQ(r.argument, "");
	ASSERT_TRUE(parse_control_request("record 3 /tmp/x.gzrec", r, error)) << error;
	EXPECT_EQ(r.seconds, 3);
	EXPECT_EQ(r.argument, "/tmp/x.gzrec");
	ASSERT_TRUE(parse_control_request("calibrate", r, error)) << error;
	EXPECT_EQ(r.command, ControlCommand::Calibrate);
	EXPECT_EQ(r.argument, "");
	ASSERT_TRUE(parse_control_request("calibrate 9 points ", r, error)) << error;
	EXPECT_EQ(r.argument, "9 points");
}

TEST(ControlRequest, BadRequestsSayWhy)
{
	ControlRequest r;
	std::string error;
	EXPECT_FALSE(parse_control_request("", r, error));
	EXPECT_NE(error.find("empty request"), std::string::npos) << error;
	EXPECT_FALSE(parse_control_request("selfdestruct now", r, error));
	EXPECT_NE(error.find("unknown command \"selfdestruct\""), std::string::npos) << error;
	EXPECT_NE(error.find("status"), std::string::npos) << error;
	EXPECT_FALSE(parse_control_request("status extra", r, error));
	EXPECT_NE(error.find("usage: status"), std::string::npos) << error;
	EXPECT_FALSE(parse_control_request("profile", r, error));
	EXPECT_NE(error.find("usage: profile NAME"), std::string::npos) << error;
	EXPECT_FALSE(parse_control_request("profile a b", r, error));
	EXPECT_FALSE(parse_control_request("record", r, error));
	EXPECT_FALSE(parse_control_request("record 0", r, error));
	EXPECT_NE(error.find("whole number >= 1"), std::string::npos) << error;
	EXPECT_FALSE(parse_control_request("record -3", r, error));
	EXPECT_FALSE(parse_control_request("record 1.5", r, error));
	EXPECT_FALSE(parse_control_request("record 9999999999", r, error));
	EXPECT_FALSE(parse_control_request("record 2 a b", r, error));
	EXPECT_FALSE(parse_control_request(std::string_view("stat\0us", 7), r, error));
	EXPECT_NE(error.find("not a line of text"), std::string::npos) << error;
	EXPECT_FALSE(parse_control_request("\x1b[2J", r, error));
}

TEST(ControlReply, ErrorReplyIsOneLineOfValidJson)
{
	const std::string reply = control_error_reply("bad \"thing\"\n\\ \x01");
	EXPECT_EQ(reply.find('\n'), std::string::npos);
	const auto parsed = nlohmann::json::parse(reply);
	EXPECT_FALSE(parsed["ok"].get<bool>());
	EXPECT_EQ(parsed["error"].get<std::string>(), "bad \"thing\"\n\\ \x01");
}

TEST(ControlReply, StatusReplyHasEveryField)
{
	ControlStatus s;
	s.frames = 42;
	s.fps = 29.97;
	s.state = gazed::algo::TrackState::Tracked;
	s.face = true;
	s.published_ns = 1000000000;
	std::snprintf(s.profile, sizeof(s.profile), "%s", "night \"shift\"");
	const std::string reply = format_status_reply(s, 1500000000);
	EXPECT_EQ(reply.find('\n'), std::string::npos);
	const auto j = nlohmann::json::parse(reply);
	EXPECT_TRUE(j["ok"].get<bool>());
	EXPECT_EQ(j["frames"].get<int>(), 42);
	EXPECT_NEAR(j["fps"].get<double>(), 29.97, 1e-9);
	EXPECT_EQ(j["profile"].get<std::string>(), "night \"shift\"");
	EXPECT_NEAR(j["last_frame_age_s"].get<double>(), 0.5, 1e-9);
	EXPECT_EQ(j["tracking"]["state"].get<std::string>(), "tracked");
	EXPECT_TRUE(j["tracking"]["face"].get<bool>());
	EXPECT_TRUE(j["latency_ms"]["capture_to_result_mean"].is_null());
	EXPECT_EQ(j["calibration"]["state"].get<std::string>(), "none");
	EXPECT_TRUE(j["calibration"]["residual_deg"].is_null());
	EXPECT_TRUE(nlohmann::json::parse(format_status_reply(ControlStatus{}, 0))["fps"].is_null());
	for (const char *key : { "uptime_s", "dropped_frames", "skipped_frames", "eyes", "hid", "gpio",
				 "recording", "settings" })
		EXPECT_TRUE(j.contains(key)) << key;
	EXPECT_TRUE(j["hid"].contains("reports_dropped"));
	EXPECT_TRUE(j["gpio"].contains("pulses"));
	EXPECT_TRUE(j["eyes"]["right"].contains("closed"));
	s.calibration.residual_deg = 1.25;
	std::snprintf(s.calibration.state, sizeof(s.calibration.state), "%s", "done");
	const auto k = nlohmann::json::parse(format_status_reply(s, 1500000000));
	EXPECT_EQ(k["calibration"]["state"].get<std::string>(), "done");
	EXPECT_NEAR(k["calibration"]["residual_deg"].get<double>(), 1.25, 1e-9);
}

TEST(ControlConfigKeys, ValuesAreApplied)
{
	Config config;
	std::string error;
	const group *own = getgrgid(getgid());
	ASSERT_NE(own, nullptr);
	const std::string text = std::string("[control]\nsocket = \"/tmp/g.sock\"\nmode = \"0640\"\n") +
				 "group = \"" + own->gr_name + "\"\nallow_record = true\n" +
				 "record_dir = \"/tmp/rec\"\nmax_record_seconds = 60\n" +
				 "[profiles]\ndir = \"/tmp/p\"\nactive = \"night\"\nremember = false\n";
	ASSERT_TRUE(parse_config(text, "t.toml", config, error)) << error;
	EXPECT_EQ(config.control.socket, "/tmp/g.sock");
	EXPECT_TRUE(config.control.socket_set);
	EXPECT_EQ(config.control.mode, 0640u);
	EXPECT_EQ(config.control.group, own->gr_name);
	EXPECT_TRUE(config.control.allow_record);
	EXPECT_EQ(config.control.record_dir, "/tmp/rec");
	EXPECT_EQ(config.control.max_record_seconds, 60);
	EXPECT_EQ(config.profiles.dir, "/tmp/p");
	EXPECT_EQ(config.profiles.active, "night");
	EXPECT_FALSE(config.profiles.remember);
	const Config built_in;
	EXPECT_EQ(built_in.control.socket, "/run/gazed/control.sock");
	EXPECT_FALSE(built_in.control.socket_set);
	EXPECT_FALSE(built_in.control.allow_record);
	EXPECT_EQ(built_in.control.mode, 0660u);
}

TEST(ControlConfigKeys, BadValuesNameFileLineAndKey)
{
	const struct {
		std::string text;
		const char *expect;
	} cases[] = {
		{ "[control]\nmode = \"0669\"\n", "t.toml:2: key 'control.mode' must be octal" },
		{ "[control]\nmode = \"660\"\n", nullptr },
		{ "[control]\nmode = \"rw\"\n", "key 'control.mode' must be octal" },
		{ "[control]\nmode = \"0666\"\n", "o+w" },
		{ "[control]\nmode = 660\n", "key 'control.mode' must be a string" },
		{ "[control]\n\ngroup = \"gazed-no-such-group\"\n",
		  "t.toml:3: key 'control.group' names no group on this system: \"gazed-no-such-group\"" },
		{ "[control]\nsocket = \"relative.sock\"\n", "key 'control.socket' must be an absolute path" },
		{ "[control]\nsocket = \"/" + std::string(120, 'x') + "\"\n", "longer than a Unix socket path" },
		{ "[control]\nmax_record_seconds = 0\n", "key 'control.max_record_seconds' must be between" },
		{ "[control]\nrecord = true\n", "unknown key 'control.record'" },
		{ "[profiles]\nactive = \"../etc\"\n", "key 'profiles.active' is not a profile name" },
		{ "[profiles]\nactive = \"a/b\"\n", "is not a profile name" },
		{ "[profiles]\ndir = \"rel\"\n", "key 'profiles.dir' must be an absolute directory path" },
	};
	for (const auto &c : cases) {
		Config config;
		std::string error;
		const bool ok = parse_config(c.text, "t.toml", config, error);
		if (!c.expect) {
			EXPECT_TRUE(ok) << c.text << ": " << error;
			continue;
		}
		EXPECT_FALSE(ok) << c.text;
		EXPECT_NE(error.find(c.expect), std::string::npos) << c.text << " -> " << error;
	}
}

class Profiles : public ::testing::Test {
protected:
	void SetUp() override
	{
		dir_ = gazed::test::make_temp_dir();
		config_.profiles.dir = dir_;
	}
	void TearDown() override { std::filesystem::remove_all(dir_); }
	std::string dir_;
	Config config_;
};

TEST_F(Profiles, NamesCannotLeaveTheFolder)
{
	std::string why;
	EXPECT_TRUE(valid_profile_name("default", why));
	EXPECT_TRUE(valid_profile_name("anna-2.night_shift", why));
	for (const char *bad : { "", "..", "../x", "a/b", ".hidden", "a b", "x\n" })
		EXPECT_FALSE(valid_profile_name(bad, why)) << bad;
	EXPECT_FALSE(valid_profile_name(std::string(65, 'a'), why));
	std::string error;
	EXPECT_FALSE(apply_profile("../gazed", config_, error));
	EXPECT_NE(error.find("not a profile name"), std::string::npos) << error;
}

TEST_F(Profiles, MissingDefaultIsNoOverridesMissingOtherIsAnError)
{
	std::string error;
	config_.profiles.active = "x";
	ASSERT_TRUE(apply_profile("default", config_, error)) << error;
	EXPECT_EQ(config_.profiles.active, "default");
	EXPECT_FLOAT_EQ(config_.tracker.min_fit_quality, Config{}.tracker.min_fit_quality);
	EXPECT_FALSE(apply_profile("nobody", config_, error));
	EXPECT_NE(error.find("unknown profile \"nobody\""), std::string::npos) << error;
	EXPECT_NE(error.find(dir_ + "/nobody.toml"), std::string::npos) << error;
	EXPECT_EQ(config_.profiles.active, "default");
}

TEST_F(Profiles, ProfileLayersOverTheConfig)
{
	std::string error;
	ASSERT_TRUE(parse_config("[tracker]\nmin_face_px = 44\nmin_fit_quality = 0.4\n", "main.toml",
				 config_, error))
		<< error;
	write_text(dir_ + "/anna.toml", "# Anna\n[tracker]\nmin_fit_quality = 0.8\n[daemon]\nlog_level = \"debug\"\n");
	ASSERT_TRUE(apply_profile("anna", config_, error)) << error;
	EXPECT_EQ(config_.profiles.active, "anna");
	EXPECT_FLOAT_EQ(config_.tracker.min_fit_quality, 0.8f);
	EXPECT_EQ(config_.tracker.min_face_px, 44);           // from the main config
	EXPECT_EQ(config_.log_level, LogLevel::Debug);
	EXPECT_EQ(config_.source_path, "main.toml");         // a reload reads the main file
	EXPECT_EQ(profile_state_path(config_, "calibration"), dir_ + "/anna.calibration");
}

TEST_F(Profiles, BadKeyInAProfileNamesFileLineAndKey)
{
	write_text(dir_ + "/bad.toml", "[tracker]\nmin_fit_quality = 0.5\nmin_fit_qualty = 0.9\n");
	std::string error;
	const Config before = config_;
	EXPECT_FALSE(apply_profile("bad", config_, error));
	EXPECT_NE(error.find(dir_ + "/bad.toml:3: unknown key 'tracker.min_fit_qualty'"), std::string::npos)
		<< error;
	EXPECT_FLOAT_EQ(config_.tracker.min_fit_quality, before.tracker.min_fit_quality);
	EXPECT_EQ(config_.profiles.active, before.profiles.active);
	write_text(dir_ + "/range.toml", "[tracker]\n\nmin_fit_quality = 7\n");
	EXPECT_FALSE(apply_profile("range", config_, error));
	EXPECT_NE(error.find(dir_ + "/range.toml:3: key 'tracker.min_fit_quality' must be between"),
		  std::string::npos)
		<< error;
	write_text(dir_ + "/sneaky.toml", "[tracker]\nmin_face_px = 40\n[control]\nallow_record = true\n");
	EXPECT_FALSE(apply_profile("sneaky", config_, error));
	EXPECT_NE(error.find(dir_ + "/sneaky.toml:3: section [control] cannot be set in a profile"),
		  std::string::npos)
		<< error;
	write_text(dir_ + "/syntax.toml", "[tracker\n");
	EXPECT_FALSE(apply_profile("syntax", config_, error));
	EXPECT_NE(error.find(dir_ + "/syntax.toml:1"), std::string::npos) << error;
}

TEST_F(Profiles, TheSwitchedProfileIsRememberedForTheNextStart)
{
	write_text(dir_ + "/night.toml", "[tracker]\nmin_face_px = 50\n");
	std::string error;
	config_.profiles.active = "night";
	ASSERT_TRUE(remember_profile(config_, error)) << error;
	EXPECT_EQ(gazed::test::read_file(dir_ + "/active"), "night\n");
	Config next;
	next.profiles.dir = dir_;
	ASSERT_TRUE(apply_start_profile(next, error)) << error;
	EXPECT_EQ(next.profiles.active, "night");
	EXPECT_EQ(next.tracker.min_face_px, 50);
	// Not remembered: the configured one.
	Config forgetful;
	forgetful.profiles.dir = dir_;
	forgetful.profiles.remember = false;
	ASSERT_TRUE(apply_start_profile(forgetful, error)) << error;
	EXPECT_EQ(forgetful.profiles.active, "default");
	// A remembered profile that is gone falls back to the configured one.
	std::filesystem::remove(dir_ + "/night.toml");
	Config after;
	after.profiles.dir = dir_;
	ASSERT_TRUE(apply_start_profile(after, error)) << error;
	EXPECT_EQ(after.profiles.active, "default");
	// A configured profile that is missing is an error at start.
	std::filesystem::remove(dir_ + "/active");
	Config missing;
	missing.profiles.dir = dir_;
	missing.profiles.active = "ghost";
	EXPECT_FALSE(apply_start_profile(missing, error));
	EXPECT_NE(error.find("unknown profile \"ghost\""), std::string::npos) << error;
}
