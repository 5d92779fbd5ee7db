// The control socket's server: socket file handling (mode, group, stale and
// foreign files, missing directory), bad clients, the hand-over of commands
// to the loop, and no allocation on the loop side while clients talk.
#include <atomic>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <string>
#include <thread>

#include <grp.h>
#include <poll.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <unistd.h>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "daemon/config.h"
#include "daemon/control_session.h"
#include "daemon/control_socket.h"
#include "daemon/daemon.h"
#include "daemon/gpio_output.h"
#include "daemon/hid_output.h"
#include "tests/support/alloc_counter.h"
#include "tests/support/control_client.h"
#include "tests/support/run_command.h"

using namespace gazed::daemon;

namespace {

int connect_to(const std::string &path)
{
	return gazed::test::connect_control_socket(path);
}

// Sends bytes as they are; returns the reply up to the connection's end.
std::string talk(const std::string &path, const std::string &bytes, int timeout_ms = 5000)
{
	return gazed::test::control_exchange(path, bytes, timeout_ms);
}

nlohmann::json reply_json(const std::string &reply)
{
	EXPECT_FALSE(reply.empty());
	EXPECT_EQ(reply.back(), '\n') << reply;
	return nlohmann::json::parse(reply, nullptr, false);
}

class ControlSocket : public ::testing::Test {
protected:
	void SetUp() override
	{
		dir_ = gazed::test::make_temp_dir();
		config_.socket = dir_ + "/control.sock";
	}
	void TearDown() override
	{
		server_.close();
		std::filesystem::remove_all(dir_);
	}
	std::string dir_;
	ControlConfig config_;
	ControlServer server_;
};

} // namespace

TEST_F(ControlSocket, ModeAndGroupAreAppliedAndTheFileRemovedAtClose)
{
	config_.mode = 0640;
	const group *own = getgrgid(getgid());
	ASSERT_NE(own, nullptr);
	config_.group = own->gr_name;
	std::string error;
	ASSERT_TRUE(server_.open(config_, error)) << error;
	struct stat st;
	ASSERT_EQ(::stat(config_.socket.c_str(), &st), 0);
	EXPECT_TRUE(S_ISSOCK(st.st_mode));
	EXPECT_EQ(st.st_mode & 07777, 0640u);
	EXPECT_EQ(st.st_gid, own->gr_gid);
	server_.close();
	EXPECT_FALSE(std::filesystem::exists(config_.socket));
}

TEST_F(ControlSocket, BadPathsAreClearErrors)
{
	std::string error;
	config_.socket = dir_ + "/missing/control.sock";
	EXPECT_FALSE(server_.open(config_, error));
	EXPECT_NE(error.find(dir_ + "/missing does not exist"), std::string::npos) << error;
	if (getuid() != 0) {
		std::filesystem::create_directory(dir_ + "/ro");
		::chmod((dir_ + "/ro").c_str(), 0555);
		config_.socket = dir_ + "/ro/control.sock";
		EXPECT_FALSE(server_.open(config_, error));
		EXPECT_NE(error.find("is not writable"), std::string::npos) << error;
		::chmod((dir_ + "/ro").c_str(), 0755);
	}
	config_.socket = dir_ + "/plain-file";
	std::ofstream(config_.socket) << "keep me";
	EXPECT_FALSE(server_.open(config_, error));
	EXPECT_NE(error.find("is not a socket; not replacing it"), std::string::npos) << error;
	EXPECT_EQ(gazed::test::read_file(config_.socket), "keep me");
	config_.socket = dir_ + "/c.sock";
	config_.group = "gazed-no-such-group";
	EXPECT_FALSE(server_.open(config_, error));
	EXPECT_NE(error.find("group \"gazed-no-such-group\" does not exist"), std::string::npos) << error;
}

