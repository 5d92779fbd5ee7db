// The real gazed binary on real files: the result schema, determinism,
// recording round trips, signals, and every kind of bad input.
#include <chrono>
#include <cmath>
#include <csignal>
#include <filesystem>
#include <fstream>
#include <string>
#include <thread>
#include <vector>

#include <sys/stat.h>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "tests/support/run_command.h"

using gazed::test::CommandResult;
using gazed::test::make_temp_dir;
using gazed::test::read_file;
using gazed::test::run_command;

namespace {

const std::string kGazed = GAZED_BIN;
const std::string kReplay = GAZED_BUNDLED_REPLAY;
const std::string kModel = "/usr/share/dlib/shape_predictor_68_face_landmarks.dat";

std::vector<nlohmann::json> parse_lines(const std::string &text)
{
	std::vector<nlohmann::json> lines;
	std::istringstream in(text);
	std::string line;
	while (std::getline(in, line))
		lines.push_back(nlohmann::json::parse(line));
	return lines;
}

void write_text(const std::string &path, const std::string &text)
{
	std::ofstream(path, std::ios::binary) << text;
}

class DaemonCli : public ::testing::Test {
protected:
	void SetUp() override { dir_ = make_temp_dir(); }
	void TearDown() override { std::filesystem::remove_all(dir_); }
	std::string dir_;
};

} // namespace

TEST_F(DaemonCli, BundledReplayGivesTheDocumentedSchema)
{
	const CommandResult r = run_command(kGazed + " --camera replay:" + kReplay +
					    " --frames 40 --results -");
	ASSERT_EQ(r.exit_code, 0) << r.err;
	const auto lines = parse_lines(r.out);
	ASSERT_EQ(lines.size(), 40u);
	int with_face = 0, with_head = 0, calibrated = 0;
	for (std::size_t i = 0; i < lines.size(); ++i) {
		const auto &j = lines[i];
		EXPECT_EQ(j["frame"], i);
		EXPECT_TRUE(j["t_ns"].is_number_integer());
		ASSERT_TRUE(j["face"].is_boolean());
		if (i > 0) {
			EXPECT_GT(j["t_ns"].get<long long>(), lines[i - 1]["t_ns"].get<long long>());
		}
		if (!j["face"])
			continue;
		++with_face;
		ASSERT_EQ(j["landmarks"].size(), 68u);
		for (const auto &p : j["landmarks"]) {
			ASSERT_EQ(p.size(), 2u);
			EXPECT_GE(p[0].get<double>(), -50.0);
			EXPECT_LE(p[0].get<double>(), 700.0);
		}
		if (j.contains("head")) {
			++with_head;
			for (const char *key : { "yaw_deg", "pitch_deg", "roll_deg" })
				EXPECT_TRUE(j["head"][key].is_number()) << key;
			ASSERT_EQ(j["head"]["t_mm"].size(), 3u);
			// The face is in front of the camera at a plausible distance.
			EXPECT_GT(j["head"]["t_mm"][2].get<double>(), 150.0);
			EXPECT_LT(j["head"]["t_mm"][2].get<double>(), 3000.0);
			if (j["head"]["calibrated"]) {
				++calibrated;
				// A flat photo facing the camera: the estimated focal
				// length must stay near a webcam's and the face near
				// frontal (the photo is moved by at most 8 degrees of
				// roll, no yaw or pitch).
				EXPECT_NEAR(j["head"]["focal_px"].get<double>(), 640.0, 0.3 * 640.0);
				EXPECT_LT(std::abs(j["head"]["yaw_deg"].get<double>()), 12.0);
				EXPECT_LT(std::abs(j["head"]["pitch_deg"].get<double>()), 12.0);
			}
		}
	}
	// The bundled replay shows one face in every frame.
	EXPECT_EQ(with_face, 40);
	EXPECT_EQ(with_head, 40);
	EXPECT_GE(calibrated, 15) << "identity and focal are fixed after 20 frames";
	EXPECT_NE(r.err.find("summary:"), std::string::npos) << r.err;
}

