// 3D head pose, face shape and focal length from the 68 2D landmarks
// (Wang, Shi, Xia, Chai, SIGGRAPH 2016, section 4.2), fitted to the model of
// algo/face_model.h.
//
// Camera: pinhole, no distortion, principal point (cx, cy) at the image centre
// unless configured; focal length f in px, configured or estimated.
//
// Energies (our reading of the paper's Eq. 4-5; its text was not available
// to us, only the five weights, so which weight weighs which term was chosen
// by measurement, tools/headpose_accuracy.cpp):
//   E_lan   = sum_i w_i |proj(R X_i + t) - l_i|^2, px^2. w_i = jaw_weight
//             (default 0.5) for the 17 jaw-contour points 0-16, which slide
//             along the silhouette, and 1 for the others.
//   w1 = 10   * sum_k (beta_k / sigma_k)^2: identity prior, identity solve
//             (the paper's 1e-5 is too weak for real faces, see below).
//   w2 = 100  * sum_j (delta_j / sigma_j)^2: expression prior, every fit.
//   w3 = 10   * sum_j ((delta_j - delta_prev_j) / sigma_j)^2: expression
//             smoothness against the previous frame, tracking only.
//   w4 = 0.25 * |log(R R_prev^T)|^2 in deg^2: rotation smoothness.
//   w5 = 0.025 * |t - t_prev|^2 in mm^2: translation smoothness. Our
//             reading of the paper's weights was 1 and 0.1; those made the
//             pose a frame late in a fast head turn, and the gaze with it
//             (docs/POINTER.md, "Head-pose smoothing").
//   w_focal = 0.01 * (f - f0)^2, px^2: a focal prior of ours (not one of
//             the paper's weights) towards f0 = the configured focal or the
//             image width (a 53 degree horizontal field of view, typical of
//             webcams), identity estimation only. Without it (at 1e-5) the
//             focal length wandered on real video: 283 px on the bundled
//             replay (a flat photo, where 640 is right) and 1393 px on the
//             Hamilton clip; at 0.01 they are 616 and 674 px.
// Measured (1 px noise, 640x480, 1000 frames): reading the weights as an
// identity prior of 100 (the first reading tried) shrinks the identity
// towards the mean and the focal length absorbs it: median translation error
// 76 mm, focal 9.9 %; with the identity prior at 1e-5 (w1): 11.7 mm, 1.7 %,
// and rotation 0.66 deg median. But 1e-5 only suits faces the modes explain
// exactly: on a real face (grace_hopper.jpg, docs/POINTER.md) the frontal
// calibration frames, which do not show depth, let the depth modes absorb
// 2D residuals and put the nose tip 94-129 mm behind the eyes, and later
// head turns read with slope 0.25-0.36. At w1 = 10 a 3-sigma coefficient
// costs 90 px^2 over the whole batch: the nose stays human
// (test FrontalCalibrationKeepsNoseDepthPlausible) and on
// gazed-headpose-accuracy (4000 frames, 1 px noise) rotation median / p90
// goes from 0.73 / 1.90 deg (1e-5) to 0.72 / 1.37, translation 33.9 to
// 31.9 mm, focal 5.5 %; at 2 px noise 1.12 / 2.60 to 1.02 / 1.88 deg. (At 100
// the focal error rises, 4.6 % median but 10.7 % max.)
// Per frame (Eq. 5 as we read it): minimise E_lan + w2 .. w5 terms over
// rotation (left-multiplied axis-angle increment), translation and the
// expression coefficients with Levenberg-Marquardt; identity and focal fixed.
// Identity (Eq. 4 as we read it): once calibration_frames frames have been
// fitted, one batch LM minimises sum over those frames of (E_lan + w2 term)
// + w1 + w_focal terms over every buffered frame's pose and expression plus the
// shared identity coefficients and focal length (a Schur complement keeps
// the solve 11 x 11). The batch has no temporal terms. A focal step outside
// 0.2 .. 5 times the initial focal is refused. Identity and focal are then
// fixed; this runs inside the update() of the calibration_frames-th accepted
// frame and costs that one call some milliseconds (see the tool).
// Before that, each frame is fitted with the current identity (the mean) and
// the initial focal (config focal_px, else the image width).
//
// Start of a fit: tracking starts from the previous frame's pose; the first
// frame (and any tracked fit whose RMS exceeds half the limit, see
// max_rms_px) is fitted
// from two starts, a perspective-refined scaled-orthographic alignment
// (POSIT) and a frontal face at the depth its eye distance implies, and the
// better result is kept.
//
// Output angles: camera_from_head R = Rz(roll) * Rx(pitch) * Ry(-yaw), with
// Rx, Ry, Rz the right-handed rotations about the camera axes (x right, y
// down, z forward). So yaw turns the face about the head's vertical axis
// towards the image's right, pitch tilts it down, roll turns it clockwise in
// the image, as algo/frame_result.h asks. Decomposition:
//   pitch = asin(R21), yaw = atan2(R20, R22), roll = atan2(-R01, R11)
// (Rrc: row r, column c, from 0), unique for |pitch| < 90 deg.
// t_mm is the model origin, the midpoint between the two eye centres (see
// algo/face_model.h), in camera coordinates. rms_residual_px is the RMS over
// the 68 landmarks of the unweighted 2D reprojection error.
//
// Allocation: none in update() and the resets (fixed-size Eigen only);
// configure() allocates only to write an error message. The object holds its
// fixed-size buffers (about 230 kB: keep it in a long-lived owner, not on a
// small thread stack).
#pragma once

