// libcamera in a helper process: spawning it, the socket protocol
// (helper_protocol.h), the shared frame slots. See libcamera_process_camera.h.
#include "hal/libcamera/libcamera_process_camera.h"

#include <cerrno>
#include <climits>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>

#include <fcntl.h>
#include <poll.h>
#include <sys/mman.h>
#include <sys/prctl.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include "hal/libcamera/helper_protocol.h"

namespace gazed::hal {

namespace {

using libcamera_helper::Command;
using libcamera_helper::CommandMessage;
using libcamera_helper::Reply;
using libcamera_helper::ReplyMessage;

constexpr int kConfigureTimeoutMs = 30000;  // libcamera enumerates; slow under emulation
constexpr int kCommandTimeoutMs = 10000;
constexpr int kGracefulExitMs = 3000;

std::int64_t monotonic_ms()
{
	struct timespec now;
	clock_gettime(CLOCK_MONOTONIC, &now);
	return static_cast<std::int64_t>(now.tv_sec) * 1000 + now.tv_nsec / 1000000;
}

bool executable(const std::string &path)
{
	struct stat status;
	return ::stat(path.c_str(), &status) == 0 && S_ISREG(status.st_mode) &&
	       ::access(path.c_str(), X_OK) == 0;
}

std::string how_it_ended(int status)
{
	if (WIFEXITED(status))
		return "exited with status " + std::to_string(WEXITSTATUS(status));
	if (WIFSIGNALED(status))
		return "was killed by signal " + std::to_string(WTERMSIG(status)) + " (" +
		       ::strsignal(WTERMSIG(status)) + ")";
	return "ended (wait status " + std::to_string(status) + ")";
}

// Waits up to timeout_ms for pid to end; true with status set when it did.
bool reap(pid_t pid, int timeout_ms, int &status)
{
	const std::int64_t deadline = monotonic_ms() + timeout_ms;
	for (;;) {
		const pid_t done = ::waitpid(pid, &status, WNOHANG);
		if (done == pid)
			return true;
		if (done < 0 && errno != EINTR)
			return false;
		if (monotonic_ms() >= deadline)
			return false;
		const struct timespec pause = { 0, 5000000 };
		::nanosleep(&pause, nullptr);
	}
}

} // namespace

LibcameraProcessCamera::LibcameraProcessCamera(std::string argument)
	: argument_(std::move(argument))
{
	LibcameraOptions options;
	std::string error;
	parse_libcamera_argument(argument_, options, error);  // create_camera() checked it
	label_ = "libcamera " + (options.camera_id.empty() ? std::string("(first camera)")
							   : "'" + options.camera_id + "'");
	last_error_.reserve(sizeof(ReplyMessage::error) + 256);
}

LibcameraProcessCamera::~LibcameraProcessCamera()
{
	end_helper(true);
}

bool LibcameraProcessCamera::fail(std::string message)
{
	last_error_ = std::move(message);
	return false;
}

std::string LibcameraProcessCamera::helper_path(std::string &error)
{
	if (const char *chosen = std::getenv("GAZED_LIBCAMERA_HELPER"); chosen && *chosen) {
		if (executable(chosen))
			return chosen;
		error = std::string("GAZED_LIBCAMERA_HELPER='") + chosen +
			"' is not an executable file";
		return {};
	}
	std::string candidates[4];
	int count = 0;
	char self[PATH_MAX];
	const ssize_t length = ::readlink("/proc/self/exe", self, sizeof self - 1);
	if (length > 0) {
		const std::string program(self, static_cast<std::size_t>(length));
		const std::size_t slash = program.rfind('/');
		if (slash != std::string::npos) {
			const std::string dir = program.substr(0, slash);
			candidates[count++] = dir + "/gazed-libcamera-helper";
			// PREFIX/bin/gazed and PREFIX/libexec/gazed/, whatever PREFIX.
			candidates[count++] = dir + "/../libexec/gazed/gazed-libcamera-helper";
		}
#ifdef GAZED_LIBCAMERA_HELPER_BUILD
		// Programs run from the build tree use its helper, not an installed one.
		const std::string build_dir = GAZED_BUILD_DIR "/";
		if (program.compare(0, build_dir.size(), build_dir) == 0)
			candidates[count++] = GAZED_LIBCAMERA_HELPER_BUILD;
#endif
	}
#ifdef GAZED_LIBCAMERA_HELPER_INSTALLED
	candidates[count++] = GAZED_LIBCAMERA_HELPER_INSTALLED;
#endif
	std::string looked;
	for (int i = 0; i < count; i++) {
		if (executable(candidates[i]))
			return candidates[i];
		looked += (looked.empty() ? "" : ", ") + candidates[i];
	}
	error = "gazed-libcamera-helper not found (looked for " +
		(looked.empty() ? std::string("nothing") : looked) +
		"; install it, or name it with GAZED_LIBCAMERA_HELPER)";
	return {};
}

bool LibcameraProcessCamera::spawn_helper()
{
	std::string error;
	std::string path = helper_path(error);
	if (path.empty())
		return fail(label_ + ": " + error);
	int pair[2];
	if (::socketpair(AF_UNIX, SOCK_SEQPACKET | SOCK_CLOEXEC, 0, pair) != 0)
		return fail(label_ + ": socketpair for gazed-libcamera-helper failed: " +
			    std::strerror(errno));

	// Everything the child needs is made before fork(): between fork and
	// exec a multithreaded parent's child may only make system calls.
	std::string version = std::to_string(libcamera_helper::kProtocolVersion);
	std::string width = std::to_string(config_.width);
	std::string height = std::to_string(config_.height);
	char fps_text[64];
	std::snprintf(fps_text, sizeof fps_text, "%.9g", config_.fps);
	std::string fps = fps_text;
	std::string buffers = std::to_string(config_.buffer_count);
	char *argv[] = { path.data(),  version.data(), argument_.data(), width.data(),
			 height.data(), fps.data(),     buffers.data(),   nullptr };
	sigset_t no_signals;
	sigemptyset(&no_signals);
	const pid_t parent = ::getpid();

	const pid_t pid = ::fork();
	if (pid < 0) {
		const int fork_errno = errno;
		::close(pair[0]);
		::close(pair[1]);
		return fail(label_ + ": cannot start gazed-libcamera-helper: fork failed: " +
			    std::strerror(fork_errno));
	}
	if (pid == 0) {
		::prctl(PR_SET_PDEATHSIG, SIGKILL);
		if (::getppid() != parent)
			::_exit(127);
		if (pair[1] == libcamera_helper::kSocketFd)
			::fcntl(pair[1], F_SETFD, 0);
		else if (::dup2(pair[1], libcamera_helper::kSocketFd) < 0)
			::_exit(127);
		// gazed's other descriptors (HID, GPIO, the control socket) are
		// not the helper's business.
		::close_range(libcamera_helper::kSocketFd + 1, ~0U, 0);
		::sigprocmask(SIG_SETMASK, &no_signals, nullptr);
		::execv(argv[0], argv);
		::_exit(127);
	}
	::close(pair[1]);
	socket_ = pair[0];
	pid_ = pid;
	helpers_started_++;
	return true;
}

void LibcameraProcessCamera::end_helper(bool gracefully)
{
	if (pid_ > 0) {
		int status = 0;
		bool ended = false;
		if (gracefully && !camera_failed_ && socket_ >= 0) {
			// A closed socket: the helper stops the camera and exits.
			::close(socket_);
			socket_ = -1;
			ended = reap(pid_, kGracefulExitMs, status);
		}
		if (!ended) {
			::kill(pid_, SIGKILL);
			reap(pid_, kGracefulExitMs, status);
		}
		pid_ = 0;
	}
	if (socket_ >= 0)
		::close(socket_);
	socket_ = -1;
	if (frames_)
		::munmap(const_cast<std::uint8_t *>(frames_), frames_bytes_);
	frames_ = nullptr;
	frames_bytes_ = 0;
	streaming_ = false;
	configured_ = false;
}

void LibcameraProcessCamera::helper_gone()
{
	int status = 0;
	std::string how = "closed its socket";
	if (pid_ > 0 && reap(pid_, 1000, status)) {
		how = how_it_ended(status);
		pid_ = 0;
	}
	char message[512];
	std::snprintf(message, sizeof message,
		      "%s: gazed-libcamera-helper %s (reopen() to retry)",
		      label_.c_str(), how.c_str());
	last_error_.assign(message);
	camera_failed_ = true;
	if (socket_ >= 0)
		::close(socket_);
	socket_ = -1;
}

bool LibcameraProcessCamera::send_command(Command command, int slot)
{
	if (socket_ < 0)
		return false;
	CommandMessage message;
	message.command = command;
	message.slot = slot;
	for (;;) {
		const ssize_t sent = ::send(socket_, &message, sizeof message, MSG_NOSIGNAL);
		if (sent == static_cast<ssize_t>(sizeof message))
			return true;
		if (sent < 0 && errno == EINTR)
			continue;
		return false;
	}
}

bool LibcameraProcessCamera::await_reply(Reply kind, int timeout_ms, ReplyMessage &reply)
{
	const std::int64_t deadline = monotonic_ms() + timeout_ms;
	for (;;) {
		const std::int64_t left = deadline - monotonic_ms();
		if (left <= 0)
			return fail(label_ + ": gazed-libcamera-helper did not answer within " +
				    std::to_string(timeout_ms) + " ms");
		struct pollfd ready = { socket_, POLLIN, 0 };
		const int polled = ::poll(&ready, 1, static_cast<int>(left));
		if (polled < 0 && errno == EINTR)
			continue;
		if (polled < 0)
			return fail(label_ + ": poll on gazed-libcamera-helper's socket failed: " +
				    std::strerror(errno));
		if (polled == 0)
			continue;
		struct iovec data = { &reply, sizeof reply };
		struct msghdr header = {};
		header.msg_iov = &data;
		header.msg_iovlen = 1;
		alignas(struct cmsghdr) char control[CMSG_SPACE(sizeof(int))] = {};
		header.msg_control = control;
		header.msg_controllen = sizeof control;
		const ssize_t got = ::recvmsg(socket_, &header, MSG_CMSG_CLOEXEC);
		if (got < 0 && errno == EINTR)
			continue;
		int passed_fd = -1;
		for (struct cmsghdr *item = CMSG_FIRSTHDR(&header); item;
		     item = CMSG_NXTHDR(&header, item))
			if (item->cmsg_level == SOL_SOCKET && item->cmsg_type == SCM_RIGHTS)
				std::memcpy(&passed_fd, CMSG_DATA(item), sizeof(int));
		if (got <= 0) {
			helper_gone();
			return false;
		}
		if (got != static_cast<ssize_t>(sizeof reply) ||
		    reply.version != libcamera_helper::kProtocolVersion) {
			if (passed_fd >= 0)
				::close(passed_fd);
			return fail(label_ + ": gazed-libcamera-helper sent a message of " +
				    std::to_string(got) + " bytes, protocol " +
				    std::to_string(reply.version) + " (want " +
				    std::to_string(sizeof reply) + " bytes, protocol " +
				    std::to_string(libcamera_helper::kProtocolVersion) +
				    "): a helper from another build?");
		}
		if (reply.reply == kind) {
			if (kind == Reply::Configured)
				reply.slot = passed_fd;  // the memfd travels in the slot field
			else if (passed_fd >= 0)
				::close(passed_fd);
			return true;
		}
		if (passed_fd >= 0)
			::close(passed_fd);
		// A frame that arrived before the answer is not wanted.
		if (reply.reply == Reply::Frame && reply.status == static_cast<int>(CaptureStatus::Ok))
			send_command(Command::Release, reply.slot);
	}
}

bool LibcameraProcessCamera::configure(const CameraConfig &config)
{
	end_helper(true);
	camera_failed_ = false;
	resume_streaming_ = false;
	last_error_.clear();
	config_ = config;
	std::string error;
	if (!check_libcamera_config(config, label_, error))
		return fail(error);
	if (!spawn_helper())
		return false;
	ReplyMessage reply;
	if (!await_reply(Reply::Configured, kConfigureTimeoutMs, reply)) {
		if (socket_ < 0 && last_error_.find("status 127") != std::string::npos)
			last_error_ = label_ + ": gazed-libcamera-helper could not be run (exit 127)";
		end_helper(false);
		return false;
	}
	const int memfd = reply.slot;
	if (!reply.ok) {
		if (memfd >= 0)
			::close(memfd);
		last_error_ = reply.error;
		end_helper(true);
		return false;
	}
	width_ = reply.width;
	height_ = reply.height;
	stream_width_ = reply.stream_width;
	stream_height_ = reply.stream_height;
	buffer_count_ = reply.buffer_count;
	slots_ = reply.slots;
	fps_ = reply.fps;
	id_ = reply.camera_id;
	format_name_ = reply.format;
	helper_describe_ = reply.describe;
	frame_bytes_ = static_cast<std::size_t>(width_) * static_cast<std::size_t>(height_);
	frames_bytes_ = frame_bytes_ * static_cast<std::size_t>(slots_);
	struct stat status;
	if (memfd < 0 || ::fstat(memfd, &status) != 0 || frames_bytes_ == 0 ||
	    static_cast<std::size_t>(status.st_size) < frames_bytes_) {
		if (memfd >= 0)
			::close(memfd);
		frames_bytes_ = 0;
		end_helper(false);
		return fail(label_ + ": gazed-libcamera-helper passed no frame memory of " +
			    std::to_string(slots_) + " x " + std::to_string(frame_bytes_) + " bytes");
	}
	void *mapped = ::mmap(nullptr, frames_bytes_, PROT_READ, MAP_SHARED, memfd, 0);
	const int map_errno = errno;
	::close(memfd);
	if (mapped == MAP_FAILED) {
		frames_bytes_ = 0;
		end_helper(false);
		return fail(label_ + ": cannot map gazed-libcamera-helper's frame memory: " +
			    std::strerror(map_errno));
	}
	frames_ = static_cast<const std::uint8_t *>(mapped);
	configured_ = true;
	return true;
}

bool LibcameraProcessCamera::start()
{
	if (!configured_)
		return fail(label_ + ": start() before a successful configure()");
	if (streaming_)
		return true;
	if (!send_command(Command::Start, -1))
		return fail(label_ + ": cannot reach gazed-libcamera-helper: " + std::strerror(errno));
	ReplyMessage reply;
	if (!await_reply(Reply::Started, kCommandTimeoutMs, reply))
		return false;
	if (!reply.ok)
		return fail(reply.error);
	streaming_ = true;
	resume_streaming_ = true;
	dropped_ = 0;
	driver_timestamped_ = 0;
	completion_timestamped_ = 0;
	last_error_.clear();
	return true;
}

void LibcameraProcessCamera::stop()
{
	resume_streaming_ = false;
	if (!streaming_)
		return;
	streaming_ = false;
	if (camera_failed_ || !send_command(Command::Stop, -1))
		return;
	ReplyMessage reply;
	await_reply(Reply::Stopped, kCommandTimeoutMs, reply);
}

bool LibcameraProcessCamera::reopen()
{
	const bool resume = resume_streaming_;
	const CameraConfig config = config_;
	// Whatever state the old helper's libcamera is in dies with it.
	end_helper(false);
	const bool configured = configure(config);
	resume_streaming_ = resume;
	if (!configured)
		return false;
	return resume ? start() : true;
}

CaptureStatus LibcameraProcessCamera::acquire(FrameView &out, int timeout_ms)
{
	if (!streaming_) {
		last_error_ = label_ + ": acquire() while not started";
		return CaptureStatus::Error;
	}
	if (socket_ < 0) {
		if (last_error_.empty())
			last_error_ = label_ + ": gazed-libcamera-helper is not running";
		return CaptureStatus::Error;
	}
	struct pollfd ready = { socket_, POLLIN, 0 };
	int polled;
	do
		polled = ::poll(&ready, 1, timeout_ms);
	while (polled < 0 && errno == EINTR);
	if (polled == 0)
		return CaptureStatus::Timeout;
	ReplyMessage message;
	ssize_t got;
	do
		got = ::recv(socket_, &message, sizeof message, 0);
	while (got < 0 && errno == EINTR);
	if (got <= 0) {
		helper_gone();
		return CaptureStatus::Error;
	}
	if (got != static_cast<ssize_t>(sizeof message) || message.reply != Reply::Frame) {
		char text[256];
		std::snprintf(text, sizeof text,
			      "%s: gazed-libcamera-helper sent an unexpected message (%zd bytes, "
			      "kind %u) while streaming",
			      label_.c_str(), got, static_cast<unsigned>(message.reply));
		last_error_.assign(text);
		return CaptureStatus::Skipped;
	}
	skipped_ = message.skipped;
	switch (static_cast<CaptureStatus>(message.status)) {
	case CaptureStatus::Ok:
		break;
	case CaptureStatus::Error:
		camera_failed_ = true;
		last_error_.assign(message.error);
		return CaptureStatus::Error;
	default:
		last_error_.assign(message.error);
		return CaptureStatus::Skipped;
	}
	if (message.slot < 0 || message.slot >= slots_) {
		last_error_.assign(label_);
		last_error_.append(": gazed-libcamera-helper named a frame slot out of range");
		return CaptureStatus::Skipped;
	}
	dropped_ = message.dropped;
	driver_timestamped_ = message.driver_timestamped;
	completion_timestamped_ = message.completion_timestamped;
	out = FrameView{};
	out.data = frames_ + frame_bytes_ * static_cast<std::size_t>(message.slot);
	out.bytes = frame_bytes_;
	out.format = PixelFormat::Gray8;
	out.width = width_;
	out.height = height_;
	out.stride = width_;
	out.t_ns = message.t_ns;
	out.sequence = message.sequence;
	out.dropped = message.dropped;
	out.buffer_index = message.slot;
	return CaptureStatus::Ok;
}

void LibcameraProcessCamera::release(const FrameView &frame)
{
	send_command(Command::Release, frame.buffer_index);
}

std::string LibcameraProcessCamera::describe() const
{
	if (!configured_)
		return "libcamera:" + argument_;
	return helper_describe_ + " (gazed-libcamera-helper pid " + std::to_string(pid_) + ")";
}

} // namespace gazed::hal
