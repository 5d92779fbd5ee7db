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
	if (config.landmark_inits < 1 || config.landmark_inits > 9) {
		error = "tracker: landmark_inits must be in 1..9";
		return false;
	}
	if (!(config.landmark_init_spread >= 0.0 && config.landmark_init_spread <= 0.2)) {
		error = "tracker: landmark_init_spread must be in 0..0.2";
		return false;
	}
	if (config.box_hold_px < 0 || config.box_hold_px > 20) {
		error = "tracker: box_hold_px must be in 0..20";
		return false;
	}
	if (!(config.reframe_iou >= kSameFaceIou && config.reframe_iou <= 1.0)) {
		error = "tracker: reframe_iou must be in 0.3..1";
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
	config_.box_hold_px = config.box_hold_px;
	config_.reframe_iou = std::clamp(config.reframe_iou, kSameFaceIou, 1.0);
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
// residual approaches a fifth of the eye distance, as the face leaves the
// image, or where the landmarks sit on a featureless patch (a covered lens, a
// blank wall: the cascade draws a face-shaped shape anywhere).
float Tracker::fit_quality(const GrayImageView &image, const RectI &box,
			   const HeadPose &head) const
{
	if (!head.valid)
		return 0.0f;
	double sum = 0.0, sum_squares = 0.0;
	int samples = 0;
	for (const Point2f &p : shape_) {
		const long x = std::lround(p.x), y = std::lround(p.y);
		if (!image.contains(x, y))
			continue;
		const double v = image.at(x, y);
		sum += v;
		sum_squares += v * v;
		++samples;
	}
	if (samples < kNumLandmarks / 2)
		return 0.0f;
	const double mean = sum / samples;
	const double contrast = std::sqrt(std::max(0.0, sum_squares / samples - mean * mean));
	if (contrast < kMinLandmarkContrast)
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

void Tracker::predict_landmarks(const GrayImageView &image, const RectI &box)
{
	if (config_.landmark_inits == 1) {
		predictor_.predict(image, box, shape_.data());
		return;
	}
	// Centre, the four sides, the four corners: symmetric for 1, 3, 5, 9.
	static constexpr int kOffsets[9][2] = { { 0, 0 },  { 1, 0 },  { -1, 0 },
						{ 0, 1 },  { 0, -1 }, { 1, 1 },
						{ -1, -1 }, { 1, -1 }, { -1, 1 } };
	const double step = config_.landmark_init_spread * double(box.width());
	std::array<double, 2 * kNumLandmarks> sum{};
	for (int k = 0; k < config_.landmark_inits; ++k) {
		const long dx = std::lround(kOffsets[k][0] * step);
		const long dy = std::lround(kOffsets[k][1] * step);
		const RectI shifted{ box.left + dx, box.top + dy, box.right + dx, box.bottom + dy };
		predictor_.predict(image, shifted, one_shape_.data());
		for (int i = 0; i < kNumLandmarks; ++i) {
			sum[2 * i] += one_shape_[i].x;
			sum[2 * i + 1] += one_shape_[i].y;
		}
	}
	const double n = config_.landmark_inits;
	for (int i = 0; i < kNumLandmarks; ++i)
		shape_[i] = { float(sum[2 * i] / n), float(sum[2 * i + 1] / n) };
}

RectI Tracker::box_of(const FollowedBox &f)
{
	const double half_w = 0.5 * f.width, half_h = 0.5 * f.height;
	return RectI{ std::lround(f.cx - half_w), std::lround(f.cy - half_h),
		      std::lround(f.cx + half_w), std::lround(f.cy + half_h) };
}

RectI Tracker::tracking_box()
{
	const RectI box = box_of(followed_);
	const long hold = config_.box_hold_px;
	if (box_held_ && hold > 0 && std::labs(box.left - held_box_.left) <= hold &&
	    std::labs(box.right - held_box_.right) <= hold &&
	    std::labs(box.top - held_box_.top) <= hold &&
	    std::labs(box.bottom - held_box_.bottom) <= hold)
		return held_box_;
	held_box_ = box;
	box_held_ = true;
	return box;
}

void Tracker::anchor_followed_box(const RectI &box, double shift_x, double shift_y, double scale)
{
	followed_.cx = 0.5 * double(box.left + box.right) + shift_x;
	followed_.cy = 0.5 * double(box.top + box.bottom) + shift_y;
	followed_.width = double(box.right - box.left) * scale;
	followed_.height = double(box.bottom - box.top) * scale;
}

// Moves the followed box with the landmarks: by the shift of their centroid
// and the change of their spread since the last frame. detected: the
// detector's box in an acquisition frame.
void Tracker::follow_shape(const RectI *detected, std::uint64_t frame)
{
	double cx = 0.0, cy = 0.0;
	for (const Point2f &p : shape_) {
		cx += p.x;
		cy += p.y;
	}
	cx /= kNumLandmarks;
	cy /= kNumLandmarks;
	double spread = 0.0;
	for (const Point2f &p : shape_)
		spread += (p.x - cx) * (p.x - cx) + (p.y - cy) * (p.y - cy);
	spread = std::sqrt(spread / kNumLandmarks);

	if (detected) {
		anchor_followed_box(*detected, 0.0, 0.0, 1.0);
		box_held_ = false;
	} else if (followed_.shape_spread > 0.0 && spread > 0.0) {
		const double scale = spread / followed_.shape_spread;
		followed_.cx += cx - followed_.shape_cx;
		followed_.cy += cy - followed_.shape_cy;
		followed_.width *= scale;
		followed_.height *= scale;
	}
	followed_.shape_cx = cx;
	followed_.shape_cy = cy;
	followed_.shape_spread = spread;

	Snapshot &snapshot = history_[frame % kHistory];
	snapshot.frame = frame;
	snapshot.track = track_;
	snapshot.followed = followed_;
}

void Tracker::drop_face()
{
	++losses_;
	tracking_ = false;
	head_pose_.reset_tracking();
}

void Tracker::verify(std::uint64_t detected_frame, const RectI *faces, int count)
{
	const Snapshot &snapshot = history_[detected_frame % kHistory];
	if (!tracking_ || snapshot.frame != detected_frame || snapshot.track != track_)
		return;
	const FollowedBox &then = snapshot.followed;
	const RectI then_box = box_of(then);

	const RectI *match = nullptr;
	double best = kSameFaceIou;
	int usable = 0;
	for (int i = 0; i < count; ++i) {
		if (faces[i].width() < config_.min_face_px)
			continue;
		++usable;
		const double o = box_overlap(faces[i], then_box);
		if (o >= best) {
			best = o;
			match = &faces[i];
		}
	}
	if (match) {
		// The detector's framing of this face, carried forward by the
		// landmarks' motion since that frame.
		const double scale = then.shape_spread > 0.0
					     ? followed_.shape_spread / then.shape_spread
					     : 1.0;
		const FollowedBox kept = followed_;
		anchor_followed_box(*match, followed_.shape_cx - then.shape_cx,
				    followed_.shape_cy - then.shape_cy, scale);
		// Close enough: keep the framing the landmarks already start from.
		if (config_.reframe_iou < 1.0 &&
		    box_overlap(box_of(followed_), box_of(kept)) >= config_.reframe_iou)
			followed_ = kept;
		else
			++reframed_;
		verify_misses_ = 0;
		++confirmed_;
		return;
	}
	// Other faces but not ours: we follow something that is no face. No face
	// at all: the detector may just miss a turned face, so only twice.
	if (usable > 0 || ++verify_misses_ >= 2) {
		++rejected_;
		verify_misses_ = 0;
		drop_face();
	}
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
				drop_face();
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
			++track_;
			verify_misses_ = 0;
		}

		std::int64_t t0 = now();
		predict_landmarks(image, box);
		times_.ns[static_cast<int>(Stage::Landmarks)] += now() - t0;

		t0 = now();
		HeadPose head;
		head_pose_.update(shape_.data(), head);
		times_.ns[static_cast<int>(Stage::HeadPose)] += now() - t0;

		const float quality = fit_quality(image, box, head);
		// A detector hit stands on its own; a followed shape must keep
		// explaining a face.
		if (state == TrackState::Tracked && quality < config_.min_fit_quality) {
			drop_face();
			continue;
		}

		follow_shape(state == TrackState::Acquired ? &box : nullptr, frame);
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