TEST_F(ControlSocket, AStaleSocketIsReplacedALiveOneIsNot)
{
	// A socket file nobody listens on, as a crashed gazed leaves it.
	{
		const int fd = ::socket(AF_UNIX, SOCK_STREAM, 0);
		sockaddr_un address = {};
		address.sun_family = AF_UNIX;
		std::snprintf(address.sun_path, sizeof(address.sun_path), "%s", config_.socket.c_str());
		ASSERT_EQ(::bind(fd, reinterpret_cast<sockaddr *>(&address), sizeof(address)), 0);
		::close(fd);
	}
	ASSERT_TRUE(std::filesystem::exists(config_.socket));
	std::string error;
	ASSERT_TRUE(server_.open(config_, error)) << error;
	EXPECT_TRUE(reply_json(talk(config_.socket, "status\n"))["ok"].get<bool>());
	ControlServer second;
	EXPECT_FALSE(second.open(config_, error));
	EXPECT_NE(error.find("another process is listening"), std::string::npos) << error;
	// The first one still serves.
	EXPECT_TRUE(reply_json(talk(config_.socket, "status\n"))["ok"].get<bool>());
}

TEST_F(ControlSocket, GarbageGetsAnErrorAndTheServerGoesOn)
{
	std::string error;
	ASSERT_TRUE(server_.open(config_, error)) << error;
	auto bad = reply_json(talk(config_.socket, "launch missiles\n"));
	EXPECT_FALSE(bad["ok"].get<bool>());
	EXPECT_NE(bad["error"].get<std::string>().find("unknown command \"launch\""), std::string::npos);
	bad = reply_json(talk(config_.socket, std::string("\xff\x01\x02garbage\n", 11)));
	EXPECT_FALSE(bad["ok"].get<bool>());
	bad = reply_json(talk(config_.socket, std::string(3000, 'x')));
	EXPECT_FALSE(bad["ok"].get<bool>());
	EXPECT_NE(bad["error"].get<std::string>().find("longer than"), std::string::npos);
	// Half a line, then gone: nobody to answer, nothing stuck.
	EXPECT_EQ(talk(config_.socket, "stat", 100).size(), 0u);
	{
		const int fd = connect_to(config_.socket);
		::send(fd, "sta", 3, MSG_NOSIGNAL);
		::close(fd);
	}
	// A client that says nothing is timed out.
	const auto start = std::chrono::steady_clock::now();
	bad = reply_json(talk(config_.socket, "", 5000));
	EXPECT_FALSE(bad["ok"].get<bool>());
	EXPECT_LT(std::chrono::steady_clock::now() - start, std::chrono::seconds(4));
	const auto good = reply_json(talk(config_.socket, "status\n"));
	EXPECT_TRUE(good["ok"].get<bool>());
	EXPECT_GE(server_.bad_requests(), 5u);
}

TEST_F(ControlSocket, CommandsAreHandedToTheLoopAndAnswered)
{
	std::string error;
	server_.set_loop_timeout_ms(3000);
	ASSERT_TRUE(server_.open(config_, error)) << error;
	std::atomic<bool> stop{ false };
	std::string seen;
	std::thread loop([&] {
		while (!stop) {
			ControlRequest request;
			if (server_.pending() && server_.take(request)) {
				seen = request.argument;
				server_.answer("{\"ok\":true,\"command\":\"profile\",\"profile\":\"" +
					       request.argument + "\"}");
			}
			std::this_thread::sleep_for(std::chrono::milliseconds(5));
		}
	});
	const auto reply = reply_json(talk(config_.socket, "profile anna\n"));
	stop = true;
	loop.join();
	EXPECT_TRUE(reply["ok"].get<bool>());
	EXPECT_EQ(reply["profile"].get<std::string>(), "anna");
	EXPECT_EQ(seen, "anna");
	EXPECT_FALSE(server_.pending());
}

TEST_F(ControlSocket, ALoopThatDoesNotTakeTheCommandGetsItWithdrawn)
{
	std::string error;
	server_.set_loop_timeout_ms(300);
	ASSERT_TRUE(server_.open(config_, error)) << error;
	const auto reply = reply_json(talk(config_.socket, "reload\n"));
	EXPECT_FALSE(reply["ok"].get<bool>());
	EXPECT_NE(reply["error"].get<std::string>().find("did not take the command"), std::string::npos);
	EXPECT_FALSE(server_.pending());
	ControlRequest request;
	EXPECT_FALSE(server_.take(request));
}

