// The config parser, through toml++ itself: every key's validation and the
// error messages that name file, line and key.
#include <fstream>
#include <string>

#include <gtest/gtest.h>

#include "daemon/config.h"

using gazed::daemon::Config;
using gazed::daemon::LogLevel;
using gazed::daemon::load_config_file;
using gazed::daemon::parse_config;

namespace {

bool parse(const std::string &text, Config &config, std::string &error)
{
	return parse_config(text, "test.toml", config, error);
}

} // namespace

TEST(Config, ShippedDefaultFileParsesToTheBuiltInDefaults)
{
	Config from_file;
	std::string error;
	ASSERT_TRUE(load_config_file(GAZED_SOURCE_DIR "/config/gazed.toml", from_file, error)) << error;
	const Config built_in;
	EXPECT_EQ(from_file.camera, built_in.camera);
	EXPECT_EQ(from_file.landmark_model, built_in.landmark_model);
	EXPECT_EQ(from_file.detector_upsample, built_in.detector_upsample);
	EXPECT_EQ(from_file.verify_interval, built_in.verify_interval);
	EXPECT_EQ(from_file.attention.count_others, built_in.attention.count_others);
	EXPECT_FLOAT_EQ(from_file.tracker.min_fit_quality, built_in.tracker.min_fit_quality);
	EXPECT_EQ(from_file.tracker.min_face_px, built_in.tracker.min_face_px);
	EXPECT_EQ(from_file.tracker.head_pose.calibration_frames,
		  built_in.tracker.head_pose.calibration_frames);
	EXPECT_DOUBLE_EQ(from_file.tracker.head_pose.focal_px, built_in.tracker.head_pose.focal_px);
	// The shipped file once kept the paper's 1e-5 after the code moved to 10.
	EXPECT_DOUBLE_EQ(from_file.tracker.head_pose.w_identity, built_in.tracker.head_pose.w_identity);
	EXPECT_DOUBLE_EQ(from_file.tracker.head_pose.w_focal, built_in.tracker.head_pose.w_focal);
	EXPECT_DOUBLE_EQ(from_file.tracker.head_pose.w_rotation_smooth,
			 built_in.tracker.head_pose.w_rotation_smooth);
	EXPECT_DOUBLE_EQ(from_file.tracker.head_pose.w_translation_smooth,
			 built_in.tracker.head_pose.w_translation_smooth);
	EXPECT_EQ(from_file.tracker.landmark_inits, built_in.tracker.landmark_inits);
	EXPECT_EQ(from_file.tracker.box_hold_px, built_in.tracker.box_hold_px);
	EXPECT_DOUBLE_EQ(from_file.tracker.reframe_iou, built_in.tracker.reframe_iou);
	EXPECT_EQ(from_file.pointer.calibration.model, built_in.pointer.calibration.model);
	EXPECT_EQ(from_file.pointer.calibration.max_skipped, built_in.pointer.calibration.max_skipped);
	EXPECT_EQ(from_file.tracker.head_pose.has_principal_point,
		  built_in.tracker.head_pose.has_principal_point);
	EXPECT_EQ(from_file.camera_config.buffer_count, built_in.camera_config.buffer_count);
	EXPECT_EQ(from_file.camera_config.loop, built_in.camera_config.loop);
	EXPECT_EQ(from_file.camera_timeout_ms, built_in.camera_timeout_ms);
	EXPECT_EQ(from_file.annotate_every, built_in.annotate_every);
	EXPECT_EQ(from_file.log_level, built_in.log_level);
	EXPECT_DOUBLE_EQ(from_file.pointer.pointer.fixation_radius_px,
			 built_in.pointer.pointer.fixation_radius_px);
	EXPECT_EQ(from_file.pointer.pointer.fixation_frames,
		  built_in.pointer.pointer.fixation_frames);
	EXPECT_DOUBLE_EQ(from_file.pointer.pointer.dead_zone_px,
			 built_in.pointer.pointer.dead_zone_px);
}

