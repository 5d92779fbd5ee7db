// The replay backend, the project's SITL: frames from a file instead of a
// sensor, delivered through the same Camera interface and pool discipline.
//
// Sources (told apart in configure()):
//   - a gazed recording (file starting with "GAZEDREC", docs/RECORDING_FORMAT.md)
//   - a single image (by extension: png, jpg, jpeg, bmp, pgm, ppm, pnm, pbm,
//     tif, tiff, webp)
//   - an image folder: its image files (by extension) in byte order of name
//   - a glob ("frames/*.png"), when the path does not exist as such and has
//     one of * ? [; every regular file it matches, in byte order of path
//   - otherwise a video file, read with OpenCV's FFmpeg backend
//
// Frames are Gray8, converted from BGR with cv::cvtColor (BT.601 luma) into
// the pool buffer. If CameraConfig width/height are set and differ from the
// source's size, frames are resized into the pool buffer (cv::resize,
// INTER_AREA when shrinking, INTER_LINEAR when growing; aspect ratio is not
// kept). Setting only one of width/height is an error.
//
// Timestamps are the media's, never the wall clock, so that a replay is
// deterministic: video frame_index * 1e9 / fps (the file's rate), images
// frame_index * 1e9 / fps (CameraConfig.fps, else 30), recordings the stored
// t_ns. CameraConfig.fps different from a video's or recording's own rate is
// an error. Sequence numbers count source frames from 0 (a recording's stored
// ones); an unreadable frame uses its number, so dropped (the count of such
// frames so far, or a recording's stored value) matches the sequence gaps.
// With loop, sequence and timestamps keep increasing over each restart.
//
// realtime paces delivery at the media rate (clock_nanosleep on
// CLOCK_MONOTONIC, anchored at the first frame); a frame not due within
// timeout_ms gives Timeout and is delivered by a later acquire(). acquire()
// is for one thread; release() may come from another. stop() then start()
// replays from the first frame.
#pragma once

#include <atomic>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/videoio.hpp>

#include "hal/camera.h"
#include "hal/frame_pool.h"
#include "hal/replay/recording.h"

namespace gazed::hal {

class ReplayCamera : public Camera {
public:
	explicit ReplayCamera(std::string path);
	~ReplayCamera() override;

	bool configure(const CameraConfig &config) override;
	bool start() override;
	void stop() override;

	CaptureStatus acquire(FrameView &out, int timeout_ms) override;
	void release(const FrameView &frame) override;

	double frame_rate() const override { return fps_; }
	int width() const override { return width_; }
	int height() const override { return height_; }

	std::uint64_t skipped_frames() const override { return skipped_; }
	const std::string &last_error() const override { return last_error_; }
	std::string describe() const override;

	// Source frames per pass: images and recording chunks are known, video
	// is the container's estimate (CAP_PROP_FRAME_COUNT), -1 if unknown.
	std::int64_t source_frame_count() const { return source_frame_count_; }

private:
	enum class SourceKind { None, Video, Images, Recording };

	bool fail(std::string message);
	bool open_source();
	bool open_video(std::string &error);
	bool open_recording(std::string &error);
	bool open_images(std::string &error);
	bool rewind_source();

	// Fill pool buffer index with the next source frame.
	enum class ReadResult { Frame, End, Unreadable, Failed };
	ReadResult read_frame(int index);
	ReadResult read_video(std::uint8_t *target);
	ReadResult read_image(std::uint8_t *target);
	ReadResult read_recording(std::uint8_t *target);
	bool convert_into(const cv::Mat &decoded, std::uint8_t *target);

	std::string path_;
	CameraConfig config_;
	SourceKind kind_ = SourceKind::None;
	bool configured_ = false;
	bool started_ = false;
	bool needs_rewind_ = false;  // the source is not at its first frame

	int source_width_ = 0;
	int source_height_ = 0;
	int width_ = 0;
	int height_ = 0;
	double fps_ = 0.0;
	std::int64_t period_ns_ = 0;
	std::int64_t source_frame_count_ = -1;

	// Pool: buffer_count frames of width_ * height_ bytes, stride width_.
	FramePool pool_;
	std::size_t frame_bytes_ = 0;

	// Decoding scratch, reused frame to frame.
	cv::VideoCapture capture_;
	cv::Mat decoded_;
	cv::Mat gray_;
	std::vector<std::string> image_paths_;
	std::vector<std::uint8_t> file_bytes_;
	RecordingReader reader_;
	std::vector<std::uint8_t> recording_pixels_;  // when resizing a recording

	// Position: frame index within the current pass and over all passes.
	std::int64_t pass_index_ = 0;
	std::uint64_t total_index_ = 0;
	std::uint64_t skipped_ = 0;
	std::uint64_t frames_this_pass_ = 0;  // delivered or skipped
	std::uint64_t passes_ = 0;

	// Recording loop offsets, so that t_ns / sequence / dropped keep growing.
	std::int64_t t_offset_ = 0;
	std::uint64_t sequence_offset_ = 0;
	std::uint64_t dropped_offset_ = 0;
	std::int64_t first_t_ns_ = 0;
	std::uint64_t first_sequence_ = 0;
	std::uint64_t first_dropped_ = 0;
	std::int64_t last_t_ns_ = 0;
	std::uint64_t last_sequence_ = 0;
	std::uint64_t last_dropped_ = 0;
	bool have_first_ = false;
	bool have_last_ = false;

	// A frame read but not yet due (realtime pacing hit the timeout).
	bool pending_ = false;
	FrameView pending_frame_;

	// Realtime pacing: the wall time the first frame's media time maps to.
	bool pacing_anchored_ = false;
	std::int64_t pacing_wall_ns_ = 0;
	std::int64_t pacing_media_ns_ = 0;

	std::string last_error_;
};

} // namespace gazed::hal
