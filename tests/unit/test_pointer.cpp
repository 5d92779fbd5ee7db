// The pointer (algo/pointer.h): the affine fit, the calibration procedure,
// the One Euro filter, the dead zone and dwell click, the calibration file.
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <random>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "algo/one_euro_filter.h"
#include "algo/pointer.h"
#include "daemon/config.h"
#include "daemon/pointer_output.h"

using namespace gazed::algo;

namespace {

constexpr double kDeg = M_PI / 180.0;

std::array<double, 9> rotation_yaw_pitch(double yaw_deg, double pitch_deg)
{
	// camera_from_head: yaw about y, then pitch about x (any rotation will do).
	const double cy = std::cos(yaw_deg * kDeg), sy = std::sin(yaw_deg * kDeg);
	const double cp = std::cos(pitch_deg * kDeg), sp = std::sin(pitch_deg * kDeg);
	// Ry * Rx
	return { cy, sy * sp, sy * cp, 0, cp, -sp, -sy, cy * sp, cy * cp };
}

std::array<double, 3> mul(const std::array<double, 9> &m, const std::array<double, 3> &v)
{
	return { m[0] * v[0] + m[1] * v[1] + m[2] * v[2], m[3] * v[0] + m[4] * v[1] + m[5] * v[2],
		 m[6] * v[0] + m[7] * v[1] + m[8] * v[2] };
}

std::array<double, 3> mul_t(const std::array<double, 9> &m, const std::array<double, 3> &v)
{
	return { m[0] * v[0] + m[3] * v[1] + m[6] * v[2], m[1] * v[0] + m[4] * v[1] + m[7] * v[2],
		 m[2] * v[0] + m[5] * v[1] + m[8] * v[2] };
}

// The "eye tracker" under test: the true head-frame gaze angles, distorted
// by the inverse of this map, are what it measures.
PointerFit known_map()
{
	PointerFit f;
	f.valid = true;
	f.yaw = { 0.03, 1.15, 0.06 };
	f.pitch = { -0.05, -0.04, 0.85 };
	return f;
}

Angles distort(const Angles &truth)
{
	// Inverse of known_map(): solve the 2x2 system.
	const PointerFit f = known_map();
	const double a = f.yaw[1], b = f.yaw[2], c = f.pitch[1], d = f.pitch[2];
	const double u = truth.yaw - f.yaw[0], v = truth.pitch - f.pitch[0];
	const double det = a * d - b * c;
	return { (d * u - b * v) / det, (-c * u + a * v) / det };
}

// A simulated user: head at origin_mm with rotation R, looking at a screen
// pixel, measured with the distortion above plus noise.
struct User {
	ScreenGeometry screen;
	std::array<double, 3> eyes_mm{ 20.0, 10.0, 600.0 };
	double head_yaw = 8.0, head_pitch = -5.0;
	double noise_deg = 0.0;
	// Added to the measured head-frame angles: a posture change after the
	// calibration reads as about an offset (docs/POINTER.md).
	double bias_yaw_deg = 0.0, bias_pitch_deg = 0.0;
	// An error that moves with the head (docs/POINTER.md, "Head
	// compensation"): per degree of head yaw and pitch away from
	// coupled_from, added to the measured yaw (deg/deg, and deg/deg^2 for
	// yaw squared) and to the measured pitch.
	double yaw_per_yaw = 0.0, yaw_per_pitch = 0.0, yaw_per_yaw2 = 0.0;
	double pitch_per_yaw = 0.0, pitch_per_pitch = 0.0;
	double coupled_from_yaw = 8.0, coupled_from_pitch = -5.0;
	bool closed = false;
	bool unsettled = false;   // the head pose's identity and focal not yet fixed
	bool gaze_unsettled = false;   // GazeResult::settled false
	std::mt19937 rng{ 7 };

	FrameResult frame(std::int64_t t_ns, double x_px, double y_px)
	{
		FrameResult r;
		r.t_ns = t_ns;
		r.face = true;
		r.head.valid = true;
		r.head.identity_fixed = !unsettled;
		r.head.rotation = rotation_yaw_pitch(head_yaw, head_pitch);
		r.head.t_mm = eyes_mm;
		for (EyeResult &e : r.eyes) {
			e.observed = true;
			e.valid = true;
			e.closed = closed;
		}
		const auto p = screen_pixel_to_camera(screen, x_px, y_px);
		std::array<double, 3> d{ p[0] - eyes_mm[0], p[1] - eyes_mm[1], p[2] - eyes_mm[2] };
		const double n = std::sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
		for (double &v : d)
			v /= n;
		Angles m = distort(direction_angles(mul_t(r.head.rotation, d)));
		m.yaw += bias_yaw_deg * kDeg;
		m.pitch += bias_pitch_deg * kDeg;
		const double dy = head_yaw - coupled_from_yaw, dp = head_pitch - coupled_from_pitch;
		m.yaw += (yaw_per_yaw * dy + yaw_per_pitch * dp + yaw_per_yaw2 * dy * dy) * kDeg;
		m.pitch += (pitch_per_yaw * dy + pitch_per_pitch * dp) * kDeg;
		std::normal_distribution<double> g(0.0, noise_deg * kDeg);
		if (noise_deg > 0.0) {
			m.yaw += g(rng);
			m.pitch += g(rng);
		}
		r.gaze.valid = true;
		r.gaze.calibrated = true;
		r.gaze.settled = !gaze_unsettled;
		r.gaze.origin_mm = eyes_mm;
		r.gaze.dir = mul(r.head.rotation, angles_direction(m));
		return r;
	}
};

constexpr std::int64_t kFrameNs = 33333333;

// How far from (x, y) the pointer with fit lands for the user looking there.
double pointer_error_px(User &user, const PointerFit &fit, double x, double y)
{
	Pointer pointer;
	pointer.configure(PointerConfig(), user.screen);
	pointer.set_fit(fit);
	ScreenPoint p;
	EXPECT_TRUE(pointer.map(pointer_ray(user.frame(0, x, y), PointerSource::Gaze), p));
	return std::hypot(p.x_px - x, p.y_px - y);
}

} // namespace

TEST(PointerFit, RecoversKnownAffineMapFromNoisySamples)
{
	std::mt19937 rng(3);
	std::normal_distribution<double> noise(0.0, 0.3 * kDeg);
	std::vector<Angles> measured, target;
	for (int i = 0; i < 9; ++i) {
		const Angles t{ (-15.0 + 15.0 * (i % 3)) * kDeg, (-8.0 + 8.0 * (i / 3)) * kDeg };
		Angles m = distort(t);
		m.yaw += noise(rng);
		m.pitch += noise(rng);
		measured.push_back(m);
		target.push_back(t);
	}
	PointerFit fit;
	std::string error;
	ASSERT_TRUE(fit_pointer_map(measured.data(), target.data(), 9, CalibrationModel::Affine, fit,
				    error))
		<< error;
	const PointerFit truth = known_map();
	for (int i = 0; i < 3; ++i) {
		EXPECT_NEAR(fit.yaw[i], truth.yaw[i], 0.03) << i;
		EXPECT_NEAR(fit.pitch[i], truth.pitch[i], 0.03) << i;
	}
	// Residual: the noise (0.3 deg per axis) less the 3 fitted parameters' share.
	EXPECT_GT(fit.fit_rms_deg, 0.1);
	EXPECT_LT(fit.fit_rms_deg, 0.6);
	std::printf("fit RMS residual %.3f deg (noise 0.3 deg per axis)\n", fit.fit_rms_deg);
}

TEST(PointerFit, RejectsTooFewAndCollinear)
{
	Angles m[5], t[5];
	PointerFit fit;
	std::string error;
	EXPECT_FALSE(fit_pointer_map(m, t, 2, CalibrationModel::Affine, fit, error));
	EXPECT_NE(error.find("at least 3"), std::string::npos) << error;
	for (int i = 0; i < 5; ++i) {
		m[i] = { i * 2.0 * kDeg, 0.0 };    // only yaw moves
		t[i] = { i * 2.0 * kDeg, i * 1.0 * kDeg };
	}
	EXPECT_FALSE(fit_pointer_map(m, t, 5, CalibrationModel::Affine, fit, error));
	EXPECT_NE(error.find("do not spread"), std::string::npos) << error;
}