#include <array>
#include <string>

#include <Eigen/Core>

#include "algo/face_model.h"
#include "algo/frame_result.h"
#include "algo/image.h"

namespace gazed::algo {

inline constexpr int kMaxCalibrationFrames = 60;

struct HeadPoseConfig {
	double focal_px = 0.0;          // 0: start at image width, estimate
	bool has_principal_point = false;
	double cx = 0.0;                // used when has_principal_point
	double cy = 0.0;
	// Frames of the identity and focal estimation. 0: identity = mean and
	// fixed from the start, focal = focal_px or the image width.
	int calibration_frames = 20;
	double jaw_weight = 0.5;        // weight of landmarks 0-16 in E_lan
	double w_identity = 10.0;       // w1 (paper: 1e-5), see above
	double w_expression = 100.0;    // w2
	double w_expression_smooth = 10.0; // w3
	double w_rotation_smooth = 0.25;    // w4, per deg^2
	double w_translation_smooth = 0.025; // w5, per mm^2
	double w_focal = 0.01;          // ours, per px^2
	int max_iterations = 15;        // LM iterations per frame
	int calibration_iterations = 30; // LM iterations of the identity solve
	// A fit whose RMS residual exceeds max(max_rms_px, max_rms_eye_distance
	// x the observed eye distance) reports valid = false. The residual of a
	// fit grows with the face's size in the image (landmark error and the
	// mean identity's shape error are both a share of the face), so a fixed
	// pixel limit refused every face close to the camera: 7 of the 44
	// pupils-dev photos (eye distance 108-232 px, RMS 13.6-26.4 px, that is
	// 0.08-0.13 eye distances, as the smaller faces). 0.15 is the 12 px at
	// an 80 px eye distance (a webcam user at about 55 cm, 640 px wide), so
	// nothing changes for faces up to that size.
	double max_rms_px = 12.0;
	double max_rms_eye_distance = 0.15;
};

class HeadPoseEstimator
{
public:
	using ExpressionVector = Eigen::Matrix<double, kNumExpressionModes, 1>;
	using IdentityVector = Eigen::Matrix<double, kNumIdentityModes, 1>;

	HeadPoseEstimator();

	bool configure(const HeadPoseConfig &config, int image_width, int image_height,
		       std::string &error);

	// landmarks: 68 points in pixels (dlib order). Returns false and
	// out.valid = false when the points are not finite, before configure(),
	// or when the fit fails (rms above the limit, see max_rms_px); the temporal state is
	// then forgotten, as by reset_tracking().
	bool update(const Point2f *landmarks, HeadPose &out);

	// Face lost: the next frame is initialised from scratch. Identity,
	// focal and calibration progress are kept.
	void reset_tracking();
	// New user: identity back to the mean, focal to its initial value,
	// calibration restarts. Implies reset_tracking().
	void reset_identity();