TEST_F(ControlSocket, TheLoopSideAllocatesNothingWhileClientsAskForStatus)
{
	std::string error;
	ASSERT_TRUE(server_.open(config_, error)) << error;
	std::atomic<bool> stop{ false };
	std::atomic<int> answered{ 0 };
	std::thread client([&] {
		while (!stop)
			if (talk(config_.socket, "status\n").find("\"ok\":true") != std::string::npos)
				++answered;
	});
	ControlStatus status;
	std::uint64_t allocations = 0;
	const auto end = std::chrono::steady_clock::now() + std::chrono::milliseconds(500);
	std::uint64_t frames = 0;
	while (std::chrono::steady_clock::now() < end || answered < 5) {
		{
			gazed::test::AllocationScope scope;
			status.frames = ++frames;
			server_.publish(status);
			EXPECT_FALSE(server_.pending());
			allocations += scope.count();
		}
		std::this_thread::sleep_for(std::chrono::microseconds(200));
	}
	stop = true;
	client.join();
	EXPECT_GE(answered.load(), 5);
	EXPECT_EQ(allocations, 0u);
	const auto last = reply_json(talk(config_.socket, "status\n"));
	EXPECT_EQ(last["frames"].get<std::uint64_t>(), frames);
}

// The loop's per-frame calls of the daemon's session (after_frame, poll) with
// the socket open and a client asking for status all along.
TEST_F(ControlSocket, TheSessionsPerFrameCallsAllocateNothing)
{
	Config config;
	config.control.socket = config_.socket;
	config.control.socket_set = true;
	ControlSession session;
	std::string error;
	ASSERT_TRUE(session.open(config, "replay:test", false, 64, 48, 30.0, error)) << error;
	std::atomic<bool> stop{ false };
	std::atomic<int> answered{ 0 };
	std::atomic<std::uint64_t> last_frames{ 0 };
	std::thread client([&] {
		while (!stop) {
			const auto reply = nlohmann::json::parse(talk(config_.socket, "status\n"), nullptr, false);
			if (reply.is_object() && reply.value("ok", false)) {
				++answered;
				last_frames = reply["frames"].get<std::uint64_t>();
			}
		}
	});
	std::vector<std::uint8_t> pixels(64 * 48, 128);
	gazed::hal::FrameView frame;
	frame.data = pixels.data();
	frame.bytes = pixels.size();
	frame.width = 64;
	frame.height = 48;
	frame.stride = 64;
	gazed::algo::FrameResult result;
	result.face = true;
	result.state = gazed::algo::TrackState::Tracked;
	result.attention.enabled = true;
	result.attention.looking = result.attention.active = true;
	result.attention.look = 3;
	result.people.valid = true;
	result.people.faces = 3;
	result.people.others = 2;
	result.people.others_looking = 1;
	RunSummary summary;
	HidOutput hid;
	GpioOutputs gpio;
	MqttStats mqtt;
	mqtt.queued = 12;
	mqtt.acknowledged = 4;
	mqtt.buffered = 8;
	mqtt.connect_failures = 3;
	std::snprintf(mqtt.last_error, sizeof(mqtt.last_error), "cannot connect: Connection refused");
	mqtt.tls_expires = 1798761600;   // 2027-01-01 00:00:00 UTC
	std::uint64_t allocations = 0;
	const auto end = std::chrono::steady_clock::now() + std::chrono::milliseconds(1300);
	while (std::chrono::steady_clock::now() < end || answered < 5) {
		{
			gazed::test::AllocationScope scope;
			session.poll();
			session.set_mqtt(mqtt);
			session.after_frame(frame, result, 1.5, summary, hid, gpio, 0);
			allocations += scope.count();
		}
		++summary.frames;
		std::this_thread::sleep_for(std::chrono::milliseconds(1));
	}
	stop = true;
	client.join();
	EXPECT_GE(answered.load(), 5);
	EXPECT_GT(last_frames.load(), 0u);
	EXPECT_EQ(allocations, 0u) << "over " << summary.frames << " frames";
	const auto status = reply_json(talk(config_.socket, "status\n"));
	EXPECT_EQ(status["frames"].get<std::uint64_t>(), summary.frames);
	EXPECT_GT(status["fps"].get<double>(), 10.0);
	EXPECT_NEAR(status["latency_ms"]["process_mean"].get<double>(), 1.5, 1e-6);
	EXPECT_EQ(status["tracking"]["state"].get<std::string>(), "tracked");
	EXPECT_TRUE(status["attention"]["active"].get<bool>());
	EXPECT_EQ(status["attention"]["looks"].get<std::uint64_t>(), 3u);
	EXPECT_EQ(status["attention"]["people_in_view"].get<int>(), 3);
	EXPECT_EQ(status["attention"]["people_looking"].get<int>(), 2);   // the tracked face and one other
	EXPECT_TRUE(status["mqtt"]["enabled"].get<bool>());
	EXPECT_FALSE(status["mqtt"]["connected"].get<bool>());
	EXPECT_EQ(status["mqtt"]["buffered"].get<std::uint64_t>(), 8u);
	EXPECT_EQ(status["mqtt"]["connect_failures"].get<std::uint64_t>(), 3u);
	EXPECT_EQ(status["mqtt"]["last_error"].get<std::string>(), "cannot connect: Connection refused");
	EXPECT_EQ(status["mqtt"]["tls_expires"].get<std::string>(), "2027-01-01T00:00:00Z");
	session.close();
	EXPECT_FALSE(std::filesystem::exists(config_.socket));
}

