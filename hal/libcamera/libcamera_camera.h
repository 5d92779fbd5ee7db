// The libcamera backend's engine: cameras that only libcamera drives (media-controller
// pipelines: a Raspberry Pi camera module, vimc, Rockchip ISP, ...) and any
// other camera libcamera lists (UVC webcams too). Built against Debian 12's
// libcamera-dev (the 0.0.3 C++ API) where pkg-config finds it
// (GAZED_WITH_LIBCAMERA).
//
// Spec: "libcamera:" (the first camera libcamera lists) or "libcamera:ID"
// (a camera by its libcamera id, as `cam -l` prints it, e.g.
// "libcamera:platform/vimc.0 Sensor B"), optionally followed by
// "?role=viewfinder" (default) or "?role=raw".
//
// Stream: one stream of the role asked for. Of the formats the pipeline
// offers for it, the one cheapest to turn into Gray8 is taken: R8, then the
// YUV formats (the Y plane or Y bytes are copied: NV12, NV21, YUV420,
// YVU420, NV16, NV61, YUV422, YUYV, YVYU, UYVY, VYUY), then packed RGB
// (BT.601 luma: RGB888, BGR888, XRGB8888, XBGR8888, ARGB8888, ABGR8888),
// then 8-bit Bayer (SBGGR8, SGBRG8, SGRBG8, SRGGB8: 2x2 binned, so the
// frames are half the stream's width and height). For a Bayer stream a
// requested width x height asks the sensor for twice that. Packed 10/12-bit
// Bayer (the Raspberry Pi's raw formats) is not supported.
//
// Size and rate come from CameraConfig: width/height 0 keep the pipeline's
// default size; a size the pipeline adjusts is an error naming both. fps > 0
// sets controls::FrameDurationLimits where the camera has that control (an
// error where it has not); frame_rate() is that rate, else 0 (unknown).
//
// Buffers: buffer_count buffers are asked of the pipeline (which may change
// the number) and the pool holds buffer_count Gray8 frames. The dmabufs are
// mmap()ed once in configure(). One request per buffer is queued at start();
// libcamera's thread hands completed requests to acquire() through a fixed
// ring under a mutex and condition variable; acquire() converts the frame
// into the pool and a small thread of this backend queues the request again
// (libcamera allocates when a request is queued; that stays off the caller's
// thread). acquire() itself allocates nothing.
//
// Timestamps: controls::SensorTimestamp from the request's metadata, else the
// FrameBuffer's metadata timestamp; either is taken only if it lies on
// CLOCK_MONOTONIC (within 2 s before the completion), else the completion
// time on CLOCK_MONOTONIC is used. sequence is the buffer's sequence number,
// dropped the gaps between delivered ones. A frame libcamera marks as an
// error is CaptureStatus::Skipped.
//
// Removal: when libcamera reports the camera disconnected, or cancels a
// request while streaming, or (checked when acquire() times out) the
// /dev/video* nodes libcamera maps to the camera are gone (libcamera 0.0.3
// was seen to report nothing when vimc was unbound, even with udevd),
// acquire() returns CaptureStatus::Error naming it. reopen() after a camera
// vanished WHILE STREAMING does not work with libcamera 0.0.3: stopping such
// a camera aborts the process and destroying it terminates it, so it is kept
// (never freed) and reopen() returns false saying gazed must be restarted.
// Otherwise reopen() tears everything down, lets
// libcamera enumerate again and configures and starts the camera (same id,
// or the first camera for "libcamera:") with the same config.
//
// gazed runs this class only inside gazed-libcamera-helper, through
// LibcameraProcessCamera (libcamera_process_camera.h), which create_camera()
// returns for "libcamera:" specs; killing that process is how a camera that
// vanished while streaming is let go of.
//
// acquire() is for one thread; release() may come from another.
#pragma once

#include <array>
#include <condition_variable>
#include <cstdint>
#include <memory>
#include <mutex>
#include <string>
#include <string_view>
#include <thread>
#include <vector>

#include <sys/types.h>

#include "hal/camera.h"
#include "hal/frame_pool.h"
#include "hal/libcamera/gray_convert.h"

namespace libcamera {
class Camera;
class CameraConfiguration;
class CameraManager;
class FrameBufferAllocator;
class Request;
class Stream;
} // namespace libcamera

