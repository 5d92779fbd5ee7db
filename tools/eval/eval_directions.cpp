// gazed-eval directions [DIR] [--models-dir DIR] [--no-failure-handling] [--scale S]
//
// The whole pipeline on real photos of one person looking centre, down, left,
// right and up (DIR, default ../shared/data/direction-samples: gaze_center.jpg,
// gaze_down.jpg, gaze_left.jpg, gaze_right.jpg, gaze_up.jpg; see its README).
// The truth is the direction's name only, so what is measured is the order:
// the eye-in-head gaze (head.rotation^T gaze.dir, the frame the pointer's
// calibration works in) of "left" and "right" must lie on opposite sides of
// "center" in yaw, "up" and "down" in pitch, and "left"/"right" must differ
// more in yaw than in pitch ("up"/"down" the other way). Each photo is its
// own single-frame run (uncalibrated iris radius, no temporal prior), as
// gazed-eval mpii. The camera is not calibrated: the focal length is the
// image width, the head pose's start value. Exit 0 when every order holds, 1
// when one does not or a photo gives no gaze, 77 without the data.
// --no-failure-handling: no eye-close detector or two-eye check ([eyes]
// failure_handling = false); --scale S: each photo resized by S first.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "daemon/frame_processor.h"
#include "daemon/frame_store.h"
#include "tools/eval/eval_registry.h"
#include "tools/eval/pipeline_models.h"

