// gazed-libcamera-helper: runs libcamera for one LibcameraProcessCamera in
// gazed, so that a camera whose device vanished while streaming (which
// libcamera 0.0.3 can neither stop nor free) dies with this process instead
// of staying in gazed's. Started by gazed, never by hand:
//
//   gazed-libcamera-helper VERSION ARGUMENT WIDTH HEIGHT FPS BUFFERS
//
// with its socket on fd 3 (helper_protocol.h). It configures the camera,
// answers Configured (with the frame memfd), then streams on Start: each
// frame is copied into a free slot of the memfd and announced; gazed gives
// the slot back with Release. It exits when gazed closes the socket.
#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include <poll.h>
#include <sys/mman.h>
#include <sys/socket.h>
#include <unistd.h>

#include "hal/libcamera/helper_protocol.h"
#include "hal/libcamera/libcamera_camera.h"

namespace {

using namespace gazed::hal;
using namespace gazed::hal::libcamera_helper;

constexpr int kAcquireTimeoutMs = 50;  // how long a command may wait while streaming

void copy_text(char *target, std::size_t size, const std::string &text)
{
	std::snprintf(target, size, "%s", text.c_str());
}

bool send_reply(const ReplyMessage &message, int fd_to_pass = -1)
{
	struct iovec data = { const_cast<ReplyMessage *>(&message), sizeof message };
	struct msghdr header = {};
	header.msg_iov = &data;
	header.msg_iovlen = 1;
	alignas(struct cmsghdr) char control[CMSG_SPACE(sizeof(int))] = {};
	if (fd_to_pass >= 0) {
		header.msg_control = control;
		header.msg_controllen = sizeof control;
		struct cmsghdr *item = CMSG_FIRSTHDR(&header);
		item->cmsg_level = SOL_SOCKET;
		item->cmsg_type = SCM_RIGHTS;
		item->cmsg_len = CMSG_LEN(sizeof(int));
		std::memcpy(CMSG_DATA(item), &fd_to_pass, sizeof(int));
	}
	for (;;) {
		const ssize_t sent = ::sendmsg(kSocketFd, &header, MSG_NOSIGNAL);
		if (sent == static_cast<ssize_t>(sizeof message))
			return true;
		if (sent < 0 && errno == EINTR)
			continue;
		return false;
	}
}

int fail_configure(const std::string &error)
{
	ReplyMessage reply;
	reply.reply = Reply::Configured;
	copy_text(reply.error, sizeof reply.error, error);
	send_reply(reply);
	return 1;
}

} // namespace