TEST(Config, ValuesAreApplied)
{
	Config config;
	std::string error;
	ASSERT_TRUE(parse("[camera]\nsource = \"replay:/tmp/x.mp4\"\nbuffers = 6\nloop = true\n"
			  "[tracker]\ndetector_upsample = 0\nmin_fit_quality = 0.5\n"
			  "[head_pose]\nfocal_px = 612.5\ncalibration_frames = 12\n"
			  "rotation_smoothing = 2.5\ntranslation_smoothing = 0.3\n"
			  "[output]\nresults = \"-\"\n[daemon]\nlog_level = \"debug\"\nmax_frames = 7\n",
			  config, error))
		<< error;
	EXPECT_EQ(config.camera, "replay:/tmp/x.mp4");
	EXPECT_EQ(config.camera_config.buffer_count, 6);
	EXPECT_TRUE(config.camera_config.loop);
	EXPECT_EQ(config.detector_upsample, 0);
	EXPECT_FLOAT_EQ(config.tracker.min_fit_quality, 0.5f);
	EXPECT_DOUBLE_EQ(config.tracker.head_pose.focal_px, 612.5);
	EXPECT_EQ(config.tracker.head_pose.calibration_frames, 12);
	EXPECT_DOUBLE_EQ(config.tracker.head_pose.w_rotation_smooth, 2.5);
	EXPECT_DOUBLE_EQ(config.tracker.head_pose.w_translation_smooth, 0.3);
	EXPECT_EQ(config.results, "-");
	EXPECT_EQ(config.log_level, LogLevel::Debug);
	EXPECT_EQ(config.max_frames, 7);
	EXPECT_EQ(config.source_path, "test.toml");
}

TEST(Config, BoxHoldKey)
{
	Config config;
	std::string error;
	ASSERT_TRUE(parse_config("[tracker]\nbox_hold_px = 3\n", "t.toml", config, error)) << error;
	EXPECT_EQ(config.tracker.box_hold_px, 3);
	EXPECT_FALSE(parse_config("[tracker]\nbox_hold_px = 21\n", "t.toml", config, error));
	EXPECT_NE(error.find("t.toml:2: key 'tracker.box_hold_px'"), std::string::npos) << error;
	EXPECT_FALSE(parse_config("[tracker]\nbox_hold_px = 1.5\n", "t.toml", config, error));
	EXPECT_NE(error.find("tracker.box_hold_px"), std::string::npos) << error;
	ASSERT_TRUE(parse_config("[pointer]\nmax_skipped = 2\n", "t.toml", config, error)) << error;
	EXPECT_EQ(config.pointer.calibration.max_skipped, 2);
	EXPECT_FALSE(parse_config("[pointer]\nmax_skipped = -1\n", "t.toml", config, error));
	EXPECT_NE(error.find("t.toml:2: key 'pointer.max_skipped'"), std::string::npos) << error;
	ASSERT_TRUE(parse_config("[tracker]\nreframe_iou = 0.6\n", "t.toml", config, error)) << error;
	EXPECT_DOUBLE_EQ(config.tracker.reframe_iou, 0.6);
	EXPECT_FALSE(parse_config("[tracker]\nreframe_iou = 0.2\n", "t.toml", config, error));
	EXPECT_NE(error.find("t.toml:2: key 'tracker.reframe_iou'"), std::string::npos) << error;
}

TEST(Config, UnknownKeyNamesFileLineAndKey)
{
	Config config;
	std::string error;
	EXPECT_FALSE(parse("[camera]\nbuffers = 4\n\nbufers = 5\n", config, error));
	EXPECT_NE(error.find("test.toml:4"), std::string::npos) << error;
	EXPECT_NE(error.find("camera.bufers"), std::string::npos) << error;
	EXPECT_NE(error.find("buffers"), std::string::npos) << "should list the known keys: " << error;
}

TEST(Config, UnknownSectionIsAnError)
{
	Config config;
	std::string error;
	EXPECT_FALSE(parse("[camra]\nsource = \"auto\"\n", config, error));
	EXPECT_NE(error.find("test.toml:2"), std::string::npos) << error;
	EXPECT_NE(error.find("camra.source"), std::string::npos) << error;
}

TEST(Config, BadValuesNameTheKeyAndWhy)
{
	struct Case {
		const char *text;
		const char *key;
		const char *why;
	};
	const Case cases[] = {
		{ "[camera]\nbuffers = 1\n", "camera.buffers", "between 2 and 32" },
		{ "[camera]\nbuffers = \"four\"\n", "camera.buffers", "integer" },
		{ "[camera]\nloop = 1\n", "camera.loop", "true or false" },
		{ "[camera]\nsource = \"\"\n", "camera.source", "empty" },
		{ "[tracker]\nmin_fit_quality = 1.5\n", "tracker.min_fit_quality", "between 0 and 1" },
		{ "[tracker]\ndetector_upsample = 3\n", "tracker.detector_upsample", "between 0 and 2" },
		{ "[head_pose]\nfocal_px = -5\n", "head_pose.focal_px", "between" },
		{ "[head_pose]\nrotation_smoothing = -1\n", "head_pose.rotation_smoothing", "between" },
		{ "[daemon]\nlog_level = \"loud\"\n", "daemon.log_level", "loud" },
	};
	for (const Case &c : cases) {
		Config config;
		std::string error;
		EXPECT_FALSE(parse(c.text, config, error)) << c.text;
		EXPECT_NE(error.find("test.toml:2"), std::string::npos) << error;
		EXPECT_NE(error.find(c.key), std::string::npos) << error;
		EXPECT_NE(error.find(c.why), std::string::npos) << error;
	}
}

