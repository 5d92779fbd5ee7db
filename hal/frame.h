// A frame as a camera backend delivers it: a view into a buffer of the
// backend's pool, valid until it is released back to the camera.
#pragma once

#include <cstddef>
#include <cstdint>

namespace gazed::hal {

enum class PixelFormat : std::uint8_t {
	Gray8,   // 8-bit luma, what the tracker consumes
	YUYV,    // packed 4:2:2
	NV12,    // planar luma + interleaved chroma
	MJPEG,   // compressed; decoded by the backend before delivery
	BGR24,
};

const char *pixel_format_name(PixelFormat format);

struct FrameView {
	const std::uint8_t *data = nullptr;  // first byte of the first plane
	std::size_t bytes = 0;
	PixelFormat format = PixelFormat::Gray8;
	int width = 0;
	int height = 0;
	int stride = 0;                      // bytes per row of the first plane
	std::int64_t t_ns = 0;               // CLOCK_MONOTONIC capture time
	std::uint64_t sequence = 0;          // source sequence number
	std::uint64_t dropped = 0;           // frames lost so far (sequence gaps)
	int buffer_index = -1;               // which pool buffer; for release()
};

} // namespace gazed::hal
