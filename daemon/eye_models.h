// The eye stage's models, loaded at daemon start from the [eyes] config keys:
// the iris/pupil pixel forest (models/iris.gzforest), the eye-close forest
// (models/eye-close.gzforest) and the two-eye k-means prior
// (models/binocular.gzkmeans). Load time only: allocates freely.
#pragma once

#include <memory>
#include <string>

#include "algo/binocular_prior.h"
#include "algo/eye_close_detector.h"
#include "algo/eye_stage.h"
#include "algo/random_forest.h"

namespace gazed::daemon {

// The source tree's models/ folder, where tools/train-models.sh writes them.
std::string default_models_dir();

// [eyes]
struct EyesConfig {
	bool enabled = true;
	std::string iris_model = default_models_dir() + "/iris.gzforest";
	std::string eye_close_model = default_models_dir() + "/eye-close.gzforest";
	std::string binocular_model = default_models_dir() + "/binocular.gzkmeans";
	float closed_threshold = 0.5f;
	// The forest fused with the eyelid landmarks' eye aspect ratio and the
	// iris area (algo/eye_aspect.h).
	bool ear_fusion = true;
	float ear_closed_ratio = 0.75f;
	int ear_baseline_frames = 90;          // both measures' open-eye baselines
	bool iris_fusion = true;
	float iris_closed_ratio = 0.75f;
	float iris_open_ratio = 0.7f;
	bool failure_handling = true;
	int calibration_frames = 20;
	double eyeball_corner_anchor = 1.0;     // algo::EyeStageConfig::corner_anchor
	double eyeball_depth_mm = 0.0;          // algo::EyeStageConfig::eyeball_depth_mm
	double gaze_edge_weight = 1.0;          // algo::GazeTrackerConfig::w_edge
	algo::GazeCentre gaze_centre = algo::GazeCentre::MeanShift;  // GazeTrackerConfig::centre
	int two_eye_disparity_frames = 0;       // algo::EyeStageConfig::disparity_frames
};

struct EyeModels {
	algo::ForestModel iris;
	algo::EyeObserverConfig observer;      // the iris model's feature parameters
	algo::EyeCloseDetector close;
	algo::BinocularPrior prior;
	std::string prior_description;
};

// Reads all three models. Fails with an error naming the file and what is
// wrong (missing, truncated, corrupt, another kind, bad parameters).
bool load_eye_models(const EyesConfig &config, EyeModels &models, std::string &error);

// The EyeStageConfig for the loaded models and the [eyes] keys.
algo::EyeStageConfig eye_stage_config(const EyesConfig &config, const EyeModels &models);

} // namespace gazed::daemon
