// libcamera capture: one stream, mmap()ed dmabufs, a request loop fed back by
// a small requeue thread. See libcamera_camera.h for what is supported.
#include "hal/libcamera/libcamera_camera.h"

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <climits>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>

#include <dirent.h>
#include <sys/mman.h>
#include <sys/stat.h>

#include <libcamera/libcamera.h>

namespace gazed::hal {

namespace {

namespace lc = libcamera;

constexpr std::int64_t kMaxTimestampAgeNs = 2000000000;  // 2 s

std::int64_t monotonic_ns()
{
	struct timespec now;
	clock_gettime(CLOCK_MONOTONIC, &now);
	return static_cast<std::int64_t>(now.tv_sec) * 1000000000 + now.tv_nsec;
}

// libcamera allows one CameraManager per process: every backend instance
// shares it, and the last one to let go stops it (so that reopen() after an
// unplug enumerates afresh).
std::mutex g_manager_mutex;
std::weak_ptr<lc::CameraManager> g_manager;

std::shared_ptr<lc::CameraManager> acquire_manager(std::string &error)
{
	std::lock_guard<std::mutex> lock(g_manager_mutex);
	if (std::shared_ptr<lc::CameraManager> manager = g_manager.lock())
		return manager;
	// libcamera logs each camera it sees at INFO on stderr; gazed's log
	// says what matters. LIBCAMERA_LOG_LEVELS still wins when set.
	// logSetLevel() takes no wildcard and categories register lazily, so
	// the variable libcamera's logger reads is set (never overridden).
	if (!std::getenv("LIBCAMERA_LOG_LEVELS")) {
		::setenv("LIBCAMERA_LOG_LEVELS", "*:WARN", 0);
		lc::logSetLevel("Camera", "WARN");
	}
	auto manager = std::make_shared<lc::CameraManager>();
	const int result = manager->start();
	if (result < 0) {
		error = std::string("libcamera: the camera manager failed to start: ") +
			std::strerror(-result);
		return nullptr;
	}
	g_manager = manager;
	return manager;
}

// What libcamera 0.0.3 can neither stop (an ASSERT aborts) nor destroy (its
// IPA thread is still running: std::terminate) once a streaming camera's
// device vanished: kept, never freed, for the life of the process.
std::vector<std::shared_ptr<void>> &graveyard()
{
	static auto *kept = new std::vector<std::shared_ptr<void>>();
	return *kept;
}

void release_manager(std::shared_ptr<lc::CameraManager> &manager)
{
	std::lock_guard<std::mutex> lock(g_manager_mutex);
	manager.reset();  // the last one stops it, under the lock
}

struct FormatChoice {
	lc::PixelFormat format;
	GrayConversion conversion;
};

GrayConversion plane()
{
	return GrayConversion{};
}

GrayConversion packed_yuv(int luma_offset)
{
	GrayConversion conversion;
	conversion.method = GrayMethod::PackedYuv;
	conversion.luma_offset = luma_offset;
	return conversion;
}

// Byte offsets in memory. libcamera's formats are DRM fourccs, named from
// the most significant byte of a little-endian word: RGB888 is B, G, R in
// memory, BGR888 is R, G, B.
GrayConversion packed_rgb(int bytes_per_pixel, int red, int green, int blue)
{
	GrayConversion conversion;
	conversion.method = GrayMethod::PackedRgb;
	conversion.bytes_per_pixel = bytes_per_pixel;
	conversion.red = red;
	conversion.green = green;
	conversion.blue = blue;
	return conversion;
}

GrayConversion bayer8()
{
	GrayConversion conversion;
	conversion.method = GrayMethod::Bayer8;
	return conversion;
}

// In order of preference: cheapest to Gray8 first.
const std::vector<FormatChoice> &format_choices()
{
	static const std::vector<FormatChoice> choices = {
		{ lc::formats::R8, plane() },
		{ lc::formats::NV12, plane() },
		{ lc::formats::NV21, plane() },
		{ lc::formats::YUV420, plane() },
		{ lc::formats::YVU420, plane() },
		{ lc::formats::NV16, plane() },
		{ lc::formats::NV61, plane() },
		{ lc::formats::YUV422, plane() },
		{ lc::formats::YUYV, packed_yuv(0) },
		{ lc::formats::YVYU, packed_yuv(0) },
		{ lc::formats::UYVY, packed_yuv(1) },
		{ lc::formats::VYUY, packed_yuv(1) },
		{ lc::formats::RGB888, packed_rgb(3, 2, 1, 0) },
		{ lc::formats::BGR888, packed_rgb(3, 0, 1, 2) },
		{ lc::formats::XRGB8888, packed_rgb(4, 2, 1, 0) },
		{ lc::formats::ARGB8888, packed_rgb(4, 2, 1, 0) },
		{ lc::formats::XBGR8888, packed_rgb(4, 0, 1, 2) },
		{ lc::formats::ABGR8888, packed_rgb(4, 0, 1, 2) },
		{ lc::formats::SBGGR8, bayer8() },
		{ lc::formats::SGBRG8, bayer8() },
		{ lc::formats::SGRBG8, bayer8() },
		{ lc::formats::SRGGB8, bayer8() },
	};
	return choices;
}

const FormatChoice *find_choice(const lc::PixelFormat &format)
{
	for (const FormatChoice &choice : format_choices())
		if (choice.format == format)
			return &choice;
	return nullptr;
}

std::string join_formats(const std::vector<lc::PixelFormat> &formats)
{
	std::string names;
	for (const lc::PixelFormat &format : formats)
		names += (names.empty() ? "" : ", ") + format.toString();
	return names.empty() ? "none" : names;
}

std::string join_ids(const std::vector<std::shared_ptr<lc::Camera>> &cameras)
{
	std::string ids;
	for (const std::shared_ptr<lc::Camera> &camera : cameras)
		ids += (ids.empty() ? "'" : ", '") + camera->id() + "'";
	return ids;
}

const char *role_name(lc::StreamRole role)
{
	return role == lc::StreamRole::Raw ? "raw" : "viewfinder";
}

} // namespace

bool parse_libcamera_argument(std::string_view argument, LibcameraOptions &options,
			      std::string &error)
{
	const std::string spec = "camera spec 'libcamera:" + std::string(argument) + "'";
	options = LibcameraOptions{};
	const std::size_t query = argument.find('?');
	options.camera_id = std::string(argument.substr(0, query));
	if (query == std::string_view::npos)
		return true;
	std::string_view rest = argument.substr(query + 1);
	while (!rest.empty()) {
		const std::size_t amp = rest.find('&');
		const std::string_view item = rest.substr(0, amp);
		rest = amp == std::string_view::npos ? std::string_view() : rest.substr(amp + 1);
		const std::size_t equals = item.find('=');
		const std::string_view key = item.substr(0, equals);
		const std::string_view value =
			equals == std::string_view::npos ? std::string_view() : item.substr(equals + 1);
		if (key != "role") {
			error = spec + ": unknown option '" + std::string(key) +
				"' (the libcamera backend knows role=viewfinder|raw)";
			return false;
		}
		if (value == "viewfinder")
			options.raw = false;
		else if (value == "raw")
			options.raw = true;
		else {
			error = spec + ": role '" + std::string(value) +
				"' is not one of viewfinder, raw";
			return false;
		}
	}
	return true;
}

bool list_libcamera_cameras(std::vector<std::string> &ids, std::string &error)
{
	std::shared_ptr<lc::CameraManager> manager = acquire_manager(error);
	if (!manager)
		return false;
	ids.clear();
	for (const std::shared_ptr<lc::Camera> &camera : manager->cameras())
		ids.push_back(camera->id());
	release_manager(manager);
	return true;
}

bool check_libcamera_config(const CameraConfig &config, const std::string &name,
			    std::string &error)
{
	if (config.buffer_count < 1 || config.buffer_count > kLibcameraMaxBuffers)
		error = name + ": buffer_count " + std::to_string(config.buffer_count) +
			" is not in 1.." + std::to_string(kLibcameraMaxBuffers);
	else if (config.width < 0 || config.height < 0 || (config.width == 0) != (config.height == 0))
		error = name + ": requested size " + std::to_string(config.width) + "x" +
			std::to_string(config.height) +
			" is invalid (set both width and height, or neither)";
	else if (!std::isfinite(config.fps) || config.fps < 0.0)
		error = name + ": requested fps " + std::to_string(config.fps) + " is invalid";
	else
		return true;
	return false;
}

LibcameraCamera::LibcameraCamera(LibcameraOptions options)
	: options_(std::move(options))
{
}

LibcameraCamera::~LibcameraCamera()
{
	teardown();
}

bool LibcameraCamera::fail(std::string message)
{
	last_error_ = std::move(message);
	return false;
}

bool LibcameraCamera::configure(const CameraConfig &config)
{
	teardown();
	resume_streaming_ = false;
	last_error_.clear();
	const std::string name =
		"libcamera " + (options_.camera_id.empty() ? "(first camera)" : "'" + options_.camera_id + "'");
	std::string error;
	if (!check_libcamera_config(config, name, error))
		return fail(error);
	config_ = config;
	if (!open_and_configure()) {
		teardown();
		return false;
	}
	configured_ = true;
	return true;
}

bool LibcameraCamera::open_and_configure()
{
	std::string error;
	manager_ = acquire_manager(error);
	if (!manager_)
		return fail(error);
	const std::vector<std::shared_ptr<lc::Camera>> cameras = manager_->cameras();
	if (options_.camera_id.empty()) {
		if (cameras.empty())
			return fail("libcamera: lists no camera (libcamera finds cameras through "
				    "udev: is systemd-udevd running? On a Raspberry Pi, Raspberry "
				    "Pi OS's own libcamera packages are needed, see the README)");
		camera_ = cameras.front();
	} else {
		camera_ = manager_->get(options_.camera_id);
		if (!camera_)
			return fail("libcamera: no camera '" + options_.camera_id + "'; libcamera lists " +
				    (cameras.empty() ? std::string("none") : join_ids(cameras)));
	}
	id_ = camera_->id();
	const std::string label = "libcamera '" + id_ + "'";
	// The video nodes libcamera maps to this camera: while they are gone,
	// so is the camera, whether or not udev told libcamera.
	nodes_.clear();
	if (DIR *dir = ::opendir("/dev")) {
		while (struct dirent *entry = ::readdir(dir)) {
			if (std::strncmp(entry->d_name, "video", 5) != 0)
				continue;
			const std::string path = std::string("/dev/") + entry->d_name;
			struct stat status;
			if (::stat(path.c_str(), &status) == 0 && S_ISCHR(status.st_mode) &&
			    manager_->get(status.st_rdev) == camera_)
				nodes_.emplace_back(path, status.st_rdev);
		}
		::closedir(dir);
	}
	if (const auto model = camera_->properties().get(lc::properties::Model))
		model_ = *model;

	if (camera_->acquire() < 0)
		return fail(label + ": cannot acquire the camera (another process is using it?)");
	acquired_ = true;

	std::vector<lc::StreamRole> roles = { lc::StreamRole::Viewfinder, lc::StreamRole::Raw };
	if (options_.raw)
		roles = { lc::StreamRole::Raw };
	std::string offered;
	for (lc::StreamRole role : roles) {
		std::unique_ptr<lc::CameraConfiguration> configuration =
			camera_->generateConfiguration({ role });
		if (!configuration || configuration->empty()) {
			offered += std::string(offered.empty() ? "" : "; ") + role_name(role) +
				   ": not offered";
			continue;
		}
		std::vector<lc::PixelFormat> formats =
			configuration->at(0).formats().pixelformats();
		if (formats.empty())
			formats.push_back(configuration->at(0).pixelFormat);
		offered += std::string(offered.empty() ? "" : "; ") + role_name(role) + ": " +
			   join_formats(formats);
		const FormatChoice *best = nullptr;
		for (const FormatChoice &choice : format_choices())
			if (!best && std::find(formats.begin(), formats.end(), choice.format) !=
					     formats.end())
				best = &choice;
		if (!best)
			continue;
		lc::StreamConfiguration &stream = configuration->at(0);
		stream.pixelFormat = best->format;
		if (config_.width > 0) {
			const unsigned scale = best->conversion.method == GrayMethod::Bayer8 ? 2 : 1;
			stream.size.width = static_cast<unsigned>(config_.width) * scale;
			stream.size.height = static_cast<unsigned>(config_.height) * scale;
		}
		stream.bufferCount = static_cast<unsigned>(config_.buffer_count);
		const lc::PixelFormat asked_format = stream.pixelFormat;
		const lc::Size asked_size = stream.size;
		if (configuration->validate() == lc::CameraConfiguration::Invalid)
			return fail(label + ": the pipeline rejects " + role_name(role) + " " +
				    asked_format.toString() + " " + asked_size.toString());
		const FormatChoice *validated = find_choice(stream.pixelFormat);
		if (!validated)
			return fail(label + ": asked for " + asked_format.toString() +
				    ", the pipeline set " + stream.pixelFormat.toString() +
				    ", which gazed cannot convert to grey");
		if (config_.width > 0 && stream.size != asked_size)
			return fail(label + ": asked for " + asked_format.toString() + " " +
				    asked_size.toString() + ", the pipeline offers " +
				    stream.size.toString() + " instead");
		if (stream.bufferCount < 1 || stream.bufferCount > kMaxBuffers)
			return fail(label + ": the pipeline wants " +
				    std::to_string(stream.bufferCount) + " buffers; gazed handles 1.." +
				    std::to_string(kMaxBuffers));
		conversion_ = validated->conversion;
		format_name_ = stream.pixelFormat.toString();
		stream_width_ = static_cast<int>(stream.size.width);
		stream_height_ = static_cast<int>(stream.size.height);
		configuration_ = std::move(configuration);
		break;
	}
	if (!configuration_)
		return fail(label + ": offers no format gazed converts to grey (" + offered +
			    "; gazed takes R8, NV12, NV21, YUV420, YVU420, NV16, NV61, YUV422, "
			    "YUYV, YVYU, UYVY, VYUY, RGB888, BGR888, XRGB8888, XBGR8888, "
			    "ARGB8888, ABGR8888 and 8-bit Bayer)");

	const int configured = camera_->configure(configuration_.get());
	if (configured < 0)
		return fail(label + ": configure " + format_name_ + " " +
			    configuration_->at(0).size.toString() + " failed: " +
			    std::strerror(-configured));
	const lc::StreamConfiguration &stream = configuration_->at(0);
	stream_ = stream.stream();
	const std::size_t bytes_per_pixel =
		conversion_.method == GrayMethod::PackedYuv
			? 2
			: (conversion_.method == GrayMethod::PackedRgb ? conversion_.bytes_per_pixel : 1);
	stream_stride_ = stream.stride > 0 ? static_cast<int>(stream.stride)
					   : static_cast<int>(stream.size.width * bytes_per_pixel);
	gray_size(conversion_, stream_width_, stream_height_, width_, height_);
	if (width_ < 1 || height_ < 1)
		return fail(label + ": stream " + stream.toString() + " gives no image");
	source_bytes_ = gray_source_bytes(conversion_, stream_width_, stream_height_, stream_stride_);

	if (!map_buffers())
		return false;

	fps_ = 0.0;
	if (config_.fps > 0.0) {
		if (camera_->controls().find(&lc::controls::FrameDurationLimits) ==
		    camera_->controls().end())
			return fail(label + ": the camera does not let the frame rate be set (no "
					    "FrameDurationLimits control; asked for " +
				    std::to_string(config_.fps) + " fps)");
		fps_ = config_.fps;
	}

	frame_bytes_ = static_cast<std::size_t>(width_) * static_cast<std::size_t>(height_);
	pool_.allocate(config_.buffer_count, frame_bytes_);
	camera_->requestCompleted.connect(this, &LibcameraCamera::on_request_completed);
	camera_->disconnected.connect(this, &LibcameraCamera::on_disconnected);
	error_label_ = label;
	last_error_.reserve(512);
	return true;
}

bool LibcameraCamera::map_buffers()
{
	const std::string label = "libcamera '" + id_ + "'";
	allocator_ = std::make_unique<lc::FrameBufferAllocator>(camera_);
	const int count = allocator_->allocate(stream_);
	if (count < 0)
		return fail(label + ": cannot allocate buffers: " + std::strerror(-count));
	const std::vector<std::unique_ptr<lc::FrameBuffer>> &buffers = allocator_->buffers(stream_);
	if (buffers.empty() || buffers.size() > kMaxBuffers)
		return fail(label + ": the pipeline allocated " + std::to_string(buffers.size()) +
			    " buffers; gazed handles 1.." + std::to_string(kMaxBuffers));
	buffers_.resize(buffers.size());
	for (std::size_t index = 0; index < buffers.size(); index++) {
		const lc::FrameBuffer &buffer = *buffers[index];
		if (buffer.planes().empty())
			return fail(label + ": buffer " + std::to_string(index) + " has no planes");
		const lc::FrameBuffer::Plane &first = buffer.planes()[0];
		const std::size_t offset =
			first.offset == lc::FrameBuffer::Plane::kInvalidOffset ? 0 : first.offset;
		if (first.length < source_bytes_)
			return fail(label + ": buffer " + std::to_string(index) + " plane 0 holds " +
				    std::to_string(first.length) + " bytes, a " + format_name_ +
				    " frame needs " + std::to_string(source_bytes_));
		// The plane may sit at an offset inside its dmabuf: map from the
		// start of the dmabuf (mmap offsets must be page aligned).
		const std::size_t map_length = offset + first.length;
		void *start = ::mmap(nullptr, map_length, PROT_READ, MAP_SHARED, first.fd.get(), 0);
		if (start == MAP_FAILED)
			return fail(label + ": mmap of buffer " + std::to_string(index) +
				    " failed: " + std::strerror(errno));
		buffers_[index].maps.emplace_back(start, map_length);
		buffers_[index].plane0 = static_cast<const std::uint8_t *>(start) + offset;
		buffers_[index].plane0_bytes = first.length;

		std::unique_ptr<lc::Request> request = camera_->createRequest(index);
		if (!request)
			return fail(label + ": cannot create request " + std::to_string(index));
		const int added = request->addBuffer(stream_, buffers[index].get());
		if (added < 0)
			return fail(label + ": cannot add buffer " + std::to_string(index) +
				    " to its request: " + std::strerror(-added));
		requests_.push_back(std::move(request));
	}
	return true;
}

bool LibcameraCamera::nodes_gone() const
{
	if (nodes_.empty())
		return false;  // unknown: libcamera mapped no node to this camera
	for (const auto &node : nodes_) {
		struct stat status;
		if (::stat(node.first.c_str(), &status) == 0 && S_ISCHR(status.st_mode) &&
		    status.st_rdev == node.second)
			return false;
	}
	return true;
}

void LibcameraCamera::stop_streaming()
{
	{
		std::lock_guard<std::mutex> lock(mutex_);
		stopping_ = true;
	}
	if (requeue_thread_.joinable()) {
		requeue_cv_.notify_all();
		requeue_thread_.join();
	}
	bool gone = false;
	{
		std::lock_guard<std::mutex> lock(mutex_);
		gone = disconnected_ || cancelled_ > 0;
	}
	gone = gone || nodes_gone();
	// libcamera 0.0.3 aborts the process (an ASSERT in PipelineHandler::
	// stop()) when a camera whose device vanished is stopped with requests
	// still queued in the dead V4L2 device; teardown() drops such a camera
	// without stopping it.
	if (streaming_ && camera_ && !gone)
		camera_->stop();  // cancels what is in flight
	vanished_while_streaming_ = vanished_while_streaming_ || (streaming_ && camera_ && gone);
	streaming_ = false;
	std::lock_guard<std::mutex> lock(mutex_);
	completed_.clear();
	requeue_.clear();
}

void LibcameraCamera::teardown()
{
	if (camera_) {
		camera_->requestCompleted.disconnect(this);
		camera_->disconnected.disconnect(this);
	}
	stop_streaming();
	if (vanished_while_streaming_ && camera_) {
		// See graveyard(): keep everything libcamera may still touch.
		std::lock_guard<std::mutex> lock(g_manager_mutex);
		graveyard().push_back(std::shared_ptr<void>(std::move(allocator_)));
		auto requests = std::make_shared<std::vector<std::unique_ptr<lc::Request>>>(
			std::move(requests_));
		graveyard().push_back(requests);
		graveyard().push_back(camera_);
		graveyard().push_back(manager_);
		requests_.clear();
		buffers_.clear();  // the mappings stay: harmless, and the buffers are kept
	}
	for (MappedBuffer &buffer : buffers_)
		for (const auto &map : buffer.maps)
			::munmap(map.first, map.second);
	buffers_.clear();
	allocator_.reset();
	configuration_.reset();
	if (camera_ && acquired_)
		camera_->release();  // -EBUSY for a vanished camera never stopped
	acquired_ = false;
	camera_.reset();
	stream_ = nullptr;
	if (manager_)
		release_manager(manager_);
	// Last: a vanished pipeline may still list our requests as queued; it
	// is gone with the manager (unless another instance holds it).
	requests_.clear();
	configured_ = false;
	std::lock_guard<std::mutex> lock(mutex_);
	disconnected_ = false;
	cancelled_ = 0;
	queue_error_ = 0;
}

bool LibcameraCamera::start()
{
	if (!configured_)
		return fail("libcamera " + (options_.camera_id.empty() ? std::string("(first camera)")
								     : "'" + options_.camera_id + "'") +
			    ": start() before a successful configure()");
	if (streaming_)
		return true;
	lc::ControlList controls(lc::controls::controls);
	if (fps_ > 0.0) {
		const std::int64_t frame_us = std::llround(1e6 / fps_);
		controls.set(lc::controls::FrameDurationLimits, { frame_us, frame_us });
	}
	int result = camera_->start(fps_ > 0.0 ? &controls : nullptr);
	if (result < 0)
		return fail(error_label_ + ": start failed: " + std::strerror(-result));
	streaming_ = true;
	{
		std::lock_guard<std::mutex> lock(mutex_);
		completed_.clear();
		requeue_.clear();
		stopping_ = false;
		queue_error_ = 0;
		cancelled_ = 0;
	}
	for (std::unique_ptr<lc::Request> &request : requests_) {
		request->reuse(lc::Request::ReuseBuffers);
		result = camera_->queueRequest(request.get());
		if (result < 0) {
			stop_streaming();
			return fail(error_label_ + ": queueing request " +
				    std::to_string(request->cookie()) +
				    " failed: " + std::strerror(-result));
		}
	}
	requeue_thread_ = std::thread(&LibcameraCamera::requeue_loop, this);
	pool_.free_all();
	have_sequence_ = false;
	sequence_ = 0;
	dropped_ = 0;
	driver_timestamped_ = 0;
	completion_timestamped_ = 0;
	last_error_.clear();
	resume_streaming_ = true;
	return true;
}

void LibcameraCamera::stop()
{
	resume_streaming_ = false;
	stop_streaming();
}

bool LibcameraCamera::reopen()
{
	const bool resume = resume_streaming_;
	const CameraConfig config = config_;
	teardown();
	if (vanished_while_streaming_) {
		// The old manager is kept alive (graveyard()), so libcamera would
		// neither enumerate afresh nor allow a second manager.
		return fail(error_label_ + ": libcamera 0.0.3 cannot let go of a camera whose "
					   "device vanished while streaming (stopping it aborts); the "
					   "process must end to use the camera again (gazed's "
					   "gazed-libcamera-helper is replaced)");
	}
	const bool configured = configure(config);
	resume_streaming_ = resume;
	if (!configured)
		return false;
	return resume ? start() : true;
}

// libcamera's thread.
void LibcameraCamera::on_request_completed(lc::Request *request)
{
	const std::int64_t now = monotonic_ns();
	const int index = static_cast<int>(request->cookie());
	{
		std::lock_guard<std::mutex> lock(mutex_);
		if (request->status() == lc::Request::RequestCancelled) {
			// stop() cancels what is in flight (start() queues it again).
			// Otherwise the pipeline could not queue it: its device failed
			// or vanished, which libcamera may report as disconnected only
			// later (it needs udev's remove event), or never.
			if (stopping_)
				return;
			cancelled_++;
		} else {
			completed_ns_[index] = now;
			completed_.push(index);
		}
	}
	completed_cv_.notify_all();
}

// libcamera's thread.
void LibcameraCamera::on_disconnected()
{
	{
		std::lock_guard<std::mutex> lock(mutex_);
		disconnected_ = true;
	}
	completed_cv_.notify_all();
}

void LibcameraCamera::requeue_loop()
{
	std::unique_lock<std::mutex> lock(mutex_);
	for (;;) {
		requeue_cv_.wait(lock, [this] { return stopping_ || requeue_.size > 0; });
		if (stopping_)
			return;
		const int index = requeue_.pop();
		lock.unlock();
		lc::Request *request = requests_[index].get();
		request->reuse(lc::Request::ReuseBuffers);
		const int result = camera_->queueRequest(request);
		lock.lock();
		if (result < 0 && queue_error_ == 0) {
			queue_error_ = -result;
			completed_cv_.notify_all();
		}
	}
}

CaptureStatus LibcameraCamera::acquire(FrameView &out, int timeout_ms)
{
	if (!streaming_) {
		last_error_ = "libcamera: acquire() while not started";
		return CaptureStatus::Error;
	}
	const std::int64_t deadline_ns =
		timeout_ms < 0 ? INT64_MAX
			       : monotonic_ns() + static_cast<std::int64_t>(timeout_ms) * 1000000;

	// libcamera keeps capturing into the requests still queued.
	const int slot = pool_.wait_for_free(deadline_ns);
	if (slot < 0)
		return CaptureStatus::Timeout;

	int index = -1;
	std::int64_t completed_ns = 0;
	{
		std::unique_lock<std::mutex> lock(mutex_);
		const auto ready = [this] {
			return completed_.size > 0 || disconnected_ || cancelled_ > 0 ||
			       queue_error_ != 0;
		};
		if (deadline_ns == INT64_MAX) {
			completed_cv_.wait(lock, ready);
		} else {
			const auto deadline = std::chrono::steady_clock::now() +
					      std::chrono::nanoseconds(deadline_ns - monotonic_ns());
			if (!completed_cv_.wait_until(lock, deadline, ready)) {
				lock.unlock();
				// Belt and braces: the manager may have dropped the camera
				// (udev's remove event) before its disconnected signal.
				if (nodes_gone() || !manager_->get(id_)) {
					std::lock_guard<std::mutex> relock(mutex_);
					disconnected_ = true;
				} else {
					return CaptureStatus::Timeout;
				}
				lock.lock();
			}
		}
		if (disconnected_ || cancelled_ > 0 || queue_error_ != 0) {
			char message[512];
			if (cancelled_ > 0 && !disconnected_)
				std::snprintf(message, sizeof message,
					      "%s: libcamera cancelled a request while streaming (the "
					      "camera failed or was disconnected; reopen() to retry)",
					      error_label_.c_str());
			else if (disconnected_)
				std::snprintf(message, sizeof message,
					      "%s: the camera was disconnected (unplugged or its "
					      "driver unbound; reopen() to retry)",
					      error_label_.c_str());
			else
				std::snprintf(message, sizeof message,
					      "%s: queueing a request failed: %s (reopen() to retry)",
					      error_label_.c_str(), std::strerror(queue_error_));
			last_error_.assign(message);
			return CaptureStatus::Error;
		}
		index = completed_.pop();
		completed_ns = completed_ns_[index];
	}

	lc::Request *request = requests_[index].get();
	const lc::FrameBuffer *buffer = request->buffers().begin()->second;
	const lc::FrameMetadata &metadata = buffer->metadata();

	if (!have_sequence_) {
		sequence_ = metadata.sequence;
		have_sequence_ = true;
	} else {
		const std::uint32_t step = metadata.sequence - last_sequence32_;
		sequence_ += step == 0 ? 1 : step;
		if (step > 1)
			dropped_ += step - 1;
	}
	last_sequence32_ = metadata.sequence;

	const std::size_t used =
		metadata.planes().empty() ? 0 : metadata.planes()[0].bytesused;
	const bool short_frame = used != 0 && used < source_bytes_;
	if (metadata.status != lc::FrameMetadata::FrameSuccess || short_frame) {
		{
			std::lock_guard<std::mutex> lock(mutex_);
			requeue_.push(index);
		}
		requeue_cv_.notify_one();
		skipped_++;
		char message[512];
		std::snprintf(message, sizeof message, "%s: frame %llu skipped: %s (%zu of %zu bytes)",
			      error_label_.c_str(), static_cast<unsigned long long>(sequence_),
			      short_frame ? "short frame" : "libcamera marked it as failed", used,
			      source_bytes_);
		last_error_.assign(message);
		return CaptureStatus::Skipped;
	}

	// SensorTimestamp is documented as CLOCK_BOOTTIME but comes from the
	// V4L2 buffer (CLOCK_MONOTONIC): the two differ only after a suspend,
	// so a value that does not sit just before the completion is not used.
	std::int64_t t_ns = static_cast<std::int64_t>(metadata.timestamp);
	if (const std::optional<std::int64_t> sensor =
		    request->metadata().get(lc::controls::SensorTimestamp))
		t_ns = *sensor;
	if (t_ns > 0 && t_ns <= completed_ns && completed_ns - t_ns < kMaxTimestampAgeNs) {
		driver_timestamped_++;
	} else {
		t_ns = completed_ns;
		completion_timestamped_++;
	}

	std::uint8_t *target = pool_.buffer(slot);
	convert_to_gray(conversion_, buffers_[index].plane0, stream_stride_, stream_width_,
			stream_height_, target);
	{
		std::lock_guard<std::mutex> lock(mutex_);
		requeue_.push(index);
	}
	requeue_cv_.notify_one();

	pool_.hand_out(slot, width_, height_, t_ns, sequence_, dropped_, out);
	return CaptureStatus::Ok;
}

void LibcameraCamera::release(const FrameView &frame)
{
	pool_.release(frame.buffer_index);
}

std::string LibcameraCamera::describe() const
{
	std::string text = "libcamera:" + options_.camera_id;
	if (!configured_)
		return text;
	char details[256];
	std::snprintf(details, sizeof details, " ('%s'%s%s) %s %dx%d, delivered as Gray8 %dx%d",
		      id_.c_str(), model_.empty() ? "" : ", ", model_.c_str(), format_name_.c_str(),
		      stream_width_, stream_height_, width_, height_);
	std::string nodes;
	for (const auto &node : nodes_)
		nodes += (nodes.empty() ? ", nodes " : " ") + node.first;
	return text + details + nodes;
}

} // namespace gazed::hal