TEST_F(DaemonCli, SameInputAndConfigGiveByteIdenticalResults)
{
	const std::string a = dir_ + "/a.jsonl", b = dir_ + "/b.jsonl";
	ASSERT_EQ(run_command(kGazed + " --camera replay:" + kReplay + " --frames 30 --results " + a).exit_code, 0);
	ASSERT_EQ(run_command(kGazed + " --camera replay:" + kReplay + " --frames 30 --results " + b).exit_code, 0);
	const std::string text_a = read_file(a);
	EXPECT_FALSE(text_a.empty());
	EXPECT_EQ(text_a, read_file(b));
}

TEST_F(DaemonCli, ARecordingReplaysToTheSameResults)
{
	const std::string rec = dir_ + "/run.gzrec", first = dir_ + "/first.jsonl",
			  second = dir_ + "/second.jsonl";
	ASSERT_EQ(run_command(kGazed + " --camera replay:" + kReplay + " --frames 25 --results " +
			      first + " --record " + rec).exit_code, 0);
	const CommandResult r = run_command(kGazed + " --camera replay:" + rec + " --results " + second);
	ASSERT_EQ(r.exit_code, 0) << r.err;
	EXPECT_EQ(read_file(first), read_file(second));
}

TEST_F(DaemonCli, AnnotatedFramesAreWritten)
{
	const std::string out = dir_ + "/annotated";
	const CommandResult r = run_command(kGazed + " --camera replay:" + kReplay +
					    " --frames 6 --annotate " + out + " --annotate-every 2");
	ASSERT_EQ(r.exit_code, 0) << r.err;
	int pngs = 0;
	for (const auto &e : std::filesystem::directory_iterator(out))
		pngs += e.path().extension() == ".png";
	EXPECT_EQ(pngs, 3);
}

TEST_F(DaemonCli, MissingVideoIsAnInputError)
{
	const CommandResult r = run_command(kGazed + " --camera replay:" + dir_ + "/nothing.mp4");
	EXPECT_EQ(r.exit_code, 5) << r.err;
	EXPECT_NE(r.err.find(dir_ + "/nothing.mp4"), std::string::npos) << r.err;
}

TEST_F(DaemonCli, CorruptVideoIsAnInputError)
{
	std::string junk(100000, '\0');
	for (std::size_t i = 0; i < junk.size(); ++i)
		junk[i] = static_cast<char>((i * 2654435761u) >> 13);
	write_text(dir_ + "/corrupt.mp4", junk);
	const CommandResult r = run_command(kGazed + " --camera replay:" + dir_ + "/corrupt.mp4");
	EXPECT_EQ(r.exit_code, 5) << r.err;
	EXPECT_NE(r.err.find("corrupt.mp4"), std::string::npos) << r.err;
}

TEST_F(DaemonCli, UnreadableImageInAFolderIsSkippedAndCounted)
{
	const std::string frames = dir_ + "/frames";
	std::filesystem::create_directories(frames);
	ASSERT_EQ(run_command(kGazed + " --camera replay:" + kReplay + " --frames 3 --annotate " +
			      frames).exit_code, 0);
	write_text(frames + "/frame_000001.png", "this is not a png");
	const CommandResult r = run_command(kGazed + " --camera replay:" + frames + " --results -");
	ASSERT_EQ(r.exit_code, 0) << r.err;
	EXPECT_EQ(parse_lines(r.out).size(), 2u);
	EXPECT_NE(r.err.find("frame_000001.png"), std::string::npos) << r.err;
	EXPECT_NE(r.err.find("1 skipped"), std::string::npos) << r.err;
}

TEST_F(DaemonCli, TruncatedModelIsAModelError)
{
	{
		std::ifstream in(kModel, std::ios::binary);
		std::vector<char> head(1 << 20);
		in.read(head.data(), static_cast<std::streamsize>(head.size()));
		std::ofstream(dir_ + "/truncated.dat", std::ios::binary).write(head.data(), in.gcount());
	}
	write_text(dir_ + "/gazed.toml", "[tracker]\nlandmark_model = \"" + dir_ + "/truncated.dat\"\n");
	const CommandResult r = run_command(kGazed + " --config " + dir_ + "/gazed.toml --camera replay:" + kReplay);
	EXPECT_EQ(r.exit_code, 4) << r.err;
	EXPECT_NE(r.err.find("truncated.dat"), std::string::npos) << r.err;
}

