// Face acquisition: finds faces when nothing is tracked. Allowed to allocate
// (it runs only while no face is tracked, never in the steady-state loop).
#pragma once

#include "algo/image.h"

namespace gazed::algo {

class FaceDetector {
public:
	virtual ~FaceDetector() = default;

	// Writes up to capacity face boxes to out, largest first; returns how
	// many were written.
	virtual int detect(const GrayImageView &image, RectI *out, int capacity) = 0;
};

} // namespace gazed::algo
