// The libcamera backend on a machine without a camera (the build host): spec
// parsing, and configure() errors that name what is missing, through the
// real gazed-libcamera-helper process. Capture, a killed helper and an
// unplug are tested against vimc in the kernel lab
// (kernel_lab_libcamera_vimc, kernel_lab_libcamera_unplug).
#include <gtest/gtest.h>

#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <memory>
#include <string>
#include <vector>

#include <sys/stat.h>
#include <unistd.h>

#include "hal/camera.h"

#if GAZED_WITH_LIBCAMERA
#include "hal/libcamera/libcamera_camera.h"
#include "hal/libcamera/libcamera_process_camera.h"
#endif

namespace {

using gazed::hal::CameraConfig;
using gazed::hal::create_camera;

#if GAZED_WITH_LIBCAMERA

using gazed::hal::LibcameraOptions;
using gazed::hal::parse_libcamera_argument;

// The host lists no camera; where it does, the "no camera" checks cannot run.
bool host_has_cameras()
{
	std::vector<std::string> ids;
	std::string error;
	EXPECT_TRUE(gazed::hal::list_libcamera_cameras(ids, error)) << error;
	for (const std::string &id : ids)
		std::printf("libcamera lists '%s' here\n", id.c_str());
	return !ids.empty();
}

TEST(LibcameraErrors, SpecsParse)
{
	LibcameraOptions options;
	std::string error;
	ASSERT_TRUE(parse_libcamera_argument("", options, error)) << error;
	EXPECT_TRUE(options.camera_id.empty());
	EXPECT_FALSE(options.raw);
	ASSERT_TRUE(parse_libcamera_argument("platform/vimc.0 Sensor B", options, error)) << error;
	EXPECT_EQ(options.camera_id, "platform/vimc.0 Sensor B");
	ASSERT_TRUE(parse_libcamera_argument("\\_SB_.PCI0-1.0-046d:0825?role=raw", options, error))
		<< error;
	EXPECT_EQ(options.camera_id, "\\_SB_.PCI0-1.0-046d:0825");
	EXPECT_TRUE(options.raw);
	ASSERT_TRUE(parse_libcamera_argument("?role=viewfinder", options, error)) << error;
	EXPECT_TRUE(options.camera_id.empty());
	EXPECT_FALSE(options.raw);
}

TEST(LibcameraErrors, BadOptionsAreNamed)
{
	std::string error;
	EXPECT_EQ(create_camera("libcamera:?role=still", error), nullptr);
	EXPECT_NE(error.find("role 'still'"), std::string::npos) << error;
	EXPECT_EQ(create_camera("libcamera:x?fps=30", error), nullptr);
	EXPECT_NE(error.find("unknown option 'fps'"), std::string::npos) << error;
	EXPECT_NE(error.find("'libcamera:x?fps=30'"), std::string::npos) << error;
}

TEST(LibcameraErrors, BackendListNamesLibcamera)
{
	std::string error;
	EXPECT_EQ(create_camera("nosuch:x", error), nullptr);
	EXPECT_NE(error.find("libcamera:"), std::string::npos) << error;
}

TEST(LibcameraErrors, NoCameraIsNamed)
{
	if (host_has_cameras())
		GTEST_SKIP() << "this machine has a libcamera camera";
	std::string error;
	std::unique_ptr<gazed::hal::Camera> camera = create_camera("libcamera:", error);
	ASSERT_NE(camera, nullptr) << error;
	EXPECT_TRUE(camera->live());
	EXPECT_FALSE(camera->configure(CameraConfig{}));
	EXPECT_NE(camera->last_error().find("lists no camera"), std::string::npos)
		<< camera->last_error();
	EXPECT_NE(camera->last_error().find("udev"), std::string::npos) << camera->last_error();
	EXPECT_FALSE(camera->start());
	EXPECT_NE(camera->last_error().find("before a successful configure()"), std::string::npos)
		<< camera->last_error();
	// Not back: reopen() fails the same way, and again.
	EXPECT_FALSE(camera->reopen());
	EXPECT_FALSE(camera->reopen());
	EXPECT_NE(camera->last_error().find("lists no camera"), std::string::npos);
}

TEST(LibcameraErrors, UnknownIdIsNamed)
{
	if (host_has_cameras())
		GTEST_SKIP() << "this machine has a libcamera camera";
	std::string error;
	std::unique_ptr<gazed::hal::Camera> camera =
		create_camera("libcamera:platform/nothing.0 Sensor Z", error);
	ASSERT_NE(camera, nullptr) << error;
	EXPECT_FALSE(camera->configure(CameraConfig{}));
	EXPECT_NE(camera->last_error().find("no camera 'platform/nothing.0 Sensor Z'"),
		  std::string::npos)
		<< camera->last_error();
	EXPECT_NE(camera->last_error().find("libcamera lists none"), std::string::npos)
		<< camera->last_error();
}

TEST(LibcameraErrors, BadConfigIsNamedBeforeLibcameraIsAsked)
{
	std::string error;
	std::unique_ptr<gazed::hal::Camera> camera = create_camera("libcamera:", error);
	ASSERT_NE(camera, nullptr) << error;
	CameraConfig config;
	config.width = 640;
	EXPECT_FALSE(camera->configure(config));
	EXPECT_NE(camera->last_error().find("set both width and height"), std::string::npos)
		<< camera->last_error();
	config = CameraConfig{};
	config.buffer_count = 0;
	EXPECT_FALSE(camera->configure(config));
	EXPECT_NE(camera->last_error().find("buffer_count 0"), std::string::npos)
		<< camera->last_error();
}

// libcamera aborts the process on a second CameraManager: in-process
// instances (what the helper runs) share one.
TEST(LibcameraErrors, TwoInProcessInstancesShareTheCameraManager)
{
	std::string error;
	auto first = std::make_unique<gazed::hal::LibcameraCamera>(LibcameraOptions{});
	auto second = std::make_unique<gazed::hal::LibcameraCamera>(LibcameraOptions{});
	std::vector<std::string> ids;
	ASSERT_TRUE(gazed::hal::list_libcamera_cameras(ids, error)) << error;
	const bool expect_ok = !ids.empty();
	EXPECT_EQ(first->configure(CameraConfig{}), expect_ok) << first->last_error();
	EXPECT_EQ(second->configure(CameraConfig{}), false);  // first holds it, or none
	first.reset();
	EXPECT_EQ(second->reopen(), expect_ok) << second->last_error();
}

// Each "libcamera:" camera runs its own helper; the second cannot have the
// camera the first holds (or there is none).
TEST(LibcameraErrors, TwoCamerasRunTwoHelpers)
{
	std::string error;
	std::unique_ptr<gazed::hal::Camera> first = create_camera("libcamera:", error);
	std::unique_ptr<gazed::hal::Camera> second = create_camera("libcamera:", error);
	ASSERT_NE(first, nullptr);
	ASSERT_NE(second, nullptr);
	std::vector<std::string> ids;
	ASSERT_TRUE(gazed::hal::list_libcamera_cameras(ids, error)) << error;
	const bool expect_ok = !ids.empty();
	EXPECT_EQ(first->configure(CameraConfig{}), expect_ok) << first->last_error();
	EXPECT_FALSE(second->configure(CameraConfig{}));
	auto *process = dynamic_cast<gazed::hal::LibcameraProcessCamera *>(second.get());
	ASSERT_NE(process, nullptr);
	EXPECT_EQ(process->helpers_started(), 1);
	EXPECT_EQ(process->helper_pid(), 0);  // it exited after saying why
	first.reset();
	EXPECT_EQ(second->reopen(), expect_ok) << second->last_error();
	EXPECT_EQ(process->helpers_started(), 2);
}

// GAZED_LIBCAMERA_HELPER set (empty: unset) for one test. ctest sets it in a
// cross build, to a wrapper that runs the helper through the emulator.
struct HelperOverride {
	explicit HelperOverride(const std::string &path)
	{
		if (const char *before = std::getenv("GAZED_LIBCAMERA_HELPER"))
			saved = before;
		if (path.empty())
			::unsetenv("GAZED_LIBCAMERA_HELPER");
		else
			::setenv("GAZED_LIBCAMERA_HELPER", path.c_str(), 1);
	}
	~HelperOverride()
	{
		if (saved.empty())
			::unsetenv("GAZED_LIBCAMERA_HELPER");
		else
			::setenv("GAZED_LIBCAMERA_HELPER", saved.c_str(), 1);
	}
	std::string saved;
};

// Run from the build tree, the backend finds the build tree's helper.
TEST(LibcameraErrors, HelperIsFoundInTheBuildTree)
{
	HelperOverride helper("");
	std::string error;
	const std::string path = gazed::hal::LibcameraProcessCamera::helper_path(error);
	ASSERT_FALSE(path.empty()) << error;
	EXPECT_EQ(path, GAZED_BINARY_DIR "/hal/gazed-libcamera-helper");
	EXPECT_EQ(::access(path.c_str(), X_OK), 0) << path;
}

// A stand-in helper: a shell script (gazed runs it with its socket on fd 3)
// that GAZED_LIBCAMERA_HELPER names while alive.
struct ScriptHelper {
	ScriptHelper(const std::string &name, const std::string &body)
		: path(::testing::TempDir() + name)
	{
		std::ofstream(path) << "#!/bin/sh\n" << body;
		EXPECT_EQ(::chmod(path.c_str(), 0755), 0);
		helper = std::make_unique<HelperOverride>(path);
	}
	~ScriptHelper() { ::unlink(path.c_str()); }
	std::string path;
	std::unique_ptr<HelperOverride> helper;
};

// The camera of "libcamera:" with whatever helper is named; false from
// configure() is expected.
std::unique_ptr<gazed::hal::Camera> configure_failing()
{
	std::string error;
	std::unique_ptr<gazed::hal::Camera> camera = create_camera("libcamera:", error);
	EXPECT_NE(camera, nullptr) << error;
	if (camera)
		EXPECT_FALSE(camera->configure(CameraConfig{}));
	return camera;
}

TEST(LibcameraErrors, MissingHelperIsNamed)
{
	HelperOverride helper("/nonexistent/gazed-libcamera-helper");
	std::unique_ptr<gazed::hal::Camera> camera = configure_failing();
	ASSERT_NE(camera, nullptr);
	EXPECT_NE(camera->last_error().find("GAZED_LIBCAMERA_HELPER='/nonexistent/"
					    "gazed-libcamera-helper' is not an executable file"),
		  std::string::npos)
		<< camera->last_error();
	EXPECT_FALSE(camera->reopen());
}

// A helper that ends without answering: how it ended is in the error.
TEST(LibcameraErrors, HelperThatDiesIsNamed)
{
	ScriptHelper script("gazed-helper-dies.sh", "kill -9 $$\n");
	std::unique_ptr<gazed::hal::Camera> camera = configure_failing();
	ASSERT_NE(camera, nullptr);
	EXPECT_NE(camera->last_error().find("gazed-libcamera-helper was killed by signal 9"),
		  std::string::npos)
		<< camera->last_error();
	EXPECT_FALSE(camera->start());
}

// A helper of another build (another protocol) is refused, saying so.
TEST(LibcameraErrors, HelperOfAnotherProtocolIsRefused)
{
	// Speaks nothing: writes a short packet on its socket and waits (as
	// itself: exec, so that killing it leaves no child behind).
	ScriptHelper script("gazed-helper-old.sh", "printf 'old' >&3\nexec sleep 5\n");
	std::unique_ptr<gazed::hal::Camera> camera = configure_failing();
	ASSERT_NE(camera, nullptr);
	EXPECT_NE(camera->last_error().find("a helper from another build?"), std::string::npos)
		<< camera->last_error();
	auto *process = dynamic_cast<gazed::hal::LibcameraProcessCamera *>(camera.get());
	ASSERT_NE(process, nullptr);
	EXPECT_EQ(process->helper_pid(), 0);  // killed, not left behind
}

#else

TEST(LibcameraErrors, BuiltWithoutLibcamera)
{
	std::string error;
	EXPECT_EQ(create_camera("libcamera:", error), nullptr);
	EXPECT_NE(error.find("unknown or not built"), std::string::npos) << error;
}

#endif

} // namespace
