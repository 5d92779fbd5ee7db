// gazed-headpose-accuracy [--seed S] [--frames N] [--calibration-frames C] [--noise PX] [--identity-prior W]
//     [--rotation-smoothing W4] [--translation-smoothing W5]
//
// Accuracy of algo::HeadPoseEstimator on synthetic landmarks: random subjects
// (identity within the model's modes), expressions and blinks, poses in yaw
// +-40, pitch +-25, roll +-20 deg at 400-1000 mm, a 640x480 camera with a
// 600 px focal length and 1 px landmark noise. Sequences of 100 frames (three
// moving, one still user, in turn), each a new subject, so every sequence
// calibrates identity and focal over its first 20 frames; errors are taken
// over the frames after calibration. Also single frames from scratch.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include "algo/head_pose.h"
#include "tests/unit/head_pose_synthetic.h"

namespace {

double percentile(std::vector<double> values, double q)
{
	if (values.empty())
		return 0.0;
	std::sort(values.begin(), values.end());
	const size_t index = std::min(values.size() - 1,
				      static_cast<size_t>(q * (values.size() - 1) + 0.5));
	return values[index];
}

struct Errors {
	std::vector<double> rotation_deg;
	std::vector<double> translation_mm;
	std::vector<double> depth_mm;
	std::vector<double> focal_percent;
	std::vector<double> focal_signed;
	std::vector<double> rms_px;
	int failures = 0;
};

void print(const char *name, const Errors &e)
{
	std::printf("%-24s %6zu frames  rotation median %.2f p90 %.2f max %.2f deg  "
		    "translation median %.1f p90 %.1f mm (depth median %.1f mm)  "
		    "rms median %.2f px  failures %d\n",
		    name, e.rotation_deg.size(), percentile(e.rotation_deg, 0.5),
		    percentile(e.rotation_deg, 0.9),
		    percentile(e.rotation_deg, 1.0), percentile(e.translation_mm, 0.5),
		    percentile(e.translation_mm, 0.9), percentile(e.depth_mm, 0.5),
		    percentile(e.rms_px, 0.5), e.failures);
	if (!e.focal_percent.empty())
		std::printf("%-24s %6zu subjects focal |error| median %.1f%% p90 %.1f%% max %.1f%%"
			    "  signed median %+.1f%%\n",
			    name, e.focal_percent.size(), percentile(e.focal_percent, 0.5),
			    percentile(e.focal_percent, 0.9), percentile(e.focal_percent, 1.0),
			    percentile(e.focal_signed, 0.5));
}

void add(Errors &errors, const gazed::test::SyntheticFrame &frame,
	 const gazed::algo::HeadPose &pose)
{
	errors.rotation_deg.push_back(gazed::test::rotation_error_deg(
		gazed::test::rotation_of(pose), frame.rotation));
	const Eigen::Vector3d t(pose.t_mm[0], pose.t_mm[1], pose.t_mm[2]);
	errors.translation_mm.push_back((t - frame.pose.t_mm).norm());
	errors.depth_mm.push_back(std::abs(t.z() - frame.pose.t_mm.z()));
	errors.rms_px.push_back(pose.rms_residual_px);
}

} // namespace

