// gazed-eval mpii [DIR] [--models-dir DIR] [--corner-anchor SHARE]
//
// The whole pipeline (face, landmarks, head pose, eye stage) on the one real
// MPIIFaceGaze frame of DIR (default ../shared/data/gaze-sample, see its
// README): DIR/example/day01_0087.jpg with the camera matrix of
// DIR/calibration/cameraCalib.xml as focal length (mean of fx and fy) and
// principal point (lens distortion is not modelled). Truth: the 3D gaze
// target in camera mm from the data's README. Reported: the angle between
// gaze.dir and the ray from gaze.origin_mm to the target (our origin is the
// midpoint of the eyeball centres; MPIIFaceGaze's own is the centre of six
// face points, so the angle to the target from that point is printed too,
// with our 3D head position), and the 2D distance of our eye and mouth corners
// from the data's six landmarks. A single frame: uncalibrated iris radius,
// no temporal prior. No target; the last line is the summary.
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "daemon/frame_processor.h"
#include "daemon/frame_store.h"
#include "tools/eval/eval_registry.h"
#include "tools/eval/pipeline_models.h"

namespace gazed::eval {

namespace {

constexpr double kTarget[3] = { -127.790719, 4.621111, -12.025310 };
// The data's six landmarks: right eye outer, right inner, left inner, left
// outer (image left to right), mouth corners; our 68-point indices for them.
constexpr double kLandmarks[6][2] = { { 551, 408 }, { 603, 405 }, { 698, 398 },
				      { 755, 393 }, { 603, 566 }, { 724, 557 } };
constexpr int kOurIndex[6] = { 36, 39, 42, 45, 48, 54 };

double angle_deg(const double a[3], const double b[3])
{
	const double na = std::sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2]);
	const double nb = std::sqrt(b[0] * b[0] + b[1] * b[1] + b[2] * b[2]);
	const double c = (a[0] * b[0] + a[1] * b[1] + a[2] * b[2]) / (na * nb);
	return std::acos(std::max(-1.0, std::min(1.0, c))) * 180.0 / M_PI;
}