// A tracked head that turns the less the more it is tilted (docs/POINTER.md):
// measured = affine + yaw * pitch, which an affine map cannot undo.
TEST(PointerFit, BilinearModelTakesACrossTermTheAffineCannot)
{
	std::vector<Angles> measured, target;
	// The calibration layout of 5 targets: centre and four corners.
	const double corners[5][2] = { { 0, 0 }, { -1, -1 }, { 1, -1 }, { -1, 1 }, { 1, 1 } };
	for (const auto &c : corners) {
		const Angles t{ 12.0 * c[0] * kDeg, 8.0 * c[1] * kDeg };
		measured.push_back({ 0.01 + 0.8 * t.yaw + 0.05 * t.pitch - 1.5 * t.yaw * t.pitch,
				     -0.02 + 0.02 * t.yaw + 0.9 * t.pitch + 0.6 * t.yaw * t.yaw });
		target.push_back(t);
	}
	PointerFit affine, bilinear;
	std::string error;
	ASSERT_TRUE(fit_pointer_map(measured.data(), target.data(), 5, CalibrationModel::Affine,
				    affine, error))
		<< error;
	ASSERT_TRUE(fit_pointer_map(measured.data(), target.data(), 5, CalibrationModel::Bilinear,
				    bilinear, error))
		<< error;
	EXPECT_EQ(affine.model, CalibrationModel::Affine);
	EXPECT_EQ(bilinear.model, CalibrationModel::Bilinear);
	EXPECT_EQ(affine.yaw[3], 0.0);
	// The yaw cross term is undone exactly on the targets; what is left is
	// pitch's yaw^2, which neither model has.
	std::printf("5 targets: affine fit %.3f deg RMS, bilinear %.3f deg\n", affine.fit_rms_deg,
		    bilinear.fit_rms_deg);
	EXPECT_GT(affine.fit_rms_deg, 0.25);
	EXPECT_LT(bilinear.fit_rms_deg, 0.5 * affine.fit_rms_deg);
	// Between the targets (a point the fit has not seen) it is closer too.
	const Angles t{ 6.0 * kDeg, -4.0 * kDeg };
	const Angles m{ 0.01 + 0.8 * t.yaw + 0.05 * t.pitch - 1.5 * t.yaw * t.pitch,
			-0.02 + 0.02 * t.yaw + 0.9 * t.pitch + 0.6 * t.yaw * t.yaw };
	const Angles a = apply_fit(affine, m), b = apply_fit(bilinear, m);
	EXPECT_LT(std::fabs(b.yaw - t.yaw), 0.5 * std::fabs(a.yaw - t.yaw));
}

TEST(PointerFit, BilinearNeedsFiveFixationsTowardsTheCorners)
{
	Angles m[5], t[5];
	PointerFit fit;
	std::string error;
	// Centre and the four edge middles: yaw * pitch is 0 on all of them.
	const double cross[5][2] = { { 0, 0 }, { -1, 0 }, { 1, 0 }, { 0, -1 }, { 0, 1 } };
	for (int i = 0; i < 5; ++i) {
		m[i] = { 10.0 * cross[i][0] * kDeg, 6.0 * cross[i][1] * kDeg };
		t[i] = m[i];
	}
	EXPECT_FALSE(fit_pointer_map(m, t, 4, CalibrationModel::Bilinear, fit, error));
	EXPECT_NE(error.find("at least 5"), std::string::npos) << error;
	EXPECT_FALSE(fit_pointer_map(m, t, 5, CalibrationModel::Bilinear, fit, error));
	EXPECT_NE(error.find("bilinear term undetermined"), std::string::npos) << error;
	EXPECT_FALSE(fit.valid);
	EXPECT_TRUE(fit_pointer_map(m, t, 5, CalibrationModel::Affine, fit, error)) << error;
	// A map that folds: the targets' order reversed in yaw on one side only.
	const double corners[5][2] = { { 0, 0 }, { -1, -1 }, { 1, -1 }, { -1, 1 }, { 1, 1 } };
	for (int i = 0; i < 5; ++i) {
		t[i] = { 10.0 * corners[i][0] * kDeg, 6.0 * corners[i][1] * kDeg };
		m[i] = { corners[i][1] > 0 ? t[i].yaw : -t[i].yaw, t[i].pitch };
	}
	EXPECT_FALSE(fit_pointer_map(m, t, 5, CalibrationModel::Bilinear, fit, error));
	EXPECT_NE(error.find("folds"), std::string::npos) << error;
}

namespace {

// Runs a calibration with the simulated user looking at each target as it
// appears; eyes closed on closed_target for its first closed_attempts tries.
struct CalRun {
	CalibrationStatus status;
	PointerFit fit;
	int frames = 0;
};

CalRun run_calibration(User &user, const CalibrationConfig &config, int closed_target = -1,
		    int closed_attempts = 0, bool jitter_fast = false)
{
	Calibrator cal;
	cal.configure(config, user.screen, PointerSource::Gaze);
	cal.start(0);
	std::int64_t t = 0;
	CalRun run;
	for (int f = 0; f < 30 * 60 && cal.running(); ++f, t += kFrameNs) {
		const int target = cal.status().target;
		const std::array<double, 2> looking = cal.target_px();
		user.closed = target == closed_target && cal.status().retries < closed_attempts;
		double x = looking[0], y = looking[1];
		if (jitter_fast)
			x += (f % 2 ? 150.0 : -150.0);
		const FrameResult r = user.frame(t, x, y);
		cal.update(t, pointer_ray(r, PointerSource::Gaze));
		run.frames = f;
	}
	run.status = cal.status();
	run.fit = cal.fit();
	return run;
}

} // namespace

namespace {

// How the simulated user looks at calibration target i: off by offset_px
// (x and y) from it (the gaze misreads it), or with the eyes closed.
struct Look {
	double offset_px = 0.0;
	bool closed = false;
};

template <typename PerTarget>
CalibrationStatus calibrate_looking(User &user, const CalibrationConfig &config,
				    PerTarget per_target, PointerFit *fit = nullptr)
{
	Calibrator cal;
	cal.configure(config, user.screen, PointerSource::Gaze);
	cal.start(0);
	std::int64_t t = 0;
	for (int f = 0; f < 30 * 60 && cal.running(); ++f, t += kFrameNs) {
		const std::array<double, 2> target = cal.target_px();
		const Look look = per_target(cal.status().target);
		user.closed = look.closed;
		cal.update(t, pointer_ray(user.frame(t, target[0] + look.offset_px,
						     target[1] + look.offset_px),
					  PointerSource::Gaze));
	}
	if (fit)
		*fit = cal.fit();
	return cal.status();
}

} // namespace

TEST(Calibrator, ConvergesToKnownMappingAndReportsResidual)
{
	User user;
	user.noise_deg = 0.5;
	CalibrationConfig config;
	config.targets = 9;
	const CalRun run = run_calibration(user, config);
	ASSERT_EQ(run.status.state, CalibrationState::Done) << run.status.reason;
	const PointerFit truth = known_map();
	for (int i = 0; i < 3; ++i) {
		EXPECT_NEAR(run.fit.yaw[i], truth.yaw[i], 0.03) << i;
		EXPECT_NEAR(run.fit.pitch[i], truth.pitch[i], 0.03) << i;
	}
	EXPECT_LT(run.status.fit_rms_deg, 0.5);
	ASSERT_GE(run.status.validation_deg, 0.0);
	EXPECT_LT(run.status.validation_deg, 0.5);
	EXPECT_LT(run.status.validation_px, 25.0);
	EXPECT_TRUE(run.status.good);
	std::printf("9 targets, 0.5 deg noise: fit %.3f deg RMS, validation %.3f deg / %.1f px, %d "
		    "rejected\n",
		    run.status.fit_rms_deg, run.status.validation_deg, run.status.validation_px,
		    run.status.rejected_samples);

	// Head movement after the calibration: the 3D model carries it.
	Pointer pointer;
	PointerConfig pc;
	pointer.configure(pc, user.screen);
	pointer.set_fit(run.fit);
	user.noise_deg = 0.0;
	user.head_yaw = -6.0;
	user.head_pitch = 4.0;
	user.eyes_mm = { -60.0, 30.0, 650.0 };
	ScreenPoint p;
	ASSERT_TRUE(pointer.map(pointer_ray(user.frame(0, 700.0, 300.0), PointerSource::Gaze), p));
	EXPECT_NEAR(p.x_px, 700.0, 20.0);
	EXPECT_NEAR(p.y_px, 300.0, 20.0);
	// Uncalibrated the same ray lands far off (the distortion is real).
	Pointer raw;
	raw.configure(pc, user.screen);
	ASSERT_TRUE(raw.map(pointer_ray(user.frame(0, 700.0, 300.0), PointerSource::Gaze), p));
	EXPECT_GT(std::hypot(p.x_px - 700.0, p.y_px - 300.0), 60.0);
}

