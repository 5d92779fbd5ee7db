// gazed-eval synthetic [--sequences N] [--frames N] [--seed S] [--models-dir DIR]
//                      [--focal PX] [--oracle-iris] [--no-failure-handling]
//                      [--centre-only] [--edge-only] [--oracle-landmarks]
//                      [--oracle-pupil] [--oracle-radius] [--compare-iris]
//                      [--corner-anchor SHARE]
// Oracles, each replacing one estimate by the renderer's truth so that its
// share of the error can be measured (any combination):
//   --oracle-iris       the iris classifier's probability map -> the true iris
//                       labels (everything else of the observation stage runs
//                       as is): the gaze stage measured apart from the
//                       classifier;
//   --oracle-landmarks  the noisy eye landmarks -> the true lid points;
//   --oracle-pupil      the mean-shift centre -> the projection of the true
//                       iris-disc centre (Eq. 9 then selects edges around it);
//   --oracle-radius     the calibrated iris radius -> the true one from the
//                       first frame.
// --compare-iris changes nothing of the run but measures, per eye, the
// classifier map's probability-weighted centroid inside o_eye minus the true
// labels' (image px), and the mean-shift centre minus the true iris-disc
// centre with the classifier's map and with the labels.
// The head pose is always the true one, and the eyeball centre the tracker
// places with it (algo/eyeball.h: mean of the neutral face's eyelid points +
// 12.5 mm depth) is the renderer's by construction: the run checks it and
// prints the largest difference. So --corner-anchor (the daemon's
// corner-anchored eyeball, [eyes] eyeball_corner_anchor) is 0 unless given:
// with a true head pose it can only add the corner landmarks' noise.
//
// The eye stage (observation with the shipped iris model, eye-close detector,
// MAP gaze, calibration, failure handling) on synthetic sequences with known
// truth, rendered by tools/eyesynth (render_eye_scene, SkinMode::Render) into
// 640x480 frames (focal 700 px unless --focal): one subject per sequence (random appearance, iris radius
// 5.5-6.5 mm, 500-700 mm away, slow head motion of +-10 degrees yaw and +-5
// pitch), both eyes fixating targets on the camera's plane (x +-250 mm,
// y -100..150 mm) for 20-45 frames each, joined by saccades, with blinks
// every 60-120 frames (8 frames, lids 1 -> 0 -> 1). The eye landmarks the
// stage gets are the renderer's true lid points with dlib-like noise
// (eyesynth::noisy_landmarks); the head pose is the true one (this measures
// sections 5-6, not the landmark or head-pose stages).
//
// Figures:
//   gaze error: angle between gaze.dir and the truth (normalised sum of the
//     two eyes' true gazes) on frames where both eyes are open (openness
//     >= 0.5), median and 90th percentile; frames without a gaze are counted.
//   jitter: RMS angle of gaze.dir about its mean within each fixation, from
//     its 5th frame, blink frames excluded.
//   per eye (the right and left lines): the eye's own gaze error, jitter and
//     signed error; the same of the back-projected mean-shift centre before
//     the MAP ("back-projected mean-shift centre"); the mean-shift centre's
//     2D distance to the true iris-disc centre (and the observed pupil's,
//     the limbus fit's); open frames on which the eye was closed, held or a
//     two-eye outlier. The sequence lines add the iris colour and median.
//   blinks: events = runs of frames with both eyes closed (truth: openness <
//     0.2; detector: eyes.closed). A detected run overlapping a true run is a
//     hit; precision, recall, F1 over events; per-eye per-frame precision and
//     recall of "closed" too.
// Goals (the issue): median <= 3 deg, jitter <= 0.5 deg RMS, blink F1 >= 0.98.
// Last line: one summary.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <string>
#include <vector>
#include <time.h>

#include "algo/eye_stage.h"
#include "daemon/eye_models.h"
#include "tools/eval/eval_registry.h"
#include "tools/eyesynth/eye_synth.h"
#include "tools/iris_training.h"

