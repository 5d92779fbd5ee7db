// Draws what the tracker saw onto a copy of the frame and writes it as PNG:
// the face box, the 68 landmarks, the head's axes and a text line. A debug
// and demo output; it allocates and is not part of the tracker loop.
#pragma once

#include <string>

#include "algo/frame_result.h"
#include "algo/image.h"

namespace gazed::daemon {

bool write_annotated_frame(const algo::GrayImageView &image, const algo::FrameResult &result,
			   double cx, double cy, const std::string &path, std::string &error);

} // namespace gazed::daemon