TEST_F(DaemonCli, MissingModelIsAModelError)
{
	write_text(dir_ + "/gazed.toml", "[tracker]\nlandmark_model = \"" + dir_ + "/none.dat\"\n");
	const CommandResult r = run_command(kGazed + " --config " + dir_ + "/gazed.toml --camera replay:" + kReplay);
	EXPECT_EQ(r.exit_code, 4) << r.err;
	EXPECT_NE(r.err.find("none.dat"), std::string::npos) << r.err;
}

TEST_F(DaemonCli, BadConfigNamesFileLineAndKey)
{
	write_text(dir_ + "/gazed.toml", "[camera]\nsource = \"auto\"\nframerate = 30\n");
	const CommandResult r = run_command(kGazed + " --config " + dir_ + "/gazed.toml");
	EXPECT_EQ(r.exit_code, 3) << r.err;
	EXPECT_NE(r.err.find(dir_ + "/gazed.toml:3"), std::string::npos) << r.err;
	EXPECT_NE(r.err.find("camera.framerate"), std::string::npos) << r.err;
}

TEST_F(DaemonCli, BadCommandLineIsAUsageError)
{
	EXPECT_EQ(run_command(kGazed + " --frobnicate").exit_code, 2);
	EXPECT_EQ(run_command(kGazed + " --frames -3").exit_code, 2);
	EXPECT_EQ(run_command(kGazed + " --frames").exit_code, 2);
	const CommandResult r = run_command(kGazed + " --camera nosuch:thing");
	EXPECT_EQ(r.exit_code, 5) << r.err;
	EXPECT_NE(r.err.find("nosuch:thing"), std::string::npos) << r.err;
}

TEST_F(DaemonCli, UnwritableResultsIsAnOutputError)
{
	const CommandResult r = run_command(kGazed + " --camera replay:" + kReplay +
					    " --results /nonexistent-dir/r.jsonl");
	EXPECT_EQ(r.exit_code, 6) << r.err;
	EXPECT_NE(r.err.find("/nonexistent-dir/r.jsonl"), std::string::npos) << r.err;
}

TEST_F(DaemonCli, SigtermStopsCleanlyAndSighupReloads)
{
	const std::string config = dir_ + "/gazed.toml", err = dir_ + "/err.txt";
	write_text(config, "[daemon]\nlog_level = \"info\"\n");
	const std::string pid_file = dir_ + "/pid";
	// A looping replay never ends by itself.
	const std::string command = kGazed + " --config " + config + " --camera replay:" + kReplay +
				    " --loop --realtime --results " + dir_ + "/r.jsonl 2>" + err +
				    " & echo $! > " + pid_file + "; wait $!; echo $? > " + dir_ + "/rc";
	std::thread runner([&] { std::system(("bash -c '" + command + "'").c_str()); });

	auto wait_for = [&](auto predicate) {
		for (int i = 0; i < 600 && !predicate(); ++i)
			std::this_thread::sleep_for(std::chrono::milliseconds(50));
		return predicate();
	};
	ASSERT_TRUE(wait_for([&] { return !read_file(dir_ + "/r.jsonl").empty(); }));
	const pid_t pid = std::stoi(read_file(pid_file));

	write_text(config, "[daemon]\nlog_level = \"info\"\n[tracker]\nmin_fit_quality = 0.4\n");
	::kill(pid, SIGHUP);
	EXPECT_TRUE(wait_for([&] { return read_file(err).find("reloaded") != std::string::npos; }))
		<< read_file(err);

	write_text(config, "[daemon]\nlog_level = \"info\"\nbogus = 1\n");
	::kill(pid, SIGHUP);
	EXPECT_TRUE(wait_for([&] { return read_file(err).find("reload refused") != std::string::npos; }))
		<< read_file(err);
	EXPECT_NE(read_file(err).find("daemon.bogus"), std::string::npos) << read_file(err);

	::kill(pid, SIGTERM);
	runner.join();
	EXPECT_EQ(read_file(dir_ + "/rc"), "0\n") << read_file(err);
	EXPECT_NE(read_file(err).find("summary:"), std::string::npos);
}