TEST(Config, SyntaxErrorNamesTheLine)
{
	Config config;
	std::string error;
	EXPECT_FALSE(parse("[camera]\nbuffers = 4\nloop = = true\n", config, error));
	EXPECT_NE(error.find("test.toml:3"), std::string::npos) << error;
}

TEST(Config, AFailedParseLeavesTheConfigUntouched)
{
	Config config;
	config.camera = "replay:keep";
	std::string error;
	EXPECT_FALSE(parse("[camera]\nsource = \"replay:new\"\nbuffers = 99\n", config, error));
	EXPECT_EQ(config.camera, "replay:keep");
}

TEST(Config, PrincipalPointNeedsBothCoordinates)
{
	Config config;
	std::string error;
	EXPECT_FALSE(parse("[head_pose]\nprincipal_x = 320\n", config, error));
	EXPECT_NE(error.find("principal_y"), std::string::npos) << error;
	ASSERT_TRUE(parse("[head_pose]\nprincipal_x = 320\nprincipal_y = 200\n", config, error)) << error;
	EXPECT_TRUE(config.tracker.head_pose.has_principal_point);
	EXPECT_DOUBLE_EQ(config.tracker.head_pose.cy, 200.0);
}

TEST(Config, MissingFileIsAnError)
{
	Config config;
	std::string error;
	EXPECT_FALSE(load_config_file("/nonexistent/gazed.toml", config, error));
	EXPECT_NE(error.find("/nonexistent/gazed.toml"), std::string::npos) << error;
}

