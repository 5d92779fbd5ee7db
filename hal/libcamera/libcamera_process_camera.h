// The libcamera backend as gazed uses it ("libcamera:" specs): libcamera runs
// in a helper process, gazed-libcamera-helper, one per camera, that drives a
// LibcameraCamera (libcamera_camera.h: formats, sizes, timestamps, removal
// detection) and hands its Gray8 frames over through shared memory.
//
// Why a process: once a camera's device vanishes while it streams, libcamera
// 0.0.3 can neither stop it (an ASSERT aborts the process) nor destroy it
// (std::terminate), and while it is kept, binding the device again makes
// libcamera abort on the duplicated id. In gazed's own process that meant a
// restart of gazed; here reopen() kills the helper and starts a fresh one,
// which enumerates afresh, so an unplugged camera comes back.
//
// Lifecycle: configure() starts the helper, which configures the camera and
// passes back the stream and a memfd of buffer_count frame slots, mapped
// read-only here once. start()/stop() are commands to it. acquire() waits on
// the socket for one fixed-size frame message and hands out a view of its
// slot (no copy, no allocation); release() gives the slot back. The helper
// copies each frame once, from libcamera's buffer into a free slot.
//
// Failure: a helper that dies or closes its socket is acquire() Error naming
// how it ended (exit status or signal), as is the camera's own Error, which
// the helper forwards. reopen() replaces the helper: false, with the new
// helper's error, while the camera is not back. The helper dies with the
// thread that started it (PR_SET_PDEATHSIG), so configure() and reopen()
// belong on a thread that lives as long as the camera (gazed's main thread).
//
// The helper: $GAZED_LIBCAMERA_HELPER when set, else gazed-libcamera-helper
// beside the running program, else in ../libexec/gazed/ from it, else the
// build tree's (for programs run from it), else the one `cmake --install`
// puts in LIBEXECDIR/gazed.
//
// acquire() is for one thread; release() may come from another.
#pragma once

#include <cstdint>
#include <string>

#include <sys/types.h>

#include "hal/camera.h"
#include "hal/libcamera/libcamera_camera.h"

namespace gazed::hal {

namespace libcamera_helper {
enum class Command : std::uint32_t;
enum class Reply : std::uint32_t;
struct ReplyMessage;
} // namespace libcamera_helper

class LibcameraProcessCamera : public Camera {
public:
	explicit LibcameraProcessCamera(std::string argument);
	~LibcameraProcessCamera() override;

	LibcameraProcessCamera(const LibcameraProcessCamera &) = delete;
	LibcameraProcessCamera &operator=(const LibcameraProcessCamera &) = delete;

	bool configure(const CameraConfig &config) override;
	bool start() override;
	void stop() override;

	CaptureStatus acquire(FrameView &out, int timeout_ms) override;
	void release(const FrameView &frame) override;

	double frame_rate() const override { return fps_; }
	int width() const override { return width_; }
	int height() const override { return height_; }

	bool live() const override { return true; }
	bool reopen() override;

	std::uint64_t skipped_frames() const override { return skipped_; }
	const std::string &last_error() const override { return last_error_; }
	std::string describe() const override;

	// After configure(), as LibcameraCamera has them (in the helper).
	const std::string &camera_id() const { return id_; }
	const std::string &stream_format() const { return format_name_; }
	int stream_width() const { return stream_width_; }
	int stream_height() const { return stream_height_; }
	int buffer_count() const { return buffer_count_; }
	std::uint64_t dropped_frames() const { return dropped_; }
	std::uint64_t driver_timestamped() const { return driver_timestamped_; }
	std::uint64_t completion_timestamped() const { return completion_timestamped_; }
	// The helper's process id (0: none running) and how many were started.
	pid_t helper_pid() const { return pid_; }
	int helpers_started() const { return helpers_started_; }

	// The helper program this process would start (see above), or empty
	// with error set.
	static std::string helper_path(std::string &error);

private:
	bool fail(std::string message);
	bool spawn_helper();
	void end_helper(bool gracefully);
	// One reply of the kind wanted within timeout_ms (frames before it are
	// given back); false with last_error_ set otherwise.
	bool await_reply(libcamera_helper::Reply kind, int timeout_ms,
			 libcamera_helper::ReplyMessage &reply);
	bool send_command(libcamera_helper::Command command, int slot);
	void helper_gone();

	std::string argument_;
	std::string label_;
	CameraConfig config_;
	bool configured_ = false;
	bool streaming_ = false;
	bool resume_streaming_ = false;
	bool camera_failed_ = false;  // the helper's camera reported Error

	pid_t pid_ = 0;
	int socket_ = -1;
	int helpers_started_ = 0;
	const std::uint8_t *frames_ = nullptr;
	std::size_t frames_bytes_ = 0;
	std::size_t frame_bytes_ = 0;
	int slots_ = 0;

	std::string id_;
	std::string format_name_;
	std::string helper_describe_;
	int stream_width_ = 0;
	int stream_height_ = 0;
	int buffer_count_ = 0;
	int width_ = 0;
	int height_ = 0;
	double fps_ = 0.0;

	std::uint64_t dropped_ = 0;
	std::uint64_t skipped_ = 0;
	std::uint64_t driver_timestamped_ = 0;
	std::uint64_t completion_timestamped_ = 0;
	std::string last_error_;
};

} // namespace gazed::hal
