// algo::HeadPoseEstimator on synthetic landmarks (tests/unit/head_pose_synthetic.h):
// accuracy over calibrating sequences and single frames, sign conventions,
// resets, bad input, and no heap allocation in update().
#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <new>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "algo/head_pose.h"
#include "tests/unit/head_pose_synthetic.h"

// Counting replacements of the global allocation functions.
namespace {
std::atomic<long> g_allocations{0};

void *counted_alloc(std::size_t size)
{
	g_allocations.fetch_add(1, std::memory_order_relaxed);
	void *p = std::malloc(size ? size : 1);
	if (!p)
		throw std::bad_alloc();
	return p;
}

void *counted_aligned_alloc(std::size_t size, std::align_val_t align)
{
	g_allocations.fetch_add(1, std::memory_order_relaxed);
	const std::size_t a = static_cast<std::size_t>(align);
	void *p = std::aligned_alloc(a, ((size ? size : 1) + a - 1) / a * a);
	if (!p)
		throw std::bad_alloc();
	return p;
}
} // namespace

void *operator new(std::size_t size) { return counted_alloc(size); }
void *operator new[](std::size_t size) { return counted_alloc(size); }
void *operator new(std::size_t size, const std::nothrow_t &) noexcept
{
	g_allocations.fetch_add(1, std::memory_order_relaxed);
	return std::malloc(size ? size : 1);
}
void *operator new[](std::size_t size, const std::nothrow_t &) noexcept
{
	g_allocations.fetch_add(1, std::memory_order_relaxed);
	return std::malloc(size ? size : 1);
}
void *operator new(std::size_t size, std::align_val_t align)
{
	return counted_aligned_alloc(size, align);
}
void *operator new[](std::size_t size, std::align_val_t align)
{
	return counted_aligned_alloc(size, align);
}
void operator delete(void *p) noexcept { std::free(p); }
void operator delete[](void *p) noexcept { std::free(p); }
void operator delete(void *p, std::size_t) noexcept { std::free(p); }
void operator delete[](void *p, std::size_t) noexcept { std::free(p); }
void operator delete(void *p, std::align_val_t) noexcept { std::free(p); }
void operator delete[](void *p, std::align_val_t) noexcept { std::free(p); }
void operator delete(void *p, std::size_t, std::align_val_t) noexcept { std::free(p); }
void operator delete[](void *p, std::size_t, std::align_val_t) noexcept { std::free(p); }