// A drift correction after a posture change: one target at the screen
// centre moves the fit's constant terms by the offset found there, which
// takes out an offset everywhere on the screen; without a calibration to
// correct it fails at once.
TEST(Calibrator, DriftCorrectionRecentresAShiftedCalibration)
{
	User user;
	user.noise_deg = 0.3;
	CalibrationConfig config;
	config.targets = 9;
	const CalRun run = run_calibration(user, config);
	ASSERT_EQ(run.status.state, CalibrationState::Done) << run.status.reason;

	user.bias_yaw_deg = 3.0;
	user.bias_pitch_deg = -2.0;
	user.noise_deg = 0.0;
	const auto error_px = [&](const PointerFit &fit, double x, double y) {
		return pointer_error_px(user, fit, x, y);
	};
	const double before = error_px(run.fit, 300.0, 200.0);
	EXPECT_GT(before, 100.0);

	Calibrator cal;
	cal.configure(config, user.screen, PointerSource::Gaze);
	user.noise_deg = 0.3;
	cal.start_drift(0, run.fit);
	ASSERT_TRUE(cal.running());
	const std::array<double, 2> centre = cal.target_px();
	EXPECT_DOUBLE_EQ(centre[0], 0.5 * user.screen.width_px);
	EXPECT_DOUBLE_EQ(centre[1], 0.5 * user.screen.height_px);
	std::int64_t t = 0;
	for (int f = 0; f < 30 * 10 && cal.running(); ++f, t += kFrameNs)
		cal.update(t, pointer_ray(user.frame(t, centre[0], centre[1]), PointerSource::Gaze));
	ASSERT_EQ(cal.status().state, CalibrationState::Done) << cal.status().reason;
	EXPECT_TRUE(cal.status().drift);
	EXPECT_EQ(cal.status().total, 1);
	// The same map but for its constant terms, and the validation kept.
	EXPECT_DOUBLE_EQ(cal.fit().yaw[1], run.fit.yaw[1]);
	EXPECT_DOUBLE_EQ(cal.fit().pitch[2], run.fit.pitch[2]);
	EXPECT_DOUBLE_EQ(cal.fit().validation_deg, run.fit.validation_deg);
	user.noise_deg = 0.0;
	const double after = error_px(cal.fit(), 300.0, 200.0);
	const double corner_after = error_px(cal.fit(), 1700.0, 950.0);
	std::printf("posture offset (3, -2) deg: drift %.2f deg; a test point %.1f px off before, "
		    "%.1f px after, the opposite corner %.1f px\n",
		    cal.status().drift_deg, before, after, corner_after);
	EXPECT_NEAR(cal.status().drift_deg, 3.5, 1.0);
	EXPECT_LT(after, 15.0);
	EXPECT_LT(corner_after, 15.0);

	// The fit's own error at the centre is not drift: the correction keeps
	// it. A fit whose residual says it read the centre 2 deg off, and which
	// now reads it right, is moved back by those 2 deg.
	ASSERT_TRUE(run.fit.has_centre_residual);
	EXPECT_LT(std::hypot(run.fit.centre_residual.yaw, run.fit.centre_residual.pitch), 0.5 * kDeg);
	PointerFit off = run.fit;
	off.centre_residual.pitch += 2.0 * kDeg;
	user.bias_yaw_deg = 0.0;
	user.bias_pitch_deg = 0.0;
	Calibrator same;
	same.configure(config, user.screen, PointerSource::Gaze);
	same.start_drift(0, off);
	t = 0;
	for (int f = 0; f < 30 * 10 && same.running(); ++f, t += kFrameNs)
		same.update(t, pointer_ray(user.frame(t, centre[0], centre[1]), PointerSource::Gaze));
	ASSERT_EQ(same.status().state, CalibrationState::Done) << same.status().reason;
	EXPECT_NEAR(same.status().drift_deg, 2.0, 0.4);
	EXPECT_NEAR(same.fit().pitch[0] - run.fit.pitch[0], 2.0 * kDeg, 0.3 * kDeg);

	Calibrator none;
	none.configure(config, user.screen, PointerSource::Gaze);
	none.start_drift(0, PointerFit());
	EXPECT_EQ(none.status().state, CalibrationState::Failed);
	EXPECT_NE(std::string(none.status().reason).find("needs a gaze calibration"),
		  std::string::npos)
		<< none.status().reason;
}

namespace {

// A calibration whose head sweep (config.head_sweep_s) the simulated user
// makes with sweep_yaw / sweep_pitch deg amplitudes about the calibration
// pose: a slow oval, the eyes on the centre target throughout.
CalRun calibrate_with_sweep(User &user, const CalibrationConfig &config, double sweep_yaw,
			    double sweep_pitch, double follow_yaw = 0.0)
{
	Calibrator cal;
	cal.configure(config, user.screen, PointerSource::Gaze);
	cal.start(0);
	const double yaw0 = user.head_yaw, pitch0 = user.head_pitch;
	std::int64_t t = 0, sweep_start = -1;
	CalRun run;
	for (int f = 0; f < 30 * 120 && cal.running(); ++f, t += kFrameNs) {
		if (cal.status().sweeping) {
			if (sweep_start < 0)
				sweep_start = t;
			const double s = double(t - sweep_start) * 1e-9;
			user.head_yaw = yaw0 + sweep_yaw * std::sin(2.0 * M_PI * s / 4.0);
			user.head_pitch = pitch0 + sweep_pitch * std::sin(2.0 * M_PI * s / 2.7);
		}
		const std::array<double, 2> looking = cal.target_px();
		// A head that turns towards each target by follow_yaw per screen width.
		if (!cal.status().sweeping)
			user.head_yaw = yaw0 + follow_yaw * (looking[0] / user.screen.width_px - 0.5);
		cal.update(t, pointer_ray(user.frame(t, looking[0], looking[1]), PointerSource::Gaze));
		run.frames = f;
	}
	user.head_yaw = yaw0;
	user.head_pitch = pitch0;
	run.status = cal.status();
	run.fit = cal.fit();
	return run;
}

} // namespace

// A gaze error that moves with the head (0.7 deg per degree of yaw, as the
// landmarks give on the scenario's face): without the sweep the fit is off
// as soon as the head turns; with it the compensation takes the error out
// at any target, and a drift correction after it finds little to correct.
TEST(Calibrator, HeadSweepCompensatesAnErrorThatMovesWithTheHead)
{
	User user;
	user.noise_deg = 0.3;
	user.yaw_per_yaw = 0.7;
	user.yaw_per_pitch = -0.1;
	user.yaw_per_yaw2 = 0.02;
	user.pitch_per_yaw = 0.2;
	user.pitch_per_pitch = 0.2;
	CalibrationConfig config;
	config.targets = 9;
	const CalRun plain = calibrate_with_sweep(user, config, 10.0, 6.0);
	ASSERT_EQ(plain.status.state, CalibrationState::Done) << plain.status.reason;
	EXPECT_FALSE(plain.fit.head.valid);
	config.head_sweep_s = 8.0;
	const CalRun swept = calibrate_with_sweep(user, config, 10.0, 6.0);
	ASSERT_EQ(swept.status.state, CalibrationState::Done) << swept.status.reason;
	ASSERT_TRUE(swept.status.head_compensated) << swept.status.head_note;
	ASSERT_TRUE(swept.fit.head.valid);
	EXPECT_GT(swept.status.sweep_yaw_deg, 15.0);
	EXPECT_GT(swept.status.sweep_pitch_deg, 9.0);
	EXPECT_GE(swept.status.sweep_samples, 200);
	EXPECT_LT(swept.status.head_residual_deg, 0.8);
	// The still head's validation is not made worse by the compensation.
	EXPECT_LT(swept.status.validation_px, plain.status.validation_px + 10.0);

	user.noise_deg = 0.0;
	const double still_plain = pointer_error_px(user, plain.fit, 500.0, 300.0);
	const double still_swept = pointer_error_px(user, swept.fit, 500.0, 300.0);
	user.head_yaw += 8.0;
	user.head_pitch -= 4.0;
	double plain_px = 0.0, swept_px = 0.0;
	const double points[4][2] = { { 500, 300 }, { 1500, 300 }, { 500, 800 }, { 1500, 800 } };
	for (const auto &p : points) {
		plain_px = std::max(plain_px, pointer_error_px(user, plain.fit, p[0], p[1]));
		swept_px = std::max(swept_px, pointer_error_px(user, swept.fit, p[0], p[1]));
	}
	std::printf("head still: %.1f px without the sweep, %.1f with it; turned (8, -4) deg: %.1f "
		    "px without, %.1f with (worst of 4 points); sweep %.1f x %.1f deg, %d samples, "
		    "%.2f deg RMS left\n",
		    still_plain, still_swept, plain_px, swept_px, swept.status.sweep_yaw_deg,
		    swept.status.sweep_pitch_deg, swept.status.sweep_samples,
		    swept.status.head_residual_deg);
	EXPECT_LT(still_swept, 25.0);
	EXPECT_GT(plain_px, 150.0);
	EXPECT_LT(swept_px, 30.0);

	// A drift correction keeps the compensation and has little left to do.
	Calibrator drift;
	drift.configure(config, user.screen, PointerSource::Gaze);
	drift.start_drift(0, swept.fit);
	const std::array<double, 2> centre = drift.target_px();
	std::int64_t t = 0;
	for (int f = 0; f < 30 * 10 && drift.running(); ++f, t += kFrameNs)
		drift.update(t, pointer_ray(user.frame(t, centre[0], centre[1]), PointerSource::Gaze));
	ASSERT_EQ(drift.status().state, CalibrationState::Done) << drift.status().reason;
	EXPECT_TRUE(drift.fit().head.valid);
	EXPECT_LT(drift.status().drift_deg, 0.5);
	EXPECT_LT(pointer_error_px(user, drift.fit(), 500.0, 300.0), 30.0);

	// The compensation survives the calibration file.
	PointerFit back;
	std::string error;
	ASSERT_TRUE(parse_pointer_fit(format_pointer_fit(swept.fit), back, error)) << error;
	ASSERT_TRUE(back.head.valid);
	EXPECT_NEAR(back.head.yaw[0], swept.fit.head.yaw[0], 1e-9);
	EXPECT_NEAR(back.head.high.pitch, swept.fit.head.high.pitch, 1e-9);
	// (9 significant digits in the file)
	EXPECT_NEAR(pointer_error_px(user, back, 500.0, 300.0),
		    pointer_error_px(user, swept.fit, 500.0, 300.0), 1e-3);
}