namespace gazed::hal {

struct LibcameraOptions {
	std::string camera_id;  // empty: the first camera libcamera lists
	bool raw = false;       // StreamRole::Raw instead of Viewfinder
};

// Parses the ARGUMENT of "libcamera:ARGUMENT". Returns false with error set
// for an unknown option or role.
bool parse_libcamera_argument(std::string_view argument, LibcameraOptions &options,
			      std::string &error);

// Most frame buffers a libcamera stream may have here.
constexpr int kLibcameraMaxBuffers = 16;

// A CameraConfig the backend can take: buffer_count in 1..kLibcameraMaxBuffers,
// width and height both set or both 0, fps finite and >= 0. False with error
// (starting with name) set otherwise.
bool check_libcamera_config(const CameraConfig &config, const std::string &name,
			    std::string &error);

// The ids of the cameras libcamera lists now (starts a camera manager if none
// is running). False with error set when libcamera cannot start.
bool list_libcamera_cameras(std::vector<std::string> &ids, std::string &error);

class LibcameraCamera : public Camera {
public:
	explicit LibcameraCamera(LibcameraOptions options);
	~LibcameraCamera() override;

	LibcameraCamera(const LibcameraCamera &) = delete;
	LibcameraCamera &operator=(const LibcameraCamera &) = delete;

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

	// After configure(): the camera's id, the stream's pixel format and
	// size as libcamera names them, the buffers the pipeline gave.
	const std::string &camera_id() const { return id_; }
	const std::string &stream_format() const { return format_name_; }
	int stream_width() const { return stream_width_; }
	int stream_height() const { return stream_height_; }
	int buffer_count() const { return static_cast<int>(buffers_.size()); }
	std::uint64_t dropped_frames() const { return dropped_; }
	// Frames timestamped by the sensor/buffer (true) or, failing a
	// monotonic driver timestamp, at completion (false) since start().
	std::uint64_t driver_timestamped() const { return driver_timestamped_; }
	std::uint64_t completion_timestamped() const { return completion_timestamped_; }

private:
	static constexpr int kMaxBuffers = kLibcameraMaxBuffers;

	struct MappedBuffer {
		const std::uint8_t *plane0 = nullptr;  // first byte of the first plane
		std::size_t plane0_bytes = 0;
		std::vector<std::pair<void *, std::size_t>> maps;  // to munmap
	};

	// A fixed ring of request indices.
	struct Ring {
		std::array<int, kMaxBuffers> slots{};
		int head = 0;
		int size = 0;
		bool push(int value)
		{
			if (size == kMaxBuffers)
				return false;
			slots[(head + size) % kMaxBuffers] = value;
			size++;
			return true;
		}
		int pop()
		{
			const int value = slots[head];
			head = (head + 1) % kMaxBuffers;
			size--;
			return value;
		}
		void clear() { head = size = 0; }
	};

	bool fail(std::string message);
	bool open_and_configure();
	bool choose_stream(libcamera::CameraConfiguration &configuration);
	bool map_buffers();
	void teardown();
	void on_request_completed(libcamera::Request *request);
	void on_disconnected();
	void requeue_loop();
	void stop_streaming();
	bool nodes_gone() const;

	LibcameraOptions options_;
	CameraConfig config_;
	bool configured_ = false;
	bool streaming_ = false;
	bool resume_streaming_ = false;
	bool vanished_while_streaming_ = false;  // see reopen(): libcamera 0.0.3 cannot recover

	std::shared_ptr<libcamera::CameraManager> manager_;
	std::shared_ptr<libcamera::Camera> camera_;
	bool acquired_ = false;
	std::unique_ptr<libcamera::CameraConfiguration> configuration_;
	std::unique_ptr<libcamera::FrameBufferAllocator> allocator_;
	libcamera::Stream *stream_ = nullptr;
	std::vector<std::unique_ptr<libcamera::Request>> requests_;
	std::vector<MappedBuffer> buffers_;

	std::string id_;
	std::string model_;
	std::vector<std::pair<std::string, dev_t>> nodes_;  // /dev/videoN and its number
	std::string format_name_;
	GrayConversion conversion_;
	int stream_width_ = 0;
	int stream_height_ = 0;
	int stream_stride_ = 0;
	std::size_t source_bytes_ = 0;
	int width_ = 0;
	int height_ = 0;
	double fps_ = 0.0;

	FramePool pool_;
	std::size_t frame_bytes_ = 0;

	// Shared with libcamera's thread and the requeue thread.
	std::mutex mutex_;
	std::condition_variable completed_cv_;
	std::condition_variable requeue_cv_;
	Ring completed_;
	Ring requeue_;
	std::array<std::int64_t, kMaxBuffers> completed_ns_{};
	bool disconnected_ = false;
	int cancelled_ = 0;  // requests cancelled while streaming: the device failed
	bool stopping_ = false;
	int queue_error_ = 0;  // a failed queueRequest(), for acquire() to report
	std::thread requeue_thread_;

	bool have_sequence_ = false;
	std::uint32_t last_sequence32_ = 0;
	std::uint64_t sequence_ = 0;
	std::uint64_t dropped_ = 0;
	std::uint64_t skipped_ = 0;
	std::uint64_t driver_timestamped_ = 0;
	std::uint64_t completion_timestamped_ = 0;

	std::string error_label_;
	std::string last_error_;
};

} // namespace gazed::hal
