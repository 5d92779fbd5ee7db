// The models a whole-pipeline subcommand (mpii, directions) loads: dlib's
// landmark model and the eye models, these from models_dir when given (else
// [eyes]'s defaults, the source tree's models/).
#pragma once

#include <cstdio>
#include <string>

#include "daemon/eye_models.h"
#include "daemon/landmark_model.h"

namespace gazed::eval {

// eyes: the [eyes] keys the run wants (its model paths are set here). On
// failure prints "gazed-eval SUBCOMMAND: why" and returns false.
inline bool load_pipeline_models(const char *subcommand, const std::string &models_dir,
				 daemon::EyesConfig &eyes, algo::ShapePredictorModel &landmarks,
				 daemon::EyeModels &models)
{
	std::string error;
	if (!daemon::load_dlib_landmark_model(GAZED_DLIB_LANDMARK_MODEL, landmarks, error)) {
		std::fprintf(stderr, "gazed-eval %s: %s\n", subcommand, error.c_str());
		return false;
	}
	if (!models_dir.empty()) {
		eyes.iris_model = models_dir + "/iris.gzforest";
		eyes.eye_close_model = models_dir + "/eye-close.gzforest";
		eyes.binocular_model = models_dir + "/binocular.gzkmeans";
	}
	if (!daemon::load_eye_models(eyes, models, error)) {
		std::fprintf(stderr, "gazed-eval %s: %s\n", subcommand, error.c_str());
		return false;
	}
	return true;
}

} // namespace gazed::eval
