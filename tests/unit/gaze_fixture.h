// Geometric test fixtures for the gaze stage: an EyeObservation made from a
// known eyeball, gaze and iris radius by projecting the iris circle,
// rasterising its edge inside an elliptic eyelid opening and computing the
// edge distance transform by brute force. No renderer, no classifier: what
// the gaze stage gets when the observation stage is exact (plus the noise a
// test asks for).
#pragma once

#include <algorithm>
#include <cmath>
#include <memory>

#include "algo/eyeball.h"
#include "algo/face_model.h"
#include "algo/splitmix.h"

namespace gazed::test {

struct GazeScene {
	algo::CameraIntrinsics camera{ 600.0, 320.0, 240.0 };
	algo::HeadPose head;
	double iris_radius_mm = 6.0;

	GazeScene(double yaw_rad = 0.0, double distance_mm = 600.0)
	{
		head.valid = true;
		head.focal_px = camera.focal_px;
		// camera_from_head = Ry(-yaw): yaw > 0 turns the face to the image's right.
		const double c = std::cos(-yaw_rad), s = std::sin(-yaw_rad);
		head.rotation = { c, 0.0, s, 0.0, 1.0, 0.0, -s, 0.0, c };
		head.t_mm = { 0.0, 0.0, distance_mm };
	}

	algo::Eyeball eyeball(algo::EyeSide side, double model_iris_radius) const
	{
		return algo::eyeball_in_camera(head,
					       algo::eyeball_centre_head(algo::face_mean_shape(), side),
					       model_iris_radius);
	}
};

struct ObservationNoise {
	double pupil_sd_px = 0.0;       // mean-shift centre noise, image px
	int spurious_edges = 0;         // random edge pixels inside the eye mask
	bool drop_edges = false;        // no edges at all (edge term off)
	double lid_half_height_mm = 5.0; // eyelid opening around the eyeball's axis
	double lid_half_width_mm = 14.0;
};

inline double gaussian(algo::SplitMix64 &rng)
{
	double u1 = rng.uniform();
	while (u1 <= 1e-300)
		u1 = rng.uniform();
	return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * M_PI * rng.uniform());
}

// obs gets the eye seen with gaze (phi, theta) and the scene's true iris
// radius. Eyelids: an ellipse in the image around the projection of the
// point 12.5 mm in front of the eyeball centre along the face's axis.
inline void make_observation(const GazeScene &scene, algo::EyeSide side, double phi, double theta,
			     const ObservationNoise &noise, algo::SplitMix64 &rng,
			     algo::EyeObservation &obs)
{
	using namespace algo;
	const Eyeball truth = scene.eyeball(side, scene.iris_radius_mm);
	const Point3d front = add(truth.centre, scale(truth.direction_camera(0.0, 0.0),
						      kEyeballRadiusMm));
	Point2f lid_centre;
	project_point(scene.camera, front, lid_centre);
	const double px_per_mm = scene.camera.focal_px / front.z;
	const double lid_a = noise.lid_half_width_mm * px_per_mm;
	const double lid_b = noise.lid_half_height_mm * px_per_mm;

	obs = EyeObservation{};
	obs.valid = true;
	obs.roi_width = kMaxEyeRoiWidth;
	obs.roi_height = kMaxEyeRoiHeight;
	obs.roi_scale = static_cast<float>(kMaxEyeRoiWidth / (2.4 * lid_a));
	obs.roi_origin = { static_cast<float>(lid_centre.x - 0.5 * kMaxEyeRoiWidth / obs.roi_scale),
			   static_cast<float>(lid_centre.y - 0.5 * kMaxEyeRoiHeight / obs.roi_scale) };
	const int w = obs.roi_width, h = obs.roi_height;
	const auto inside_lids = [&](Point2f image, double shrink) {
		const double dx = (image.x - lid_centre.x) / (lid_a - shrink);
		const double dy = (image.y - lid_centre.y) / (lid_b - shrink);
		return dx * dx + dy * dy <= 1.0;
	};
	for (int y = 0; y < h; ++y)
		for (int x = 0; x < w; ++x)
			obs.eye_mask[y * w + x] = inside_lids(eye_roi_to_image(obs, { float(x), float(y) }), 0.0);

	// The iris circle, densely sampled, rasterised in the ROI.
	auto edge_map = std::make_unique<std::array<std::uint8_t, kMaxEyeRoiPixels>>();
	edge_map->fill(0);
	const Point3d d = truth.direction_camera(phi, theta);
	const Point3d iris = truth.iris_centre(phi, theta);
	Point3d u{ d.z, 0.0, -d.x };    // d x (0, 1, 0)
	u = scale(normalized(u), scene.iris_radius_mm);
	const Point3d v = scale(normalized(Point3d{ d.y * u.z - d.z * u.y, d.z * u.x - d.x * u.z,
						    d.x * u.y - d.y * u.x }),
				scene.iris_radius_mm);
	if (!noise.drop_edges) {
		for (int i = 0; i < 1440; ++i) {
			const double a = 2.0 * M_PI * i / 1440.0;
			Point2f p;
			if (!project_point(scene.camera,
					   add(iris, add(scale(u, std::cos(a)), scale(v, std::sin(a)))), p))
				continue;
			if (!inside_lids(p, 1.0))
				continue;
			const Point2f r = eye_image_to_roi(obs, p);
			const int x = std::lround(r.x), y = std::lround(r.y);
			if (x >= 0 && y >= 0 && x < w && y < h)
				(*edge_map)[y * w + x] = 1;
		}
		for (int k = 0; k < noise.spurious_edges; ++k) {
			const int x = rng.in(0, w - 1), y = rng.in(0, h - 1);
			if (obs.eye_mask[y * w + x])
				(*edge_map)[y * w + x] = 1;
		}
	}
	for (int y = 0; y < h && obs.edge_count < kMaxIrisEdgePoints; ++y)
		for (int x = 0; x < w && obs.edge_count < kMaxIrisEdgePoints; ++x)
			if ((*edge_map)[y * w + x])
				obs.edges[obs.edge_count++] = { float(x), float(y) };
	for (int y = 0; y < h; ++y) {
		for (int x = 0; x < w; ++x) {
			float best = float(w + h);
			for (int k = 0; k < obs.edge_count; ++k)
				best = std::min(best, std::hypot(obs.edges[k].x - x, obs.edges[k].y - y));
			obs.edge_distance[y * w + x] = best;
		}
	}

	Point2f pupil;
	project_point(scene.camera, iris, pupil);
	obs.pupil_valid = true;
	obs.pupil = { static_cast<float>(pupil.x + noise.pupil_sd_px * gaussian(rng)),
		      static_cast<float>(pupil.y + noise.pupil_sd_px * gaussian(rng)) };
	obs.pupil_mean_shift = obs.pupil;  // what the gaze tracker reads
	obs.eye_height_px = static_cast<float>(2.0 * lid_b);
}

inline double angle_deg(const algo::Point3d &a, const algo::Point3d &b)
{
	const double c = algo::dot(algo::normalized(a), algo::normalized(b));
	return std::acos(std::clamp(c, -1.0, 1.0)) * 180.0 / M_PI;
}

} // namespace gazed::test