int main(int argc, char **argv)
{
	unsigned seed = 1;
	int frames = 4000;
	int calibration = 20;
	double noise = 1.0;
	double w_identity = gazed::algo::HeadPoseConfig{}.w_identity;
	double w_rotation_smooth = gazed::algo::HeadPoseConfig{}.w_rotation_smooth;
	double w_translation_smooth = gazed::algo::HeadPoseConfig{}.w_translation_smooth;
	for (int i = 1; i < argc; i++) {
		if (!std::strcmp(argv[i], "--seed") && i + 1 < argc) {
			seed = static_cast<unsigned>(std::strtoul(argv[++i], nullptr, 10));
		} else if (!std::strcmp(argv[i], "--frames") && i + 1 < argc) {
			frames = std::atoi(argv[++i]);
		} else if (!std::strcmp(argv[i], "--calibration-frames") && i + 1 < argc) {
			calibration = std::atoi(argv[++i]);
		} else if (!std::strcmp(argv[i], "--identity-prior") && i + 1 < argc) {
			w_identity = std::atof(argv[++i]);
		} else if (!std::strcmp(argv[i], "--rotation-smoothing") && i + 1 < argc) {
			w_rotation_smooth = std::atof(argv[++i]);
		} else if (!std::strcmp(argv[i], "--translation-smoothing") && i + 1 < argc) {
			w_translation_smooth = std::atof(argv[++i]);
		} else if (!std::strcmp(argv[i], "--noise") && i + 1 < argc) {
			noise = std::atof(argv[++i]);
		} else {
			std::fprintf(stderr,
				     "usage: %s [--seed S] [--frames N] [--calibration-frames C]"
				     " [--noise PX] [--identity-prior W]"
				     " [--rotation-smoothing W4] [--translation-smoothing W5]\n",
				     argv[0]);
			return 2;
		}
	}
	if (frames < 100) {
		std::fprintf(stderr, "--frames must be >= 100\n");
		return 2;
	}
	using namespace gazed;
	test::SyntheticCamera camera;
	camera.noise_px = noise;
	algo::HeadPoseConfig config;
	config.calibration_frames = calibration;
	config.w_identity = w_identity;
	config.w_rotation_smooth = w_rotation_smooth;
	config.w_translation_smooth = w_translation_smooth;
	std::string error;
	static algo::HeadPoseEstimator estimator;
	if (!estimator.configure(config, camera.width, camera.height, error)) {
		std::fprintf(stderr, "configure: %s\n", error.c_str());
		return 1;
	}
	std::mt19937 rng(seed);
	Errors moving, still, all, calibration_frames, single;
	std::vector<double> update_us, calibration_us;
	const int sequences = frames / 100;
	for (int s = 0; s < sequences; s++) {
		const bool is_still = s % 4 == 3;
		const test::SyntheticSubject subject = test::random_subject(rng);
		const auto sequence = test::make_sequence(rng, camera, subject, 100, is_still);
		estimator.reset_identity();
		Errors &bucket = is_still ? still : moving;
		for (const auto &frame : sequence) {
			algo::HeadPose pose;
			const bool was_fixed = estimator.identity_fixed();
			const auto start = std::chrono::steady_clock::now();
			const bool ok = estimator.update(frame.landmarks.data(), pose);
			const double us = std::chrono::duration<double, std::micro>(
						  std::chrono::steady_clock::now() - start)
						  .count();
			if (!ok) {
				bucket.failures++;
				all.failures++;
				continue;
			}
			if (!was_fixed && pose.identity_fixed)
				calibration_us.push_back(us);
			if (!was_fixed) {
				add(calibration_frames, frame, pose);
				continue;
			}
			update_us.push_back(us);
			add(bucket, frame, pose);
			add(all, frame, pose);
		}
		const double focal_error =
			100.0 * std::abs(estimator.focal_px() - camera.focal_px) / camera.focal_px;
		const double focal_signed =
			100.0 * (estimator.focal_px() - camera.focal_px) / camera.focal_px;
		bucket.focal_signed.push_back(focal_signed);
		all.focal_signed.push_back(focal_signed);
		bucket.focal_percent.push_back(focal_error);
		all.focal_percent.push_back(focal_error);
	}
	// Single frames: a new subject and pose each, from scratch, the mean
	// identity and the initial focal (image width = 640 px, not 600).
	algo::HeadPoseConfig single_config = config;
	single_config.calibration_frames = 0;
	static algo::HeadPoseEstimator single_estimator;
	single_estimator.configure(single_config, camera.width, camera.height, error);
	static algo::HeadPoseEstimator single_known_focal;
	algo::HeadPoseConfig known_config = single_config;
	known_config.focal_px = camera.focal_px;
	single_known_focal.configure(known_config, camera.width, camera.height, error);
	Errors single_known;
	for (int n = 0; n < frames / 4; n++) {
		const test::SyntheticSubject subject = test::random_subject(rng);
		const auto sequence = test::make_sequence(rng, camera, subject, 1, false);
		algo::HeadPose pose;
		single_estimator.reset_tracking();
		if (single_estimator.update(sequence[0].landmarks.data(), pose))
			add(single, sequence[0], pose);
		else
			single.failures++;
		single_known_focal.reset_tracking();
		if (single_known_focal.update(sequence[0].landmarks.data(), pose))
			add(single_known, sequence[0], pose);
		else
			single_known.failures++;
	}
	std::printf("camera 640x480, focal 600 px, noise %.2f px, calibration %d frames, seed %u, "
		    "smoothing %g / %g\n",
		    noise, calibration, seed, w_rotation_smooth, w_translation_smooth);
	print("calibration frames", calibration_frames);
	print("moving, calibrated", moving);
	print("still, calibrated", still);
	print("single, focal 640", single);
	print("single, focal 600", single_known);
	std::printf("update() after calibration: median %.1f us, p90 %.1f us, p99 %.1f us, "
		    "max %.1f us; calibrating frame median %.1f us, max %.1f us\n",
		    percentile(update_us, 0.5), percentile(update_us, 0.9),
		    percentile(update_us, 0.99), percentile(update_us, 1.0),
		    percentile(calibration_us, 0.5),
		    percentile(calibration_us, 1.0));
	std::printf("headpose: %zu frames, median rotation error %.2f deg, p90 %.2f deg, "
		    "median translation error %.1f mm, focal error %.1f%%\n",
		    all.rotation_deg.size(), percentile(all.rotation_deg, 0.5),
		    percentile(all.rotation_deg, 0.9), percentile(all.translation_mm, 0.5),
		    percentile(all.focal_percent, 0.5));
	return 0;
}
