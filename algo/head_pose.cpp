#include "algo/head_pose.h"

#include <algorithm>
#include <cmath>

#include <Eigen/Cholesky>
#include <Eigen/Geometry>
#include <Eigen/LU>
#include <Eigen/SVD>

namespace gazed::algo {

namespace {

constexpr double kRadToDeg = 57.29577951308232;
constexpr double kMinDepthMm = 1.0;
constexpr int kJawLast = 16;

using Vec2 = Eigen::Vector2d;
using Mat23 = Eigen::Matrix<double, 2, 3>;

Eigen::Matrix3d skew(const Eigen::Vector3d &v)
{
	Eigen::Matrix3d m;
	m << 0.0, -v.z(), v.y(), v.z(), 0.0, -v.x(), -v.y(), v.x(), 0.0;
	return m;
}

Eigen::Matrix3d exp_rotation(const Eigen::Vector3d &omega)
{
	const double angle = omega.norm();
	if (angle < 1e-12)
		return Eigen::Matrix3d::Identity() + skew(omega);
	return Eigen::AngleAxisd(angle, omega / angle).toRotationMatrix();
}

Eigen::Vector3d log_rotation(const Eigen::Matrix3d &rotation)
{
	const Eigen::AngleAxisd angle_axis(rotation);
	return angle_axis.angle() * angle_axis.axis();
}

Eigen::Matrix3d nearest_rotation(const Eigen::Matrix3d &m)
{
	Eigen::JacobiSVD<Eigen::Matrix3d> svd(m, Eigen::ComputeFullU | Eigen::ComputeFullV);
	Eigen::Matrix3d d = Eigen::Matrix3d::Identity();
	if ((svd.matrixU() * svd.matrixV().transpose()).determinant() < 0.0)
		d(2, 2) = -1.0;
	return svd.matrixU() * d * svd.matrixV().transpose();
}

// Projection of a camera point and d(pixel)/d(camera point). False behind
// the camera.
bool project(const Eigen::Vector3d &p, double focal, double cx, double cy, Vec2 &pixel,
	     Mat23 &d_pixel)
{
	if (!(p.z() > kMinDepthMm))
		return false;
	const double inv_z = 1.0 / p.z();
	const double x = p.x() * inv_z;
	const double y = p.y() * inv_z;
	pixel << focal * x + cx, focal * y + cy;
	const double fz = focal * inv_z;
	d_pixel << fz, 0.0, -fz * x, 0.0, fz, -fz * y;
	return true;
}

// Marquardt damping: the diagonal scaled by 1 + lambda.
template <typename Matrix>
Matrix damp(const Matrix &hessian, double lambda)
{
	Matrix damped = hessian;
	for (int a = 0; a < hessian.rows(); a++)
		damped(a, a) += lambda * std::max(hessian(a, a), 1e-9);
	return damped;
}

} // namespace

HeadPoseEstimator::HeadPoseEstimator()
{
	const ModelShape &mean = face_mean_shape();
	const auto &identity_modes = face_identity_modes();
	const auto &expression_modes = face_expression_modes();
	for (int i = 0; i < kNumLandmarks; i++) {
		mean_.col(i) << mean[i].x, mean[i].y, mean[i].z;
		for (int k = 0; k < kK; k++) {
			const Point3d &u = identity_modes[k].unit[i];
			identity_basis_.block<3, 1>(3 * i, k) << u.x, u.y, u.z;
		}
		for (int j = 0; j < kE; j++) {
			const Point3d &u = expression_modes[j].unit[i];
			expression_basis_.block<3, 1>(3 * i, j) << u.x, u.y, u.z;
		}
	}
	for (int k = 0; k < kK; k++)
		identity_sigma_(k) = identity_modes[k].std_mm;
	for (int j = 0; j < kE; j++)
		expression_sigma_(j) = expression_modes[j].std_mm;
	set_identity(IdentityVector::Zero());
}

bool HeadPoseEstimator::configure(const HeadPoseConfig &config, int image_width,
				  int image_height, std::string &error)
{
	configured_ = false;
	if (image_width <= 0 || image_height <= 0) {
		error = "head pose: image size must be positive";
		return false;
	}
	if (!(config.focal_px >= 0.0) || !std::isfinite(config.focal_px)) {
		error = "head pose: focal_px must be >= 0 (0 = estimate)";
		return false;
	}
	if (config.calibration_frames < 0 || config.calibration_frames > kMaxCalibrationFrames) {
		error = "head pose: calibration_frames must be in [0, " +
			std::to_string(kMaxCalibrationFrames) + "]";
		return false;
	}
	if (!(config.jaw_weight >= 0.0 && config.jaw_weight <= 1.0)) {
		error = "head pose: jaw_weight must be in [0, 1]";
		return false;
	}
	if (!(config.w_focal >= 0.0) || !(config.w_identity > 0.0) ||
	    !(config.w_expression > 0.0) || !(config.w_expression_smooth >= 0.0) ||
	    !(config.w_rotation_smooth >= 0.0) || !(config.w_translation_smooth >= 0.0)) {
		error = "head pose: weights must be >= 0 (identity and expression > 0)";
		return false;
	}
	if (config.max_iterations < 1 || config.calibration_iterations < 1) {
		error = "head pose: iteration counts must be >= 1";
		return false;
	}
	if (!(config.max_rms_px > 0.0) || !(config.max_rms_eye_distance >= 0.0)) {
		error = "head pose: max_rms_px must be > 0 and max_rms_eye_distance >= 0";
		return false;
	}
	if (config.has_principal_point &&
	    (!std::isfinite(config.cx) || !std::isfinite(config.cy))) {
		error = "head pose: principal point must be finite";
		return false;
	}
	config_ = config;
	cx_ = config.has_principal_point ? config.cx : 0.5 * image_width;
	cy_ = config.has_principal_point ? config.cy : 0.5 * image_height;
	focal_initial_ = config.focal_px > 0.0 ? config.focal_px : 1.0 * image_width;
	estimate_focal_ = config.focal_px == 0.0;
	for (int i = 0; i < kNumLandmarks; i++)
		weight_[i] = i <= kJawLast ? config.jaw_weight : 1.0;
	configured_ = true;
	reset_identity();
	return true;
}

void HeadPoseEstimator::reset_tracking()
{
	tracking_ = false;
	expression_.setZero();
}

void HeadPoseEstimator::reset_identity()
{
	reset_tracking();
	set_identity(IdentityVector::Zero());
	focal_ = focal_initial_;
	calibration_count_ = 0;
	identity_fixed_ = config_.calibration_frames == 0;
}

void HeadPoseEstimator::neutral_shape(const IdentityVector &identity, Shape &neutral) const
{
	const Eigen::Matrix<double, 3 * kNumLandmarks, 1> offset = identity_basis_ * identity;
	for (int i = 0; i < kNumLandmarks; i++)
		neutral.col(i) = mean_.col(i) + offset.segment<3>(3 * i);
}

void HeadPoseEstimator::set_identity(const IdentityVector &identity)
{
	identity_ = identity;
	neutral_shape(identity, neutral_);
}

HeadPoseEstimator::Vec3 HeadPoseEstimator::head_point(const Shape &neutral,
						       const ExpressionVector &expression,
						       int landmark) const
{
	return neutral.col(landmark) +
	       expression_basis_.block<3, kE>(3 * landmark, 0) * expression;
}

double HeadPoseEstimator::landmark_energy(const Observations &observed, const FrameState &state,
					  const Shape &neutral, double focal) const
{
	double energy = 0.0;
	Vec2 pixel;
	Mat23 d_pixel;
	for (int i = 0; i < kNumLandmarks; i++) {
		const Vec3 p = state.rotation * head_point(neutral, state.expression, i) +
			       state.translation;
		if (!project(p, focal, cx_, cy_, pixel, d_pixel))
			return HUGE_VAL;
		energy += weight_[i] * (pixel - observed.col(i)).squaredNorm();
	}
	return energy;
}

double HeadPoseEstimator::prior_energy(const FrameState &state, bool temporal) const
{
	double energy = config_.w_expression *
			state.expression.cwiseQuotient(expression_sigma_).squaredNorm();
	if (temporal) {
		energy += config_.w_expression_smooth *
			  (state.expression - previous_.expression)
				  .cwiseQuotient(expression_sigma_)
				  .squaredNorm();
		const Vec3 rotation_step =
			kRadToDeg * log_rotation(state.rotation * previous_.rotation.transpose());
		energy += config_.w_rotation_smooth * rotation_step.squaredNorm() +
			  config_.w_translation_smooth *
				  (state.translation - previous_.translation).squaredNorm();
	}
	return energy;
}

void HeadPoseEstimator::accumulate(const Observations &observed, const FrameState &state,
				   const Shape &neutral, double focal, bool temporal,
				   FrameMat &hessian, FrameVec &gradient, CrossMat *cross,
				   SharedMat *shared_hessian, SharedVec *shared_gradient) const
{
	hessian.setZero();
	gradient.setZero();
	if (cross)
		cross->setZero();
	Eigen::Matrix<double, 2, kF> jacobian;
	Eigen::Matrix<double, 2, kS> shared_jacobian;
	Vec2 pixel;
	Mat23 d_pixel;
	for (int i = 0; i < kNumLandmarks; i++) {
		const Vec3 head = head_point(neutral, state.expression, i);
		const Vec3 rotated = state.rotation * head;
		if (!project(rotated + state.translation, focal, cx_, cy_, pixel, d_pixel))
			continue;
		const double w = weight_[i];
		const Vec2 residual = pixel - observed.col(i);
		const Mat23 d_rotated = d_pixel * state.rotation;
		jacobian.block<2, 3>(0, 0) = -d_pixel * skew(rotated);
		jacobian.block<2, 3>(0, 3) = d_pixel;
		jacobian.block<2, kE>(0, 6) =
			d_rotated * expression_basis_.block<3, kE>(3 * i, 0);
		hessian.noalias() += w * jacobian.transpose() * jacobian;
		gradient.noalias() += w * jacobian.transpose() * residual;
		if (!cross)
			continue;
		shared_jacobian.block<2, kK>(0, 0) =
			d_rotated * identity_basis_.block<3, kK>(3 * i, 0);
		shared_jacobian.col(kK) = (pixel - Vec2(cx_, cy_)) / focal;
		cross->noalias() += w * jacobian.transpose() * shared_jacobian;
		shared_hessian->noalias() += w * shared_jacobian.transpose() * shared_jacobian;
		shared_gradient->noalias() += w * shared_jacobian.transpose() * residual;
	}
	for (int j = 0; j < kE; j++) {
		const double inv_var = 1.0 / (expression_sigma_(j) * expression_sigma_(j));
		hessian(6 + j, 6 + j) += config_.w_expression * inv_var;
		gradient(6 + j) += config_.w_expression * inv_var * state.expression(j);
		if (temporal) {
			hessian(6 + j, 6 + j) += config_.w_expression_smooth * inv_var;
			gradient(6 + j) += config_.w_expression_smooth * inv_var *
					   (state.expression(j) - previous_.expression(j));
		}
	}
	if (temporal) {
		// The log map's Jacobian is taken as the identity: the steps are
		// small between frames.
		const Vec3 rotation_step =
			kRadToDeg * log_rotation(state.rotation * previous_.rotation.transpose());
		const double wr = config_.w_rotation_smooth * kRadToDeg;
		for (int a = 0; a < 3; a++) {
			hessian(a, a) += wr * kRadToDeg;
			gradient(a) += wr * rotation_step(a);
			hessian(3 + a, 3 + a) += config_.w_translation_smooth;
			gradient(3 + a) += config_.w_translation_smooth *
					   (state.translation(a) - previous_.translation(a));
		}
	}
}

void HeadPoseEstimator::apply_step(const FrameState &state, const FrameVec &step,
				   FrameState &out)
{
	out.rotation = exp_rotation(step.segment<3>(0)) * state.rotation;
	out.translation = state.translation + step.segment<3>(3);
	out.expression = state.expression + step.segment<kE>(6);
}

double HeadPoseEstimator::fit_frame(const Observations &observed, FrameState &state,
				    bool temporal, int iterations) const
{
	double energy = landmark_energy(observed, state, neutral_, focal_) +
			prior_energy(state, temporal);
	if (!std::isfinite(energy))
		return energy;
	double lambda = 1e-3;
	FrameMat hessian;
	FrameVec gradient;
	FrameState trial;
	for (int iteration = 0; iteration < iterations; iteration++) {
		accumulate(observed, state, neutral_, focal_, temporal, hessian, gradient,
			   nullptr, nullptr, nullptr);
		bool accepted = false;
		double previous_energy = energy;
		for (int attempt = 0; attempt < 10 && !accepted; attempt++) {
			const FrameVec step = -damp(hessian, lambda).ldlt().solve(gradient);
			apply_step(state, step, trial);
			const double trial_energy =
				landmark_energy(observed, trial, neutral_, focal_) +
				prior_energy(trial, temporal);
			if (trial_energy < energy) {
				state = trial;
				energy = trial_energy;
				lambda = std::max(lambda * 0.3, 1e-9);
				accepted = true;
			} else {
				lambda *= 6.0;
			}
		}
		if (!accepted || previous_energy - energy < 1e-7 * previous_energy + 1e-9)
			break;
	}
	return energy;
}

bool HeadPoseEstimator::initialise(const Observations &observed, FrameState &state) const
{
	// Scaled orthographic fit refined for perspective (POSIT): normalised
	// image points x_i (1 + eps_i) = (r1.X_i + tx) / Zc with eps_i the
	// point's relative depth about the centroid. Weighted by weight_.
	Eigen::Matrix<double, 2, kNumLandmarks> normalised;
	for (int i = 0; i < kNumLandmarks; i++)
		normalised.col(i) << (observed(0, i) - cx_) / focal_,
			(observed(1, i) - cy_) / focal_;
	double weight_sum = 0.0;
	Vec3 model_centroid = Vec3::Zero();
	for (int i = 0; i < kNumLandmarks; i++) {
		model_centroid += weight_[i] * neutral_.col(i);
		weight_sum += weight_[i];
	}
	model_centroid /= weight_sum;
	Mat3 model_scatter = Mat3::Zero();
	for (int i = 0; i < kNumLandmarks; i++) {
		const Vec3 d = neutral_.col(i) - model_centroid;
		model_scatter.noalias() += weight_[i] * d * d.transpose();
	}
	const Mat3 scatter_inverse = model_scatter.inverse();
	Eigen::Matrix<double, 1, kNumLandmarks> epsilon;
	epsilon.setZero();
	Mat3 rotation = Mat3::Identity();
	double centroid_depth = 0.0;
	Vec2 image_centroid;
	for (int iteration = 0; iteration < 5; iteration++) {
		image_centroid.setZero();
		for (int i = 0; i < kNumLandmarks; i++)
			image_centroid += weight_[i] * normalised.col(i) * (1.0 + epsilon(i));
		image_centroid /= weight_sum;
		Eigen::Matrix<double, 3, 2> cross = Eigen::Matrix<double, 3, 2>::Zero();
		for (int i = 0; i < kNumLandmarks; i++) {
			const Vec2 image = normalised.col(i) * (1.0 + epsilon(i)) - image_centroid;
			cross.noalias() +=
				weight_[i] * (neutral_.col(i) - model_centroid) * image.transpose();
		}
		const Eigen::Matrix<double, 3, 2> rows = scatter_inverse * cross;
		const double s1 = rows.col(0).norm();
		const double s2 = rows.col(1).norm();
		if (!(s1 > 1e-12 && s2 > 1e-12))
			return false;
		const Vec3 r1 = rows.col(0) / s1;
		const Vec3 r2 = rows.col(1) / s2;
		Mat3 estimate;
		estimate.row(0) = r1.transpose();
		estimate.row(1) = r2.transpose();
		estimate.row(2) = r1.cross(r2).transpose();
		rotation = nearest_rotation(estimate);
		centroid_depth = 2.0 / (s1 + s2);
		for (int i = 0; i < kNumLandmarks; i++)
			epsilon(i) = rotation.row(2).dot(neutral_.col(i) - model_centroid) /
				     centroid_depth;
	}
	if (!std::isfinite(centroid_depth) || centroid_depth <= kMinDepthMm)
		return false;
	state.rotation = rotation;
	const Vec3 centroid_camera(image_centroid.x() * centroid_depth,
				   image_centroid.y() * centroid_depth, centroid_depth);
	state.translation = centroid_camera - rotation * model_centroid;
	state.expression.setZero();
	return state.translation.allFinite() && rotation.allFinite();
}

double HeadPoseEstimator::calibration_energy(bool trial, const Shape &neutral,
					     const IdentityVector &identity, double focal) const
{
	double energy = config_.w_identity * identity.cwiseQuotient(identity_sigma_).squaredNorm();
	if (estimate_focal_)
		energy += config_.w_focal * (focal - focal_initial_) * (focal - focal_initial_);
	for (int b = 0; b < calibration_count_; b++) {
		const CalibrationFrame &frame = calibration_[b];
		const FrameState &state = trial ? frame.trial : frame.state;
		energy += landmark_energy(frame.observed, state, neutral, focal) +
			  prior_energy(state, false);
	}
	return energy;
}

void HeadPoseEstimator::calibrate()
{
	IdentityVector identity = identity_;
	double focal = focal_;
	Shape neutral = neutral_;
	double energy = calibration_energy(false, neutral, identity, focal);
	double lambda = 1e-3;
	for (int iteration = 0; iteration < config_.calibration_iterations; iteration++) {
		SharedMat shared_hessian = SharedMat::Zero();
		SharedVec shared_gradient = SharedVec::Zero();
		for (int b = 0; b < calibration_count_; b++) {
			CalibrationFrame &frame = calibration_[b];
			accumulate(frame.observed, frame.state, neutral, focal, false,
				   frame.hessian, frame.gradient, &frame.cross, &shared_hessian,
				   &shared_gradient);
		}
		for (int k = 0; k < kK; k++) {
			const double inv_var = 1.0 / (identity_sigma_(k) * identity_sigma_(k));
			shared_hessian(k, k) += config_.w_identity * inv_var;
			shared_gradient(k) += config_.w_identity * inv_var * identity(k);
		}
		if (estimate_focal_) {
			shared_hessian(kK, kK) += config_.w_focal;
			shared_gradient(kK) += config_.w_focal * (focal - focal_initial_);
		} else {
			shared_hessian.row(kK).setZero();
			shared_hessian.col(kK).setZero();
			shared_hessian(kK, kK) = 1.0;
			shared_gradient(kK) = 0.0;
			for (int b = 0; b < calibration_count_; b++)
				calibration_[b].cross.col(kK).setZero();
		}
		bool accepted = false;
		const double previous_energy = energy;
		for (int attempt = 0; attempt < 10 && !accepted; attempt++) {
			// Schur complement on the shared block.
			SharedMat reduced = damp(shared_hessian, lambda);
			SharedVec reduced_gradient = shared_gradient;
			for (int b = 0; b < calibration_count_; b++) {
				const CalibrationFrame &frame = calibration_[b];
				const Eigen::LDLT<FrameMat> factor(damp(frame.hessian, lambda));
				const CrossMat solved_cross = factor.solve(frame.cross);
				const FrameVec solved_gradient = factor.solve(frame.gradient);
				reduced.noalias() -= frame.cross.transpose() * solved_cross;
				reduced_gradient.noalias() -=
					frame.cross.transpose() * solved_gradient;
			}
			const SharedVec shared_step = -reduced.ldlt().solve(reduced_gradient);
			for (int b = 0; b < calibration_count_; b++) {
				CalibrationFrame &frame = calibration_[b];
				const Eigen::LDLT<FrameMat> factor(damp(frame.hessian, lambda));
				const FrameVec frame_step =
					-factor.solve(frame.gradient + frame.cross * shared_step);
				apply_step(frame.state, frame_step, frame.trial);
			}
			const IdentityVector trial_identity = identity + shared_step.segment<kK>(0);
			const double trial_focal = focal + shared_step(kK);
			double trial_energy = HUGE_VAL;
			Shape trial_neutral;
			// A focal length outside 0.2 .. 5 times the initial one is no
			// webcam's: refuse the step.
			if (trial_focal > 0.2 * focal_initial_ &&
			    trial_focal < 5.0 * focal_initial_) {
				neutral_shape(trial_identity, trial_neutral);
				trial_energy = calibration_energy(true, trial_neutral,
								  trial_identity, trial_focal);
			}
			if (std::isfinite(trial_energy) && trial_energy < energy) {
				for (int b = 0; b < calibration_count_; b++)
					calibration_[b].state = calibration_[b].trial;
				identity = trial_identity;
				focal = trial_focal;
				neutral = trial_neutral;
				energy = trial_energy;
				lambda = std::max(lambda * 0.3, 1e-9);
				accepted = true;
			} else {
				lambda *= 6.0;
			}
		}
		if (!accepted || previous_energy - energy < 1e-8 * previous_energy + 1e-9)
			break;
	}
	set_identity(identity);
	focal_ = focal;
	identity_fixed_ = true;
}

void HeadPoseEstimator::finish(const Observations &observed, const FrameState &state,
			       HeadPose &out)
{
	previous_ = state;
	tracking_ = true;
	expression_ = state.expression;
	double squared_sum = 0.0;
	Vec2 pixel;
	Mat23 d_pixel;
	for (int i = 0; i < kNumLandmarks; i++) {
		const Vec3 p = state.rotation * head_point(neutral_, state.expression, i) +
			       state.translation;
		fitted_camera_[i] = {p.x(), p.y(), p.z()};
		if (project(p, focal_, cx_, cy_, pixel, d_pixel))
			squared_sum += (pixel - observed.col(i)).squaredNorm();
	}
	const Mat3 &r = state.rotation;
	out.valid = true;
	out.pitch_deg = kRadToDeg * std::asin(std::clamp(r(2, 1), -1.0, 1.0));
	out.yaw_deg = kRadToDeg * std::atan2(r(2, 0), r(2, 2));
	out.roll_deg = kRadToDeg * std::atan2(-r(0, 1), r(1, 1));
	for (int a = 0; a < 3; a++) {
		out.t_mm[a] = state.translation(a);
		for (int b = 0; b < 3; b++)
			out.rotation[3 * a + b] = r(a, b);
	}
	out.focal_px = focal_;
	out.identity_fixed = identity_fixed_;
	out.rms_residual_px = std::sqrt(squared_sum / kNumLandmarks);
}

double HeadPoseEstimator::rms_px(const Observations &observed, const FrameState &state) const
{
	double squared_sum = 0.0;
	Vec2 pixel;
	Mat23 d_pixel;
	for (int i = 0; i < kNumLandmarks; i++) {
		const Vec3 p = state.rotation * head_point(neutral_, state.expression, i) +
			       state.translation;
		if (!project(p, focal_, cx_, cy_, pixel, d_pixel))
			return HUGE_VAL;
		squared_sum += (pixel - observed.col(i)).squaredNorm();
	}
	return std::sqrt(squared_sum / kNumLandmarks);
}

bool HeadPoseEstimator::fit_from_scratch(const Observations &observed, FrameState &state) const
{
	// Two starts: the perspective-refined orthographic solution, and a
	// frontal face at the depth its eye distance implies. The better wins.
	FrameState best;
	double best_energy = HUGE_VAL;
	FrameState candidate;
	if (initialise(observed, candidate)) {
		const double energy = fit_frame(observed, candidate, false, config_.max_iterations);
		if (energy < best_energy) {
			best = candidate;
			best_energy = energy;
		}
	}
	const Vec2 right_eye = 0.5 * (observed.col(36) + observed.col(39));
	const Vec2 left_eye = 0.5 * (observed.col(42) + observed.col(45));
	const double eye_distance_px = (left_eye - right_eye).norm();
	const double eye_distance_mm = (0.5 * (neutral_.col(42) + neutral_.col(45)) -
					0.5 * (neutral_.col(36) + neutral_.col(39)))
					       .norm();
	if (eye_distance_px > 1.0) {
		const double depth = focal_ * eye_distance_mm / eye_distance_px;
		const Vec2 middle = 0.5 * (left_eye + right_eye);
		candidate.rotation.setIdentity();
		candidate.translation << (middle.x() - cx_) * depth / focal_,
			(middle.y() - cy_) * depth / focal_, depth;
		candidate.expression.setZero();
		const double energy = fit_frame(observed, candidate, false, config_.max_iterations);
		if (energy < best_energy) {
			best = candidate;
			best_energy = energy;
		}
	}
	if (!std::isfinite(best_energy))
		return false;
	state = best;
	return true;
}

bool HeadPoseEstimator::update(const Point2f *landmarks, HeadPose &out)
{
	out = HeadPose{};
	if (!configured_ || landmarks == nullptr)
		return false;
	Observations observed;
	for (int i = 0; i < kNumLandmarks; i++) {
		if (!std::isfinite(landmarks[i].x) || !std::isfinite(landmarks[i].y)) {
			reset_tracking();
			return false;
		}
		observed.col(i) << landmarks[i].x, landmarks[i].y;
	}

	// The residual limit scales with the face (see max_rms_eye_distance).
	const Vec2 right_eye = 0.5 * (observed.col(36) + observed.col(39));
	const Vec2 left_eye = 0.5 * (observed.col(42) + observed.col(45));
	const double max_rms = std::max(config_.max_rms_px,
					config_.max_rms_eye_distance * (left_eye - right_eye).norm());

	FrameState state;
	bool fitted = false;
	if (tracking_) {
		state = previous_;
		fit_frame(observed, state, true, config_.max_iterations);
		fitted = rms_px(observed, state) <= 0.5 * max_rms;
	}
	if (!fitted) {
		FrameState fresh;
		if (fit_from_scratch(observed, fresh) &&
		    (!tracking_ || rms_px(observed, fresh) < rms_px(observed, state)))
			state = fresh;
		else if (!tracking_) {
			reset_tracking();
			return false;
		}
	}
	if (!(rms_px(observed, state) <= max_rms)) {
		reset_tracking();
		return false;
	}

	if (!identity_fixed_) {
		CalibrationFrame &frame = calibration_[calibration_count_++];
		frame.observed = observed;
		frame.state = state;
		if (calibration_count_ == config_.calibration_frames) {
			calibrate();
			state = calibration_[calibration_count_ - 1].state;
		}
	}
	finish(observed, state, out);
	return true;
}

} // namespace gazed::algo
