#include "daemon/eye_models.h"

#include "daemon/binocular_file.h"
#include "daemon/forest_file.h"

namespace gazed::daemon {

std::string default_models_dir() { return GAZED_MODELS_DIR; }

bool load_eye_models(const EyesConfig &config, EyeModels &models, std::string &error)
{
	const std::string hint = " (models are made by tools/train-models.sh; eyes.enabled = false "
				 "runs without the eye stage)";
	if (!load_binocular_prior(config.binocular_model, models.prior, models.prior_description,
				  error)) {
		error = "eyes.binocular_model: " + error;
		return false;
	}
	ForestParams params;
	algo::ForestModel iris;
	if (!load_forest(config.iris_model, iris, algo::kIrisModelKind, params, error)) {
		error = "eyes.iris_model: " + error + hint;
		return false;
	}
	algo::IrisFeatureParams features;
	if (!algo::iris_params_from_strings(params, features, error)) {
		error = "eyes.iris_model: " + config.iris_model + ": " + error;
		return false;
	}
	if (iris.num_features != features.num_features) {
		error = "eyes.iris_model: " + config.iris_model + ": the forest uses " +
			std::to_string(iris.num_features) + " features, its parameters say " +
			std::to_string(features.num_features);
		return false;
	}
	ForestParams close_params;
	algo::ForestModel close;
	if (!load_forest(config.eye_close_model, close, algo::kEyeCloseModelKind, close_params,
			 error)) {
		error = "eyes.eye_close_model: " + error + hint;
		return false;
	}
	if (!models.close.configure(close, close_params, error)) {
		error = "eyes.eye_close_model: " + config.eye_close_model + ": " + error;
		return false;
	}
	models.iris = std::move(iris);
	models.observer.features = features;
	return true;
}

algo::EyeStageConfig eye_stage_config(const EyesConfig &config, const EyeModels &models)
{
	algo::EyeStageConfig out;
	out.observer = models.observer;
	out.closed_threshold = config.closed_threshold;
	out.aspect.enabled = config.ear_fusion;
	out.aspect.closed_ratio = config.ear_closed_ratio;
	out.aspect.baseline_frames = config.ear_baseline_frames;
	out.aspect.iris_enabled = config.iris_fusion;
	out.aspect.iris_closed_ratio = config.iris_closed_ratio;
	out.aspect.iris_open_ratio = config.iris_open_ratio;
	out.failure_handling = config.failure_handling;
	out.calibration.frames = config.calibration_frames;
	out.corner_anchor = config.eyeball_corner_anchor;
	out.eyeball_depth_mm = config.eyeball_depth_mm;
	out.gaze.w_edge = config.gaze_edge_weight;
	out.gaze.centre = config.gaze_centre;
	out.disparity_frames = config.two_eye_disparity_frames;
	return out;
}

} // namespace gazed::daemon
