// The gaze stage's refined pupil centres as methods of `gazed-eval pupils`
// (tools/eval/pupil_methods.h): the MAP gaze with the centre term only, the
// edge term only, both, and both with failure handling (an eye called
// closed gives no centre, a miss; a two-eye outlier has no previous state to
// hold on a single image, so its estimate stands, flagged). Each image is independent:
// head pose from its landmarks with the mean identity and the image width as
// focal length, population iris radius, no temporal prior.
#include <cstdio>
#include <memory>

#include "algo/eye_stage.h"
#include "algo/head_pose.h"
#include "daemon/binocular_file.h"
#include "daemon/eye_models.h"
#include "daemon/forest_file.h"
#include "tools/eval/eval_registry.h"
#include "tools/eval/pupil_methods.h"

namespace gazed::eval {

namespace {

struct FailureModels {
	bool loaded = false;
	algo::EyeCloseDetector close;
	algo::BinocularPrior prior;
};

const FailureModels &failure_models()
{
	static FailureModels models;
	static bool tried = false;
	if (!tried) {
		tried = true;
		const daemon::EyesConfig paths;
		std::string error, description;
		daemon::ForestParams params;
		algo::ForestModel forest;
		if (!daemon::load_forest(paths.eye_close_model, forest, algo::kEyeCloseModelKind,
					 params, error) ||
		    !models.close.configure(forest, params, error) ||
		    !daemon::load_binocular_prior(paths.binocular_model, models.prior, description,
						  error))
			std::fprintf(stderr, "gaze methods: failure handling off: %s\n", error.c_str());
		else
			models.loaded = true;
	}
	return models;
}

bool locate(const PupilContext &c, algo::Point2f out[2], bool centre, bool edge, bool failure,
	    double corner_anchor = 0.0)
{
	if (!c.eyes[0] || !c.eyes[1])
		return false;
	const FailureModels *models = failure ? &failure_models() : nullptr;
	if (failure && !models->loaded)
		return false;
	auto head = std::make_unique<algo::HeadPoseEstimator>();
	algo::HeadPoseConfig head_config;
	head_config.calibration_frames = 0;
	std::string error;
	if (!head->configure(head_config, c.image.width, c.image.height, error))
		return false;
	algo::FrameResult r;
	r.face = true;
	r.landmarks = c.landmarks;
	if (!head->update(c.landmarks.data(), r.head))
		return false;

	algo::EyeStageConfig config;
	config.gaze.use_centre = centre;
	config.gaze.use_edge = edge;
	config.failure_handling = failure;
	config.corner_anchor = corner_anchor;
	config.calibrate = false;
	auto stage = std::make_unique<algo::EyeStage>();
	if (!stage->configure_core(config, failure ? &models->prior : nullptr, error))
		return false;
	algo::ModelShape neutral;
	algo::face_synthesize(head->identity().data(), nullptr, neutral);
	const algo::CameraIntrinsics camera{ r.head.focal_px, 0.5 * c.image.width,
					     0.5 * c.image.height };
	std::array<float, 2> open{ 1.0f, 1.0f };
	if (failure) {
		for (int eye = 0; eye < 2; ++eye) {
			std::array<algo::Point2f, algo::kEyeLandmarkCount> points;
			for (int i = 0; i < algo::kEyeLandmarkCount; ++i)
				points[i] = c.landmarks[(eye ? 42 : 36) + i];
			open[eye] = models->close.open_probability(
				c.image, points, eye ? algo::EyeSide::Left : algo::EyeSide::Right);
		}
	}
	stage->process_observations({ c.eyes[0], c.eyes[1] }, open, neutral, camera, r);
	for (int eye = 0; eye < 2; ++eye)
		out[eye] = r.eyes[eye].pupil;
	return r.eyes[0].valid && r.eyes[1].valid;
}

bool gaze_both(const PupilContext &c, algo::Point2f out[2]) { return locate(c, out, true, true, false); }
bool gaze_centre(const PupilContext &c, algo::Point2f out[2]) { return locate(c, out, true, false, false); }
bool gaze_edge(const PupilContext &c, algo::Point2f out[2]) { return locate(c, out, false, true, false); }
bool gaze_failure(const PupilContext &c, algo::Point2f out[2]) { return locate(c, out, true, true, true); }
bool gaze_corner_anchor(const PupilContext &c, algo::Point2f out[2])
{
	return locate(c, out, true, true, false, 1.0);
}

} // namespace

GAZED_EVAL_PUPIL_METHOD("gaze centre term", gaze_centre);
GAZED_EVAL_PUPIL_METHOD("gaze edge term", gaze_edge);
GAZED_EVAL_PUPIL_METHOD("gaze both terms", gaze_both);
GAZED_EVAL_PUPIL_METHOD("gaze both + failure handling", gaze_failure);
GAZED_EVAL_PUPIL_METHOD("gaze both, corner-anchored eyeball", gaze_corner_anchor);

} // namespace gazed::eval
