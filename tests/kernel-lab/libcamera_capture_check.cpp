// gazed-libcamera-check: the libcamera backend against a real pipeline (vimc,
// in the kernel lab, with systemd-udevd running). Captures frames through
// hal::create_camera("libcamera:..."), checks what the HAL promises, prints
// one PASS or FAIL line per check and exits 0 only if every check passed.
//
// Usage: gazed-libcamera-check [--spec libcamera:] [--frames N]
//                              [--width W --height H] [--unplug]
// Without --unplug: capture, stop() and start(), then the helper process that
// runs libcamera killed (acquire() must report Error naming the signal) and
// reopen() bringing frames back from a new one.
// --unplug: unbinds vimc.0 from its driver while streaming (acquire() must
// report Error), checks that reopen() fails while it is gone, binds it again
// and checks that reopen() brings frames back.
#include <algorithm>
#include <cinttypes>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <memory>
#include <string>
#include <vector>

#include <signal.h>
#include <unistd.h>

#include "hal/camera.h"
#include "hal/libcamera/libcamera_camera.h"
#include "hal/libcamera/libcamera_process_camera.h"
#include "tests/support/alloc_counter.h"

namespace {

using gazed::hal::CaptureStatus;
using gazed::hal::FrameView;
using gazed::hal::LibcameraProcessCamera;

int failures = 0;

std::int64_t monotonic_ns()
{
	struct timespec now;
	clock_gettime(CLOCK_MONOTONIC, &now);
	return static_cast<std::int64_t>(now.tv_sec) * 1000000000 + now.tv_nsec;
}

const std::int64_t program_start_ns = monotonic_ns();

void report(bool ok, const std::string &name, const std::string &details)
{
	std::printf("%s %s: %s [at %.1f s]\n", ok ? "PASS" : "FAIL", name.c_str(),
		    details.c_str(), (monotonic_ns() - program_start_ns) / 1e9);
	std::fflush(stdout);
	if (!ok)
		failures++;
}

const char *status_name(CaptureStatus status)
{
	switch (status) {
	case CaptureStatus::Ok:
		return "Ok";
	case CaptureStatus::Timeout:
		return "Timeout";
	case CaptureStatus::EndOfStream:
		return "EndOfStream";
	case CaptureStatus::Skipped:
		return "Skipped";
	case CaptureStatus::Error:
		return "Error";
	}
	return "?";
}

struct Capture {
	int frames = 0;
	int skipped = 0;
	int timeouts = 0;
	std::string problem;  // empty: every check held
	double fps = 0.0;
	int min_pixel = 255;
	int max_pixel = 0;
	std::uint64_t last_sequence = 0;
	std::uint64_t allocations = 0;  // by acquire() and release(), on this thread
	// From each frame's t_ns to acquire() returning it, ms (the first 64).
	double latency_ms[64] = {};
	int latencies = 0;
	double median_latency_ms() const
	{
		double sorted[64];
		std::copy(latency_ms, latency_ms + latencies, sorted);
		std::sort(sorted, sorted + latencies);
		return latencies ? sorted[latencies / 2] : 0.0;
	}
};

// Captures frames frames, checking each: size, increasing t_ns on
// CLOCK_MONOTONIC, increasing sequence; records the pixel range.
Capture capture(gazed::hal::Camera &camera, int frames, int width, int height)
{
	Capture result;
	std::int64_t last_t = 0;
	std::uint64_t last_sequence = 0;
	std::int64_t first_t = 0;
	for (int attempt = 0; result.frames < frames && attempt < frames * 4; attempt++) {
		FrameView frame;
		CaptureStatus status;
		{
			gazed::test::AllocationScope counting;
			status = camera.acquire(frame, 10000);
			result.allocations += counting.count();
		}
		if (status == CaptureStatus::Skipped) {
			result.skipped++;
			continue;
		}
		if (status == CaptureStatus::Timeout) {
			result.timeouts++;
			continue;
		}
		if (status != CaptureStatus::Ok) {
			result.problem = std::string("acquire() returned ") + status_name(status) +
					 ": " + camera.last_error();
			return result;
		}
		const std::int64_t now = monotonic_ns();
		if (result.latencies < 64)
			result.latency_ms[result.latencies++] = (now - frame.t_ns) / 1e6;
		char problem[256] = "";
		if (frame.width != width || frame.height != height || frame.stride != width)
			std::snprintf(problem, sizeof problem, "frame %d is %dx%d stride %d, want %dx%d",
				      result.frames, frame.width, frame.height, frame.stride, width,
				      height);
		else if (frame.t_ns <= last_t)
			std::snprintf(problem, sizeof problem, "t_ns %" PRId64 " not after %" PRId64,
				      frame.t_ns, last_t);
		else if (frame.t_ns > now || now - frame.t_ns > 2000000000)
			std::snprintf(problem, sizeof problem,
				      "t_ns %" PRId64 " is not on CLOCK_MONOTONIC (now %" PRId64 ")",
				      frame.t_ns, now);
		else if (result.frames > 0 && frame.sequence <= last_sequence)
			std::snprintf(problem, sizeof problem, "sequence %" PRIu64 " after %" PRIu64,
				      frame.sequence, last_sequence);
		for (int i = 0; i < frame.width * frame.height; i += 7) {
			result.min_pixel = std::min<int>(result.min_pixel, frame.data[i]);
			result.max_pixel = std::max<int>(result.max_pixel, frame.data[i]);
		}
		if (result.frames == 0)
			first_t = frame.t_ns;
		last_t = frame.t_ns;
		last_sequence = frame.sequence;
		{
			gazed::test::AllocationScope counting;
			camera.release(frame);
			result.allocations += counting.count();
		}
		result.frames++;
		if (problem[0]) {
			result.problem = problem;
			return result;
		}
	}
	if (result.frames > 1)
		result.fps = (result.frames - 1) / ((last_t - first_t) / 1e9);
	result.last_sequence = last_sequence;
	if (result.frames < frames && result.problem.empty())
		result.problem = "only " + std::to_string(result.frames) + " of " +
				 std::to_string(frames) + " frames (" +
				 std::to_string(result.timeouts) + " timeouts, " +
				 std::to_string(result.skipped) + " skipped)";
	return result;
}

bool write_file(const char *path, const char *text)
{
	FILE *file = std::fopen(path, "w");
	if (!file)
		return false;
	const bool ok = std::fputs(text, file) >= 0;
	return std::fclose(file) == 0 && ok;
}

} // namespace