// A sweep the head hardly makes fits nothing: the calibration is done, as
// without a sweep, and says why there is no compensation.
TEST(Calibrator, HeadSweepTooSmallFitsNoCompensation)
{
	User user;
	user.noise_deg = 0.3;
	user.yaw_per_yaw = 0.7;
	CalibrationConfig config;
	config.targets = 9;
	config.head_sweep_s = 6.0;
	const CalRun run = calibrate_with_sweep(user, config, 2.0, 1.0);
	ASSERT_EQ(run.status.state, CalibrationState::Done) << run.status.reason;
	EXPECT_FALSE(run.status.head_compensated);
	EXPECT_FALSE(run.fit.head.valid);
	EXPECT_NE(std::string(run.status.head_note).find("no head compensation: the sweep turned the "
							 "head 4.0 deg in yaw"),
		  std::string::npos)
		<< run.status.head_note;
	std::printf("%s\n", run.status.head_note);
	// A head that followed the targets: the map has taken part of the error.
	const CalRun followed = calibrate_with_sweep(user, config, 10.0, 6.0, 20.0);
	ASSERT_EQ(followed.status.state, CalibrationState::Done) << followed.status.reason;
	EXPECT_FALSE(followed.fit.head.valid);
	EXPECT_NE(std::string(followed.status.head_note).find("the head moved"), std::string::npos)
		<< followed.status.head_note;
	std::printf("%s\n", followed.status.head_note);
	// The head source has no sweep: its calibration ends on the same frame
	// with head_sweep_s as without.
	const auto head_frames = [&](double sweep_s) {
		CalibrationConfig c = config;
		c.head_sweep_s = sweep_s;
		Calibrator head;
		head.configure(c, user.screen, PointerSource::Head);
		head.start(0);
		std::int64_t t = 0;
		int frames = 0;
		for (; frames < 30 * 60 && head.running(); ++frames, t += kFrameNs) {
			head.update(t, pointer_ray(user.frame(t, 960, 540), PointerSource::Head));
			EXPECT_FALSE(head.status().sweeping);
		}
		return frames;
	};
	EXPECT_EQ(head_frames(6.0), head_frames(0.0));
}

// The bilinear model through the whole procedure, on the 5-target layout: an
// affine truth leaves its cross term near 0 and validates as well.
TEST(Calibrator, BilinearModelConvergesOnFiveTargets)
{
	User user;
	user.noise_deg = 0.5;
	CalibrationConfig config;
	config.targets = 5;
	config.model = CalibrationModel::Bilinear;
	const CalRun run = run_calibration(user, config);
	ASSERT_EQ(run.status.state, CalibrationState::Done) << run.status.reason;
	EXPECT_EQ(run.fit.model, CalibrationModel::Bilinear);
	const PointerFit truth = known_map();
	for (int i = 0; i < 3; ++i) {
		EXPECT_NEAR(run.fit.yaw[i], truth.yaw[i], 0.05) << i;
		EXPECT_NEAR(run.fit.pitch[i], truth.pitch[i], 0.05) << i;
	}
	EXPECT_LT(std::fabs(run.fit.yaw[3]), 0.6);
	EXPECT_LT(std::fabs(run.fit.pitch[3]), 0.6);
	EXPECT_LT(run.status.validation_deg, 0.6);
	std::printf("bilinear, 5 targets, 0.5 deg noise: fit %.3f deg RMS, validation %.3f deg / "
		    "%.1f px, cross terms %.3f / %.3f\n",
		    run.status.fit_rms_deg, run.status.validation_deg, run.status.validation_px,
		    run.fit.yaw[3], run.fit.pitch[3]);
}

// The first frames of a run, before the head pose's identity and focal
// length are fixed, give no fixation samples: the head pose (and the gaze
// placed by it) jumps when they are fixed. A drift correction on the first
// frame (drift_on_start) collects after it.
TEST(Calibrator, TakesNoSamplesBeforeTheHeadPoseSettles)
{
	User user;
	CalibrationConfig config;
	config.targets = 9;
	const CalRun run = run_calibration(user, config);
	ASSERT_EQ(run.status.state, CalibrationState::Done) << run.status.reason;
	Calibrator cal;
	cal.configure(config, user.screen, PointerSource::Gaze);
	cal.start_drift(0, run.fit);
	const std::array<double, 2> centre = cal.target_px();
	std::int64_t t = 0;
	int frames = 0;
	// Unsettled for the settle and half of the collect window, and biased
	// while unsettled (a head pose off by degrees).
	const int unsettled = int((config.settle_s + 0.5 * config.collect_s) * 30);
	for (; frames < 30 * 10 && cal.running(); ++frames, t += kFrameNs) {
		user.unsettled = frames < unsettled;
		user.bias_yaw_deg = user.unsettled ? 4.0 : 0.0;
		cal.update(t, pointer_ray(user.frame(t, centre[0], centre[1]), PointerSource::Gaze));
	}
	ASSERT_EQ(cal.status().state, CalibrationState::Done) << cal.status().reason;
	// (the frame on the settle's end is still in it)
	EXPECT_NEAR(cal.status().rejected_samples, unsettled - int(config.settle_s * 30), 1);
	EXPECT_LT(cal.status().drift_deg, 0.1);
}

TEST(Calibrator, RejectsBlinksAndRetriesATarget)
{
	User user;
	CalibrationConfig config;
	const CalRun run = run_calibration(user, config, 2, 1);
	ASSERT_EQ(run.status.state, CalibrationState::Done) << run.status.reason;
	EXPECT_EQ(run.status.retries, 1);
	EXPECT_GE(run.status.rejected_samples, int(config.collect_s * 30) - 1);
	EXPECT_LT(run.status.validation_px, 10.0);
}

TEST(Calibrator, FailsCleanlyWhenATargetNeverGetsFixations)
{
	User user;
	CalibrationConfig config;
	config.max_retries = 1;
	config.max_skipped = 0;
	const CalRun run = run_calibration(user, config, 1, 99);
	ASSERT_EQ(run.status.state, CalibrationState::Failed);
	EXPECT_NE(std::string(run.status.reason).find("target 1"), std::string::npos)
		<< run.status.reason;
	EXPECT_FALSE(run.fit.valid);
}

// One target without fixations (the user kept blinking) is left out: the
// fit on the other four still finds the mapping, and the log counts it.
TEST(Calibrator, SkipsATargetThatNeverGetsFixations)
{
	for (const int target : { 1, 6 }) {   // a calibration target, a validation target
		User user;
		user.noise_deg = 0.5;
		CalibrationConfig config;
		config.max_retries = 1;
		config.max_skipped = 1;
		const CalRun run = run_calibration(user, config, target, 99);
		ASSERT_EQ(run.status.state, CalibrationState::Done) << target << ": " << run.status.reason;
		EXPECT_EQ(run.status.skipped, 1) << target;
		EXPECT_EQ(run.status.skipped_targets, 1u << target) << target;
		EXPECT_EQ(run.status.retries, 1) << target;
		const PointerFit truth = known_map();
		for (int i = 0; i < 3; ++i) {
			EXPECT_NEAR(run.fit.yaw[i], truth.yaw[i], 0.05) << target << " " << i;
			EXPECT_NEAR(run.fit.pitch[i], truth.pitch[i], 0.05) << target << " " << i;
		}
		ASSERT_GE(run.status.validation_deg, 0.0) << target;
		EXPECT_LT(run.status.validation_deg, 0.6) << target;
		EXPECT_LT(run.status.validation_px, 30.0) << target;
		std::printf("target %d skipped: fit %.3f deg RMS, validation %.3f deg / %.1f px\n",
			    target, run.status.fit_rms_deg, run.status.validation_deg,
			    run.status.validation_px);
	}
}

