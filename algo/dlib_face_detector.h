// dlib's frontal-face HOG detector (the detector dlib's 68-point model was
// trained with), behind the FaceDetector interface.
#pragma once

#include <memory>

#include "algo/face_detector.h"

namespace gazed::algo {

class DlibFaceDetector final : public FaceDetector {
public:
	// upsample: 0 finds faces of about 80 px and more; 1 doubles the image
	// first and finds faces down to about 40 px, at about 4x the cost.
	explicit DlibFaceDetector(int upsample = 1);
	~DlibFaceDetector() override;

	int detect(const GrayImageView &image, RectI *out, int capacity) override;
	int upsample() const { return upsample_; }

private:
	struct Impl;
	std::unique_ptr<Impl> impl_;
	int upsample_;
};

} // namespace gazed::algo