int main(int argc, char **argv)
{
	std::string spec = "libcamera:";
	int frames = 30;
	int width = 480;  // vimc scales by 3 from a sensor width that is a multiple of 4
	int height = 360;
	bool unplug = false;
	for (int i = 1; i < argc; i++) {
		const std::string arg = argv[i];
		if (arg == "--spec" && i + 1 < argc)
			spec = argv[++i];
		else if (arg == "--frames" && i + 1 < argc)
			frames = std::atoi(argv[++i]);
		else if (arg == "--width" && i + 1 < argc)
			width = std::atoi(argv[++i]);
		else if (arg == "--height" && i + 1 < argc)
			height = std::atoi(argv[++i]);
		else if (arg == "--unplug")
			unplug = true;
		else {
			std::fprintf(stderr, "usage: %s [--spec SPEC] [--frames N] [--width W "
					     "--height H] [--unplug]\n", argv[0]);
			return 2;
		}
	}

	std::vector<std::string> ids;
	std::string error;
	const bool listed = gazed::hal::list_libcamera_cameras(ids, error);
	std::string id_list;
	for (const std::string &id : ids)
		id_list += (id_list.empty() ? "'" : ", '") + id + "'";
	report(listed && !ids.empty(), "libcamera-list",
	       listed ? (ids.empty() ? "libcamera lists no camera" : "cameras " + id_list) : error);
	if (!listed || ids.empty())
		return 1;

	std::unique_ptr<gazed::hal::Camera> camera = gazed::hal::create_camera(spec, error);
	if (!camera) {
		report(false, "libcamera-create", error);
		return 1;
	}
	gazed::hal::CameraConfig config;
	config.width = width;
	config.height = height;
	config.buffer_count = 4;
	const std::int64_t configure_start = monotonic_ns();
	if (!camera->configure(config)) {
		report(false, "libcamera-configure", camera->last_error());
		return 1;
	}
	auto *libcamera = dynamic_cast<LibcameraProcessCamera *>(camera.get());
	report(libcamera != nullptr && camera->width() == width && camera->height() == height,
	       "libcamera-configure",
	       camera->describe() + ", " + std::to_string(libcamera ? libcamera->buffer_count() : 0) +
		       " buffers mapped, in " +
		       std::to_string((monotonic_ns() - configure_start) / 1000000) + " ms");
	if (!libcamera)
		return 1;
	if (!camera->start()) {
		report(false, "libcamera-start", camera->last_error());
		return 1;
	}

	if (!unplug) {
		Capture first = capture(*camera, frames, width, height);
		char details[320];
		std::snprintf(details, sizeof details,
			      "%d frames %dx%d from %s, t_ns and sequence increasing on "
			      "CLOCK_MONOTONIC, %.1f fps, %d skipped, %" PRIu64 " dropped, "
			      "timestamps: %" PRIu64 " from the driver, %" PRIu64 " at completion",
			      first.frames, width, height, libcamera->stream_format().c_str(), first.fps,
			      first.skipped, libcamera->dropped_frames(),
			      libcamera->driver_timestamped(), libcamera->completion_timestamped());
		report(first.problem.empty(), "libcamera-capture",
		       first.problem.empty() ? details : first.problem);
		report(first.max_pixel - first.min_pixel >= 32, "libcamera-image",
		       "pixel values " + std::to_string(first.min_pixel) + ".." +
			       std::to_string(first.max_pixel) + " (a test pattern, not a constant)");
		std::uint64_t seen = 0;
		{
			// The counter sees an allocation at all.
			gazed::test::AllocationScope counting;
			void *block = std::malloc(64);
			asm volatile("" : : "g"(block) : "memory");
			std::free(block);
			seen = counting.count();
		}
		report(first.allocations == 0 && seen > 0, "libcamera-no-allocation",
		       std::to_string(first.allocations) + " heap allocations in acquire() and "
		       "release() over " + std::to_string(first.frames) + " frames (the counter "
		       "saw " + std::to_string(seen) + " of 1 test allocation)");
		report(libcamera->driver_timestamped() > 0, "libcamera-timestamps",
		       std::to_string(libcamera->driver_timestamped()) +
			       " frames stamped by libcamera's metadata (SensorTimestamp or the "
			       "buffer), " +
			       std::to_string(libcamera->completion_timestamped()) + " at completion");

		// stop() and start() again: the requests are reused.
		camera->stop();
		const bool restarted = camera->start();
		Capture second = restarted ? capture(*camera, 5, width, height) : Capture{};
		report(restarted && second.problem.empty(), "libcamera-restart",
		       !restarted ? camera->last_error()
				  : (second.problem.empty()
					     ? std::to_string(second.frames) + " frames after stop() and start()"
					     : second.problem));

		// The helper process dies mid-stream (as when libcamera aborts in
		// it): acquire() says how, and reopen() starts a new one.
		const pid_t helper = libcamera->helper_pid();
		const bool killed = restarted && helper > 0 && ::kill(helper, SIGKILL) == 0;
		CaptureStatus status = CaptureStatus::Ok;
		for (int i = 0; killed && i < 40 && status != CaptureStatus::Error; i++) {
			FrameView frame;
			status = camera->acquire(frame, 250);
			if (status == CaptureStatus::Ok)
				camera->release(frame);
		}
		report(killed && status == CaptureStatus::Error &&
			       camera->last_error().find("killed by signal 9") != std::string::npos,
		       "libcamera-helper-killed",
		       !killed ? "no helper to kill (pid " + std::to_string(helper) + ")"
			       : std::string("acquire() after SIGKILL to helper pid ") +
					 std::to_string(helper) + ": " + status_name(status) + " (" +
					 camera->last_error() + ")");
		const std::int64_t reopen_start = monotonic_ns();
		const bool reopened = killed && camera->reopen();
		Capture third = reopened ? capture(*camera, 5, width, height) : Capture{};
		report(reopened && third.problem.empty() && libcamera->helper_pid() != helper,
		       "libcamera-helper-reopen",
		       !reopened ? camera->last_error()
				 : (third.problem.empty()
					    ? std::to_string(third.frames) + " frames from a new helper (pid " +
						      std::to_string(libcamera->helper_pid()) + ") after " +
						      std::to_string((monotonic_ns() - reopen_start) / 1000000) +
						      " ms"
					    : third.problem));
		camera->stop();

		// What the helper costs: the same capture with libcamera in this
		// process (LibcameraCamera, what the helper runs), one after the
		// other on the same camera.
		camera.reset();
		gazed::hal::LibcameraCamera in_process{ gazed::hal::LibcameraOptions{} };
		const bool direct = in_process.configure(config) && in_process.start();
		Capture fourth = direct ? capture(in_process, frames, width, height) : Capture{};
		in_process.stop();
		char cost[320];
		std::snprintf(cost, sizeof cost,
			      "from the frame's timestamp to acquire() returning it, median of %d "
			      "frames: %.2f ms through gazed-libcamera-helper, %.2f ms with libcamera "
			      "in this process (%.2fx); %.1f and %.1f fps",
			      first.latencies, first.median_latency_ms(), fourth.median_latency_ms(),
			      fourth.median_latency_ms() > 0
				      ? first.median_latency_ms() / fourth.median_latency_ms()
				      : 0.0,
			      first.fps, fourth.fps);
		report(direct && fourth.problem.empty(), "libcamera-helper-cost",
		       !direct ? in_process.last_error()
			       : (fourth.problem.empty() ? cost : fourth.problem));
	} else {
		const char *driver = "/sys/bus/platform/drivers/vimc";
		const std::string unbind = std::string(driver) + "/unbind";
		const std::string bind = std::string(driver) + "/bind";
		Capture before = capture(*camera, 3, width, height);
		report(before.problem.empty(), "libcamera-unplug-before",
		       before.problem.empty() ? std::to_string(before.frames) + " frames before the unplug"
					      : before.problem);
		if (!write_file(unbind.c_str(), "vimc.0")) {
			report(false, "libcamera-unplug", "cannot write vimc.0 to " + unbind);
			return 1;
		}
		const std::int64_t unbound_ns = monotonic_ns();
		CaptureStatus status = CaptureStatus::Ok;
		for (int i = 0; i < 120 && status != CaptureStatus::Error; i++) {
			FrameView frame;
			status = camera->acquire(frame, 250);
			if (status == CaptureStatus::Ok)
				camera->release(frame);
		}
		report(status == CaptureStatus::Error &&
			       camera->last_error().find("disconnected") != std::string::npos,
		       "libcamera-unplug",
		       std::string("acquire() after unbinding vimc.0: ") + status_name(status) + " (" +
			       camera->last_error() + ") after " +
			       std::to_string((monotonic_ns() - unbound_ns) / 1000000) + " ms");
		if (status != CaptureStatus::Error) {
			// libcamera 0.0.3 aborts when a vanished camera it does not know
			// is gone is stopped: bind vimc again for the programs after
			// this one and leave without tearing down.
			const bool rebound = write_file(bind.c_str(), "vimc.0");
			std::printf("FAIL libcamera-check: removal not reported; vimc.0 %s\n",
				    rebound ? "bound again" : "NOT bound again");
			std::fflush(stdout);
			std::_Exit(1);
		}
		const bool reopened_while_gone = camera->reopen();
		report(!reopened_while_gone, "libcamera-reopen-while-gone",
		       reopened_while_gone ? "reopen() succeeded with vimc unbound"
					   : "reopen() false: " + camera->last_error());
		if (!write_file(bind.c_str(), "vimc.0")) {
			report(false, "libcamera-rebind", "cannot write vimc.0 to " + bind);
			return 1;
		}
		const std::int64_t bound_ns = monotonic_ns();
		bool back = false;
		int attempts = 0;
		while (!back && monotonic_ns() - bound_ns < 20000000000LL) {
			attempts++;
			back = camera->reopen();
			if (!back)
				::usleep(250000);
		}
		Capture after = back ? capture(*camera, 5, width, height) : Capture{};
		report(back && after.problem.empty(), "libcamera-reopen",
		       !back ? "not back 20 s after binding vimc.0 again: " + camera->last_error()
			     : (after.problem.empty()
					? "back after " + std::to_string(attempts) + " reopen() calls (" +
						  std::to_string((monotonic_ns() - bound_ns) / 1000000) +
						  " ms), " + std::to_string(after.frames) + " frames"
					: after.problem));
		camera->stop();
	}
	camera.reset();
	report(failures == 0, "libcamera-check",
	       failures == 0 ? "all checks passed" : std::to_string(failures) + " checks failed");
	return failures == 0 ? 0 : 1;
}
