#include "algo/dlib_face_detector.h"

#include <algorithm>
#include <vector>

#include <dlib/image_processing/frontal_face_detector.h>
#include <dlib/image_transforms/interpolation.h>

namespace gazed::algo {

struct DlibFaceDetector::Impl {
	dlib::frontal_face_detector detector = dlib::get_frontal_face_detector();
	dlib::array2d<unsigned char> grey;
	dlib::array2d<unsigned char> upsampled;
};

DlibFaceDetector::DlibFaceDetector(int upsample)
	: impl_(std::make_unique<Impl>()), upsample_(std::clamp(upsample, 0, 2))
{
}

DlibFaceDetector::~DlibFaceDetector() = default;

int DlibFaceDetector::detect(const GrayImageView &image, RectI *out, int capacity)
{
	if (image.empty() || capacity <= 0)
		return 0;

	impl_->grey.set_size(image.height, image.width);
	for (int y = 0; y < image.height; ++y)
		std::copy_n(image.data + static_cast<long>(y) * image.stride, image.width,
			    &impl_->grey[y][0]);

	std::vector<dlib::rectangle> faces;
	if (upsample_ == 0) {
		faces = impl_->detector(impl_->grey);
	} else {
		const dlib::pyramid_down<2> pyramid;
		dlib::pyramid_up(impl_->grey, impl_->upsampled, pyramid);
		for (int i = 1; i < upsample_; ++i)
			dlib::pyramid_up(impl_->upsampled, pyramid);
		faces = impl_->detector(impl_->upsampled);
		dlib::pyramid_down<2> down;
		for (auto &face : faces)
			for (int i = 0; i < upsample_; ++i)
				face = down.rect_down(face);
	}

	std::stable_sort(faces.begin(), faces.end(),
			 [](const dlib::rectangle &a, const dlib::rectangle &b) {
				 return a.area() > b.area();
			 });
	const int count = std::min<int>(capacity, static_cast<int>(faces.size()));
	for (int i = 0; i < count; ++i)
		out[i] = RectI{ faces[i].left(), faces[i].top(), faces[i].right(),
				faces[i].bottom() };
	return count;
}

} // namespace gazed::algo
