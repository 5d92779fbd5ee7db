#include "algo/tracker.h"

#include <algorithm>
#include <cmath>

namespace gazed::algo {

namespace {

Point2f mean_of(const std::array<Point2f, kNumLandmarks> &shape, int first, int count)
{
	Point2f m;
	for (int i = first; i < first + count; ++i) {
		m.x += shape[i].x;
		m.y += shape[i].y;
	}
	m.x /= static_cast<float>(count);
	m.y /= static_cast<float>(count);
	return m;
}

double visible_fraction(const RectI &box, int width, int height)
{
	if (box.empty())
		return 0.0;
	const long left = std::max<long>(box.left, 0);
	const long top = std::max<long>(box.top, 0);
	const long right = std::min<long>(box.right, width - 1);
	const long bottom = std::min<long>(box.bottom, height - 1);
	if (right < left || bottom < top)
		return 0.0;
	return static_cast<double>((right - left + 1) * (bottom - top + 1)) /
	       static_cast<double>(box.area());
}

} // namespace

bool Tracker::configure(const TrackerConfig &config, const ShapePredictorModel &model,
			FaceDetector &detector, int image_width, int image_height,
			std::string &error)
{
	if (image_width <= 0 || image_height <= 0) {
		error = "tracker: image size must be positive";
		return false;
	}
	if (model.num_landmarks != kNumLandmarks) {
		error = "tracker: the landmark model has " + std::to_string(model.num_landmarks) +
			" points; the tracker needs " + std::to_string(kNumLandmarks);
		return false;
	}
	if (!predictor_.configure(model, error))
		return false;
	if (!head_pose_.configure(config.head_pose, image_width, image_height, error))
		return false;

	config_ = config;
	model_ = &model;
	detector_ = &detector;
	width_ = image_width;
	height_ = image_height;
	tracking_ = false;
	return true;
}

void Tracker::update_thresholds(const TrackerConfig &config)
{
	config_.min_fit_quality = config.min_fit_quality;
	config_.min_face_px = config.min_face_px;
}

void Tracker::reset()
{
	tracking_ = false;
	head_pose_.reset_tracking();
}

bool Tracker::acquire(const GrayImageView &image, RectI &box)
{
	const int found = detector_->detect(image, boxes_.data(), kMaxFaces);
	// Largest first: the person nearest the camera is the user.
	for (int i = 0; i < found; ++i) {
		if (boxes_[i].width() >= config_.min_face_px) {
			box = boxes_[i];
			return true;
		}
	}
	return false;
}

// 1 for a shape the 3D model explains well, falling to 0 as the reprojection
// residual approaches a fifth of the eye distance, or as the face leaves the
// image.
float Tracker::fit_quality(const RectI &box, const HeadPose &head) const
{
	if (!head.valid)
		return 0.0f;
	const Point2f right_eye = mean_of(shape_, 36, 6);
	const Point2f left_eye = mean_of(shape_, 42, 6);
	const double eye_distance = std::hypot(left_eye.x - right_eye.x, left_eye.y - right_eye.y);
	if (eye_distance < 1.0)
		return 0.0f;
	const double residual = head.rms_residual_px / eye_distance;
	const double fit = std::clamp(1.0 - residual / 0.2, 0.0, 1.0);
	const double visible = std::clamp((visible_fraction(box, width_, height_) - 0.5) / 0.3,
					  0.0, 1.0);
	return static_cast<float>(std::min(fit, visible));
}

RectI Tracker::tracking_box() const
{
	const RectI fitted = box_from_shape(*model_, shape_.data());
	if (fitted.empty())
		return fitted;
	const double w = double(fitted.right - fitted.left);
	const double h = double(fitted.bottom - fitted.top);
	const double cx = 0.5 * double(fitted.left + fitted.right) + framing_.offset_x * w;
	const double cy = 0.5 * double(fitted.top + fitted.bottom) + framing_.offset_y * h;
	const double half_w = 0.5 * w * framing_.scale_x;
	const double half_h = 0.5 * h * framing_.scale_y;
	return RectI{ std::lround(cx - half_w), std::lround(cy - half_h), std::lround(cx + half_w),
		      std::lround(cy + half_h) };
}

void Tracker::process(const GrayImageView &image, std::uint64_t frame, std::int64_t t_ns,
		      std::uint64_t sequence, FrameResult &out)
{
	times_ = StageTimes{};
	out.frame = frame;
	out.t_ns = t_ns;
	out.sequence = sequence;
	out.face = false;
	out.state = TrackState::NoFace;
	out.fit_quality = 0.0f;
	out.head = HeadPose{};

	// Up to two passes: follow the tracked face; if it is lost, acquire anew
	// in the same frame.
	for (int pass = 0; pass < 2; ++pass) {
		RectI box;
		TrackState state;
		if (tracking_) {
			box = tracking_box();
			state = TrackState::Tracked;
			if (box.width() < config_.min_face_px) {
				// A collapsed shape: nothing left to follow.
				++losses_;
				tracking_ = false;
				head_pose_.reset_tracking();
				continue;
			}
		} else {
			const std::int64_t t0 = now();
			const bool found = acquire(image, box);
			times_.ns[static_cast<int>(Stage::Detect)] += now() - t0;
			if (!found) {
				head_pose_.reset_tracking();
				return;
			}
			state = TrackState::Acquired;
			++acquisitions_;
		}

		std::int64_t t0 = now();
		predictor_.predict(image, box, shape_.data());
		times_.ns[static_cast<int>(Stage::Landmarks)] += now() - t0;

		if (state == TrackState::Acquired) {
			const RectI fitted = box_from_shape(*model_, shape_.data());
			framing_ = BoxFraming{};
			if (!fitted.empty() && fitted.right > fitted.left && fitted.bottom > fitted.top) {
				const double w = double(fitted.right - fitted.left);
				const double h = double(fitted.bottom - fitted.top);
				framing_.scale_x = double(box.right - box.left) / w;
				framing_.scale_y = double(box.bottom - box.top) / h;
				framing_.offset_x = (0.5 * double(box.left + box.right) -
						     0.5 * double(fitted.left + fitted.right)) / w;
				framing_.offset_y = (0.5 * double(box.top + box.bottom) -
						     0.5 * double(fitted.top + fitted.bottom)) / h;
			}
		}

		t0 = now();
		HeadPose head;
		head_pose_.update(shape_.data(), head);
		times_.ns[static_cast<int>(Stage::HeadPose)] += now() - t0;

		const float quality = fit_quality(box, head);
		// A detector hit stands on its own; a followed shape must keep
		// explaining a face.
		if (state == TrackState::Tracked && quality < config_.min_fit_quality) {
			++losses_;
			tracking_ = false;
			head_pose_.reset_tracking();
			continue;
		}

		tracking_ = true;
		out.face = true;
		out.state = state;
		out.face_box = box;
		out.fit_quality = quality;
		out.landmarks = shape_;
		out.head = head;
		return;
	}
}

} // namespace gazed::algo