namespace gazed::eval {

namespace {

using algo::Point2f;
using algo::Point3d;
namespace es = eyesynth;

constexpr int kWidth = 640, kHeight = 480;
constexpr double kDeg = M_PI / 180.0;

double angle_deg(const Point3d &a, const Point3d &b)
{
	const double c = algo::dot(algo::normalized(a), algo::normalized(b));
	return std::acos(std::clamp(c, -1.0, 1.0)) / kDeg;
}

std::int64_t now_ns()
{
	timespec ts;
	clock_gettime(CLOCK_MONOTONIC, &ts);
	return std::int64_t(ts.tv_sec) * 1000000000 + ts.tv_nsec;
}

double percentile(std::vector<double> v, double p)
{
	if (v.empty())
		return 0.0;
	std::sort(v.begin(), v.end());
	return v[std::min(v.size() - 1, static_cast<std::size_t>(p * double(v.size())))];
}

struct Options {
	int sequences = 4;
	int frames = 300;
	std::uint64_t seed = 2016;
	std::string models_dir;
	bool failure_handling = true;
	// 0, not the daemon's 1: the head pose here is the renderer's, so the
	// anchor has no head-fit error to take out, only the corners' noise to add.
	double corner_anchor = 0.0;
	bool use_centre = true;
	bool use_edge = true;
	double focal_px = 700.0;
	bool oracle_iris = false;
	bool oracle_landmarks = false;
	bool oracle_pupil = false;
	bool oracle_radius = false;
	bool compare_iris = false;
	// The eval runs the observation stage itself (as EyeStage::process()
	// does) when an oracle must replace a part of it.
	bool manual() const { return oracle_iris || oracle_pupil || compare_iris; }
};

// Per-eye figures: the stage's gaze of the eye, the raw back-projected
// mean-shift centre, and the 2D centre against the true iris-disc centre.
struct EyeFigures {
	std::vector<double> errors, raw_errors, centre_px, jitter_sq;
	double yaw = 0.0, pitch = 0.0, raw_yaw = 0.0, raw_pitch = 0.0;
	double dx = 0.0, dy = 0.0;
	std::vector<double> refined_px;         // obs.pupil (the limbus fit's when it succeeded)
	int closed = 0, held = 0, outlier = 0;  // on open frames (openness >= 0.5)
	std::vector<Point3d> fixation_dirs;
};

void signed_angles(const Point3d &dir, const Point3d &truth, double &yaw, double &pitch)
{
	yaw += (std::atan2(dir.x, -dir.z) - std::atan2(truth.x, -truth.z)) / kDeg;
	pitch += (std::asin(std::clamp(dir.y, -1.0, 1.0)) - std::asin(std::clamp(truth.y, -1.0, 1.0))) / kDeg;
}

struct Events {
	int true_events = 0, detected_events = 0, hits = 0, detected_hits = 0;
};

// Runs of true values; a run of a overlapping a run of b counts.
void count_events(const std::vector<bool> &truth, const std::vector<bool> &detected, Events &e)
{
	const auto runs = [](const std::vector<bool> &v) {
		std::vector<std::pair<int, int>> out;
		for (int i = 0; i < int(v.size()); ++i) {
			if (v[i] && (i == 0 || !v[i - 1]))
				out.push_back({ i, i });
			if (v[i])
				out.back().second = i;
		}
		return out;
	};
	const auto t = runs(truth), d = runs(detected);
	const auto overlaps = [](std::pair<int, int> a, std::pair<int, int> b) {
		return a.first <= b.second && b.first <= a.second;
	};
	e.true_events += int(t.size());
	e.detected_events += int(d.size());
	for (const auto &a : t)
		e.hits += std::any_of(d.begin(), d.end(), [&](auto b) { return overlaps(a, b); });
	for (const auto &b : d)
		e.detected_hits += std::any_of(t.begin(), t.end(), [&](auto a) { return overlaps(a, b); });
}

int run(int argc, char **argv)
{
	Options o;
	for (int i = 1; i < argc; ++i) {
		const std::string arg = argv[i];
		const auto next = [&]() -> const char * { return i + 1 < argc ? argv[++i] : ""; };
		if (arg == "--sequences")
			o.sequences = std::max(1, std::atoi(next()));
		else if (arg == "--frames")
			o.frames = std::max(30, std::atoi(next()));
		else if (arg == "--seed")
			o.seed = std::strtoull(next(), nullptr, 10);
		else if (arg == "--oracle-iris")
			o.oracle_iris = true;
		else if (arg == "--oracle-landmarks")
			o.oracle_landmarks = true;
		else if (arg == "--oracle-pupil")
			o.oracle_pupil = true;
		else if (arg == "--oracle-radius")
			o.oracle_radius = true;
		else if (arg == "--compare-iris")
			o.compare_iris = true;
		else if (arg == "--focal")
			o.focal_px = std::max(100.0, std::atof(next()));
		else if (arg == "--models-dir")
			o.models_dir = next();
		else if (arg == "--no-failure-handling")
			o.failure_handling = false;
		else if (arg == "--corner-anchor")
			o.corner_anchor = std::atof(next());
		else if (arg == "--centre-only")
			o.use_edge = false;
		else if (arg == "--edge-only")
			o.use_centre = false;
		else {
			std::fprintf(stderr, "gazed-eval synthetic: unknown argument '%s'\n", arg.c_str());
			return 2;
		}
	}
	daemon::EyesConfig paths;
	if (!o.models_dir.empty()) {
		paths.iris_model = o.models_dir + "/iris.gzforest";
		paths.eye_close_model = o.models_dir + "/eye-close.gzforest";
		paths.binocular_model = o.models_dir + "/binocular.gzkmeans";
	}
	auto models = std::make_unique<daemon::EyeModels>();
	std::string error;
	if (!daemon::load_eye_models(paths, *models, error)) {
		std::fprintf(stderr, "gazed-eval synthetic: %s\n", error.c_str());
		return 4;
	}
	algo::EyeStageConfig config = daemon::eye_stage_config(paths, *models);
	config.failure_handling = o.failure_handling;
	config.corner_anchor = o.corner_anchor;
	config.gaze.use_centre = o.use_centre;
	config.gaze.use_edge = o.use_edge;
	algo::HeadPoseConfig head_config;
	head_config.focal_px = o.focal_px;

	// The renderer's face is the mean shape: an estimator that was never fed
	// has the mean identity.
	auto mean_identity = std::make_unique<algo::HeadPoseEstimator>();
	algo::ModelShape neutral;
	algo::face_synthesize(mean_identity->identity().data(), nullptr, neutral);
	// The tracker's eyeball centre (from the neutral shape it is given)
	// against the renderer's: a convention mismatch would be a bias.
	double centre_mismatch_mm = 0.0;
	for (const algo::EyeSide side : { algo::EyeSide::Right, algo::EyeSide::Left })
		for (const algo::ModelShape *shape :
		     { static_cast<const algo::ModelShape *>(&neutral), &algo::face_mean_shape() }) {
			const Point3d d = algo::sub(algo::eyeball_centre_head(*shape, side),
						    es::model_eyeball_centre(side));
			centre_mismatch_mm = std::max(centre_mismatch_mm, std::sqrt(algo::dot(d, d)));
		}
	// Oracles of the observation stage: the eval runs the stage's own region,
	// classifier (or the true labels), mean shift, Canny, Eq. 9 and distance
	// transform itself, as EyeStage::process() does, and replaces a part.
	auto observer = std::make_unique<algo::EyeObserver>();
	auto oracle_obs = std::make_unique<std::array<algo::EyeObservation, 2>>();
	auto label_obs = std::make_unique<algo::EyeObservation>();
	// --compare-iris, per eye: the classifier map's centroid minus the true
	// labels' (both inside o_eye), and the mean-shift centre minus the true
	// iris-disc centre with either map (ROI px = image px at scale 1).
	struct Compare {
		std::vector<double> map_dx, map_dy, ms_dx, ms_dy, oracle_dx, oracle_dy;
	};
	std::array<Compare, 2> compare;
	std::array<algo::EyeOpennessFusion, 2> fusion;
	std::vector<std::uint8_t> labels(std::size_t(kWidth) * kHeight, 0);
	std::vector<double> errors, jitter_sq;
	std::array<EyeFigures, 2> per_eye;
	double bias_yaw = 0.0, bias_pitch = 0.0;
	double gaze_ns = 0.0;
	int gaze_calls = 0;
	int open_frames = 0, no_gaze = 0, calibrated_frames = 0;
	Events events;
	int eye_tp = 0, eye_fp = 0, eye_fn = 0;
	double radius_error_sum = 0.0;
	int radius_count = 0;

	for (int s = 0; s < o.sequences; ++s) {
		algo::SplitMix64 rng{ o.seed * 1000 + std::uint64_t(s) };
		auto stage = std::make_unique<algo::EyeStage>();
		if (o.manual() ? !stage->configure_core(config, &models->prior, error) ||
					 !observer->configure(models->iris, config.observer, error)
			       : !stage->configure(config, models->iris, &models->close, &models->prior,
						   head_config, kWidth, kHeight, error)) {
			std::fprintf(stderr, "gazed-eval synthetic: %s\n", error.c_str());
			return 3;
		}
		for (algo::EyeOpennessFusion &f : fusion)
			f.configure(config.aspect, config.closed_threshold);
		const std::size_t first_error = errors.size();
		const double distance = rng.range(500.0, 700.0);
		const double iris_radius = rng.range(5.5, 6.5);
		if (o.oracle_radius)
			stage->set_iris_radius(iris_radius);
		const double phase = rng.range(0.0, 2.0 * M_PI);
		es::PinholeCamera camera{ o.focal_px, 0.5 * kWidth, 0.5 * kHeight };
		const double eye_width_px = 30.0 * camera.focal_px / distance;
		const es::EyeAppearance appearance =
			es::random_appearance(rng, es::EyeSynthParams{}, eye_width_px);
		const std::uint8_t background = std::uint8_t(
			std::clamp(255.0 * appearance.skin_level * appearance.light_level, 20.0, 235.0));

		Point3d target{ 0.0, 0.0, 0.0 };
		int fixation_left = 0, next_blink = rng.in(40, 90), blink_frame = -1;
		std::vector<Point3d> fixation_dirs;
		std::vector<bool> truth_closed, detected_closed;
		const auto flush = [&](std::vector<Point3d> &dirs, std::vector<double> &sq) {
			if (dirs.size() >= 3) {
				Point3d mean;
				for (const Point3d &d : dirs)
					mean = algo::add(mean, d);
				for (const Point3d &d : dirs) {
					const double a = angle_deg(d, mean);
					sq.push_back(a * a);
				}
			}
			dirs.clear();
		};
		const auto flush_fixation = [&]() {
			flush(fixation_dirs, jitter_sq);
			for (EyeFigures &e : per_eye)
				flush(e.fixation_dirs, e.jitter_sq);
		};
		int fixation_age = 0;
		es::GrayImage frame;
		for (int f = 0; f < o.frames; ++f) {
			if (fixation_left-- <= 0) {
				flush_fixation();
				target = { rng.range(-250.0, 250.0), rng.range(-100.0, 150.0), 0.0 };
				fixation_left = rng.in(20, 45);
				fixation_age = 0;
			}
			++fixation_age;
			static constexpr double kBlink[8] = { 0.7, 0.3, 0.1, 0.0, 0.0, 0.1, 0.4, 0.8 };
			double openness = 1.0;
			if (blink_frame < 0 && --next_blink <= 0)
				blink_frame = 0;
			if (blink_frame >= 0) {
				openness = kBlink[blink_frame];
				if (++blink_frame >= 8) {
					blink_frame = -1;
					next_blink = rng.in(60, 120);
				}
			}

			es::HeadPoseSpec pose;
			pose.yaw_deg = 10.0 * std::sin(0.02 * f + phase);
			pose.pitch_deg = 5.0 * std::sin(0.013 * f + 2.0 * phase);
			pose.t_mm = { 20.0 * std::sin(0.01 * f), 10.0, distance };
			const std::array<double, 9> rotation = es::head_rotation(pose);
			const Point3d t{ pose.t_mm.x, pose.t_mm.y, pose.t_mm.z };

			frame.resize(kWidth, kHeight, background);
			algo::FrameResult result;
			result.frame = std::uint64_t(f);
			result.face = true;
			result.head.valid = true;
			result.head.rotation = rotation;
			result.head.t_mm = { t.x, t.y, t.z };
			result.head.focal_px = camera.focal_px;
			result.head.identity_fixed = true;
			std::array<Point3d, 2> true_gaze;
			std::array<Point2f, 2> true_centre;
			bool render_ok = true;
			for (int eye = 0; eye < 2; ++eye) {
				const algo::EyeSide side = eye ? algo::EyeSide::Left : algo::EyeSide::Right;
				es::EyeScene scene;
				scene.camera = camera;
				scene.side = side;
				scene.eyeball_centre_mm =
					algo::add(algo::rotate(rotation, es::model_eyeball_centre(side)), t);
				scene.iris_radius_mm = iris_radius;
				scene.pupil_radius_mm = 2.0;
				scene.gaze = algo::normalized(algo::sub(target, scene.eyeball_centre_mm));
				true_gaze[eye] = scene.gaze;
				// The iris-disc centre the renderer draws (algo/eyeball.h).
				true_centre[eye] = es::project(
					camera, algo::add(scene.eyeball_centre_mm,
							  algo::scale(scene.gaze,
								      std::sqrt(scene.eyeball_radius_mm *
										scene.eyeball_radius_mm -
										iris_radius * iris_radius))));
				double yaw, pitch;
				es::gaze_angles(algo::rotate_transposed(rotation, scene.gaze), yaw, pitch);
				const auto lids_head =
					es::model_eyelid_points(side, openness, 1.0, 0.7 * pitch);
				for (int i = 0; i < algo::kEyeLandmarkCount; ++i)
					scene.lids[i] = es::project(
						camera, algo::add(algo::rotate(rotation, lids_head[i]), t));
				scene.appearance = appearance;
				float x0 = 1e9f, y0 = 1e9f, x1 = -1e9f, y1 = -1e9f;
				for (const Point2f &p : scene.lids) {
					x0 = std::min(x0, p.x);
					y0 = std::min(y0, p.y);
					x1 = std::max(x1, p.x);
					y1 = std::max(y1, p.y);
				}
				const float margin = 0.8f * float(x1 - x0);
				const algo::RectI region{ long(x0 - margin), long(y0 - margin),
							  long(x1 + margin), long(y1 + margin) };
				es::MutableGrayView view{ frame.pixels.data(), frame.width, frame.height,
							  frame.width };
				if (es::render_eye_scene(scene, es::SkinMode::Render, view,
							 o.oracle_iris || o.compare_iris ? labels.data() : nullptr, kWidth,
							 region, error) < 0) {
					std::fprintf(stderr, "gazed-eval synthetic: %s\n", error.c_str());
					render_ok = false;
					break;
				}
				// Drawn in every run, so that each oracle sees the same scenes.
				const auto noisy = es::noisy_landmarks(scene.lids, side,
								       es::LandmarkNoise{}, rng);
				for (int i = 0; i < algo::kEyeLandmarkCount; ++i)
					result.landmarks[(eye ? 42 : 36) + i] =
						o.oracle_landmarks ? scene.lids[i] : noisy[i];
			}
			if (!render_ok)
				return 1;
			if (!es::apply_camera_effects(frame, appearance, rng.next(), error)) {
				std::fprintf(stderr, "gazed-eval synthetic: %s\n", error.c_str());
				return 1;
			}
			const algo::CameraIntrinsics intrinsics{ camera.focal_px, camera.cx, camera.cy };
			if (!o.manual()) {
				stage->process(frame.view(), *mean_identity, result);
			} else {
				// The closed decision as EyeStage::process() makes it: forest,
				// lids and both eyes' iris areas.
				std::array<float, 2> open{}, forest_open{}, ear{}, area{ -1.0f, -1.0f };
				for (int eye = 0; eye < 2; ++eye) {
					const algo::EyeSide side = eye ? algo::EyeSide::Left : algo::EyeSide::Right;
					std::array<Point2f, algo::kEyeLandmarkCount> points;
					for (int i = 0; i < algo::kEyeLandmarkCount; ++i)
						points[i] = result.landmarks[(eye ? 42 : 36) + i];
					forest_open[eye] = models->close.open_probability(frame.view(), points, side);
					ear[eye] = algo::eye_aspect_ratio(points);
					algo::EyeObservation &ob = (*oracle_obs)[eye];
					ob.valid = ob.pupil_valid = false;
					if (!observer->prepare(frame.view(), points, side, ob))
						continue;
					const auto fill_labels = [&](algo::EyeObservation &target) {
						for (int y = 0; y < target.roi_height; ++y) {
							for (int x = 0; x < target.roi_width; ++x) {
								const Point2f p = algo::eye_roi_to_image(target, { float(x), float(y) });
								const long ix = std::lround(p.x), iy = std::lround(p.y);
								const bool iris = ix >= 0 && iy >= 0 && ix < kWidth &&
										  iy < kHeight &&
										  labels[std::size_t(iy) * kWidth + ix];
								target.iris_probability_q16[y * target.roi_width + x] =
									iris && target.eye_mask[y * target.roi_width + x] ? 65535 : 0;
							}
						}
					};
					if (!o.oracle_iris)
						observer->classify(ob);
					else
						fill_labels(ob);
					if (o.compare_iris && !o.oracle_iris) {
						algo::EyeObservation &lb = *label_obs;
						lb = ob;
						fill_labels(lb);
						Compare &c = compare[eye];
						double dx = 0, dy = 0;
						const auto label = [&](int x, int y) {
							return lb.iris_probability_q16[y * lb.roi_width + x] / 65535.0;
						};
						if (iris_training::map_centroid_offset(ob, label, dx, dy)) {
							c.map_dx.push_back(dx);
							c.map_dy.push_back(dy);
							observer->find_pupil(lb);
							observer->find_pupil(ob);
							if (lb.pupil_valid && ob.pupil_valid) {
								c.ms_dx.push_back(ob.pupil_mean_shift.x - true_centre[eye].x);
								c.ms_dy.push_back(ob.pupil_mean_shift.y - true_centre[eye].y);
								c.oracle_dx.push_back(lb.pupil_mean_shift.x - true_centre[eye].x);
								c.oracle_dy.push_back(lb.pupil_mean_shift.y - true_centre[eye].y);
							}
						}
					}
					observer->find_pupil(ob);
					if (o.oracle_pupil && ob.pupil_valid)
						ob.pupil = ob.pupil_mean_shift = true_centre[eye];
					observer->find_edges(ob);
					area[eye] = algo::iris_area(ob, points);
				}
				const auto openness =
					algo::EyeOpennessFusion::update_both(fusion, forest_open, ear, area);
				open = { openness[0].open, openness[1].open };
				const std::int64_t t0 = now_ns();
				stage->process_observations({ &(*oracle_obs)[0], &(*oracle_obs)[1] }, open,
							    neutral, intrinsics, result);
				gaze_ns += double(now_ns() - t0);
				++gaze_calls;
				if (o.oracle_iris || o.compare_iris)
					std::fill(labels.begin(), labels.end(), 0);
			}

			if (std::getenv("GAZED_EVAL_DEBUG") && f == 0)
				es::write_pgm(std::string(std::getenv("GAZED_EVAL_DEBUG")) + ".pgm",
					      frame.view(), error);
			if (std::getenv("GAZED_EVAL_DEBUG") && f < 5)
				for (int eye = 0; eye < 2; ++eye) {
					const algo::EyeObservation &ob =
						o.manual() ? (*oracle_obs)[eye] : stage->observation(eye);
					int mask = 0, maxp = 0, sil = 0;
					for (int k = 0; k < ob.roi_width * ob.roi_height; ++k) {
						mask += ob.eye_mask[k];
						sil += ob.silhouette[k];
						maxp = std::max<int>(maxp, ob.iris_probability_q16[k]);
					}
					std::printf("debug mask %d sil %d max prob %.3f\n", mask, sil, maxp / 65536.0);
					std::printf("debug f%d eye%d: valid %d pupil %d (%.1f %.1f) edges %d roi %dx%d scale %.2f; "
						    "result valid %d open %.2f gaze (%.3f %.3f %.3f)\n",
						    f, eye, ob.valid, ob.pupil_valid, ob.pupil.x, ob.pupil.y,
						    ob.edge_count, ob.roi_width, ob.roi_height, ob.roi_scale,
						    result.eyes[eye].valid, result.eyes[eye].open,
						    result.eyes[eye].gaze[0], result.eyes[eye].gaze[1],
						    result.eyes[eye].gaze[2]);
				}
			const bool closed = openness < es::kClosedOpenness;
			truth_closed.push_back(closed);
			detected_closed.push_back(result.eyes[0].closed && result.eyes[1].closed);
			for (int eye = 0; eye < 2; ++eye) {
				const bool c = result.eyes[eye].closed;
				eye_tp += c && closed;
				eye_fp += c && !closed;
				eye_fn += !c && closed;
			}
			const bool steady = openness == 1.0 && fixation_age >= 5 && blink_frame < 0;
			if (openness >= 0.5) {
				++open_frames;
				if (!result.gaze.valid) {
					++no_gaze;
				} else {
					const Point3d dir{ result.gaze.dir[0], result.gaze.dir[1],
							   result.gaze.dir[2] };
					const Point3d truth = algo::normalized(algo::add(true_gaze[0], true_gaze[1]));
					errors.push_back(angle_deg(dir, truth));
					signed_angles(dir, truth, bias_yaw, bias_pitch);
					if (steady)
						fixation_dirs.push_back(dir);
				}
				for (int eye = 0; eye < 2; ++eye) {
					EyeFigures &e = per_eye[eye];
					const algo::EyeResult &r = result.eyes[eye];
					e.closed += r.closed;
					e.held += r.held;
					e.outlier += r.outlier;
					if (r.valid) {
						const Point3d dir{ r.gaze[0], r.gaze[1], r.gaze[2] };
						e.errors.push_back(angle_deg(dir, true_gaze[eye]));
						signed_angles(dir, true_gaze[eye], e.yaw, e.pitch);
						if (steady)
							e.fixation_dirs.push_back(dir);
					}
					const algo::EyeObservation &ob =
						o.manual() ? (*oracle_obs)[eye] : stage->observation(eye);
					if (!ob.valid || !ob.pupil_valid)
						continue;
					const double dx = ob.pupil_mean_shift.x - true_centre[eye].x;
					const double dy = ob.pupil_mean_shift.y - true_centre[eye].y;
					e.centre_px.push_back(std::hypot(dx, dy));
					e.refined_px.push_back(std::hypot(ob.pupil.x - true_centre[eye].x,
									  ob.pupil.y - true_centre[eye].y));
					e.dx += dx;
					e.dy += dy;
					// The centre term's start: the mean-shift centre on the
					// eyeball of this frame's radius, before the MAP.
					const algo::Eyeball ball = algo::eyeball_in_camera(
						result.head,
						algo::eyeball_centre_head(neutral, eye ? algo::EyeSide::Left
										       : algo::EyeSide::Right),
						result.gaze.iris_radius_mm);
					double phi, theta;
					if (algo::back_project_iris_centre(intrinsics, ball, ob.pupil_mean_shift,
									   phi, theta)) {
						const Point3d raw = ball.direction_camera(phi, theta);
						e.raw_errors.push_back(angle_deg(raw, true_gaze[eye]));
						signed_angles(raw, true_gaze[eye], e.raw_yaw, e.raw_pitch);
					}
				}
			}
			calibrated_frames += result.gaze.calibrated;
		}
		flush_fixation();
		count_events(truth_closed, detected_closed, events);
		if (stage->calibrator().done()) {
			radius_error_sum += std::fabs(stage->calibrator().iris_radius_mm() - iris_radius);
			++radius_count;
		}
		std::printf("sequence %d: iris %.2f mm, calibrated %.2f mm, distance %.0f mm, "
			    "outliers %llu; %s iris, gaze error median %.2f deg\n",
			    s, iris_radius, stage->calibrator().iris_radius_mm(), distance,
			    (unsigned long long)stage->outliers(), es::iris_colour_name(appearance.iris_colour),
			    percentile(std::vector<double>(errors.begin() + first_error, errors.end()), 0.5));
	}

	const double median = percentile(errors, 0.5), p90 = percentile(errors, 0.9);
	double jitter = 0.0;
	for (double v : jitter_sq)
		jitter += v;
	jitter = jitter_sq.empty() ? 0.0 : std::sqrt(jitter / double(jitter_sq.size()));
	const double precision = events.detected_events ? double(events.detected_hits) / events.detected_events : 0.0;
	const double recall = events.true_events ? double(events.hits) / events.true_events : 0.0;
	const double f1 = precision + recall > 0 ? 2 * precision * recall / (precision + recall) : 0.0;
	const double eye_p = eye_tp + eye_fp ? double(eye_tp) / (eye_tp + eye_fp) : 0.0;
	const double eye_r = eye_tp + eye_fn ? double(eye_tp) / (eye_tp + eye_fn) : 0.0;
	std::printf("open frames %d, without a gaze %d; calibrated frames %d; iris radius error "
		    "%.2f mm mean over %d sequences\n",
		    open_frames, no_gaze, calibrated_frames,
		    radius_count ? radius_error_sum / radius_count : 0.0, radius_count);
	if (gaze_calls)
		std::printf("gaze stage (sections 6.1-6.4, both eyes, after observation): %.3f ms/frame\n",
			    gaze_ns / gaze_calls * 1e-6);
	std::printf("mean signed gaze error: yaw %+.2f deg, pitch %+.2f deg (> 0: right, down)\n",
		    errors.empty() ? 0.0 : bias_yaw / double(errors.size()),
		    errors.empty() ? 0.0 : bias_pitch / double(errors.size()));
	std::printf("eyeball centre: tracker's convention against the renderer's, largest difference "
		    "%.4f mm\n",
		    centre_mismatch_mm);
	for (int eye = 0; eye < 2; ++eye) {
		const EyeFigures &e = per_eye[eye];
		double jsq = 0.0;
		for (double v : e.jitter_sq)
			jsq += v;
		const double n = std::max<double>(1.0, double(e.errors.size()));
		const double n_raw = std::max<double>(1.0, double(e.raw_errors.size()));
		const double n_px = std::max<double>(1.0, double(e.centre_px.size()));
		std::printf("%s eye: gaze error median %.2f deg, p90 %.2f, jitter %.2f deg RMS, signed yaw "
			    "%+.2f pitch %+.2f; back-projected mean-shift centre median %.2f deg, signed "
			    "yaw %+.2f pitch %+.2f; mean-shift centre to the true iris centre median "
			    "%.2f px, mean dx %+.2f dy %+.2f px (observed pupil %.2f px); on open frames "
			    "closed %d, held %d, outlier %d\n",
			    eye ? "left" : "right", percentile(e.errors, 0.5), percentile(e.errors, 0.9),
			    e.jitter_sq.empty() ? 0.0 : std::sqrt(jsq / double(e.jitter_sq.size())),
			    e.yaw / n, e.pitch / n, percentile(e.raw_errors, 0.5), e.raw_yaw / n_raw,
			    e.raw_pitch / n_raw, percentile(e.centre_px, 0.5), e.dx / n_px, e.dy / n_px,
			    percentile(e.refined_px, 0.5), e.closed, e.held, e.outlier);
	}
	if (o.compare_iris)
		for (int eye = 0; eye < 2; ++eye) {
			const Compare &c = compare[eye];
			const auto mean = [](const std::vector<double> &v) {
				double sum = 0.0;
				for (double x : v)
					sum += x;
				return v.empty() ? 0.0 : sum / double(v.size());
			};
			std::printf("%s eye, compare-iris: classifier map centroid - label centroid (in o_eye, image px) "
				    "over %zu eyes: mean dx %+.3f dy %+.3f, median dx %+.3f dy %+.3f; mean-shift "
				    "centre - true centre over %zu eyes: classifier mean dx %+.3f dy %+.3f median dx "
				    "%+.3f dy %+.3f, labels mean dx %+.3f dy %+.3f median dx %+.3f dy %+.3f\n",
				    eye ? "left" : "right", c.map_dx.size(), mean(c.map_dx), mean(c.map_dy),
				    percentile(c.map_dx, 0.5), percentile(c.map_dy, 0.5), c.ms_dx.size(), mean(c.ms_dx),
				    mean(c.ms_dy), percentile(c.ms_dx, 0.5), percentile(c.ms_dy, 0.5),
				    mean(c.oracle_dx), mean(c.oracle_dy), percentile(c.oracle_dx, 0.5),
				    percentile(c.oracle_dy, 0.5));
		}
	std::printf("blink events: %d true, %d detected, %d hit; per-eye closed frames: precision "
		    "%.3f recall %.3f\n",
		    events.true_events, events.detected_events, events.hits, eye_p, eye_r);
	std::printf("synthetic: %d sequences x %d frames, gaze error median %.2f deg, p90 %.2f deg "
		    "(goal median <= 3), jitter %.2f deg RMS (goal <= 0.5), blink precision %.3f "
		    "recall %.3f F1 %.3f (goal >= 0.98)\n",
		    o.sequences, o.frames, median, p90, jitter, precision, recall, f1);
	return 0;
}

} // namespace

GAZED_EVAL_SUBCOMMAND("synthetic", "[--sequences N] [--frames N] [--focal PX] [--oracle-iris] "
		      "[--oracle-landmarks] [--oracle-pupil] [--oracle-radius] [--compare-iris] "
		      "[--no-failure-handling] [--corner-anchor SHARE] "
		      "[--centre-only|--edge-only]: gaze error, jitter, blinks on synthetic sequences",
		      run);

} // namespace gazed::eval