namespace gazed::eval {

namespace {

constexpr const char *kNames[5] = { "center", "down", "left", "right", "up" };
enum { kCenter, kDown, kLeft, kRight, kUp };

struct Direction {
	double head_yaw = 0.0, head_pitch = 0.0;
	double yaw = 0.0, pitch = 0.0;          // eye in head, deg
	double camera_yaw = 0.0, camera_pitch = 0.0;
};

// The pointer's angles (docs/POINTER.md): yaw = atan2(x, -z), pitch = asin(y).
void angles(const double d[3], double &yaw, double &pitch)
{
	yaw = std::atan2(d[0], -d[2]) * 180.0 / M_PI;
	pitch = std::asin(std::max(-1.0, std::min(1.0, d[1]))) * 180.0 / M_PI;
}

int run(int argc, char **argv)
{
	std::string dir = std::string(GAZED_SHARED_DATA) + "/direction-samples";
	std::string models_dir;
	bool failure_handling = true;
	double scale = 1.0;
	for (int i = 1; i < argc; ++i) {
		const std::string arg = argv[i];
		if (arg == "--models-dir" && i + 1 < argc)
			models_dir = argv[++i];
		else if (arg == "--scale" && i + 1 < argc)
			scale = std::atof(argv[++i]);
		else if (arg == "--no-failure-handling")
			failure_handling = false;
		else if (!arg.empty() && arg[0] != '-')
			dir = arg;
		else {
			std::fprintf(stderr, "gazed-eval directions: unknown argument '%s'\n", arg.c_str());
			return 2;
		}
	}
	if (!(scale > 0.0 && scale <= 8.0)) {
		std::fprintf(stderr, "gazed-eval directions: --scale must be in (0, 8], not %g\n", scale);
		return 2;
	}
	for (const char *name : kNames)
		if (!std::filesystem::exists(dir + "/gaze_" + name + ".jpg")) {
			std::fprintf(stderr, "gazed-eval directions: %s/gaze_%s.jpg: not there (skipped)\n",
				     dir.c_str(), name);
			return 77;
		}
	std::string error;
	algo::ShapePredictorModel landmark_model;
	daemon::EyesConfig eyes;
	eyes.failure_handling = failure_handling;
	auto models = std::make_unique<daemon::EyeModels>();
	if (!load_pipeline_models("directions", models_dir, eyes, landmark_model, *models))
		return 4;

	Direction d[5];
	int missing = 0;
	for (int k = 0; k < 5; ++k) {
		const std::string path = dir + "/gaze_" + kNames[k] + ".jpg";
		std::vector<daemon::StoredFrame> frames;
		if (!daemon::load_frames("replay:" + path, 1, frames, error) || frames.empty()) {
			std::fprintf(stderr, "gazed-eval directions: %s: %s\n", path.c_str(), error.c_str());
			return 5;
		}
		if (scale != 1.0) {
			const cv::Mat in(frames[0].height, frames[0].width, CV_8UC1, frames[0].pixels.data());
			cv::Mat out;
			cv::resize(in, out, cv::Size(), scale, scale, scale > 1.0 ? cv::INTER_CUBIC : cv::INTER_AREA);
			frames[0].width = out.cols;
			frames[0].height = out.rows;
			frames[0].pixels.assign(out.data, out.data + out.total());
		}
		daemon::FrameProcessorConfig config;
		config.verify_interval = 0;
		auto processor = std::make_unique<daemon::FrameProcessor>();
		if (!processor->configure(config, landmark_model, frames[0].width, frames[0].height, error) ||
		    !processor->configure_eyes(daemon::eye_stage_config(eyes, *models), *models, error)) {
			std::fprintf(stderr, "gazed-eval directions: %s\n", error.c_str());
			return 3;
		}
		algo::FrameResult r;
		processor->process(frames[0].view(), 0, 0, 0, r);
		if (!r.face || !r.head.valid || !r.gaze.valid) {
			std::printf("%-6s %s: no %s (face %d px wide; eyes: open %.2f%s %s, open %.2f%s %s)\n",
				    kNames[k], path.c_str(),
				    !r.face ? "face" : !r.head.valid ? "head pose" : "gaze",
				    static_cast<int>(r.face_box.width()), r.eyes[0].open, r.eyes[0].closed ? " closed" : "",
				    r.eyes[0].valid ? "valid" : "no gaze", r.eyes[1].open,
				    r.eyes[1].closed ? " closed" : "", r.eyes[1].valid ? "valid" : "no gaze");
			++missing;
			continue;
		}
		d[k].head_yaw = r.head.yaw_deg;
		d[k].head_pitch = r.head.pitch_deg;
		const double cam[3] = { r.gaze.dir[0], r.gaze.dir[1], r.gaze.dir[2] };
		angles(cam, d[k].camera_yaw, d[k].camera_pitch);
		// head.rotation is camera_from_head, row-major: R^T dir.
		const double *R = r.head.rotation.data();
		const double head[3] = { R[0] * cam[0] + R[3] * cam[1] + R[6] * cam[2],
					 R[1] * cam[0] + R[4] * cam[1] + R[7] * cam[2],
					 R[2] * cam[0] + R[5] * cam[1] + R[8] * cam[2] };
		angles(head, d[k].yaw, d[k].pitch);
		std::printf("%-6s %dx%d, face %d px wide, %.1f m away: head yaw %6.1f pitch %6.1f deg; "
			    "gaze in the head yaw %6.1f pitch %6.1f deg (camera %6.1f, %6.1f); eyes %s / %s\n",
			    kNames[k], frames[0].width, frames[0].height, static_cast<int>(r.face_box.width()),
			    r.head.t_mm[2] / 1000.0, d[k].head_yaw, d[k].head_pitch, d[k].yaw, d[k].pitch,
			    d[k].camera_yaw, d[k].camera_pitch,
			    r.eyes[0].held ? "held" : "measured", r.eyes[1].held ? "held" : "measured");
	}
	if (missing > 0) {
		std::printf("directions: %d of 5 photos gave no gaze: order not measured\n", missing);
		return 1;
	}
	const double lr_yaw = d[kLeft].yaw - d[kRight].yaw, lr_pitch = d[kLeft].pitch - d[kRight].pitch;
	const double ud_yaw = d[kUp].yaw - d[kDown].yaw, ud_pitch = d[kUp].pitch - d[kDown].pitch;
	// Opposite sides of the centre, and the named axis the larger change.
	const bool lr_sides = (d[kLeft].yaw - d[kCenter].yaw) * (d[kRight].yaw - d[kCenter].yaw) < 0.0;
	const bool ud_sides = (d[kUp].pitch - d[kCenter].pitch) * (d[kDown].pitch - d[kCenter].pitch) < 0.0;
	const bool lr_axis = std::fabs(lr_yaw) > std::fabs(lr_pitch);
	const bool ud_axis = std::fabs(ud_pitch) > std::fabs(ud_yaw);
	std::printf("left - right: yaw %+.1f pitch %+.1f deg; centre between them in yaw: %s; yaw the "
		    "larger: %s\n",
		    lr_yaw, lr_pitch, lr_sides ? "yes" : "NO", lr_axis ? "yes" : "NO");
	std::printf("up - down: yaw %+.1f pitch %+.1f deg (pitch is positive down); centre between "
		    "them in pitch: %s; pitch the larger: %s\n",
		    ud_yaw, ud_pitch, ud_sides ? "yes" : "NO", ud_axis ? "yes" : "NO");
	double yaw_min = d[0].head_yaw, yaw_max = yaw_min, pitch_min = d[0].head_pitch, pitch_max = pitch_min;
	for (const Direction &e : d) {
		yaw_min = std::min(yaw_min, e.head_yaw);
		yaw_max = std::max(yaw_max, e.head_yaw);
		pitch_min = std::min(pitch_min, e.head_pitch);
		pitch_max = std::max(pitch_max, e.head_pitch);
	}
	std::printf("head moved between the photos: yaw %.1f..%.1f, pitch %.1f..%.1f deg\n", yaw_min,
		    yaw_max, pitch_min, pitch_max);
	const int held = lr_sides + ud_sides + lr_axis + ud_axis;
	std::printf("directions: %d of 4 orders hold (uncalibrated, one frame each)\n", held);
	return held == 4 ? 0 : 1;
}

} // namespace

GAZED_EVAL_SUBCOMMAND("directions", "[DIR] [--models-dir DIR] [--no-failure-handling] [--scale S]: gaze order on real photos looking centre, down, left, right, up",
		      run);

} // namespace gazed::eval
