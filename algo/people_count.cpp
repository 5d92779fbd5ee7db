#include "algo/people_count.h"

#include <algorithm>

namespace gazed::algo {

bool PeopleCounter::configure(const ShapePredictorModel &model, int image_width, int image_height,
			      std::string &error)
{
	if (image_width <= 0 || image_height <= 0) {
		error = "people counter: bad image size";
		return false;
	}
	width_ = image_width;
	height_ = image_height;
	focal_px_ = 0.0;
	return predictor_.configure(model, error);
}

void PeopleCounter::count(const GrayImageView &image, const RectI *faces, int count,
			  const RectI &tracked, double focal_px, const ScreenGeometry &screen,
			  double margin_mm, std::uint64_t frame, PeopleCount &out)
{
	out = PeopleCount{};
	out.valid = true;
	out.frame = frame;
	count = std::clamp(count, 0, kMaxFaces);
	out.faces = count;
	int tracked_index = -1;
	double best = kSameFaceIou;
	for (int i = 0; i < count && !tracked.empty(); ++i) {
		const double o = box_overlap(faces[i], tracked);
		if (o >= best) {
			best = o;
			tracked_index = i;
		}
	}
	// The tracked face's focal length: the same camera. Reconfigured only when
	// it changes (once, after the tracker's identity and focal estimation).
	if (focal_px > 0.0 && focal_px != focal_px_) {
		HeadPoseConfig c;
		c.focal_px = focal_px;
		c.calibration_frames = 0;   // the mean face, fixed
		std::string error;
		if (head_pose_.configure(c, width_, height_, error))
			focal_px_ = focal_px;
	}
	for (int i = 0; i < count; ++i) {
		if (i == tracked_index)
			continue;
		++out.others;
		if (focal_px_ <= 0.0 || !configured())
			continue;
		predictor_.predict(image, faces[i], landmarks_.data());
		head_pose_.reset_tracking();   // another person: no temporal state
		HeadPose head;
		if (!head_pose_.update(landmarks_.data(), head) || !head.valid)
			continue;
		++out.others_fitted;
		out.others_looking += screen_point_within(screen, head_ray_on_screen(screen, head), margin_mm);
	}
}

} // namespace gazed::algo