// Loop commands through the session: record refused unless allowed, the
// calibrate hook (absent: "not available"; present: called with its args).
TEST_F(ControlSocket, SessionRefusesRecordUnlessAllowedAndCallsTheCalibrateHook)
{
	Config config;
	config.control.socket = config_.socket;
	config.control.socket_set = true;
	config.control.allow_record = false;
	config.control.record_dir = dir_;
	ControlSession session;
	std::string error;
	ASSERT_TRUE(session.open(config, "replay:test", false, 64, 48, 30.0, error)) << error;
	std::atomic<bool> stop{ false };
	std::thread loop([&] {
		while (!stop) {
			session.poll();
			std::this_thread::sleep_for(std::chrono::milliseconds(2));
		}
	});
	auto reply = reply_json(talk(config_.socket, "record 1\n"));
	EXPECT_FALSE(reply["ok"].get<bool>());
	EXPECT_NE(reply["error"].get<std::string>().find("allow_record = false"), std::string::npos)
		<< reply.dump();
	reply = reply_json(talk(config_.socket, "calibrate\n"));
	EXPECT_FALSE(reply["ok"].get<bool>());
	EXPECT_EQ(reply["error"].get<std::string>(), "calibration not available in this build/config");
	stop = true;
	loop.join();

	std::string seen_args;
	session.set_calibrate_handler([&](const std::string &args, std::string &message) {
		seen_args = args;
		message = "calibration started: look at the 9 points";
		return true;
	});
	CalibrationStatus calibration;
	std::snprintf(calibration.state, sizeof(calibration.state), "%s", "running");
	calibration.residual_px = 12.5;
	calibration.head_compensated = true;
	session.set_calibration(calibration);
	stop = false;
	std::thread loop2([&] {
		while (!stop) {
			session.poll();
			std::this_thread::sleep_for(std::chrono::milliseconds(2));
		}
	});
	reply = reply_json(talk(config_.socket, "calibrate 9 points\n"));
	stop = true;
	loop2.join();
	EXPECT_TRUE(reply["ok"].get<bool>()) << reply.dump();
	EXPECT_EQ(reply["message"].get<std::string>(), "calibration started: look at the 9 points");
	EXPECT_EQ(seen_args, "9 points");
	const auto status = reply_json(talk(config_.socket, "status\n"));
	EXPECT_EQ(status["calibration"]["state"].get<std::string>(), "running");
	EXPECT_NEAR(status["calibration"]["residual_px"].get<double>(), 12.5, 1e-9);
	EXPECT_TRUE(status["calibration"]["residual_deg"].is_null());
	EXPECT_TRUE(status["calibration"]["head_compensated"].get<bool>());
}
