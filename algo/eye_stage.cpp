#include "algo/eye_stage.h"

#include <algorithm>
#include <cmath>

#include "algo/splitmix.h"

namespace gazed::algo {

namespace {

constexpr EyeSide kSides[2] = { EyeSide::Right, EyeSide::Left };

std::array<Point2f, kEyeLandmarkCount> eye_landmarks(const FrameResult &r, int eye)
{
	const int first = eye == kEyeRight ? kRightEyeFirstLandmark : kLeftEyeFirstLandmark;
	std::array<Point2f, kEyeLandmarkCount> points;
	for (int i = 0; i < kEyeLandmarkCount; ++i)
		points[i] = r.landmarks[first + i];
	return points;
}

// The mean image offset of the eye's two corners, observed minus the head
// model's projection, px; false when a corner does not project.
bool corner_offset(const FrameResult &out, const ModelShape &neutral, int eye,
		   const CameraIntrinsics &camera, Point2f &offset)
{
	const int first = eye == kEyeRight ? kRightEyeFirstLandmark : kLeftEyeFirstLandmark;
	float dx = 0.0f, dy = 0.0f;
	for (int corner : { first, first + 3 }) {
		Point2f model;
		if (!project_point(camera, head_point_in_camera(out.head, neutral[corner]), model))
			return false;
		dx += out.landmarks[corner].x - model.x;
		dy += out.landmarks[corner].y - model.y;
	}
	offset = { 0.5f * dx, 0.5f * dy };
	return true;
}

std::uint64_t sample_seed(std::uint64_t frame, int eye)
{
	SplitMix64 mix{ frame * 2 + std::uint64_t(eye) + 0x67617a65ull };
	return mix.next();
}

} // namespace

bool EyeStage::configure_core(const EyeStageConfig &config, const BinocularPrior *prior,
			      std::string &error)
{
	if (!(config.closed_threshold >= 0.0f && config.closed_threshold <= 1.0f)) {
		error = "eye stage: closed_threshold must be between 0 and 1";
		return false;
	}
	if (!(std::fabs(config.eyeball_depth_mm) <= kMaxEyeballDepthMm)) {
		error = "eye stage: eyeball_depth_mm must be within +-8 mm";
		return false;
	}
	if (!(config.corner_anchor >= 0.0 && config.corner_anchor <= 1.0)) {
		error = "eye stage: corner_anchor must be between 0 and 1";
		return false;
	}
	if (config.gaze.samples < 1 || config.gaze.samples > kMaxGazeSamples) {
		error = "eye stage: gaze samples must be between 1 and " +
			std::to_string(kMaxGazeSamples);
		return false;
	}
	if (!check_eye_aspect_config(config.aspect, error))
		return false;
	config_ = config;
	prior_ = prior && !prior->empty() ? prior : nullptr;
	for (EyeOpennessFusion &f : fusion_)
		f.configure(config.aspect, config.closed_threshold);
	for (GazeTracker &g : gaze_)
		g.configure(config.gaze);
	calibrator_.configure(config.calibration);
	outliers_ = 0;
	vertical_disparity_ = 0.0;
	disparity_updates_ = 0;
	configured_ = true;
	return true;
}

bool EyeStage::configure(const EyeStageConfig &config, const ForestModel &iris_forest,
			 const EyeCloseDetector *close_detector, const BinocularPrior *prior,
			 const HeadPoseConfig &head, int image_width, int image_height,
			 std::string &error)
{
	configured_ = false;
	if (image_width <= 0 || image_height <= 0) {
		error = "eye stage: image size must be positive";
		return false;
	}
	if (!observer_.configure(iris_forest, config.observer, error)) {
		error = "eye stage: " + error;
		return false;
	}
	if (close_detector && !close_detector->configured()) {
		error = "eye stage: the eye-close detector is not configured";
		return false;
	}
	if (!configure_core(config, prior, error))
		return false;
	has_observer_ = true;
	close_ = close_detector;
	has_principal_point_ = head.has_principal_point;
	camera_.cx = head.has_principal_point ? head.cx : 0.5 * image_width;
	camera_.cy = head.has_principal_point ? head.cy : 0.5 * image_height;
	return true;
}

void EyeStage::reset()
{
	for (GazeTracker &g : gaze_)
		g.reset();
	// The baselines are this person's: the next face may be someone else.
	for (EyeOpennessFusion &f : fusion_)
		f.reset();
	vertical_disparity_ = 0.0;
	disparity_updates_ = 0;
}

void EyeStage::reset_calibration()
{
	reset();
	calibrator_.reset();
}

void EyeStage::clear(FrameResult &out) const
{
	out.eyes = {};
	out.gaze = GazeResult{};
}

void EyeStage::process(const GrayImageView &image, const HeadPoseEstimator &head_pose,
		       FrameResult &out)
{
	const std::int64_t t0 = clock_ ? clock_->now_ns() : 0;
	clear(out);
	if (!configured_ || !has_observer_ || !out.face || !out.head.valid) {
		reset();
		last_ns_ = clock_ ? clock_->now_ns() - t0 : 0;
		return;
	}
	ModelShape neutral;
	face_synthesize(head_pose.identity().data(), nullptr, neutral);
	CameraIntrinsics camera = camera_;
	camera.focal_px = out.head.focal_px;

	std::array<float, 2> open{ 1.0f, 1.0f };
	std::array<float, 2> forest_open{ 1.0f, 1.0f }, ear{ -1.0f, -1.0f }, area{ -1.0f, -1.0f };
	for (int eye = 0; eye < 2; ++eye) {
		const std::array<Point2f, kEyeLandmarkCount> points = eye_landmarks(out, eye);
		if (close_) {
			forest_open[eye] = close_->open_probability(image, points, kSides[eye]);
			ear[eye] = eye_aspect_ratio(points);
		}
		// Every eye is observed, also one the forest and the lids call
		// closed: the other eye's decision compares the two iris areas (a
		// wink's open eye is told from the winking one by them alone), and
		// two open eyes, the worst case, cost as much. A closed eye's gaze
		// is held all the same (process_observations()).
		obs_[eye].valid = false;
		obs_[eye].pupil_valid = false;
		observer_.observe(image, points, kSides[eye], obs_[eye]);
		area[eye] = iris_area(obs_[eye], points);
	}
	if (close_) {
		openness_ = EyeOpennessFusion::update_both(fusion_, forest_open, ear, area);
		open = { openness_[0].open, openness_[1].open };
	} else {
		for (EyeOpenness &o : openness_) {
			o = EyeOpenness{};
			o.open = o.forest_open = 1.0f;
		}
	}
	process_observations({ &obs_[0], &obs_[1] }, open, neutral, camera, out);
	for (int eye = 0; eye < 2; ++eye) {
		out.eyes[eye].forest_open = openness_[eye].forest_open;
		out.eyes[eye].ear_ratio = openness_[eye].ear_ratio;
		out.eyes[eye].iris_ratio = openness_[eye].iris_ratio;
	}
	last_ns_ = clock_ ? clock_->now_ns() - t0 : 0;
}

void EyeStage::process_observations(const std::array<const EyeObservation *, 2> &obs,
				    const std::array<float, 2> &open, const ModelShape &neutral,
				    const CameraIntrinsics &camera, FrameResult &out)
{
	clear(out);
	if (!configured_ || !out.face || !out.head.valid || !(camera.focal_px > 0.0)) {
		reset();
		return;
	}
	// The radius of this frame's estimates: calibrated or the population's.
	const bool calibrated = calibrator_.done();
	const double iris_radius = calibrator_.iris_radius_mm();
	std::array<Eyeball, 2> eyeballs;
	std::array<GazeEstimate, 2> estimate;
	std::array<bool, 2> measured{ false, false };
	std::array<bool, 2> had_state{};
	std::array<double, 2> previous_phi{}, previous_theta{};

	for (int eye = 0; eye < 2; ++eye) {
		EyeResult &r = out.eyes[eye];
		Point3d centre_head = eyeball_centre_head(neutral, kSides[eye]);
		centre_head.z += config_.eyeball_depth_mm;
		eyeballs[eye] = eyeball_in_camera(out.head, centre_head, iris_radius);
		Point2f offset;
		if (config_.corner_anchor > 0.0 && corner_offset(out, neutral, eye, camera, offset)) {
			// This frame's offset alone: a low-pass over 3 to 5 frames
			// lagged the head fit's own lag into the gaze (docs/EYE_PIPELINE.md).
			const double mm = config_.corner_anchor * eyeballs[eye].centre.z / camera.focal_px;
			eyeballs[eye].centre.x += mm * offset.x;
			eyeballs[eye].centre.y += mm * offset.y;
		}
		had_state[eye] = gaze_[eye].has_state();
		previous_phi[eye] = gaze_[eye].phi();
		previous_theta[eye] = gaze_[eye].theta();
		r.observed = true;
		r.open = open[eye];
		r.forest_open = open[eye];  // process() puts the forest's own here
		r.closed = open[eye] < config_.closed_threshold;
		r.observed_pupil_valid = obs[eye] && obs[eye]->valid && obs[eye]->pupil_valid;
		if (r.observed_pupil_valid)
			r.observed_pupil = obs[eye]->pupil;
		if (obs[eye] && obs[eye]->valid)
			r.iris_edges = obs[eye]->edge_count;
		if (r.closed && config_.failure_handling)
			continue;
		measured[eye] = obs[eye] && gaze_[eye].update(*obs[eye], camera, eyeballs[eye],
							      sample_seed(out.frame, eye), estimate[eye]);
	}

	// The two-eye constraint: hold the eye whose previous state explains the
	// pair, else both.
	std::array<bool, 2> outlier{ false, false };
	if (config_.failure_handling && prior_ && measured[0] && measured[1]) {
		const GazeEstimate &right = estimate[kEyeRight], &left = estimate[kEyeLeft];
		double half_disparity = 0.0;
		if (config_.disparity_frames > 0) {
			// From 0, so that a first frame or a single image is tested
			// as the paper tests it.
			vertical_disparity_ += (left.theta - right.theta - vertical_disparity_) /
					       config_.disparity_frames;
			disparity_updates_ = std::min(disparity_updates_ + 1, config_.disparity_frames);
			half_disparity = 0.5 * vertical_disparity_;
		}
		const auto state = [&](double pl, double tl, double pr, double tr) {
			return BinocularState{ pl, tl - half_disparity, pr, tr + half_disparity };
		};
		if (prior_->is_outlier(state(left.phi, left.theta, right.phi, right.theta),
				       config_.outlier_rad)) {
			++outliers_;
			double hold_left = 1e9, hold_right = 1e9;
			if (had_state[kEyeLeft])
				hold_left = prior_->nearest_distance(
					state(previous_phi[kEyeLeft], previous_theta[kEyeLeft],
					      right.phi, right.theta));
			if (had_state[kEyeRight])
				hold_right = prior_->nearest_distance(
					state(left.phi, left.theta, previous_phi[kEyeRight],
					      previous_theta[kEyeRight]));
			const bool left_fixes = hold_left < config_.outlier_rad;
			const bool right_fixes = hold_right < config_.outlier_rad;
			if (left_fixes && (!right_fixes || hold_left <= hold_right))
				outlier[kEyeLeft] = true;
			else if (right_fixes)
				outlier[kEyeRight] = true;
			else
				outlier[kEyeLeft] = outlier[kEyeRight] = true;
		}
	}

	int valid = 0;
	bool any_held = false;
	Point3d direction_sum, origin_sum;
	for (int eye = 0; eye < 2; ++eye) {
		EyeResult &r = out.eyes[eye];
		GazeEstimate e = estimate[eye];
		const bool keep = measured[eye] && !outlier[eye];
		if (!keep) {
			// Hold: the previous state (from before this frame's update).
			if (had_state[eye] && config_.failure_handling) {
				gaze_[eye].set_state(previous_phi[eye], previous_theta[eye]);
				gaze_[eye].held(camera, eyeballs[eye], e);
				r.held = e.valid;
			} else if (!measured[eye]) {
				e.valid = false;
			}
			r.outlier = outlier[eye];
			if (outlier[eye] && !had_state[eye]) {
				// Nothing to hold (a first frame, a single image): the
				// measurement (e) stands, flagged, so one image still gives
				// a gaze; it does not seed the next frame's prior.
				gaze_[eye].reset();
			}
		}
		r.valid = e.valid;
		if (!r.valid)
			continue;
		r.pupil = e.pupil;
		r.gaze = { e.direction.x, e.direction.y, e.direction.z };
		r.phi = e.phi;
		r.theta = e.theta;
		++valid;
		any_held = any_held || r.held;
		direction_sum = add(direction_sum, e.direction);
	}
	for (int eye = 0; eye < 2; ++eye)
		origin_sum = add(origin_sum, eyeballs[eye].centre);

	// Calibration: open, estimated, non-outlier eyes of this frame.
	if (config_.calibrate && !calibrator_.done()) {
		std::array<IrisMeasurement, 2> m{};
		for (int eye = 0; eye < 2; ++eye)
			if (measured[eye] && !outlier[eye] && obs[eye])
				m[eye] = measure_iris_radius(*obs[eye], camera, eyeballs[eye],
							     estimate[eye].observed_phi,
							     estimate[eye].observed_theta,
							     config_.calibration);
		calibrator_.add_frame(m[kEyeRight], m[kEyeLeft]);
	}

	GazeResult &g = out.gaze;
	g.calibrated = calibrated;
	g.settled = calibrated && disparity_updates_ >= config_.disparity_frames;
	g.iris_radius_mm = iris_radius;
	g.valid = valid == 2;
	g.held = any_held;
	const Point3d origin = scale(origin_sum, 0.5);
	g.origin_mm = { origin.x, origin.y, origin.z };
	if (g.valid) {
		const Point3d d = normalized(direction_sum);
		g.dir = { d.x, d.y, d.z };
		g.yaw_deg = std::atan2(d.x, -d.z) * 180.0 / M_PI;
		g.pitch_deg = std::asin(std::clamp(d.y, -1.0, 1.0)) * 180.0 / M_PI;
	}
}

} // namespace gazed::algo