// Skipping cannot go below what the model needs: the bilinear fit on 5
// targets needs all 5, and the reason says a target was skipped.
TEST(Calibrator, SkippingBelowTheModelsTargetsFails)
{
	User user;
	CalibrationConfig config;
	config.targets = 5;
	config.model = CalibrationModel::Bilinear;
	config.max_skipped = 1;
	const CalRun run = run_calibration(user, config, 2, 99);
	ASSERT_EQ(run.status.state, CalibrationState::Failed);
	EXPECT_EQ(run.status.skipped, 1);
	EXPECT_NE(std::string(run.status.reason).find("after skipping 1 targets"), std::string::npos)
		<< run.status.reason;
	EXPECT_FALSE(run.fit.valid);
}

// More targets without fixations than max_skipped: the one after the last
// skip fails the calibration and is named.
TEST(Calibrator, FailsOnTheTargetBeyondMaxSkipped)
{
	User user;
	CalibrationConfig config;
	config.max_retries = 0;
	config.max_skipped = 1;
	const CalibrationStatus s = calibrate_looking(user, config, [](int target) {
		return Look{ 0.0, target == 1 || target == 3 };
	});
	ASSERT_EQ(s.state, CalibrationState::Failed);
	EXPECT_EQ(s.skipped, 1);
	EXPECT_NE(std::string(s.reason).find("target 3"), std::string::npos) << s.reason;
}

// One calibration target read 250 px (about 6 deg) off, as the gaze misreads
// a far corner: with outlier_factor its leave-one-out error marks it and the
// fit on the other 8 finds the mapping; without, the map is tilted.
TEST(Calibrator, LeavesOutAnOutlierTarget)
{
	double mean_error[2] = {};
	for (const double factor : { 0.0, 2.5 }) {
		User user;
		user.noise_deg = 0.3;
		CalibrationConfig config;
		config.targets = 9;
		config.outlier_factor = factor;
		PointerFit fit;
		const CalibrationStatus s = calibrate_looking(
			user, config, [](int target) { return Look{ target == 2 ? 250.0 : 0.0, false }; },
			&fit);
		ASSERT_EQ(s.state, CalibrationState::Done) << s.reason;
		const PointerFit truth = known_map();
		double err = 0.0;
		for (int i = 0; i < 3; ++i)
			err += std::fabs(fit.yaw[i] - truth.yaw[i]) + std::fabs(fit.pitch[i] - truth.pitch[i]);
		mean_error[factor > 0.0] = err / 6.0;
		std::printf("outlier_factor %.1f: left out %d (%.2f deg, others' median %.2f), fit %.3f "
			    "deg RMS, validation %.3f deg / %.1f px, coefficient error %.4f\n",
			    factor, s.outlier_target, s.outlier_deg, s.outlier_median_deg,
			    s.fit_rms_deg, s.validation_deg, s.validation_px, err / 6.0);
		if (factor > 0.0) {
			EXPECT_EQ(s.outlier_target, 2);
			EXPECT_GT(s.outlier_deg, 2.5 * s.outlier_median_deg);
			EXPECT_LT(s.validation_deg, 0.6);
		} else {
			EXPECT_EQ(s.outlier_target, -1);
			EXPECT_GT(s.validation_deg, 0.6);
		}
	}
	EXPECT_LT(mean_error[1], 0.5 * mean_error[0]);

	// With a calibration target skipped, none is taken out as well.
	{
		User user;
		user.noise_deg = 0.3;
		CalibrationConfig config;
		config.targets = 9;
		config.outlier_factor = 2.5;
		config.max_retries = 0;
		const CalibrationStatus s = calibrate_looking(user, config, [](int target) {
			return Look{ target == 2 ? 250.0 : 0.0, target == 7 };
		});
		ASSERT_EQ(s.state, CalibrationState::Done) << s.reason;
		EXPECT_EQ(s.skipped_targets, 1u << 7);
		EXPECT_EQ(s.outlier_target, -1);
	}

	// No outlier: nothing is left out.
	User user;
	user.noise_deg = 0.5;
	CalibrationConfig config;
	config.targets = 9;
	config.outlier_factor = 2.5;
	const CalRun run = run_calibration(user, config);
	ASSERT_EQ(run.status.state, CalibrationState::Done) << run.status.reason;
	EXPECT_EQ(run.status.outlier_target, -1) << run.status.outlier_deg;
}

TEST(Calibrator, RejectsSaccadeSamples)
{
	User user;
	CalibrationConfig config;
	config.max_skipped = 0;
	// The gaze jumps 300 px (about 17 deg) every frame: no sample is a fixation.
	const CalRun run = run_calibration(user, config, -1, 0, true);
	ASSERT_EQ(run.status.state, CalibrationState::Failed);
	EXPECT_NE(std::string(run.status.reason).find("target 0: 0 fixation samples"),
		  std::string::npos)
		<< run.status.reason;
}

namespace {

// Frames to come within tol of a 600 px step, at 30 fps.
int step_frames(const OneEuroConfig &config, double tol)
{
	OneEuroFilter f;
	f.configure(config);
	for (int i = 0; i < 30; ++i)
		f.filter(100.0, i / 30.0);
	for (int i = 0; i < 300; ++i)
		if (std::fabs(f.filter(700.0, (30 + i) / 30.0) - 700.0) < tol)
			return i + 1;
	return 1000;
}

double jitter_ratio(const OneEuroConfig &config)
{
	OneEuroFilter f;
	f.configure(config);
	std::mt19937 rng(5);
	std::normal_distribution<double> noise(0.0, 20.0);
	double in = 0.0, out = 0.0;
	const int n = 300;
	for (int i = 0; i < n + 30; ++i) {
		const double x = 500.0 + noise(rng);
		const double y = f.filter(x, i / 30.0);
		if (i >= 30) {
			in += (x - 500.0) * (x - 500.0);
			out += (y - 500.0) * (y - 500.0);
		}
	}
	return std::sqrt(out / in);
}

} // namespace

TEST(OneEuroFilter, SmoothsFixationsAndPassesSteps)
{
	const OneEuroConfig adaptive{ 0.8, 0.005, 1.0 };
	const OneEuroConfig plain{ 0.8, 0.0, 1.0 };
	const double ratio = jitter_ratio(adaptive);
	const int fast = step_frames(adaptive, 30.0);
	const int slow = step_frames(plain, 30.0);
	std::printf("jitter ratio %.3f (20 px noise); 600 px step within 30 px after %d frames "
		    "(beta 0.005) vs %d (beta 0)\n", ratio, fast, slow);
	EXPECT_LT(ratio, 0.45);    // less than half the noise
	EXPECT_LE(fast, 4);    // about 130 ms at 30 fps
	EXPECT_GT(slow, 2 * fast);
}

namespace {

// A still point with slow wander (a 1 Hz sine of 40 px, out of reach of a
// low-pass without lag) plus 25 px of frame noise and a 60 px level shift
// half-way, like the head pointer's on the scenario; then a 600 px move.
struct StabiliserRun {
	double jitter = 0.0;        // RMS about the mean over the fixation's last 0.8 s
	int move_frames = 0;        // until within 50 px of the new position
	double outlier_shift = 0.0; // output moved by a single 300 px outlier
};

StabiliserRun run_stabiliser(double radius_px, int frames)
{
	const OneEuroConfig euro{ 0.8, 0.005, 1.0 };
	OneEuroFilter fx, fy;
	fx.configure(euro);
	fy.configure(euro);
	FixationStabiliser stabiliser;
	stabiliser.configure(radius_px, frames);
	std::mt19937 rng(11);
	std::normal_distribution<double> noise(0.0, 25.0);
	StabiliserRun run;
	auto step = [&](int i, double x, double y) {
		const double t = i / 30.0;
		return stabiliser.update(x, y, fx.filter(x, t), fy.filter(y, t));
	};
	std::vector<std::array<double, 2>> still;
	int i = 0;
	for (; i < 45; ++i) {
		const double wander =
			40.0 * std::sin(2.0 * M_PI * i / 30.0) + (i >= 22 ? 60.0 : 0.0);
		const auto out = step(i, 800.0 + wander + noise(rng), 400.0 + noise(rng));
		if (i >= 21)
			still.push_back(out);
	}
	double mx = 0.0, my = 0.0;
	for (const auto &p : still) {
		mx += p[0] / still.size();
		my += p[1] / still.size();
	}
	double sq = 0.0;
	for (const auto &p : still)
		sq += (p[0] - mx) * (p[0] - mx) + (p[1] - my) * (p[1] - my);
	run.jitter = std::sqrt(sq / still.size());
	// One frame 300 px off: noise, not a move.
	const auto before = step(i++, 830.0, 400.0);
	const auto outlier = step(i++, 1130.0, 400.0);
	run.outlier_shift = std::hypot(outlier[0] - before[0], outlier[1] - before[1]);
	for (int k = 0; k < 5; ++k)
		step(i++, 830.0 + noise(rng), 400.0 + noise(rng));
	run.move_frames = 1000;
	for (int k = 0; k < 30; ++k) {
		const auto out = step(i++, 1430.0 + noise(rng), 400.0 + noise(rng));
		if (std::hypot(out[0] - 1430.0, out[1] - 400.0) < 50.0) {
			run.move_frames = k + 1;
			break;
		}
	}
	return run;
}

} // namespace

