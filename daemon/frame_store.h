// Reads frames through the HAL into memory, so tests and the bench can time
// or count the tracker alone, without decoding inside the loop.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "algo/image.h"
#include "hal/camera.h"

#include <algorithm>
#include <memory>

namespace gazed::daemon {

struct StoredFrame {
	std::vector<std::uint8_t> pixels;
	int width = 0;
	int height = 0;
	std::int64_t t_ns = 0;
	std::uint64_t sequence = 0;

	algo::GrayImageView view() const { return { pixels.data(), width, height, width }; }
};

inline bool load_frames(const std::string &spec, std::size_t max_frames,
			std::vector<StoredFrame> &frames, std::string &error)
{
	std::unique_ptr<hal::Camera> camera = hal::create_camera(spec, error);
	if (!camera)
		return false;
	hal::CameraConfig config;
	if (!camera->configure(config) || !camera->start()) {
		error = camera->last_error();
		return false;
	}
	while (frames.size() < max_frames) {
		hal::FrameView frame;
		const hal::CaptureStatus status = camera->acquire(frame, 1000);
		if (status == hal::CaptureStatus::EndOfStream)
			break;
		if (status == hal::CaptureStatus::Skipped || status == hal::CaptureStatus::Timeout)
			continue;
		if (status != hal::CaptureStatus::Ok) {
			error = camera->last_error();
			return false;
		}
		StoredFrame stored;
		stored.width = frame.width;
		stored.height = frame.height;
		stored.t_ns = frame.t_ns;
		stored.sequence = frame.sequence;
		stored.pixels.resize(static_cast<std::size_t>(frame.width) * frame.height);
		for (int y = 0; y < frame.height; ++y)
			std::copy_n(frame.data + static_cast<std::size_t>(y) * frame.stride, frame.width,
				    stored.pixels.data() + static_cast<std::size_t>(y) * frame.width);
		camera->release(frame);
		frames.push_back(std::move(stored));
	}
	camera->stop();
	return true;
}

} // namespace gazed::daemon
