// The messages between LibcameraProcessCamera (in gazed) and
// gazed-libcamera-helper (the process that runs libcamera). Internal to the
// libcamera backend. One fixed-size message per SOCK_SEQPACKET packet, so
// neither side allocates per frame; the frames themselves go through a
// memfd the helper creates after configuring and passes with SCM_RIGHTS.
#pragma once

#include <cstdint>

namespace gazed::hal::libcamera_helper {

// Bumped whenever a message changes: a helper of another build is refused.
constexpr std::uint32_t kProtocolVersion = 1;

// The helper's end of the socket pair, as the helper sees it.
constexpr int kSocketFd = 3;

enum class Command : std::uint32_t {
	Start = 1,    // start streaming; every slot is free again
	Stop = 2,     // stop streaming
	Release = 3,  // gazed is done with frame slot `slot`
};

struct CommandMessage {
	std::uint32_t version = kProtocolVersion;
	Command command = Command::Start;
	std::int32_t slot = -1;
};

enum class Reply : std::uint32_t {
	Configured = 1,  // after configure(): ok and the stream, or the error (then it exits)
	Started = 2,     // after Start: ok, or the error
	Stopped = 3,     // after Stop
	Frame = 4,       // a capture result: status, and for Ok the slot and its metadata
};

// CaptureStatus values as integers (hal/camera.h).
struct ReplyMessage {
	std::uint32_t version = kProtocolVersion;
	Reply reply = Reply::Frame;
	std::int32_t ok = 0;
	std::int32_t status = 0;
	std::int32_t slot = -1;
	// Configured
	std::int32_t width = 0;
	std::int32_t height = 0;
	std::int32_t stream_width = 0;
	std::int32_t stream_height = 0;
	std::int32_t buffer_count = 0;  // buffers the pipeline gave
	std::int32_t slots = 0;         // frames in the memfd, width * height bytes each
	double fps = 0.0;
	// Frame
	std::int64_t t_ns = 0;
	std::uint64_t sequence = 0;
	std::uint64_t dropped = 0;
	std::uint64_t skipped = 0;
	std::uint64_t driver_timestamped = 0;
	std::uint64_t completion_timestamped = 0;
	char camera_id[256] = {};
	char format[32] = {};
	char describe[512] = {};
	char error[1024] = {};  // for !ok, Skipped and Error
};

} // namespace gazed::hal::libcamera_helper