TEST(FixationStabiliser, AveragesTheWanderOfAFixationAndFollowsAMove)
{
	const StabiliserRun off = run_stabiliser(0.0, 4);
	const StabiliserRun on = run_stabiliser(150.0, 4);
	std::printf("fixation jitter %.1f px with the One Euro filter alone, %.1f px stabilised "
		    "(radius 150 px, 4 frames); a 600 px move within 50 px after %d / %d frames; "
		    "a 300 px outlier moves the output %.1f / %.1f px\n",
		    off.jitter, on.jitter, off.move_frames, on.move_frames, off.outlier_shift,
		    on.outlier_shift);
	EXPECT_GT(off.jitter, 15.0);    // the wander gets through the filter
	EXPECT_LT(on.jitter, 0.4 * off.jitter);
	EXPECT_LT(on.outlier_shift, 1.0);   // held: one frame is no new fixation
	EXPECT_GT(off.outlier_shift, 10.0);
	EXPECT_LE(on.move_frames, 6);   // 200 ms at 30 fps: the new fixation's mean
}

// A saccade caught mid-flight (one frame 140 px short of a 600 px move, as
// the scenario's 50 ms saccades are at 30 fps) stays out of the fixation
// that follows it: after a move, and when the stabiliser starts (after a
// calibration) on such a frame.
TEST(FixationStabiliser, LeavesTheMidSaccadeFrameOutOfTheNewFixation)
{
	FixationStabiliser stabiliser;
	stabiliser.configure(150.0, 4);
	// The filter's point is passed as given: what the test sees is the
	// stabiliser's own choice.
	auto step = [&](double x) { return stabiliser.update(x, 400.0, x, 400.0); };
	for (int i = 0; i < 30; ++i)
		step(800.0);
	std::array<double, 2> out = step(1260.0);
	EXPECT_DOUBLE_EQ(out[0], 800.0);   // one frame outside holds
	for (int i = 0; i < 3; ++i)
		out = step(1400.0);
	EXPECT_NEAR(out[0], 1400.0, 1e-9);   // the new fixation, at once and exact

	stabiliser.reset();
	out = step(1260.0);
	EXPECT_DOUBLE_EQ(out[0], 1260.0);   // no fixation yet: the filter's point
	out = step(1400.0);
	EXPECT_DOUBLE_EQ(out[0], 1400.0);
	for (int i = 0; i < 2; ++i)
		out = step(1400.0);
	EXPECT_NEAR(out[0], 1400.0, 1e-9);
	out = step(1420.0);   // and it is a fixation now: the mean, not the point
	EXPECT_NEAR(out[0], 1405.0, 1e-9);
}

// After a calibration the head pointer's first fixation can form before the
// head has turned to the new target; a turn inside the radius then moves it
// at once while it is young. Later fixations average such a shift (a gaze
// fixation's noise moves a 4-frame mean that far).
TEST(FixationStabiliser, RestartsAYoungFirstFixationThatMovesInsideTheRadius)
{
	FixationStabiliser stabiliser;
	stabiliser.configure(150.0, 4);
	auto step = [&](double x) { return stabiliser.update(x, 400.0, x, 400.0); };
	std::array<double, 2> out{};
	for (int i = 0; i < 8; ++i)
		out = step(600.0);
	EXPECT_DOUBLE_EQ(out[0], 600.0);
	for (int i = 0; i < 3; ++i)
		out = step(720.0);   // 120 px: inside the radius, over two thirds of it
	EXPECT_LT(out[0], 660.0);   // averaged in so far
	out = step(720.0);
	EXPECT_NEAR(out[0], 720.0, 1e-9);   // the last 4 points: restarted there

	// A second fixation (after a move) averages the same shift.
	for (int i = 0; i < 8; ++i)
		out = step(1400.0);
	EXPECT_NEAR(out[0], 1400.0, 1e-9);
	for (int i = 0; i < 4; ++i)
		out = step(1520.0);
	EXPECT_LT(out[0], 1460.0);
	EXPECT_GT(out[0], 1400.0);
}

// The Pointer's own path: fixation_radius_px switches the stabiliser on
// after the One Euro filter, a calibration's target frames restart it.
TEST(Pointer, FixationRadiusStabilisesTheOutput)
{
	auto run = [](double radius_px, double &jitter, int &move_frames) {
		User user;
		user.noise_deg = 1.0;   // about 40 px a frame
		PointerConfig pc;
		pc.fixation_radius_px = radius_px;
		Pointer pointer;
		pointer.configure(pc, user.screen);
		pointer.set_fit(known_map());
		std::int64_t t = 0;
		PointerResult out;
		const std::array<double, 2> target{ 100.0, 100.0 };
		for (int f = 0; f < 10; ++f, t += kFrameNs)
			pointer.update(user.frame(t, 800.0, 400.0), &target, out);
		double sx = 0.0, sy = 0.0, sq = 0.0;
		std::vector<std::array<double, 2>> still;
		for (int f = 0; f < 60; ++f, t += kFrameNs) {
			pointer.update(user.frame(t, 800.0, 400.0), nullptr, out);
			if (f >= 30)
				still.push_back({ out.x_px, out.y_px });
		}
		for (const auto &p : still) {
			sx += p[0] / still.size();
			sy += p[1] / still.size();
		}
		for (const auto &p : still)
			sq += (p[0] - sx) * (p[0] - sx) + (p[1] - sy) * (p[1] - sy);
		jitter = std::sqrt(sq / still.size());
		move_frames = 1000;
		for (int f = 0; f < 30; ++f, t += kFrameNs) {
			pointer.update(user.frame(t, 1400.0, 400.0), nullptr, out);
			if (std::hypot(out.x_px - 1400.0, out.y_px - 400.0) < 50.0) {
				move_frames = f + 1;
				break;
			}
		}
	};
	double off = 0.0, on = 0.0;
	int off_frames = 0, on_frames = 0;
	run(0.0, off, off_frames);
	run(150.0, on, on_frames);
	std::printf("pointer jitter %.1f px, %.1f px with fixation_radius_px 150; a 600 px move "
		    "within 50 px after %d / %d frames\n", off, on, off_frames, on_frames);
	EXPECT_LT(on, 0.5 * off);
	EXPECT_LE(on_frames, 6);
}

TEST(Pointer, DeadZoneAndDwellClick)
{
	User user;
	PointerConfig pc;
	pc.filter = { 5.0, 0.0, 1.0 };
	pc.dead_zone_px = 15.0;
	pc.dwell_s = 1.0;
	pc.dwell_radius_px = 50.0;
	pc.click_s = 0.1;
	Pointer pointer;
	pointer.configure(pc, user.screen);
	pointer.set_fit(known_map());
	std::int64_t t = 0;
	int clicks = 0, click_frames = 0;
	bool was = false;
	double first_click_s = -1.0;
	std::mt19937 rng(2);
	std::uniform_real_distribution<double> wobble(-5.0, 5.0);
	double held_x = -1.0;
	bool dead_zone_held = true;
	for (int f = 0; f < 90; ++f, t += kFrameNs) {
		PointerResult out;
		pointer.update(user.frame(t, 800.0 + wobble(rng), 400.0 + wobble(rng)), nullptr, out);
		ASSERT_TRUE(out.valid);
		if (f == 30)
			held_x = out.x_px;
		if (f > 30 && out.x_px != held_x)
			dead_zone_held = false;
		if (out.dwell_click) {
			++click_frames;
			if (!was) {
				++clicks;
				if (first_click_s < 0)
					first_click_s = t * 1e-9;
			}
		}
		was = out.dwell_click;
	}
	EXPECT_TRUE(dead_zone_held);   // +-5 px wobble stays inside the 15 px dead zone
	EXPECT_EQ(clicks, 1);          // 3 s still: one click, not three
	EXPECT_NEAR(first_click_s, 1.0, 0.1);
	EXPECT_GE(click_frames, 3);    // 100 ms at 30 fps: 3 or 4 frames
	EXPECT_LE(click_frames, 4);
	// Leave and come back: a new dwell, a new click.
	for (int f = 0; f < 60; ++f, t += kFrameNs) {
		PointerResult out;
		pointer.update(user.frame(t, f < 10 ? 300.0 : 800.0, 400.0), nullptr, out);
		if (out.dwell_click && !was)
			++clicks;
		was = out.dwell_click;
	}
	EXPECT_EQ(clicks, 2);
}

