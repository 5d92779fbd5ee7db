// The replay backend; the source kinds and the timestamp rules are described
// in replay_camera.h.
#include "hal/replay/replay_camera.h"

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cstdint>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <system_error>
#include <time.h>

#include <fcntl.h>
#include <glob.h>
#include <sys/stat.h>
#include <unistd.h>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

namespace gazed::hal {

namespace {

constexpr double kDefaultImageFps = 30.0;
constexpr int kMaxBufferCount = 64;

std::int64_t monotonic_ns()
{
	struct timespec now;
	clock_gettime(CLOCK_MONOTONIC, &now);
	return static_cast<std::int64_t>(now.tv_sec) * 1000000000 + now.tv_nsec;
}

void sleep_until_ns(std::int64_t deadline_ns)
{
	struct timespec deadline;
	deadline.tv_sec = static_cast<time_t>(deadline_ns / 1000000000);
	deadline.tv_nsec = static_cast<long>(deadline_ns % 1000000000);
	while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &deadline, nullptr) == EINTR) {
	}
}

bool has_image_extension(const std::filesystem::path &path)
{
	static constexpr const char *kExtensions[] = {
		".png", ".jpg", ".jpeg", ".bmp", ".pgm", ".ppm", ".pnm",
		".pbm", ".tif", ".tiff", ".webp",
	};
	std::string extension = path.extension().string();
	std::transform(extension.begin(), extension.end(), extension.begin(),
		       [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
	for (const char *known : kExtensions) {
		if (extension == known)
			return true;
	}
	return false;
}

bool has_glob_characters(const std::string &path)
{
	return path.find_first_of("*?[") != std::string::npos;
}

// Reads a whole file into bytes, whose capacity is reused.
bool read_file(const std::string &path, std::vector<std::uint8_t> &bytes, std::string &error)
{
	int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
	if (fd < 0) {
		error = std::strerror(errno);
		return false;
	}
	struct stat status;
	if (::fstat(fd, &status) != 0) {
		error = std::strerror(errno);
		::close(fd);
		return false;
	}
	bytes.resize(static_cast<std::size_t>(status.st_size));
	std::size_t done = 0;
	while (done < bytes.size()) {
		ssize_t got = ::read(fd, bytes.data() + done, bytes.size() - done);
		if (got < 0 && errno == EINTR)
			continue;
		if (got <= 0) {
			error = got < 0 ? std::strerror(errno) : "file shrank while reading";
			::close(fd);
			return false;
		}
		done += static_cast<std::size_t>(got);
	}
	::close(fd);
	return true;
}

bool starts_with_recording_magic(const std::string &path)
{
	int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
	if (fd < 0)
		return false;
	std::array<char, kRecordingMagic.size()> magic{};
	ssize_t got = ::read(fd, magic.data(), magic.size());
	::close(fd);
	return got == static_cast<ssize_t>(magic.size()) && magic == kRecordingMagic;
}

std::int64_t media_time_ns(std::uint64_t index, double fps)
{
	return std::llround(static_cast<double>(index) * 1e9 / fps);
}

} // namespace

ReplayCamera::ReplayCamera(std::string path)
	: path_(std::move(path))
{
}

ReplayCamera::~ReplayCamera()
{
	stop();
}

bool ReplayCamera::fail(std::string message)
{
	last_error_ = std::move(message);
	return false;
}

bool ReplayCamera::configure(const CameraConfig &config)
{
	stop();
	configured_ = false;
	kind_ = SourceKind::None;
	capture_.release();
	reader_.close();
	image_paths_.clear();
	last_error_.clear();
	source_width_ = 0;
	source_height_ = 0;
	width_ = 0;
	height_ = 0;
	fps_ = 0.0;
	source_frame_count_ = -1;

	if (config.buffer_count < 1 || config.buffer_count > kMaxBufferCount)
		return fail("replay " + path_ + ": buffer_count " +
			    std::to_string(config.buffer_count) + " is not in 1.." +
			    std::to_string(kMaxBufferCount));
	if (config.width < 0 || config.height < 0 || config.width > kRecordingMaxDimension ||
	    config.height > kRecordingMaxDimension || (config.width == 0) != (config.height == 0))
		return fail("replay " + path_ + ": requested size " + std::to_string(config.width) +
			    "x" + std::to_string(config.height) +
			    " is invalid (set both width and height, or neither)");
	if (!std::isfinite(config.fps) || config.fps < 0.0)
		return fail("replay " + path_ + ": requested fps " + std::to_string(config.fps) +
			    " is invalid");
	config_ = config;

	if (!open_source())
		return false;

	width_ = config.width > 0 ? config.width : source_width_;
	height_ = config.height > 0 ? config.height : source_height_;
	period_ns_ = std::llround(1e9 / fps_);
	frame_bytes_ = static_cast<std::size_t>(width_) * static_cast<std::size_t>(height_);
	pool_.allocate(config.buffer_count, frame_bytes_);

	const bool resizing = width_ != source_width_ || height_ != source_height_;
	if (resizing)
		gray_.create(source_height_, source_width_, CV_8UC1);
	if (resizing && kind_ == SourceKind::Recording)
		recording_pixels_.assign(reader_.frame_bytes(), 0);
	else
		recording_pixels_.clear();

	configured_ = true;
	return true;
}

bool ReplayCamera::open_source()
{
	std::string error;
	bool opened = false;
	struct stat status;
	if (::stat(path_.c_str(), &status) == 0) {
		if (::access(path_.c_str(), S_ISDIR(status.st_mode) ? R_OK | X_OK : R_OK) != 0)
			error = "replay " + path_ + ": cannot read: " + std::strerror(errno);
		else if (S_ISDIR(status.st_mode))
			opened = open_images(error);
		else if (starts_with_recording_magic(path_))
			opened = open_recording(error);
		else if (has_image_extension(path_))
			opened = open_images(error);
		else
			opened = open_video(error);
	} else if (has_glob_characters(path_)) {
		opened = open_images(error);
	} else {
		error = "replay " + path_ + ": no such file or folder";
	}
	if (!opened) {
		kind_ = SourceKind::None;
		return fail(error);
	}
	return true;
}

bool ReplayCamera::open_video(std::string &error)
{
	try {
		if (!capture_.open(path_, cv::CAP_FFMPEG)) {
			error = "replay " + path_ +
				": not a gazed recording, an image or a video file OpenCV can read";
			return false;
		}
		if (!capture_.read(decoded_) || decoded_.empty()) {
			error = "replay " + path_ + ": video has no decodable frame";
			capture_.release();
			return false;
		}
		const double file_fps = capture_.get(cv::CAP_PROP_FPS);
		const double count = capture_.get(cv::CAP_PROP_FRAME_COUNT);
		source_frame_count_ = count > 0 ? static_cast<std::int64_t>(count) : -1;
		source_width_ = decoded_.cols;
		source_height_ = decoded_.rows;
		if (std::isfinite(file_fps) && file_fps > 0.0) {
			if (config_.fps > 0.0 &&
			    std::abs(config_.fps - file_fps) > 1e-6 * file_fps) {
				error = "replay " + path_ + ": cannot deliver " +
					std::to_string(config_.fps) + " fps, the video is " +
					std::to_string(file_fps) + " fps";
				capture_.release();
				return false;
			}
			fps_ = file_fps;
		} else {
			// The container gives no rate: take the requested one.
			fps_ = config_.fps > 0.0 ? config_.fps : kDefaultImageFps;
		}
	} catch (const cv::Exception &exception) {
		error = "replay " + path_ + ": OpenCV cannot open the video: " + exception.what();
		capture_.release();
		return false;
	}
	kind_ = SourceKind::Video;
	needs_rewind_ = true;  // the probe read the first frame
	return true;
}

bool ReplayCamera::open_recording(std::string &error)
{
	if (!reader_.open(path_, error))
		return false;
	const RecordingHeader &header = reader_.header();
	if (header.fps > 0.0 && config_.fps > 0.0 &&
	    std::abs(config_.fps - header.fps) > 1e-6 * header.fps) {
		error = "replay " + path_ + ": cannot deliver " + std::to_string(config_.fps) +
			" fps, the recording is " + std::to_string(header.fps) + " fps";
		reader_.close();
		return false;
	}
	fps_ = header.fps > 0.0 ? header.fps
				: (config_.fps > 0.0 ? config_.fps : kDefaultImageFps);
	source_width_ = header.width;
	source_height_ = header.height;
	source_frame_count_ = -1;
	kind_ = SourceKind::Recording;
	needs_rewind_ = false;
	return true;
}

bool ReplayCamera::open_images(std::string &error)
{
	namespace fs = std::filesystem;
	std::error_code code;
	std::string what;
	if (fs::is_directory(path_, code)) {
		what = "folder";
		for (fs::directory_iterator it(path_, code), end; !code && it != end;
		     it.increment(code)) {
			if (it->is_regular_file(code) && has_image_extension(it->path()))
				image_paths_.push_back(it->path().string());
		}
		if (code) {
			error = "replay " + path_ + ": cannot list the folder: " + code.message();
			return false;
		}
		if (image_paths_.empty()) {
			error = "replay " + path_ + ": the folder holds no image files";
			return false;
		}
	} else if (fs::exists(path_, code)) {
		what = "image";
		image_paths_.push_back(path_);
	} else {
		what = "glob";
		glob_t matches;
		int result = ::glob(path_.c_str(), 0, nullptr, &matches);
		if (result == 0) {
			for (std::size_t i = 0; i < matches.gl_pathc; i++) {
				if (fs::is_regular_file(matches.gl_pathv[i], code))
					image_paths_.push_back(matches.gl_pathv[i]);
			}
		}
		globfree(&matches);
		if (result != 0 && result != GLOB_NOMATCH) {
			error = "replay " + path_ + ": glob failed (read error)";
			return false;
		}
		if (image_paths_.empty()) {
			error = "replay " + path_ + ": the glob matches no files";
			return false;
		}
	}
	// Byte order of names, independent of locale and directory order.
	std::sort(image_paths_.begin(), image_paths_.end());

	// Size the read buffer for the largest file, and the frame size from the
	// first image that decodes.
	std::size_t largest = 0;
	for (const std::string &image : image_paths_) {
		struct stat status;
		if (::stat(image.c_str(), &status) == 0)
			largest = std::max(largest, static_cast<std::size_t>(status.st_size));
	}
	file_bytes_.reserve(largest);

	std::string first_failure;
	for (const std::string &image : image_paths_) {
		std::string read_error;
		bool decoded = false;
		if (read_file(image, file_bytes_, read_error)) {
			try {
				decoded_.release();
				cv::imdecode(file_bytes_, cv::IMREAD_ANYCOLOR, &decoded_);
				decoded = !decoded_.empty();
			} catch (const cv::Exception &exception) {
				read_error = exception.what();
			}
		}
		if (decoded) {
			source_width_ = decoded_.cols;
			source_height_ = decoded_.rows;
			break;
		}
		if (first_failure.empty())
			first_failure = image + (read_error.empty() ? "" : ": " + read_error);
	}
	if (source_width_ <= 0 || source_height_ <= 0) {
		error = "replay " + path_ + ": " +
			(what == "image" ? "cannot decode the image"
					 : "no image of the " + what + " decodes (first: " +
						   first_failure + ")");
		image_paths_.clear();
		return false;
	}

	fps_ = config_.fps > 0.0 ? config_.fps : kDefaultImageFps;
	source_frame_count_ = static_cast<std::int64_t>(image_paths_.size());
	kind_ = SourceKind::Images;
	needs_rewind_ = false;
	return true;
}

bool ReplayCamera::rewind_source()
{
	switch (kind_) {
	case SourceKind::Video:
		try {
			capture_.release();
			if (!capture_.open(path_, cv::CAP_FFMPEG))
				return fail("replay " + path_ + ": cannot reopen the video");
		} catch (const cv::Exception &exception) {
			return fail("replay " + path_ + ": cannot reopen the video: " +
				    exception.what());
		}
		break;
	case SourceKind::Recording:
		reader_.rewind();
		break;
	case SourceKind::Images:
	case SourceKind::None:
		break;
	}
	pass_index_ = 0;
	frames_this_pass_ = 0;
	return true;
}

bool ReplayCamera::start()
{
	if (!configured_)
		return fail("replay " + path_ + ": start() before a successful configure()");
	if (started_)
		return true;
	if (needs_rewind_ && !rewind_source())
		return false;
	needs_rewind_ = true;
	pass_index_ = 0;
	frames_this_pass_ = 0;
	total_index_ = 0;
	skipped_ = 0;
	t_offset_ = 0;
	sequence_offset_ = 0;
	dropped_offset_ = 0;
	have_first_ = false;
	have_last_ = false;
	pending_ = false;
	pacing_anchored_ = false;
	pool_.free_all();
	last_error_.clear();
	started_ = true;
	return true;
}

void ReplayCamera::stop()
{
	if (pending_ && pending_frame_.buffer_index >= 0)
		pool_.release(pending_frame_.buffer_index);
	pending_ = false;
	started_ = false;
}

bool ReplayCamera::convert_into(const cv::Mat &decoded, std::uint8_t *target)
{
	cv::Mat out(height_, width_, CV_8UC1, target);
	const bool resizing = decoded.cols != width_ || decoded.rows != height_;
	cv::Mat &gray = resizing ? gray_ : out;
	if (decoded.depth() != CV_8U)
		return false;
	switch (decoded.channels()) {
	case 1:
		decoded.copyTo(gray);
		break;
	case 3:
		cv::cvtColor(decoded, gray, cv::COLOR_BGR2GRAY);
		break;
	case 4:
		cv::cvtColor(decoded, gray, cv::COLOR_BGRA2GRAY);
		break;
	default:
		return false;
	}
	if (resizing) {
		const bool shrinking = width_ <= gray.cols && height_ <= gray.rows;
		cv::resize(gray, out, out.size(), 0.0, 0.0,
			   shrinking ? cv::INTER_AREA : cv::INTER_LINEAR);
	}
	// OpenCV reallocates instead of failing when the sizes disagree.
	return out.data == target;
}

ReplayCamera::ReadResult ReplayCamera::read_video(std::uint8_t *target)
{
	try {
		if (!capture_.read(decoded_) || decoded_.empty())
			return ReadResult::End;
		if (!convert_into(decoded_, target)) {
			last_error_ = "replay " + path_ + ": frame " + std::to_string(pass_index_) +
				      ": unsupported decoded pixel layout";
			return ReadResult::Unreadable;
		}
	} catch (const cv::Exception &exception) {
		last_error_ = "replay " + path_ + ": frame " + std::to_string(pass_index_) + ": " +
			      exception.what();
		return ReadResult::Unreadable;
	}
	return ReadResult::Frame;
}

ReplayCamera::ReadResult ReplayCamera::read_image(std::uint8_t *target)
{
	if (pass_index_ >= static_cast<std::int64_t>(image_paths_.size()))
		return ReadResult::End;
	const std::string &image = image_paths_[static_cast<std::size_t>(pass_index_)];
	std::string reason;
	try {
		if (!read_file(image, file_bytes_, reason)) {
			reason = "cannot read: " + reason;
		} else {
			// imdecode() leaves dst untouched for unknown data, so start
			// empty: stale pixels must never pass for a decoded frame.
			decoded_.release();
			cv::imdecode(file_bytes_, cv::IMREAD_ANYCOLOR, &decoded_);
			if (decoded_.empty())
				reason = "cannot decode the image";
			else if (!convert_into(decoded_, target))
				reason = "unsupported pixel layout";
		}
	} catch (const cv::Exception &exception) {
		reason = exception.what();
	}
	if (!reason.empty()) {
		last_error_ = "replay " + path_ + ": frame " + std::to_string(pass_index_) + " (" +
			      image + "): " + reason;
		return ReadResult::Unreadable;
	}
	return ReadResult::Frame;
}

ReplayCamera::ReadResult ReplayCamera::read_recording(std::uint8_t *target)
{
	const bool resizing = !recording_pixels_.empty();
	std::span<std::uint8_t> pixels = resizing
						 ? std::span<std::uint8_t>(recording_pixels_)
						 : std::span<std::uint8_t>(target, frame_bytes_);
	RecordedFrame recorded;
	switch (reader_.read_next(recorded, pixels, last_error_)) {
	case RecordingStatus::Ok:
		break;
	case RecordingStatus::EndOfStream:
		return ReadResult::End;
	case RecordingStatus::Corrupt:
	case RecordingStatus::Truncated:
		return ReadResult::Unreadable;
	case RecordingStatus::Error:
		return ReadResult::Failed;
	}
	if (resizing) {
		try {
			cv::Mat source(source_height_, source_width_, CV_8UC1,
				       recording_pixels_.data());
			if (!convert_into(source, target)) {
				last_error_ = "replay " + path_ + ": frame " +
					      std::to_string(recorded.frame_index) +
					      ": resize failed";
				return ReadResult::Unreadable;
			}
		} catch (const cv::Exception &exception) {
			last_error_ = "replay " + path_ + ": frame " +
				      std::to_string(recorded.frame_index) + ": " +
				      exception.what();
			return ReadResult::Unreadable;
		}
	}

	if (!have_first_) {
		first_t_ns_ = recorded.t_ns;
		first_sequence_ = recorded.sequence;
		first_dropped_ = recorded.dropped;
		have_first_ = true;
	}
	pending_frame_.t_ns = recorded.t_ns + t_offset_;
	pending_frame_.sequence = recorded.sequence + sequence_offset_;
	pending_frame_.dropped = recorded.dropped + dropped_offset_;
	return ReadResult::Frame;
}

ReplayCamera::ReadResult ReplayCamera::read_frame(int index)
{
	std::uint8_t *target = pool_.buffer(index);
	ReadResult result = ReadResult::End;
	switch (kind_) {
	case SourceKind::Video:
		result = read_video(target);
		break;
	case SourceKind::Images:
		result = read_image(target);
		break;
	case SourceKind::Recording:
		result = read_recording(target);
		break;
	case SourceKind::None:
		last_error_ = "replay " + path_ + ": no source";
		return ReadResult::Failed;
	}
	if (result == ReadResult::End || result == ReadResult::Failed)
		return result;

	// A source frame was consumed, readable or not.
	frames_this_pass_++;
	pass_index_++;
	if (kind_ != SourceKind::Recording) {
		// File sources: the frame's number and time are its position.
		pending_frame_.sequence = total_index_;
		pending_frame_.t_ns = media_time_ns(total_index_, fps_);
	}
	total_index_++;
	if (result == ReadResult::Unreadable) {
		skipped_++;
		return result;
	}
	if (kind_ != SourceKind::Recording)
		pending_frame_.dropped = skipped_;

	pending_frame_.data = target;
	pending_frame_.bytes = frame_bytes_;
	pending_frame_.format = PixelFormat::Gray8;
	pending_frame_.width = width_;
	pending_frame_.height = height_;
	pending_frame_.stride = width_;
	pending_frame_.buffer_index = index;
	last_t_ns_ = pending_frame_.t_ns;
	last_sequence_ = pending_frame_.sequence;
	last_dropped_ = pending_frame_.dropped;
	have_last_ = true;
	return ReadResult::Frame;
}

CaptureStatus ReplayCamera::acquire(FrameView &out, int timeout_ms)
{
	if (!started_) {
		last_error_ = "replay " + path_ + ": acquire() while not started";
		return CaptureStatus::Error;
	}
	const std::int64_t entry_ns = monotonic_ns();
	const std::int64_t deadline_ns =
		timeout_ms < 0 ? INT64_MAX
			       : entry_ns + static_cast<std::int64_t>(timeout_ms) * 1000000;

	if (!pending_) {
		int index = pool_.find_free();
		while (index < 0) {
			// The consumer (maybe another thread) holds every buffer.
			if (monotonic_ns() >= deadline_ns)
				return CaptureStatus::Timeout;
			sleep_until_ns(std::min(deadline_ns, monotonic_ns() + 1000000));
			index = pool_.find_free();
		}

		ReadResult result = read_frame(index);
		if (result == ReadResult::End && config_.loop && frames_this_pass_ > 0) {
			// Continue after the last frame of this pass.
			if (kind_ == SourceKind::Recording && have_first_ && have_last_) {
				t_offset_ = last_t_ns_ + period_ns_ - first_t_ns_;
				sequence_offset_ = last_sequence_ + 1 - first_sequence_;
				dropped_offset_ = last_dropped_ - first_dropped_;
			}
			if (!rewind_source())
				return CaptureStatus::Error;
			result = read_frame(index);
		}
		switch (result) {
		case ReadResult::Frame:
			break;
		case ReadResult::End:
			return CaptureStatus::EndOfStream;
		case ReadResult::Unreadable:
			return CaptureStatus::Skipped;
		case ReadResult::Failed:
			return CaptureStatus::Error;
		}
		pool_.mark_in_use(index);
		pending_ = true;
	}

	if (config_.realtime) {
		if (!pacing_anchored_) {
			pacing_wall_ns_ = entry_ns;
			pacing_media_ns_ = pending_frame_.t_ns;
			pacing_anchored_ = true;
		}
		const std::int64_t due_ns =
			pacing_wall_ns_ + (pending_frame_.t_ns - pacing_media_ns_);
		if (due_ns > deadline_ns) {
			// Not due within the timeout: keep the frame for the next call.
			sleep_until_ns(deadline_ns);
			return CaptureStatus::Timeout;
		}
		sleep_until_ns(due_ns);
	}

	pending_ = false;
	out = pending_frame_;
	return CaptureStatus::Ok;
}

void ReplayCamera::release(const FrameView &frame)
{
	pool_.release(frame.buffer_index);
}

std::string ReplayCamera::describe() const
{
	std::string kind;
	switch (kind_) {
	case SourceKind::Video:
		kind = "video";
		break;
	case SourceKind::Images:
		kind = image_paths_.size() == 1 ? "image" : "images";
		break;
	case SourceKind::Recording:
		kind = "recording";
		break;
	case SourceKind::None:
		return "replay " + path_ + " (not configured)";
	}
	std::string text = "replay " + kind + " " + path_ + ": " + std::to_string(width_) + "x" +
			   std::to_string(height_) + " Gray8 at " + std::to_string(fps_) + " fps";
	if (width_ != source_width_ || height_ != source_height_)
		text += " (resized from " + std::to_string(source_width_) + "x" +
			std::to_string(source_height_) + ")";
	if (source_frame_count_ >= 0)
		text += ", " + std::to_string(source_frame_count_) + " frames";
	text += config_.realtime ? ", realtime" : ", as fast as possible";
	if (config_.loop)
		text += ", looping";
	return text;
}

} // namespace gazed::hal