int main(int argc, char **argv)
{
	if (argc != 7) {
		std::fprintf(stderr, "gazed-libcamera-helper: started by gazed's libcamera backend, "
				     "not by hand\n");
		return 2;
	}
	if (std::strtoul(argv[1], nullptr, 10) != kProtocolVersion)
		return fail_configure(std::string("gazed-libcamera-helper speaks protocol ") +
				      std::to_string(kProtocolVersion) + ", gazed asked for " + argv[1] +
				      " (the helper is from another build of gazed)");
	LibcameraOptions options;
	std::string error;
	if (!parse_libcamera_argument(argv[2], options, error))
		return fail_configure(error);
	CameraConfig config;
	config.width = std::atoi(argv[3]);
	config.height = std::atoi(argv[4]);
	config.fps = std::strtod(argv[5], nullptr);
	config.buffer_count = std::atoi(argv[6]);

	LibcameraCamera camera(options);
	if (!camera.configure(config))
		return fail_configure(camera.last_error());

	const int slots = config.buffer_count;
	const std::size_t frame_bytes =
		static_cast<std::size_t>(camera.width()) * static_cast<std::size_t>(camera.height());
	const int memfd = ::memfd_create("gazed-libcamera-frames", MFD_CLOEXEC);
	if (memfd < 0 || ::ftruncate(memfd, static_cast<off_t>(frame_bytes * slots)) != 0)
		return fail_configure(std::string("gazed-libcamera-helper: cannot create the frame "
						  "memory: ") + std::strerror(errno));
	void *mapped = ::mmap(nullptr, frame_bytes * slots, PROT_READ | PROT_WRITE, MAP_SHARED,
			      memfd, 0);
	if (mapped == MAP_FAILED)
		return fail_configure(std::string("gazed-libcamera-helper: cannot map the frame "
						  "memory: ") + std::strerror(errno));
	auto *frames = static_cast<std::uint8_t *>(mapped);
	std::vector<bool> slot_free(static_cast<std::size_t>(slots), true);

	ReplyMessage reply;
	reply.reply = Reply::Configured;
	reply.ok = 1;
	reply.width = camera.width();
	reply.height = camera.height();
	reply.stream_width = camera.stream_width();
	reply.stream_height = camera.stream_height();
	reply.buffer_count = camera.buffer_count();
	reply.slots = slots;
	reply.fps = camera.frame_rate();
	copy_text(reply.camera_id, sizeof reply.camera_id, camera.camera_id());
	copy_text(reply.format, sizeof reply.format, camera.stream_format());
	copy_text(reply.describe, sizeof reply.describe, camera.describe());
	if (!send_reply(reply, memfd))
		return 1;
	::close(memfd);

	bool streaming = false;
	bool failed = false;  // the camera reported Error: never touch it again
	int next_slot = 0;
	for (;;) {
		int free_slot = -1;
		for (int i = 0; i < slots && free_slot < 0; i++)
			if (slot_free[static_cast<std::size_t>((next_slot + i) % slots)])
				free_slot = (next_slot + i) % slots;
		const bool capture = streaming && !failed && free_slot >= 0;

		struct pollfd socket_poll = { kSocketFd, POLLIN, 0 };
		const int ready = ::poll(&socket_poll, 1, capture ? 0 : 200);
		if (ready < 0 && errno != EINTR)
			break;
		if (ready > 0) {
			CommandMessage command;
			const ssize_t got = ::recv(kSocketFd, &command, sizeof command, 0);
			if (got == 0 || (got < 0 && errno != EINTR && errno != EAGAIN))
				break;  // gazed is gone or closed the socket
			if (got != static_cast<ssize_t>(sizeof command) ||
			    command.version != kProtocolVersion)
				break;
			ReplyMessage answer;
			switch (command.command) {
			case Command::Start:
				answer.reply = Reply::Started;
				answer.ok = !failed && camera.start();
				if (!answer.ok)
					copy_text(answer.error, sizeof answer.error,
						  failed ? std::string("the camera failed; reopen it")
							 : camera.last_error());
				streaming = answer.ok;
				slot_free.assign(slot_free.size(), true);
				send_reply(answer);
				break;
			case Command::Stop:
				if (!failed)
					camera.stop();
				streaming = false;
				answer.reply = Reply::Stopped;
				answer.ok = 1;
				send_reply(answer);
				break;
			case Command::Release:
				if (command.slot >= 0 && command.slot < slots)
					slot_free[static_cast<std::size_t>(command.slot)] = true;
				break;
			}
			continue;
		}
		if (!capture)
			continue;

		FrameView frame;
		const CaptureStatus status = camera.acquire(frame, kAcquireTimeoutMs);
		if (status == CaptureStatus::Timeout)
			continue;
		ReplyMessage message;
		message.reply = Reply::Frame;
		message.status = static_cast<std::int32_t>(status);
		message.skipped = camera.skipped_frames();
		if (status == CaptureStatus::Ok) {
			std::uint8_t *target = frames + frame_bytes * static_cast<std::size_t>(free_slot);
			for (int row = 0; row < frame.height; row++)
				std::memcpy(target + static_cast<std::size_t>(row) * frame.width,
					    frame.data + static_cast<std::size_t>(row) * frame.stride,
					    static_cast<std::size_t>(frame.width));
			message.ok = 1;
			message.slot = free_slot;
			message.t_ns = frame.t_ns;
			message.sequence = frame.sequence;
			message.dropped = frame.dropped;
			message.driver_timestamped = camera.driver_timestamped();
			message.completion_timestamped = camera.completion_timestamped();
			camera.release(frame);
			slot_free[static_cast<std::size_t>(free_slot)] = false;
			next_slot = (free_slot + 1) % slots;
		} else {
			copy_text(message.error, sizeof message.error, camera.last_error());
			if (status == CaptureStatus::Error)
				failed = true;
		}
		if (!send_reply(message))
			break;
	}
	if (failed) {
		// libcamera 0.0.3 aborts or terminates when a camera whose device
		// vanished is stopped or destroyed: leave without touching it.
		std::fflush(stderr);
		::_exit(0);
	}
	return 0;
}