// The closed decision's [eyes] keys (algo/eye_aspect.h) and the eyeball corner
// anchor (algo/eye_stage.h): the shipped file's
// values are the built-in ones, values reach the eye stage's config, and out
// of range is refused naming the key.
TEST(Config, EyeAspectKeys)
{
	Config from_file;
	std::string error;
	ASSERT_TRUE(load_config_file(GAZED_SOURCE_DIR "/config/gazed.toml", from_file, error)) << error;
	const Config built_in;
	EXPECT_EQ(from_file.eyes.ear_fusion, built_in.eyes.ear_fusion);
	EXPECT_FLOAT_EQ(from_file.eyes.ear_closed_ratio, built_in.eyes.ear_closed_ratio);
	EXPECT_EQ(from_file.eyes.ear_baseline_frames, built_in.eyes.ear_baseline_frames);
	EXPECT_EQ(from_file.eyes.iris_fusion, built_in.eyes.iris_fusion);
	EXPECT_FLOAT_EQ(from_file.eyes.iris_closed_ratio, built_in.eyes.iris_closed_ratio);
	EXPECT_FLOAT_EQ(from_file.eyes.iris_open_ratio, built_in.eyes.iris_open_ratio);
	EXPECT_DOUBLE_EQ(from_file.eyes.eyeball_corner_anchor, built_in.eyes.eyeball_corner_anchor);
	EXPECT_DOUBLE_EQ(from_file.eyes.eyeball_depth_mm, built_in.eyes.eyeball_depth_mm);
	EXPECT_DOUBLE_EQ(built_in.eyes.eyeball_depth_mm, gazed::algo::EyeStageConfig{}.eyeball_depth_mm);
	EXPECT_DOUBLE_EQ(from_file.eyes.gaze_edge_weight, built_in.eyes.gaze_edge_weight);
	EXPECT_DOUBLE_EQ(built_in.eyes.gaze_edge_weight, gazed::algo::GazeTrackerConfig{}.w_edge);
	EXPECT_EQ(from_file.eyes.gaze_centre, built_in.eyes.gaze_centre);
	EXPECT_EQ(built_in.eyes.gaze_centre, gazed::algo::GazeTrackerConfig{}.centre);
	EXPECT_EQ(from_file.eyes.two_eye_disparity_frames, built_in.eyes.two_eye_disparity_frames);
	EXPECT_EQ(built_in.eyes.two_eye_disparity_frames,
		  gazed::algo::EyeStageConfig{}.disparity_frames);
	const gazed::algo::EyeAspectConfig algo_defaults;
	EXPECT_EQ(built_in.eyes.ear_fusion, algo_defaults.enabled);
	EXPECT_FLOAT_EQ(built_in.eyes.ear_closed_ratio, algo_defaults.closed_ratio);
	EXPECT_EQ(built_in.eyes.ear_baseline_frames, algo_defaults.baseline_frames);
	EXPECT_EQ(built_in.eyes.iris_fusion, algo_defaults.iris_enabled);
	EXPECT_FLOAT_EQ(built_in.eyes.iris_closed_ratio, algo_defaults.iris_closed_ratio);
	EXPECT_FLOAT_EQ(built_in.eyes.iris_open_ratio, algo_defaults.iris_open_ratio);

	Config config;
	ASSERT_TRUE(parse("[eyes]\near_fusion = false\near_closed_ratio = 0.6\n"
			  "ear_baseline_frames = 120\niris_fusion = false\niris_closed_ratio = 0.55\n"
			  "iris_open_ratio = 0.8\neyeball_corner_anchor = 0.25\ngaze_edge_weight = 6\n"
			  "eyeball_depth_mm = -4\n"
			  "gaze_centre = \"limbus_height\"\ntwo_eye_disparity_frames = 50\n",
			  config, error))
		<< error;
	EXPECT_FALSE(config.eyes.ear_fusion);
	EXPECT_FLOAT_EQ(config.eyes.ear_closed_ratio, 0.6f);
	EXPECT_EQ(config.eyes.ear_baseline_frames, 120);
	const gazed::algo::EyeStageConfig stage =
		gazed::daemon::eye_stage_config(config.eyes, gazed::daemon::EyeModels{});
	EXPECT_FALSE(stage.aspect.enabled);
	EXPECT_FLOAT_EQ(stage.aspect.closed_ratio, 0.6f);
	EXPECT_EQ(stage.aspect.baseline_frames, 120);
	EXPECT_FALSE(stage.aspect.iris_enabled);
	EXPECT_FLOAT_EQ(stage.aspect.iris_closed_ratio, 0.55f);
	EXPECT_FLOAT_EQ(stage.aspect.iris_open_ratio, 0.8f);
	EXPECT_DOUBLE_EQ(stage.corner_anchor, 0.25);
	EXPECT_DOUBLE_EQ(stage.eyeball_depth_mm, -4.0);
	EXPECT_DOUBLE_EQ(stage.gaze.w_edge, 6.0);
	EXPECT_EQ(stage.gaze.centre, gazed::algo::GazeCentre::LimbusHeight);
	EXPECT_EQ(stage.disparity_frames, 50);

	EXPECT_FALSE(parse("[eyes]\near_closed_ratio = 1.5\n", config, error));
	EXPECT_NE(error.find("eyes.ear_closed_ratio"), std::string::npos) << error;
	EXPECT_FALSE(parse("[eyes]\near_baseline_frames = 1000\n", config, error));
	EXPECT_NE(error.find("eyes.ear_baseline_frames"), std::string::npos) << error;
	EXPECT_FALSE(parse("[eyes]\niris_closed_ratio = 0\n", config, error));
	EXPECT_NE(error.find("eyes.iris_closed_ratio"), std::string::npos) << error;
	EXPECT_FALSE(parse("[eyes]\niris_open_ratio = 3\n", config, error));
	EXPECT_NE(error.find("eyes.iris_open_ratio"), std::string::npos) << error;
	EXPECT_FALSE(parse("[eyes]\neyeball_corner_anchor = 1.5\n", config, error));
	EXPECT_NE(error.find("eyes.eyeball_corner_anchor"), std::string::npos) << error;
	EXPECT_FALSE(parse("[eyes]\neyeball_depth_mm = 9\n", config, error));
	EXPECT_NE(error.find("eyes.eyeball_depth_mm"), std::string::npos) << error;
	EXPECT_FALSE(parse("[eyes]\ngaze_edge_weight = -1\n", config, error));
	EXPECT_NE(error.find("eyes.gaze_edge_weight"), std::string::npos) << error;
	EXPECT_FALSE(parse("[eyes]\ngaze_centre = \"limbus\"\n", config, error));
	EXPECT_NE(error.find("eyes.gaze_centre"), std::string::npos) << error;
	EXPECT_NE(error.find("\"mean_shift\" or \"limbus_height\""), std::string::npos) << error;
	EXPECT_FALSE(parse("[eyes]\ntwo_eye_disparity_frames = -1\n", config, error));
	EXPECT_NE(error.find("eyes.two_eye_disparity_frames"), std::string::npos) << error;
}