	bool identity_fixed() const { return identity_fixed_; }
	double focal_px() const { return focal_; }
	const IdentityVector &identity() const { return identity_; }
	const ExpressionVector &expression() const { return expression_; }
	// The last fit's 3D landmarks (with identity and expression) in camera
	// coordinates, mm.
	const std::array<Point3d, kNumLandmarks> &fitted_points_camera() const
	{
		return fitted_camera_;
	}

private:
	static constexpr int kE = kNumExpressionModes;
	static constexpr int kK = kNumIdentityModes;
	static constexpr int kF = 6 + kE;       // per-frame parameters
	static constexpr int kS = kK + 1;       // shared: identity + focal

	using Mat3 = Eigen::Matrix3d;
	using Vec3 = Eigen::Vector3d;
	using Observations = Eigen::Matrix<double, 2, kNumLandmarks>;
	using Shape = Eigen::Matrix<double, 3, kNumLandmarks>;
	using Basis = Eigen::Matrix<double, 3 * kNumLandmarks, kE>;
	using IdBasis = Eigen::Matrix<double, 3 * kNumLandmarks, kK>;
	using FrameVec = Eigen::Matrix<double, kF, 1>;
	using FrameMat = Eigen::Matrix<double, kF, kF>;
	using SharedVec = Eigen::Matrix<double, kS, 1>;
	using SharedMat = Eigen::Matrix<double, kS, kS>;
	using CrossMat = Eigen::Matrix<double, kF, kS>;

	struct FrameState {
		Mat3 rotation = Mat3::Identity();
		Vec3 translation = Vec3::Zero();
		ExpressionVector expression = ExpressionVector::Zero();
	};

	struct CalibrationFrame {
		Observations observed;
		FrameState state;
		FrameState trial;
		FrameMat hessian;               // A: frame x frame
		CrossMat cross;                 // B: frame x shared
		FrameVec gradient;
	};

	void neutral_shape(const IdentityVector &identity, Shape &neutral) const;
	void set_identity(const IdentityVector &identity);
	Vec3 head_point(const Shape &neutral, const ExpressionVector &expression,
			int landmark) const;
	double landmark_energy(const Observations &observed, const FrameState &state,
			       const Shape &neutral, double focal) const;
	double prior_energy(const FrameState &state, bool temporal) const;
	void accumulate(const Observations &observed, const FrameState &state,
			const Shape &neutral, double focal, bool temporal, FrameMat &hessian,
			FrameVec &gradient, CrossMat *cross, SharedMat *shared_hessian,
			SharedVec *shared_gradient) const;
	static void apply_step(const FrameState &state, const FrameVec &step, FrameState &out);
	double fit_frame(const Observations &observed, FrameState &state, bool temporal,
			 int iterations) const;
	bool initialise(const Observations &observed, FrameState &state) const;
	bool fit_from_scratch(const Observations &observed, FrameState &state) const;
	double rms_px(const Observations &observed, const FrameState &state) const;
	double calibration_energy(bool trial, const Shape &neutral,
				  const IdentityVector &identity, double focal) const;
	void calibrate();
	void finish(const Observations &observed, const FrameState &state, HeadPose &out);

	bool configured_ = false;
	HeadPoseConfig config_;
	double cx_ = 0.0;
	double cy_ = 0.0;
	double focal_initial_ = 0.0;
	double focal_ = 0.0;
	bool estimate_focal_ = false;
	std::array<double, kNumLandmarks> weight_{};

	Shape mean_;
	IdBasis identity_basis_;
	Basis expression_basis_;
	IdentityVector identity_sigma_;
	ExpressionVector expression_sigma_;

	IdentityVector identity_ = IdentityVector::Zero();
	Shape neutral_;                         // mean + identity
	bool identity_fixed_ = false;

	bool tracking_ = false;
	FrameState previous_;
	ExpressionVector expression_ = ExpressionVector::Zero();
	std::array<Point3d, kNumLandmarks> fitted_camera_{};

	std::array<CalibrationFrame, kMaxCalibrationFrames> calibration_{};
	int calibration_count_ = 0;
};

} // namespace gazed::algo