// --help names every section the parser knows (its own list, from the error
// for a key outside any section), and --check-config checks without running.
TEST_F(DaemonCli, HelpListsEveryConfigSectionAndCheckConfigChecks)
{
	write_text(dir_ + "/bad.toml", "stray = 1\n");
	CommandResult r = run_command(kGazed + " --config " + dir_ + "/bad.toml --check-config");
	EXPECT_EQ(r.exit_code, 3) << r.err;
	const std::string marker = "known sections: ";
	const std::size_t at = r.err.find(marker);
	ASSERT_NE(at, std::string::npos) << r.err;
	std::string list = r.err.substr(at + marker.size());
	list = list.substr(0, list.find('\n'));
	const CommandResult help = run_command(kGazed + " --help");
	EXPECT_EQ(help.exit_code, 0);
	int sections = 0;
	for (std::size_t from = 0; from < list.size();) {
		std::size_t to = list.find(", ", from);
		if (to == std::string::npos)
			to = list.size();
		const std::string name = list.substr(from, to - from);
		EXPECT_NE(help.out.find("[" + name + "]"), std::string::npos) << name << " in\n" << help.out;
		++sections;
		from = to + 2;
	}
	EXPECT_GE(sections, 15);
	EXPECT_NE(help.out.find("--check-config"), std::string::npos);

	write_text(dir_ + "/good.toml", "[blink]\nenabled = true\nhold_ms = 300\n");
	r = run_command(kGazed + " --config " + dir_ + "/good.toml --check-config");
	EXPECT_EQ(r.exit_code, 0) << r.err;
	EXPECT_NE(r.out.find("ok"), std::string::npos) << r.out;
	write_text(dir_ + "/range.toml", "[attention]\nmin_look_ms = -1\n");
	r = run_command(kGazed + " --config " + dir_ + "/range.toml --check-config");
	EXPECT_EQ(r.exit_code, 3);
	EXPECT_NE(r.err.find(dir_ + "/range.toml:2: key 'attention.min_look_ms'"), std::string::npos)
		<< r.err;
#if GAZED_WITH_MQTT
	// The [mqtt] files are checked too: a CA file that is no certificate.
	write_text(dir_ + "/ca.pem", "-----BEGIN PRIVATE KEY-----\n");
	write_text(dir_ + "/mqtt.toml", "[mqtt]\nenabled = true\ntls_ca_file = \"" + dir_ + "/ca.pem\"\n");
	r = run_command(kGazed + " --config " + dir_ + "/mqtt.toml --check-config");
	EXPECT_EQ(r.exit_code, 3) << r.err;
	EXPECT_NE(r.err.find(dir_ + "/mqtt.toml: mqtt.tls_ca_file '" + dir_ + "/ca.pem': no PEM"),
		  std::string::npos)
		<< r.err;
	// A certificate cut short is an error; one that has expired is a
	// warning (the daemon starts with it, its other outputs work).
	write_text(dir_ + "/ca.pem", "-----BEGIN CERTIFICATE-----\nMIIBfzCCASWgAwIBAgIU\n");
	r = run_command(kGazed + " --config " + dir_ + "/mqtt.toml --check-config");
	EXPECT_EQ(r.exit_code, 3) << r.err;
	EXPECT_NE(r.err.find("mqtt.tls_ca_file '" + dir_ + "/ca.pem': certificate 1: no END line"),
		  std::string::npos)
		<< r.err;
	if (run_command("command -v openssl").exit_code == 0) {
		const CommandResult made = run_command(
			"(cd " + dir_ + " && openssl req -newkey ec -pkeyopt ec_paramgen_curve:prime256v1"
			" -nodes -keyout ca.key -out ca.csr -subj /CN=gazed-expired-ca"
			" && openssl x509 -req -in ca.csr -key ca.key -days -1 -out ca.pem)");
		ASSERT_EQ(made.exit_code, 0) << made.err;
		r = run_command(kGazed + " --config " + dir_ + "/mqtt.toml --check-config");
		EXPECT_EQ(r.exit_code, 0) << r.err;
		EXPECT_NE(r.err.find("gazed: warning: mqtt.tls_ca_file '" + dir_ + "/ca.pem': expired on "),
			  std::string::npos)
			<< r.err;
		EXPECT_NE(r.out.find("ok"), std::string::npos) << r.out;
	}
	// Secrets others can read: warned of, not refused.
	write_text(dir_ + "/password", "secret\n");
	ASSERT_EQ(::chmod((dir_ + "/password").c_str(), 0644), 0);
	write_text(dir_ + "/secret.toml", "[mqtt]\nenabled = true\nusername = \"kiosk\"\npassword_file = \"" +
						  dir_ + "/password\"\n");
	r = run_command(kGazed + " --config " + dir_ + "/secret.toml --check-config");
	EXPECT_EQ(r.exit_code, 0) << r.err;
	EXPECT_NE(r.err.find("gazed: warning: mqtt.password_file '" + dir_ +
			     "/password': mode 0644 lets the group or others read this secret"),
		  std::string::npos)
		<< r.err;
	ASSERT_EQ(::chmod((dir_ + "/password").c_str(), 0600), 0);
	r = run_command(kGazed + " --config " + dir_ + "/secret.toml --check-config");
	EXPECT_EQ(r.exit_code, 0) << r.err;
	EXPECT_EQ(r.err.find("warning"), std::string::npos) << r.err;
	write_text(dir_ + "/inline.toml", "[mqtt]\nenabled = true\nusername = \"kiosk\"\npassword = \"secret\"\n");
	ASSERT_EQ(::chmod((dir_ + "/inline.toml").c_str(), 0644), 0);
	r = run_command(kGazed + " --config " + dir_ + "/inline.toml --check-config");
	EXPECT_EQ(r.exit_code, 0) << r.err;
	EXPECT_NE(r.err.find("gazed: warning: mqtt.password is written in " + dir_ +
			     "/inline.toml, which the group or others can read"),
		  std::string::npos)
		<< r.err;
	ASSERT_EQ(::chmod((dir_ + "/inline.toml").c_str(), 0600), 0);
	r = run_command(kGazed + " --config " + dir_ + "/inline.toml --check-config");
	EXPECT_EQ(r.err.find("warning"), std::string::npos) << r.err;
	// The same password in the start profile's file: that file is named.
	ASSERT_EQ(::mkdir((dir_ + "/profiles").c_str(), 0700), 0);
	write_text(dir_ + "/profiled.toml", "[mqtt]\nenabled = true\nusername = \"kiosk\"\n[profiles]\ndir = \"" +
						    dir_ + "/profiles\"\nactive = \"kiosk\"\n");
	write_text(dir_ + "/profiles/kiosk.toml", "[mqtt]\npassword = \"secret\"\n");
	ASSERT_EQ(::chmod((dir_ + "/profiles/kiosk.toml").c_str(), 0644), 0);
	r = run_command(kGazed + " --config " + dir_ + "/profiled.toml --check-config");
	EXPECT_EQ(r.exit_code, 0) << r.err;
	EXPECT_NE(r.err.find("gazed: warning: mqtt.password is written in " + dir_ +
			     "/profiles/kiosk.toml, which the group or others can read"),
		  std::string::npos)
		<< r.err;
	ASSERT_EQ(::chmod((dir_ + "/profiles/kiosk.toml").c_str(), 0600), 0);
	r = run_command(kGazed + " --config " + dir_ + "/profiled.toml --check-config");
	EXPECT_EQ(r.exit_code, 0) << r.err;
	EXPECT_EQ(r.err.find("warning"), std::string::npos) << r.err;
#endif
}