int run(int argc, char **argv)
{
	std::string dir = std::string(GAZED_SHARED_DATA) + "/gaze-sample";
	std::string models_dir;
	double corner_anchor = daemon::EyesConfig{}.eyeball_corner_anchor;
	for (int i = 1; i < argc; ++i) {
		const std::string arg = argv[i];
		if (arg == "--models-dir" && i + 1 < argc)
			models_dir = argv[++i];
		else if (arg == "--corner-anchor" && i + 1 < argc)
			corner_anchor = std::atof(argv[++i]);
		else if (!arg.empty() && arg[0] != '-')
			dir = arg;
		else {
			std::fprintf(stderr, "gazed-eval mpii: unknown argument '%s'\n", arg.c_str());
			return 2;
		}
	}
	const std::string image_path = dir + "/example/day01_0087.jpg";
	const std::string calib_path = dir + "/calibration/cameraCalib.xml";
	cv::Mat camera_matrix;
	try {
		cv::FileStorage fs(calib_path, cv::FileStorage::READ);
		if (!fs.isOpened()) {
			std::fprintf(stderr, "gazed-eval mpii: %s: cannot open\n", calib_path.c_str());
			return 77;
		}
		fs["camera_matrix"] >> camera_matrix;
	} catch (const cv::Exception &e) {
		std::fprintf(stderr, "gazed-eval mpii: %s: %s\n", calib_path.c_str(), e.what());
		return 5;
	}
	if (camera_matrix.rows != 3 || camera_matrix.cols != 3) {
		std::fprintf(stderr, "gazed-eval mpii: %s: no 3x3 camera_matrix\n", calib_path.c_str());
		return 5;
	}
	camera_matrix.convertTo(camera_matrix, CV_64F);
	const double fx = camera_matrix.at<double>(0, 0), fy = camera_matrix.at<double>(1, 1);
	const double cx = camera_matrix.at<double>(0, 2), cy = camera_matrix.at<double>(1, 2);

	std::vector<daemon::StoredFrame> frames;
	std::string error;
	if (!daemon::load_frames("replay:" + image_path, 1, frames, error) || frames.empty()) {
		std::fprintf(stderr, "gazed-eval mpii: %s: %s\n", image_path.c_str(), error.c_str());
		return 5;
	}
	algo::ShapePredictorModel landmark_model;
	daemon::EyesConfig eyes;
	eyes.eyeball_corner_anchor = corner_anchor;
	auto models = std::make_unique<daemon::EyeModels>();
	if (!load_pipeline_models("mpii", models_dir, eyes, landmark_model, *models))
		return 4;
	daemon::FrameProcessorConfig config;
	config.verify_interval = 0;
	config.tracker.head_pose.focal_px = 0.5 * (fx + fy);
	config.tracker.head_pose.has_principal_point = true;
	config.tracker.head_pose.cx = cx;
	config.tracker.head_pose.cy = cy;
	auto processor = std::make_unique<daemon::FrameProcessor>();
	if (!processor->configure(config, landmark_model, frames[0].width, frames[0].height, error) ||
	    !processor->configure_eyes(daemon::eye_stage_config(eyes, *models), *models, error)) {
		std::fprintf(stderr, "gazed-eval mpii: %s\n", error.c_str());
		return 3;
	}
	algo::FrameResult r;
	processor->process(frames[0].view(), 0, 0, 0, r);
	std::printf("camera: focal %.1f px (fx %.1f, fy %.1f), principal point (%.1f, %.1f)\n",
		    0.5 * (fx + fy), fx, fy, cx, cy);
	if (!r.face || !r.head.valid) {
		std::printf("mpii: no face or head pose found in %s: gaze error not measured\n",
			    image_path.c_str());
		return 1;
	}
	double landmark_error = 0.0;
	for (int i = 0; i < 6; ++i)
		landmark_error += std::hypot(r.landmarks[kOurIndex[i]].x - kLandmarks[i][0],
					     r.landmarks[kOurIndex[i]].y - kLandmarks[i][1]);
	std::printf("head: yaw %.1f pitch %.1f roll %.1f deg, t (%.1f, %.1f, %.1f) mm; six "
		    "landmarks %.1f px mean from the data's\n",
		    r.head.yaw_deg, r.head.pitch_deg, r.head.roll_deg, r.head.t_mm[0], r.head.t_mm[1],
		    r.head.t_mm[2], landmark_error / 6.0);
	for (int eye = 0; eye < 2; ++eye) {
		const algo::EyeResult &e = r.eyes[eye];
		std::printf("%s eye: open %.3f%s, %s, pupil (%.1f, %.1f), gaze (%.3f, %.3f, %.3f)\n",
			    eye ? "left" : "right", e.open, e.closed ? " (closed)" : "",
			    e.valid ? (e.held ? "held" : "measured") : "no gaze", e.pupil.x, e.pupil.y,
			    e.gaze[0], e.gaze[1], e.gaze[2]);
	}
	// Head-pose-only baseline: the face's forward axis (-z of the head) from
	// the head origin.
	const double head_forward[3] = { -r.head.rotation[2], -r.head.rotation[5], -r.head.rotation[8] };
	const double from_head[3] = { kTarget[0] - r.head.t_mm[0], kTarget[1] - r.head.t_mm[1],
				      kTarget[2] - r.head.t_mm[2] };
	std::printf("the face's forward axis alone: %.2f deg from the target\n",
		    angle_deg(head_forward, from_head));
	if (!r.gaze.valid) {
		std::printf("mpii: no gaze in %s: gaze error not measured\n", image_path.c_str());
		return 1;
	}
	const double truth[3] = { kTarget[0] - r.gaze.origin_mm[0], kTarget[1] - r.gaze.origin_mm[1],
				  kTarget[2] - r.gaze.origin_mm[2] };
	const double error_deg = angle_deg(r.gaze.dir.data(), truth);
	double per_eye[2] = { 0.0, 0.0 };
	for (int eye = 0; eye < 2; ++eye)
		per_eye[eye] = angle_deg(r.eyes[eye].gaze.data(), truth);
	std::printf("origin (%.1f, %.1f, %.1f) mm, dir (%.3f, %.3f, %.3f), true dir from origin "
		    "(%.3f, %.3f, %.3f); right eye %.2f deg, left eye %.2f deg\n",
		    r.gaze.origin_mm[0], r.gaze.origin_mm[1], r.gaze.origin_mm[2], r.gaze.dir[0],
		    r.gaze.dir[1], r.gaze.dir[2], truth[0], truth[1], truth[2], per_eye[0], per_eye[1]);
	std::printf("mpii: %s: 3D gaze angular error %.2f deg (uncalibrated, single frame; no "
		    "target)\n",
		    image_path.c_str(), error_deg);
	return 0;
}

} // namespace

GAZED_EVAL_SUBCOMMAND("mpii", "[DIR] [--models-dir DIR] [--corner-anchor SHARE]: gaze error on the MPIIFaceGaze sample frame",
		      run);

} // namespace gazed::eval
