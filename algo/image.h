// Pixel and geometry types shared by every algo stage. Plain structs, no
// ownership: frames are owned by the HAL's pool, results by the caller.
#pragma once

#include <cstddef>
#include <cstdint>

namespace gazed::algo {

// An 8-bit grey image somebody else owns. Row y starts at data + y * stride.
struct GrayImageView {
	const std::uint8_t *data = nullptr;
	int width = 0;
	int height = 0;
	int stride = 0;

	bool empty() const { return data == nullptr || width <= 0 || height <= 0; }
	bool contains(long x, long y) const
	{
		return x >= 0 && y >= 0 && x < width && y < height;
	}
	std::uint8_t at(long x, long y) const { return data[y * stride + x]; }
};

struct Point2f {
	float x = 0.0f;
	float y = 0.0f;
};

// Inclusive pixel rectangle, as dlib's rectangle: width = right - left + 1.
struct RectI {
	long left = 0;
	long top = 0;
	long right = -1;
	long bottom = -1;

	bool empty() const { return right < left || bottom < top; }
	long width() const { return empty() ? 0 : right - left + 1; }
	long height() const { return empty() ? 0 : bottom - top + 1; }
	long area() const { return width() * height(); }
};

// A detection overlapping a followed face's box this much (box_overlap) is
// the same face: the tracker's verification, the people count.
inline constexpr double kSameFaceIou = 0.3;

// Intersection over union of two boxes, 0 when they do not overlap.
inline double box_overlap(const RectI &a, const RectI &b)
{
	const long left = a.left > b.left ? a.left : b.left, right = a.right < b.right ? a.right : b.right;
	const long top = a.top > b.top ? a.top : b.top, bottom = a.bottom < b.bottom ? a.bottom : b.bottom;
	if (right < left || bottom < top)
		return 0.0;
	const double shared = double(right - left + 1) * double(bottom - top + 1);
	return shared / (double(a.area()) + double(b.area()) - shared);
}

} // namespace gazed::algo
