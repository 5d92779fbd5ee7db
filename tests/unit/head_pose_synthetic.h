// Synthetic landmark sequences for the head pose tests and
// gazed-headpose-accuracy: the face model of algo/face_model.h with a random
// identity and expressions, posed, projected by a pinhole camera and noised.
// Test and tool code only (allocates freely).
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <random>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "algo/face_model.h"
#include "algo/frame_result.h"

namespace gazed::test {

struct SyntheticCamera {
	int width = 640;
	int height = 480;
	double focal_px = 600.0;
	double noise_px = 1.0;
};

struct SyntheticPose {
	double yaw_deg = 0.0;
	double pitch_deg = 0.0;
	double roll_deg = 0.0;
	Eigen::Vector3d t_mm = Eigen::Vector3d(0.0, 0.0, 600.0);
};

struct SyntheticFrame {
	SyntheticPose pose;
	Eigen::Matrix3d rotation;
	std::array<double, algo::kNumExpressionModes> expression{};
	std::array<algo::Point2f, algo::kNumLandmarks> landmarks{};
	bool in_view = true;
};

inline constexpr double kDegToRad = 0.017453292519943295;

// camera_from_head = Rz(roll) Rx(pitch) Ry(-yaw), as algo/head_pose.h defines.
inline Eigen::Matrix3d rotation_from_angles(double yaw_deg, double pitch_deg, double roll_deg)
{
	return (Eigen::AngleAxisd(roll_deg * kDegToRad, Eigen::Vector3d::UnitZ()) *
		Eigen::AngleAxisd(pitch_deg * kDegToRad, Eigen::Vector3d::UnitX()) *
		Eigen::AngleAxisd(-yaw_deg * kDegToRad, Eigen::Vector3d::UnitY()))
		.toRotationMatrix();
}

inline double rotation_error_deg(const Eigen::Matrix3d &estimate, const Eigen::Matrix3d &truth)
{
	const Eigen::AngleAxisd difference(estimate.transpose() * truth);
	return std::abs(difference.angle()) / kDegToRad;
}

inline Eigen::Matrix3d rotation_of(const algo::HeadPose &pose)
{
	Eigen::Matrix3d r;
	for (int a = 0; a < 3; a++)
		for (int b = 0; b < 3; b++)
			r(a, b) = pose.rotation[3 * a + b];
	return r;
}

// Projects a shape; false when a point leaves the image or the camera's front.
inline bool project_shape(const algo::ModelShape &shape, const Eigen::Matrix3d &rotation,
			  const Eigen::Vector3d &t, const SyntheticCamera &camera,
			  std::mt19937 *rng,
			  std::array<algo::Point2f, algo::kNumLandmarks> &out)
{
	std::normal_distribution<double> noise(0.0, camera.noise_px);
	bool inside = true;
	for (int i = 0; i < algo::kNumLandmarks; i++) {
		const Eigen::Vector3d p =
			rotation * Eigen::Vector3d(shape[i].x, shape[i].y, shape[i].z) + t;
		if (p.z() < 10.0)
			return false;
		double u = camera.focal_px * p.x() / p.z() + 0.5 * camera.width;
		double v = camera.focal_px * p.y() / p.z() + 0.5 * camera.height;
		if (u < 0.0 || v < 0.0 || u >= camera.width || v >= camera.height)
			inside = false;
		if (rng && camera.noise_px > 0.0) {
			u += noise(*rng);
			v += noise(*rng);
		}
		out[i] = {static_cast<float>(u), static_cast<float>(v)};
	}
	return inside;
}

struct SyntheticSubject {
	std::array<double, algo::kNumIdentityModes> identity{};
};

inline SyntheticSubject random_subject(std::mt19937 &rng)
{
	SyntheticSubject subject;
	std::normal_distribution<double> normal(0.0, 1.0);
	const auto &modes = algo::face_identity_modes();
	for (int k = 0; k < algo::kNumIdentityModes; k++)
		subject.identity[k] = std::clamp(normal(rng), -2.0, 2.0) * modes[k].std_mm;
	return subject;
}

inline SyntheticPose random_pose(std::mt19937 &rng, const SyntheticCamera &camera)
{
	std::uniform_real_distribution<double> unit(-1.0, 1.0);
	SyntheticPose pose;
	pose.yaw_deg = 40.0 * unit(rng);
	pose.pitch_deg = 25.0 * unit(rng);
	pose.roll_deg = 20.0 * unit(rng);
	const double depth = 700.0 + 300.0 * unit(rng);
	// Origin somewhere in the central half of the image.
	const double u = 0.5 * camera.width + 0.25 * camera.width * unit(rng);
	const double v = 0.5 * camera.height + 0.2 * camera.height * unit(rng);
	pose.t_mm << (u - 0.5 * camera.width) * depth / camera.focal_px,
		(v - 0.5 * camera.height) * depth / camera.focal_px, depth;
	return pose;
}

// A sequence of `frames` frames: smooth motion between random poses in range
// (still = false) or one pose held (still = true), with smoothly varying
// expressions and blinks, noised. A segment whose landmarks leave the image
// is redrawn.
inline std::vector<SyntheticFrame> make_sequence(std::mt19937 &rng, const SyntheticCamera &camera,
						 const SyntheticSubject &subject, int frames,
						 bool still)
{
	std::uniform_real_distribution<double> uniform(0.0, 1.0);
	const auto &expression_modes = algo::face_expression_modes();
	std::array<double, algo::kNumExpressionModes> amplitude{}, phase{}, rate{};
	for (int j = 0; j < algo::kNumExpressionModes; j++) {
		amplitude[j] = uniform(rng) * expression_modes[j].std_mm;
		phase[j] = 6.283 * uniform(rng);
		rate[j] = 0.05 + 0.2 * uniform(rng);
	}
	auto make_frame = [&](const SyntheticPose &from, const SyntheticPose &to, double s, int f,
			      SyntheticFrame &frame) {
		frame.pose.yaw_deg = from.yaw_deg + s * (to.yaw_deg - from.yaw_deg);
		frame.pose.pitch_deg = from.pitch_deg + s * (to.pitch_deg - from.pitch_deg);
		frame.pose.roll_deg = from.roll_deg + s * (to.roll_deg - from.roll_deg);
		frame.pose.t_mm = from.t_mm + s * (to.t_mm - from.t_mm);
		frame.rotation = rotation_from_angles(frame.pose.yaw_deg, frame.pose.pitch_deg,
						      frame.pose.roll_deg);
		for (int j = 0; j < algo::kNumExpressionModes; j++)
			frame.expression[j] = amplitude[j] * std::sin(rate[j] * f + phase[j]);
		const int blink = f % 30;
		if (blink < 3) {
			const double closure = (blink == 1 ? 2.3 : 1.2) * 3.0;
			frame.expression[algo::kExprRightEyelidClose] = closure;
			frame.expression[algo::kExprLeftEyelidClose] = closure;
		}
		algo::ModelShape shape;
		algo::face_synthesize(subject.identity.data(), frame.expression.data(), shape);
		frame.in_view = project_shape(shape, frame.rotation, frame.pose.t_mm, camera, &rng,
					      frame.landmarks);
		return frame.in_view;
	};
	std::vector<SyntheticFrame> sequence;
	sequence.reserve(frames);
	const int segment = 40;
	SyntheticPose from = random_pose(rng, camera);
	std::vector<SyntheticFrame> pending;
	for (int attempt = 0; attempt < 10000 && static_cast<int>(sequence.size()) < frames;
	     attempt++) {
		const int start = static_cast<int>(sequence.size());
		const int count = std::min(segment, frames - start);
		const SyntheticPose to = still ? from : random_pose(rng, camera);
		pending.clear();
		bool ok = true;
		for (int index = 0; index < count && ok; index++) {
			const double s = 0.5 - 0.5 * std::cos(3.14159265 * (index + 1) / segment);
			SyntheticFrame frame;
			ok = make_frame(from, to, still ? 0.0 : s, start + index, frame);
			pending.push_back(frame);
		}
		if (!ok) {
			if (start == 0)
				from = random_pose(rng, camera);
			continue;
		}
		sequence.insert(sequence.end(), pending.begin(), pending.end());
		from = to;
	}
	return sequence;
}

} // namespace gazed::test