TEST(PointerFile, RoundTripAndErrors)
{
	PointerFit fit = known_map();
	fit.source = PointerSource::Head;
	fit.targets = 5;
	fit.fit_rms_deg = 0.5;
	fit.validation_deg = 0.7;
	fit.validation_px = 12.5;
	const std::string text = format_pointer_fit(fit);
	PointerFit back;
	std::string error;
	ASSERT_TRUE(parse_pointer_fit(text, back, error)) << error;
	EXPECT_EQ(back.source, PointerSource::Head);
	EXPECT_NEAR(back.yaw[1], fit.yaw[1], 1e-9);
	EXPECT_NEAR(back.pitch[0], fit.pitch[0], 1e-9);
	EXPECT_EQ(back.targets, 5);

	// Truncated: the last lines lost.
	const std::string cut = text.substr(0, text.find("targets"));
	EXPECT_FALSE(parse_pointer_fit(cut, back, error));
	EXPECT_NE(error.find("truncated: no 'targets' line"), std::string::npos) << error;
	// Corrupt number on line 4 (yaw).
	std::string bad = text;
	bad.replace(bad.find("yaw ") + 4, 3, "x.y");
	EXPECT_FALSE(parse_pointer_fit(bad, back, error));
	EXPECT_EQ(error.rfind("line 4: yaw needs three numbers", 0), 0u) << error;
	EXPECT_EQ(back.model, CalibrationModel::Affine);
	EXPECT_EQ(back.yaw[3], 0.0);
	// A bilinear fit: four numbers an angle; both angles alike.
	PointerFit cross = fit;
	cross.model = CalibrationModel::Bilinear;
	cross.yaw[3] = -2.5;
	cross.pitch[3] = 0.25;
	const std::string cross_text = format_pointer_fit(cross);
	ASSERT_TRUE(parse_pointer_fit(cross_text, back, error)) << error;
	EXPECT_EQ(back.model, CalibrationModel::Bilinear);
	EXPECT_NEAR(back.yaw[3], -2.5, 1e-9);
	EXPECT_NEAR(back.pitch[3], 0.25, 1e-9);
	std::string mixed = cross_text;
	mixed.erase(mixed.find(" 0.25\n"), 5);
	EXPECT_FALSE(parse_pointer_fit(mixed, back, error));
	EXPECT_EQ(error.rfind("line 5: yaw and pitch need the same number of coefficients", 0), 0u)
		<< error;
	// The head compensation: its three lines together, gaze source only.
	PointerFit headed = known_map();
	headed.targets = 9;
	headed.head.valid = true;
	headed.head.reference = { 0.1, -0.2 };
	headed.head.low = { -0.2, -0.1 };
	headed.head.high = { 0.2, 0.1 };
	headed.head.yaw = { 0.7, -0.1, 0.5, 0.0, 0.1 };
	headed.head.pitch = { 0.2, 0.2, 0.0, 0.3, 0.0 };
	const std::string headed_text = format_pointer_fit(headed);
	ASSERT_TRUE(parse_pointer_fit(headed_text, back, error)) << error;
	EXPECT_TRUE(back.head.valid);
	EXPECT_NEAR(back.head.reference.pitch, -0.2, 1e-9);
	EXPECT_NEAR(back.head.low.yaw, -0.2, 1e-9);
	EXPECT_NEAR(back.head.pitch[3], 0.3, 1e-9);
	std::string no_pitch = headed_text;
	no_pitch.erase(no_pitch.find("head_pitch"), no_pitch.find("end") - no_pitch.find("head_pitch"));
	EXPECT_FALSE(parse_pointer_fit(no_pitch, back, error));
	EXPECT_NE(error.find("needs all of head_reference, head_yaw and head_pitch"), std::string::npos)
		<< error;
	std::string few = "head_yaw 1 2\n";
	std::string bad_yaw = headed_text.substr(0, headed_text.find("head_yaw")) + few +
			      headed_text.substr(headed_text.find("head_pitch"));
	EXPECT_FALSE(parse_pointer_fit(bad_yaw, back, error));
	EXPECT_NE(error.find("head_yaw needs 5 numbers"), std::string::npos) << error;
	std::string head_source = headed_text;
	head_source.replace(head_source.find("source gaze"), 11, "source head");
	EXPECT_FALSE(parse_pointer_fit(head_source, back, error));
	EXPECT_NE(error.find("for the gaze source only"), std::string::npos) << error;
	// The centre target's residual, for drift corrections.
	PointerFit centred = known_map();
	centred.targets = 9;
	centred.has_centre_residual = true;
	centred.centre_residual = { 0.001, -0.05 };
	ASSERT_TRUE(parse_pointer_fit(format_pointer_fit(centred), back, error)) << error;
	EXPECT_TRUE(back.has_centre_residual);
	EXPECT_NEAR(back.centre_residual.pitch, -0.05, 1e-9);
	std::string bad_centre = format_pointer_fit(centred);
	bad_centre.replace(bad_centre.find("centre_residual"), 15, "centre_residual 3");
	EXPECT_FALSE(parse_pointer_fit(bad_centre, back, error));
	EXPECT_NE(error.find("centre_residual needs two numbers"), std::string::npos) << error;
	EXPECT_FALSE(parse_pointer_fit("gazed-pointer-calibration 2\n", back, error));
	EXPECT_NE(error.find("unsupported version '2'"), std::string::npos) << error;
	EXPECT_FALSE(parse_pointer_fit("hello\n", back, error));
	EXPECT_NE(error.find("line 1: not a gazed pointer calibration"), std::string::npos) << error;

	// The daemon side: a file error names the file; the pointer runs uncalibrated.
	const std::string dir = std::string(GAZED_BINARY_DIR) + "/test_pointer";
	std::filesystem::create_directories(dir);
	const std::string path = dir + "/calibration.txt";
	ASSERT_TRUE(gazed::daemon::PointerOutput::save_fit(path, fit, error)) << error;
	ASSERT_TRUE(gazed::daemon::PointerOutput::load_fit(path, back, error)) << error;
	EXPECT_EQ(back.targets, 5);
	std::ofstream(path, std::ios::trunc) << cut;
	EXPECT_FALSE(gazed::daemon::PointerOutput::load_fit(path, back, error));
	EXPECT_EQ(error.rfind(path + ": line ", 0), 0u) << error;
	gazed::daemon::PointerSettings settings;
	settings.enabled = true;
	settings.pointer.source = PointerSource::Head;
	settings.calibration_file = path;
	gazed::daemon::PointerOutput output;
	ASSERT_TRUE(output.configure(settings, ScreenGeometry(), error)) << error;
	EXPECT_FALSE(output.fit().valid);
	ASSERT_TRUE(gazed::daemon::PointerOutput::save_fit(path, fit, error)) << error;
	gazed::daemon::PointerOutput reloaded;
	ASSERT_TRUE(reloaded.configure(settings, ScreenGeometry(), error)) << error;
	EXPECT_TRUE(reloaded.fit().valid);
}

TEST(PointerConfig, KeysAreParsedAndBadValuesNamed)
{
	gazed::daemon::Config config;
	std::string error;
	ASSERT_TRUE(gazed::daemon::parse_config("[pointer]\nenabled = true\nsource = \"head\"\n"
						"targets = 9\ndwell_ms = 800\nbeta = 0.01\n"
						"fixation_radius_px = 150\nfixation_frames = 5\n"
						"calibrate_field = \"eyes.closed\"\n"
						"drift_on_start = true\ndrift_field = \"gesture.blink\"\n",
						"p.toml", config, error))
		<< error;
	EXPECT_TRUE(config.pointer.drift_on_start);
	EXPECT_EQ(config.pointer.drift_field, "gesture.blink");
	EXPECT_TRUE(config.pointer.enabled);
	EXPECT_EQ(config.pointer.pointer.source, PointerSource::Head);
	EXPECT_EQ(config.pointer.calibration.targets, 9);
	EXPECT_NEAR(config.pointer.pointer.dwell_s, 0.8, 1e-9);
	EXPECT_EQ(config.pointer.calibrate_field, "eyes.closed");
	EXPECT_DOUBLE_EQ(config.pointer.pointer.fixation_radius_px, 150.0);
	EXPECT_EQ(config.pointer.pointer.fixation_frames, 5);
	EXPECT_EQ(config.pointer.calibration.model, CalibrationModel::Affine);
	ASSERT_TRUE(gazed::daemon::parse_config("[pointer]\ncalibration_model = \"bilinear\"\n",
						"p.toml", config, error))
		<< error;
	EXPECT_EQ(config.pointer.calibration.model, CalibrationModel::Bilinear);
	EXPECT_FALSE(gazed::daemon::parse_config("[pointer]\ncalibration_model = \"quadratic\"\n",
						 "p.toml", config, error));
	EXPECT_NE(error.find("p.toml:2: key 'pointer.calibration_model'"), std::string::npos)
		<< error;
	EXPECT_FALSE(gazed::daemon::parse_config("[pointer]\nfixation_frames = 0\n", "p.toml",
						 config, error));
	EXPECT_NE(error.find("pointer.fixation_frames"), std::string::npos) << error;
	EXPECT_FALSE(gazed::daemon::parse_config("[pointer]\nfixation_radius_px = -1\n", "p.toml",
						 config, error));
	EXPECT_NE(error.find("pointer.fixation_radius_px"), std::string::npos) << error;
	EXPECT_FALSE(gazed::daemon::parse_config("[pointer]\nsource = \"nose\"\n", "p.toml", config,
						 error));
	EXPECT_NE(error.find("p.toml:2: key 'pointer.source'"), std::string::npos) << error;
	EXPECT_FALSE(gazed::daemon::parse_config("[pointer]\ntargets = 4\n", "p.toml", config, error));
	EXPECT_NE(error.find("pointer.targets"), std::string::npos) << error;
	EXPECT_FALSE(gazed::daemon::parse_config("[pointer]\ncalibrate_field = \"gesture.none\"\n",
						 "p.toml", config, error));
	EXPECT_NE(error.find("names no result field"), std::string::npos) << error;
	EXPECT_FALSE(gazed::daemon::parse_config("[pointer]\ndrift_field = \"gesture.none\"\n",
						 "p.toml", config, error));
	EXPECT_NE(error.find("p.toml:2: key 'pointer.drift_field'"), std::string::npos) << error;
	EXPECT_FALSE(gazed::daemon::parse_config("[pointer]\ndrift_on_start = 1\n", "p.toml",
						 config, error));
	EXPECT_NE(error.find("pointer.drift_on_start"), std::string::npos) << error;
	ASSERT_TRUE(gazed::daemon::parse_config("[pointer]\nhead_sweep_ms = 12000\n", "p.toml",
						config, error))
		<< error;
	EXPECT_DOUBLE_EQ(config.pointer.calibration.head_sweep_s, 12.0);
	EXPECT_FALSE(gazed::daemon::parse_config("[pointer]\nhead_sweep_ms = 40000\n", "p.toml",
						 config, error));
	EXPECT_NE(error.find("p.toml:2: key 'pointer.head_sweep_ms'"), std::string::npos) << error;
}