namespace {

using gazed::algo::HeadPose;
using gazed::algo::HeadPoseConfig;
using gazed::algo::HeadPoseEstimator;
namespace test = gazed::test;

double percentile(std::vector<double> values, double q)
{
	if (values.empty())
		return NAN;
	std::sort(values.begin(), values.end());
	const size_t index = std::min(values.size() - 1,
				      static_cast<size_t>(q * (values.size() - 1) + 0.5));
	return values[index];
}

// Large: keep off the stack.
HeadPoseEstimator &shared_estimator()
{
	static HeadPoseEstimator estimator;
	return estimator;
}

bool configure(HeadPoseEstimator &estimator, const HeadPoseConfig &config)
{
	std::string error;
	const bool ok = estimator.configure(config, 640, 480, error);
	EXPECT_TRUE(ok) << error;
	return ok;
}

struct SequenceErrors {
	std::vector<double> rotation_deg;
	std::vector<double> translation_mm;
	std::vector<double> relative_translation;
	std::vector<double> rms_px;
	std::vector<double> focal_percent;
	int failures = 0;
	int not_calibrated = 0;
};

// Runs subjects through fresh calibrations; errors over calibrated frames.
SequenceErrors run_sequences(HeadPoseEstimator &estimator, unsigned seed, int subjects,
			     bool still, const HeadPoseConfig &config)
{
	SequenceErrors errors;
	if (!configure(estimator, config))
		return errors;
	std::mt19937 rng(seed);
	test::SyntheticCamera camera;
	for (int s = 0; s < subjects; s++) {
		const auto subject = test::random_subject(rng);
		const auto sequence = test::make_sequence(rng, camera, subject, 80, still);
		estimator.reset_identity();
		for (const auto &frame : sequence) {
			HeadPose pose;
			const bool was_fixed = estimator.identity_fixed();
			if (!estimator.update(frame.landmarks.data(), pose)) {
				errors.failures++;
				continue;
			}
			if (!was_fixed)
				continue;
			const Eigen::Vector3d t(pose.t_mm[0], pose.t_mm[1], pose.t_mm[2]);
			errors.rotation_deg.push_back(
				test::rotation_error_deg(test::rotation_of(pose), frame.rotation));
			errors.translation_mm.push_back((t - frame.pose.t_mm).norm());
			errors.relative_translation.push_back((t - frame.pose.t_mm).norm() /
							      frame.pose.t_mm.norm());
			errors.rms_px.push_back(pose.rms_residual_px);
		}
		if (!estimator.identity_fixed())
			errors.not_calibrated++;
		errors.focal_percent.push_back(100.0 * std::abs(estimator.focal_px() - 600.0) /
					       600.0);
	}
	return errors;
}

void report(const char *name, const SequenceErrors &e)
{
	std::printf("[ %s ] %zu frames: rotation median %.2f p90 %.2f deg, translation median "
		    "%.1f mm (%.1f%%), rms median %.2f px, focal |error| median %.1f%% max "
		    "%.1f%%, failures %d\n",
		    name, e.rotation_deg.size(), percentile(e.rotation_deg, 0.5),
		    percentile(e.rotation_deg, 0.9), percentile(e.translation_mm, 0.5),
		    100.0 * percentile(e.relative_translation, 0.5), percentile(e.rms_px, 0.5),
		    percentile(e.focal_percent, 0.5), percentile(e.focal_percent, 1.0),
		    e.failures);
}

TEST(FaceModel, AnthropometryAndSymmetry)
{
	using gazed::algo::face_mirror_landmark;
	const auto &mean = gazed::algo::face_mean_shape();
	for (int i = 0; i < gazed::algo::kNumLandmarks; i++) {
		const int m = face_mirror_landmark(i);
		ASSERT_GE(m, 0);
		EXPECT_EQ(face_mirror_landmark(m), i);
		EXPECT_DOUBLE_EQ(mean[m].x, -mean[i].x) << i;
		EXPECT_DOUBLE_EQ(mean[m].y, mean[i].y) << i;
		EXPECT_DOUBLE_EQ(mean[m].z, mean[i].z) << i;
	}
	auto width = [&](int a, int b) { return std::abs(mean[a].x - mean[b].x); };
	EXPECT_NEAR(width(36, 45), 90.0, 1e-9);                 // ex-ex
	EXPECT_NEAR(width(39, 42), 32.0, 1e-9);                 // en-en
	EXPECT_NEAR(width(48, 54), 50.0, 1e-9);                 // ch-ch
	EXPECT_NEAR(width(0, 16), 130.0, 5.0);                  // ~ zy-zy
	EXPECT_NEAR(width(4, 12), 100.0, 5.0);                  // ~ go-go
	EXPECT_NEAR(mean[33].y - mean[27].y, 50.0, 3.0);        // n-sn
	EXPECT_NEAR(mean[8].y - mean[33].y, 70.0, 3.0);         // sn-gn
	EXPECT_NEAR(mean[8].y - mean[27].y, 120.0, 3.0);        // n-gn
	// Origin: the midpoint of the eye centres.
	EXPECT_NEAR(mean[36].x + mean[39].x + mean[42].x + mean[45].x, 0.0, 1e-9);
	EXPECT_NEAR(mean[36].y + mean[39].y + mean[42].y + mean[45].y, 0.0, 1e-9);
	EXPECT_NEAR(mean[36].z + mean[39].z + mean[42].z + mean[45].z, 0.0, 1e-9);
	// z points into the head: the nose tip is the nearest point, the
	// contour recedes towards the ears.
	for (int i = 0; i < gazed::algo::kNumLandmarks; i++) {
		if (i != 30) {
			EXPECT_GT(mean[i].z, mean[30].z) << i;
		}
	}
	EXPECT_GT(mean[0].z, mean[4].z);
	EXPECT_GT(mean[4].z, mean[8].z);
	EXPECT_GT(mean[36].z, mean[39].z);
	// Modes: unit displacement 1 mm at the reference point; identity modes
	// symmetric and keeping the origin fixed.
	auto check_mode = [&](const gazed::algo::ShapeMode &mode, bool symmetric) {
		double largest = 0.0;
		double origin[3] = {0.0, 0.0, 0.0};
		for (int i = 0; i < gazed::algo::kNumLandmarks; i++) {
			const auto &u = mode.unit[i];
			largest = std::max({largest, std::abs(u.x), std::abs(u.y), std::abs(u.z)});
			if (symmetric) {
				const auto &v = mode.unit[face_mirror_landmark(i)];
				EXPECT_DOUBLE_EQ(v.x, -u.x) << mode.name << " " << i;
				EXPECT_DOUBLE_EQ(v.y, u.y) << mode.name << " " << i;
				EXPECT_DOUBLE_EQ(v.z, u.z) << mode.name << " " << i;
			}
		}
		for (int i : {36, 39, 42, 45}) {
			origin[0] += mode.unit[i].x;
			origin[1] += mode.unit[i].y;
			origin[2] += mode.unit[i].z;
		}
		EXPECT_NEAR(largest, 1.0, 1e-9) << mode.name;
		EXPECT_GT(mode.std_mm, 0.0) << mode.name;
		for (double o : origin)
			EXPECT_NEAR(o, 0.0, 1e-9) << mode.name;
	};
	for (const auto &mode : gazed::algo::face_identity_modes())
		check_mode(mode, true);
	const auto &expressions = gazed::algo::face_expression_modes();
	for (int j = 0; j < gazed::algo::kNumExpressionModes; j++)
		check_mode(expressions[j], j != gazed::algo::kExprRightEyelidClose &&
					   j != gazed::algo::kExprLeftEyelidClose);
	// The two eyelid modes mirror each other.
	for (int i = 0; i < gazed::algo::kNumLandmarks; i++) {
		const auto &r = expressions[gazed::algo::kExprRightEyelidClose].unit[i];
		const auto &l = expressions[gazed::algo::kExprLeftEyelidClose]
					.unit[face_mirror_landmark(i)];
		EXPECT_DOUBLE_EQ(l.y, r.y) << i;
	}
}

TEST(HeadPose, MovingSequencesCalibrateIdentityAndFocal)
{
	const SequenceErrors e = run_sequences(shared_estimator(), 11, 12, false, HeadPoseConfig{});
	report("moving", e);
	EXPECT_EQ(e.failures, 0);
	EXPECT_EQ(e.not_calibrated, 0);
	ASSERT_GT(e.rotation_deg.size(), 500u);
	EXPECT_LE(percentile(e.rotation_deg, 0.5), 2.0);
	EXPECT_LE(percentile(e.rotation_deg, 0.9), 4.0);
	// Depth follows the focal error (distance/focal is what the image
	// fixes); see the figures in the report line.
	// The focal prior pulls towards the image width (640 px); the synthetic
	// camera's is 600 px, so about 6 % of focal and depth error is the prior.
	EXPECT_LE(percentile(e.relative_translation, 0.5), 0.08);
	EXPECT_LE(percentile(e.focal_percent, 0.5), 8.0);
	EXPECT_LE(percentile(e.focal_percent, 1.0), 15.0);
	EXPECT_LE(percentile(e.rms_px, 0.5), 2.0);
}

TEST(HeadPose, StillUserCalibrates)
{
	const SequenceErrors e = run_sequences(shared_estimator(), 12, 6, true, HeadPoseConfig{});
	report("still", e);
	EXPECT_EQ(e.failures, 0);
	EXPECT_EQ(e.not_calibrated, 0);
	EXPECT_LE(percentile(e.rotation_deg, 0.5), 2.0);
	EXPECT_LE(percentile(e.relative_translation, 0.5), 0.25);
	EXPECT_LE(percentile(e.focal_percent, 0.5), 20.0);
	EXPECT_LE(percentile(e.focal_percent, 1.0), 150.0);
	EXPECT_LE(percentile(e.rms_px, 0.5), 2.0);
}

TEST(HeadPose, KnownFocalGivesMetricTranslation)
{
	HeadPoseConfig config;
	config.focal_px = 600.0;
	const SequenceErrors e = run_sequences(shared_estimator(), 13, 8, false, config);
	report("known focal", e);
	EXPECT_EQ(e.failures, 0);
	EXPECT_LE(percentile(e.rotation_deg, 0.5), 2.0);
	EXPECT_LE(percentile(e.translation_mm, 0.5), 30.0);
	EXPECT_LE(percentile(e.focal_percent, 1.0), 1e-9);
}

// A real face is not in the model's span. Calibrated on frontal frames
// only (which do not show depth) of a face with per-landmark deviations the
// modes cannot explain, the identity must keep a human nose: with the prior
// at 1e-5 the fit pushed the nose tip far behind the eyes to absorb 2D
// residuals (docs/POINTER.md), and later head turns read far too small.
TEST(HeadPose, FrontalCalibrationKeepsNoseDepthPlausible)
{
	std::mt19937 rng(31);
	std::normal_distribution<double> deviation(0.0, 2.5);
	std::uniform_real_distribution<double> unit(-1.0, 1.0);
	int checked = 0;
	for (int subject = 0; subject < 4; subject++) {
		HeadPoseEstimator &estimator = shared_estimator();
		ASSERT_TRUE(configure(estimator, HeadPoseConfig{}));
		gazed::algo::ModelShape shape;
		gazed::algo::face_synthesize(nullptr, nullptr, shape);
		for (auto &p : shape) {
			p.x += deviation(rng);
			p.y += deviation(rng);
			p.z += deviation(rng);
		}
		test::SyntheticCamera camera;
		for (int f = 0; f < 40 && !estimator.identity_fixed(); f++) {
			const Eigen::Matrix3d rotation = test::rotation_from_angles(
				2.0 * unit(rng), 2.0 * unit(rng), 2.0 * unit(rng));
			const Eigen::Vector3d t(5.0 * unit(rng), 5.0 * unit(rng), 650.0);
			std::array<gazed::algo::Point2f, gazed::algo::kNumLandmarks> landmarks;
			ASSERT_TRUE(test::project_shape(shape, rotation, t, camera, &rng, landmarks));
			HeadPose pose;
			estimator.update(landmarks.data(), pose);
		}
		ASSERT_TRUE(estimator.identity_fixed());
		gazed::algo::ModelShape fitted;
		gazed::algo::face_synthesize(estimator.identity().data(), nullptr, fitted);
		// Pronasale 20-45 mm in front of the eye centres (mean shape: 32).
		const double nose_z = fitted[30].z;
		std::printf("[ frontal calibration ] subject %d: nose tip z %.1f mm (truth %.1f), "
			    "focal %.0f px\n", subject, nose_z, shape[30].z, estimator.focal_px());
		EXPECT_LT(nose_z, -20.0) << "subject " << subject;
		EXPECT_GT(nose_z, -45.0) << "subject " << subject;
		checked++;
	}
	EXPECT_EQ(checked, 4);
}

// Each frame from scratch: a new subject, the mean identity, no calibration.
void single_frames(double focal_px, unsigned seed, const char *name, double max_median_mm)
{
	HeadPoseConfig config;
	config.calibration_frames = 0;
	config.focal_px = focal_px;
	HeadPoseEstimator &estimator = shared_estimator();
	if (!configure(estimator, config))
		return;
	std::mt19937 rng(seed);
	test::SyntheticCamera camera;
	std::vector<double> rotation, translation;
	int failures = 0;
	for (int n = 0; n < 300; n++) {
		const auto subject = test::random_subject(rng);
		const auto frames = test::make_sequence(rng, camera, subject, 1, false);
		HeadPose pose;
		estimator.reset_tracking();
		if (!estimator.update(frames[0].landmarks.data(), pose)) {
			failures++;
			continue;
		}
		EXPECT_TRUE(pose.identity_fixed);
		rotation.push_back(
			test::rotation_error_deg(test::rotation_of(pose), frames[0].rotation));
		translation.push_back((Eigen::Vector3d(pose.t_mm[0], pose.t_mm[1], pose.t_mm[2]) -
				       frames[0].pose.t_mm)
					      .norm());
	}
	std::printf("[ %s ] %zu frames: rotation median %.2f p90 %.2f max %.2f deg, translation "
		    "median %.1f mm, failures %d\n",
		    name, rotation.size(), percentile(rotation, 0.5), percentile(rotation, 0.9),
		    percentile(rotation, 1.0), percentile(translation, 0.5), failures);
	EXPECT_EQ(failures, 0);
	EXPECT_LE(percentile(rotation, 0.5), 2.0);
	EXPECT_LE(percentile(rotation, 0.9), 5.0);
	EXPECT_LE(percentile(translation, 0.5), max_median_mm);
}

TEST(HeadPose, SingleFramesKnownFocal) { single_frames(600.0, 21, "single, focal 600", 20.0); }

// The same face with the same landmark error as a share of its size, far
// (600 mm) and near (200 mm, three times larger in the image): both fits are
// accepted with about the same residual per eye distance; a fixed pixel limit
// refused the near one (real photos of faces near the camera got no head
// pose, hence no gaze). Landmarks no face explains are still refused near.
TEST(HeadPose, AFitIsJudgedRelativeToTheFaceSize)
{
	HeadPoseConfig config;
	config.calibration_frames = 0;
	HeadPoseEstimator &estimator = shared_estimator();
	if (!configure(estimator, config))
		return;
	std::mt19937 rng(31);
	const auto subject = test::random_subject(rng);
	gazed::algo::ModelShape shape;
	gazed::algo::face_synthesize(subject.identity.data(), nullptr, shape);
	std::normal_distribution<double> normal(0.0, 1.0);
	std::array<double, 2 * gazed::algo::kNumLandmarks> pattern;
	for (double &n : pattern)
		n = normal(rng);
	test::SyntheticCamera camera;
	camera.focal_px = 640.0;
	camera.noise_px = 0.0;
	const auto noisy = [&](double depth_mm, double share) {
		std::array<gazed::algo::Point2f, gazed::algo::kNumLandmarks> p;
		test::project_shape(shape, test::rotation_from_angles(10.0, -5.0, 3.0),
				    Eigen::Vector3d(0.0, 0.0, depth_mm), camera, nullptr, p);
		const double d = 0.5 * std::hypot(p[42].x + p[45].x - p[36].x - p[39].x,
						  p[42].y + p[45].y - p[36].y - p[39].y);
		for (int i = 0; i < gazed::algo::kNumLandmarks; i++) {
			p[i].x += static_cast<float>(share * d * pattern[2 * i]);
			p[i].y += static_cast<float>(share * d * pattern[2 * i + 1]);
		}
		return std::make_pair(p, d);
	};
	HeadPose far_pose, near_pose, garbage_pose;
	const auto far = noisy(600.0, 0.06);
	estimator.reset_tracking();
	ASSERT_TRUE(estimator.update(far.first.data(), far_pose));
	const auto near = noisy(200.0, 0.06);
	estimator.reset_tracking();
	EXPECT_TRUE(estimator.update(near.first.data(), near_pose));
	std::printf("eye distance %.0f px: rms %.2f px (%.3f); %.0f px: rms %.2f px (%.3f)\n",
		    far.second, far_pose.rms_residual_px, far_pose.rms_residual_px / far.second,
		    near.second, near_pose.rms_residual_px, near_pose.rms_residual_px / near.second);
	EXPECT_LT(far_pose.rms_residual_px, config.max_rms_px);
	EXPECT_GT(near_pose.rms_residual_px, config.max_rms_px);
	EXPECT_NEAR(near_pose.rms_residual_px / near.second, far_pose.rms_residual_px / far.second,
		    0.25 * far_pose.rms_residual_px / far.second);
	EXPECT_NEAR(near_pose.t_mm[2], 200.0, 20.0);
	const auto garbage = noisy(200.0, 0.3);
	estimator.reset_tracking();
	EXPECT_FALSE(estimator.update(garbage.first.data(), garbage_pose));
}

// Focal left at its initial guess (image width 640 px, 6.7 % long): depth
// scales with it.
TEST(HeadPose, SingleFramesInitialFocal) { single_frames(0.0, 22, "single, focal 640", 80.0); }

// A noise-free frontal-ish face of the mean identity at a given pose.
std::array<gazed::algo::Point2f, gazed::algo::kNumLandmarks>
posed(double yaw, double pitch, double roll)
{
	gazed::algo::ModelShape shape;
	gazed::algo::face_synthesize(nullptr, nullptr, shape);
	test::SyntheticCamera camera;
	camera.noise_px = 0.0;
	std::array<gazed::algo::Point2f, gazed::algo::kNumLandmarks> out;
	EXPECT_TRUE(test::project_shape(shape, test::rotation_from_angles(yaw, pitch, roll),
					Eigen::Vector3d(0.0, 0.0, 600.0), camera, nullptr, out));
	return out;
}

double eye_mid_x(const std::array<gazed::algo::Point2f, 68> &p)
{
	return 0.25 * (p[36].x + p[39].x + p[42].x + p[45].x);
}

double eye_mid_y(const std::array<gazed::algo::Point2f, 68> &p)
{
	return 0.25 * (p[36].y + p[39].y + p[42].y + p[45].y);
}

HeadPose estimate_once(const std::array<gazed::algo::Point2f, 68> &landmarks)
{
	HeadPoseConfig config;
	config.calibration_frames = 0;
	config.focal_px = 600.0;
	HeadPoseEstimator &estimator = shared_estimator();
	configure(estimator, config);
	HeadPose pose;
	EXPECT_TRUE(estimator.update(landmarks.data(), pose));
	return pose;
}

TEST(HeadPose, SignConventions)
{
	const auto frontal = posed(0.0, 0.0, 0.0);
	// The image itself, independently of the Euler code: turned to the
	// image's right puts the nose tip right of the eyes; looking down moves
	// it further below them; clockwise roll lowers the eye on the image's
	// right (the subject's left, 45).
	for (double sign : {1.0, -1.0}) {
		const auto yawed = posed(25.0 * sign, 0.0, 0.0);
		EXPECT_GT(sign * (yawed[30].x - eye_mid_x(yawed)), 10.0);
		HeadPose pose = estimate_once(yawed);
		EXPECT_NEAR(pose.yaw_deg, 25.0 * sign, 1.0);
		EXPECT_NEAR(pose.pitch_deg, 0.0, 1.0);
		EXPECT_NEAR(pose.roll_deg, 0.0, 1.0);

		const auto pitched = posed(0.0, 20.0 * sign, 0.0);
		EXPECT_GT(sign * ((pitched[30].y - eye_mid_y(pitched)) -
				  (frontal[30].y - eye_mid_y(frontal))),
			  3.0);
		pose = estimate_once(pitched);
		EXPECT_NEAR(pose.pitch_deg, 20.0 * sign, 1.0);
		EXPECT_NEAR(pose.yaw_deg, 0.0, 1.0);
		EXPECT_NEAR(pose.roll_deg, 0.0, 1.0);

		const auto rolled = posed(0.0, 0.0, 15.0 * sign);
		EXPECT_GT(sign * (rolled[45].y - rolled[36].y), 10.0);
		pose = estimate_once(rolled);
		EXPECT_NEAR(pose.roll_deg, 15.0 * sign, 1.0);
		EXPECT_NEAR(pose.yaw_deg, 0.0, 1.0);
		EXPECT_NEAR(pose.pitch_deg, 0.0, 1.0);
	}
	// Combined angles come back through the documented decomposition.
	const HeadPose pose = estimate_once(posed(-30.0, 15.0, 10.0));
	EXPECT_NEAR(pose.yaw_deg, -30.0, 1.0);
	EXPECT_NEAR(pose.pitch_deg, 15.0, 1.0);
	EXPECT_NEAR(pose.roll_deg, 10.0, 1.0);
	EXPECT_NEAR(pose.t_mm[2], 600.0, 5.0);
	EXPECT_NEAR(pose.t_mm[0], 0.0, 1.0);
	EXPECT_NEAR(pose.t_mm[1], 0.0, 1.0);
	EXPECT_LT(pose.rms_residual_px, 0.05);
}

TEST(HeadPose, FittedPointsAreConsistentWithPose)
{
	const HeadPose pose = estimate_once(posed(20.0, -10.0, 5.0));
	const auto &points = shared_estimator().fitted_points_camera();
	// The origin is the midpoint of the two eye centres (canthus midpoints).
	for (int a = 0; a < 3; a++) {
		const double mid = 0.25 * ((&points[36].x)[a] + (&points[39].x)[a] +
					   (&points[42].x)[a] + (&points[45].x)[a]);
		EXPECT_NEAR(mid, pose.t_mm[a], 1e-6);
	}
	// Reprojections match the landmarks.
	const auto landmarks = posed(20.0, -10.0, 5.0);
	for (int i = 0; i < gazed::algo::kNumLandmarks; i++) {
		EXPECT_NEAR(600.0 * points[i].x / points[i].z + 320.0, landmarks[i].x, 0.2);
		EXPECT_NEAR(600.0 * points[i].y / points[i].z + 240.0, landmarks[i].y, 0.2);
	}
	// The nose tip is the nearest point of a face turned 20 degrees.
	EXPECT_LT(points[30].z, points[36].z);
	EXPECT_LT(points[30].z, points[45].z);
}

TEST(HeadPose, ResetsAndBadInput)
{
	HeadPoseEstimator &estimator = shared_estimator();
	HeadPose pose;
	std::string error;
	EXPECT_FALSE(estimator.configure(HeadPoseConfig{}, 0, 480, error));
	EXPECT_FALSE(error.empty());
	EXPECT_FALSE(estimator.update(posed(0.0, 0.0, 0.0).data(), pose));  // not configured
	HeadPoseConfig bad;
	bad.calibration_frames = gazed::algo::kMaxCalibrationFrames + 1;
	EXPECT_FALSE(estimator.configure(bad, 640, 480, error));
	bad = HeadPoseConfig{};
	bad.focal_px = -1.0;
	EXPECT_FALSE(estimator.configure(bad, 640, 480, error));

	ASSERT_TRUE(configure(estimator, HeadPoseConfig{}));
	std::mt19937 rng(5);
	test::SyntheticCamera camera;
	const auto subject = test::random_subject(rng);
	const auto sequence = test::make_sequence(rng, camera, subject, 30, false);
	for (int f = 0; f < 19; f++) {
		ASSERT_TRUE(estimator.update(sequence[f].landmarks.data(), pose));
		EXPECT_FALSE(pose.identity_fixed);
		EXPECT_DOUBLE_EQ(pose.focal_px, 640.0);
	}
	ASSERT_TRUE(estimator.update(sequence[19].landmarks.data(), pose));
	EXPECT_TRUE(pose.identity_fixed);
	const double focal = pose.focal_px;
	EXPECT_NE(focal, 640.0);

	auto broken = sequence[20].landmarks;
	broken[33].x = NAN;
	EXPECT_FALSE(estimator.update(broken.data(), pose));
	EXPECT_FALSE(pose.valid);
	// Garbage that no face explains: rejected, identity kept.
	std::array<gazed::algo::Point2f, 68> scattered;
	for (int i = 0; i < 68; i++)
		scattered[i] = {static_cast<float>((i * 37) % 640),
				static_cast<float>((i * 91) % 480)};
	EXPECT_FALSE(estimator.update(scattered.data(), pose));
	EXPECT_FALSE(pose.valid);

	estimator.reset_tracking();
	ASSERT_TRUE(estimator.update(sequence[21].landmarks.data(), pose));
	EXPECT_TRUE(pose.identity_fixed);
	EXPECT_DOUBLE_EQ(pose.focal_px, focal);

	estimator.reset_identity();
	EXPECT_FALSE(estimator.identity_fixed());
	ASSERT_TRUE(estimator.update(sequence[22].landmarks.data(), pose));
	EXPECT_FALSE(pose.identity_fixed);
	EXPECT_DOUBLE_EQ(pose.focal_px, 640.0);
	EXPECT_EQ(estimator.identity().norm(), 0.0);
}

TEST(HeadPose, NoAllocationInUpdate)
{
	HeadPoseEstimator &estimator = shared_estimator();
	ASSERT_TRUE(configure(estimator, HeadPoseConfig{}));
	std::mt19937 rng(7);
	test::SyntheticCamera camera;
	const auto subject = test::random_subject(rng);
	const auto sequence = test::make_sequence(rng, camera, subject, 120, false);
	std::array<gazed::algo::Point2f, 68> broken = sequence[0].landmarks;
	broken[0].y = NAN;
	std::vector<HeadPose> poses(sequence.size());
	// The counter sees allocations at all.
	const long probe = g_allocations.load();
	auto *allocated = new std::array<double, 16>();
	EXPECT_GT(g_allocations.load(), probe);
	delete allocated;
	int ok = 0;
	const long before = g_allocations.load();
	for (size_t f = 0; f < sequence.size(); f++) {
		if (f == 60)
			estimator.reset_tracking();
		if (f == 70)
			estimator.update(broken.data(), poses[f]);
		if (f == 80)
			estimator.reset_identity();   // a second calibration at f = 99
		ok += estimator.update(sequence[f].landmarks.data(), poses[f]);
	}
	const long after = g_allocations.load();
	EXPECT_EQ(after - before, 0);
	EXPECT_EQ(ok, static_cast<int>(sequence.size()));
	EXPECT_TRUE(poses.back().identity_fixed);
}

} // namespace