TEST(PointerOutput, StartsOnRequestFieldEdgeAndButton)
{
	User user;
	std::string error;
	gazed::daemon::PointerSettings settings;
	settings.enabled = true;
	settings.calibrate_field = "eyes.closed";
	settings.calibrate_on_button = true;
	const auto running = [](const gazed::daemon::PointerOutput &o) {
		return o.calibration_status().state == CalibrationState::Running;
	};
	gazed::daemon::PointerOutput output;
	ASSERT_TRUE(output.configure(settings, user.screen, error)) << error;
	FrameResult r = user.frame(0, 960, 540);
	output.update(r, 0);
	EXPECT_FALSE(running(output));
	EXPECT_TRUE(r.pointer.valid);
	EXPECT_FALSE(r.pointer.calibrating);
	output.start_calibration();
	output.update(r, 0);
	EXPECT_TRUE(running(output));
	EXPECT_TRUE(r.pointer.calibrating);
	EXPECT_EQ(r.pointer.target, 0);
	EXPECT_NEAR(r.pointer.x, 0.5, 1e-9);   // the centre target is shown

	gazed::daemon::PointerOutput by_field;
	ASSERT_TRUE(by_field.configure(settings, user.screen, error)) << error;
	user.closed = true;   // the rising edge of eyes.closed
	r = user.frame(0, 960, 540);
	by_field.update(r, 0);
	EXPECT_TRUE(running(by_field));

	gazed::daemon::PointerOutput by_button;
	ASSERT_TRUE(by_button.configure(settings, user.screen, error)) << error;
	user.closed = false;
	r = user.frame(0, 960, 540);
	by_button.update(r, 1);   // the GPIO button counted one press
	EXPECT_TRUE(running(by_button));
}

// The daemon's drift correction: drift_on_start with a calibration file, a
// drift_field edge or start_drift() re-centre the fit in use and save it;
// without a calibration none runs and the pointer stays uncalibrated.
TEST(PointerOutput, DriftCorrectionRecentresAndSavesTheCalibration)
{
	User user;
	user.noise_deg = 0.3;
	CalibrationConfig calibration;
	calibration.targets = 9;
	const CalRun run = run_calibration(user, calibration);
	ASSERT_EQ(run.status.state, CalibrationState::Done) << run.status.reason;
	const std::string dir = ::testing::TempDir() + "pointer-drift";
	std::filesystem::create_directories(dir);
	const std::string file = dir + "/calibration.txt";
	std::string error;
	ASSERT_TRUE(gazed::daemon::PointerOutput::save_fit(file, run.fit, error)) << error;

	gazed::daemon::PointerSettings settings;
	settings.enabled = true;
	settings.calibration = calibration;
	settings.calibration_file = file;
	settings.drift_on_start = true;
	settings.drift_field = "eyes.closed";
	user.bias_yaw_deg = 3.0;   // the posture changed since
	// One drift correction's frames, looking where the cursor is.
	const auto drift = [&](gazed::daemon::PointerOutput &output, std::int64_t &t) {
		FrameResult r = user.frame(t, 960, 540);
		for (int f = 0; f < 30 * 3; ++f, t += kFrameNs) {
			r = user.frame(t, r.pointer.calibrating ? r.pointer.x_px : 960.0,
				       r.pointer.calibrating ? r.pointer.y_px : 540.0);
			output.update(r, 0);
		}
		return output.calibration_status();
	};
	gazed::daemon::PointerOutput output;
	ASSERT_TRUE(output.configure(settings, user.screen, error)) << error;
	std::int64_t t = 0;
	// drift_on_start waits while the gaze has not settled, then starts.
	user.gaze_unsettled = true;
	for (int f = 0; f < 20; ++f, t += kFrameNs) {
		FrameResult r = user.frame(t, 960, 540);
		output.update(r, 0);
	}
	EXPECT_EQ(output.calibration_status().state, CalibrationState::Idle);
	user.gaze_unsettled = false;
	CalibrationStatus s = drift(output, t);
	ASSERT_EQ(s.state, CalibrationState::Done) << s.reason;
	EXPECT_TRUE(s.drift);
	EXPECT_GT(s.drift_deg, 2.5);
	PointerFit saved;
	ASSERT_TRUE(gazed::daemon::PointerOutput::load_fit(file, saved, error)) << error;
	EXPECT_NEAR(saved.yaw[0], output.fit().yaw[0], 1e-8);   // %.9g in the file
	EXPECT_NE(saved.yaw[0], run.fit.yaw[0]);
	std::printf("drift_on_start: %.2f deg taken out; yaw constant %.4f -> %.4f rad\n",
		    s.drift_deg, run.fit.yaw[0], saved.yaw[0]);

	// The field's rising edge and the control socket's request run another.
	user.bias_yaw_deg = 0.0;
	user.closed = true;
	FrameResult r = user.frame(t, 960, 540);
	output.update(r, 0);
	user.closed = false;
	EXPECT_EQ(output.calibration_status().state, CalibrationState::Running);
	EXPECT_TRUE(output.calibration_status().drift);
	s = drift(output, t);
	ASSERT_EQ(s.state, CalibrationState::Done) << s.reason;
	EXPECT_GT(s.drift_deg, 2.5);   // back by about as much
	output.start_drift();
	s = drift(output, t);
	ASSERT_EQ(s.state, CalibrationState::Done) << s.reason;
	EXPECT_LT(s.drift_deg, 1.0);   // nothing left to take out

	// Asked on the same frame, a full calibration wins; a correction asked
	// while it runs does not interrupt it.
	output.start_drift();
	output.start_calibration();
	r = user.frame(t, 960, 540);
	output.update(r, 0);
	t += kFrameNs;
	EXPECT_EQ(output.calibration_status().state, CalibrationState::Running);
	EXPECT_FALSE(output.calibration_status().drift);
	output.start_drift();
	r = user.frame(t, 960, 540);
	output.update(r, 0);
	t += kFrameNs;
	EXPECT_EQ(output.calibration_status().state, CalibrationState::Running);
	EXPECT_FALSE(output.calibration_status().drift);
	EXPECT_EQ(output.calibration_status().target, 0);
	output.cancel_calibration();

	// No calibration: nothing runs.
	std::filesystem::remove(file);
	gazed::daemon::PointerOutput none;
	ASSERT_TRUE(none.configure(settings, user.screen, error)) << error;
	r = user.frame(0, 960, 540);
	none.update(r, 0);
	EXPECT_NE(none.calibration_status().state, CalibrationState::Running);
	EXPECT_FALSE(none.fit().valid);
	EXPECT_FALSE(std::filesystem::exists(file));

	settings.drift_field = "gesture.none";
	EXPECT_FALSE(none.configure(settings, user.screen, error));
	EXPECT_NE(error.find("key 'pointer.drift_field': names no result field"), std::string::npos)
		<< error;
	std::filesystem::remove_all(dir);
}
