#include "algo/gaze_tracker.h"

#include <algorithm>
#include <cmath>

#include "algo/splitmix.h"

namespace gazed::algo {

namespace {

// Standard normal pairs by Box-Muller from splitmix64 (fully specified).
struct Normal {
	SplitMix64 rng;
	bool has_spare = false;
	double spare = 0.0;

	double next()
	{
		if (has_spare) {
			has_spare = false;
			return spare;
		}
		double u1 = rng.uniform();
		while (u1 <= 1e-300)
			u1 = rng.uniform();
		const double u2 = rng.uniform();
		const double r = std::sqrt(-2.0 * std::log(u1));
		spare = r * std::sin(2.0 * M_PI * u2);
		has_spare = true;
		return r * std::cos(2.0 * M_PI * u2);
	}
};

Point3d cross(const Point3d &a, const Point3d &b)
{
	return { a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x };
}

// Bilinear lookup of the edge distance transform at ROI coordinates; false
// outside the ROI or outside the eye mask (under the eyelids).
bool visible_distance(const EyeObservation &obs, float x, float y, float &distance)
{
	if (!(x >= 0.0f && y >= 0.0f && x <= obs.roi_width - 1.0f && y <= obs.roi_height - 1.0f))
		return false;
	const int w = obs.roi_width;
	const int xi = std::min(static_cast<int>(x), std::max(0, w - 2));
	const int yi = std::min(static_cast<int>(y), std::max(0, obs.roi_height - 2));
	const int nx = std::lround(x), ny = std::lround(y);
	if (!obs.eye_mask[ny * w + nx])
		return false;
	const float fx = std::clamp(x - xi, 0.0f, 1.0f), fy = std::clamp(y - yi, 0.0f, 1.0f);
	const int x1 = std::min(xi + 1, w - 1), y1 = std::min(yi + 1, obs.roi_height - 1);
	const float *dt = obs.edge_distance.data();
	const float top = dt[yi * w + xi] * (1.0f - fx) + dt[yi * w + x1] * fx;
	const float bottom = dt[y1 * w + xi] * (1.0f - fx) + dt[y1 * w + x1] * fx;
	distance = top * (1.0f - fy) + bottom * fy;
	return true;
}

} // namespace

void finish_gaze_estimate(const CameraIntrinsics &camera, const Eyeball &eyeball, double phi,
			  double theta, GazeEstimate &estimate)
{
	estimate.phi = phi;
	estimate.theta = theta;
	estimate.direction = eyeball.direction_camera(phi, theta);
	// The reported pupil is the cornea-side point C + 12.5 d, where a person
	// (and the synthetic renderer's truth) puts the pupil centre.
	estimate.valid = project_point(
		camera, add(eyeball.centre, scale(estimate.direction, kEyeballRadiusMm)), estimate.pupil);
}

void GazeTracker::configure(const GazeTrackerConfig &config)
{
	config_ = config;
	config_.samples = std::clamp(config_.samples, 1, kMaxGazeSamples);
	for (int i = 0; i < kIrisContourPoints; ++i) {
		const double a = 2.0 * M_PI * i / kIrisContourPoints;
		cos_[i] = std::cos(a);
		sin_[i] = std::sin(a);
	}
	has_state_ = false;
}

void GazeTracker::set_state(double phi, double theta)
{
	phi_ = phi;
	theta_ = theta;
	has_state_ = true;
}

GazeEnergies GazeTracker::energies(const EyeObservation &obs, const CameraIntrinsics &camera,
				   const Eyeball &eyeball, double phi, double theta) const
{
	GazeEnergies e;
	const Point3d d = eyeball.direction_camera(phi, theta);
	const Point3d iris = add(eyeball.centre, scale(d, eyeball.iris_centre_distance()));
	Point2f pupil;
	if (!project_point(camera, iris, pupil)) {
		e.centre = e.edge = 1e3;
		return e;
	}
	const double r_px = std::max(0.25, config_.energy_unit * eyeball.iris_radius_mm *
						      camera.focal_px / iris.z);
	if (obs.pupil_valid) {
		const Point2f centre = observed_iris_centre(obs, config_.centre);
		const double dx = pupil.x - centre.x, dy = pupil.y - centre.y;
		e.centre = (dx * dx + dy * dy) / (r_px * r_px);
	}

	// The iris circle: in the plane perpendicular to d around the iris centre.
	const Point3d up{ 0.0, 1.0, 0.0 };
	Point3d u = cross(d, up);
	if (dot(u, u) < 1e-12)
		u = cross(d, Point3d{ 1.0, 0.0, 0.0 });
	u = scale(normalized(u), eyeball.iris_radius_mm);
	const Point3d v = scale(normalized(cross(d, u)), eyeball.iris_radius_mm);
	std::array<float, kIrisContourPoints> distances;
	int visible = 0;
	for (int i = 0; i < kIrisContourPoints; ++i) {
		const Point3d p = add(iris, add(scale(u, cos_[i]), scale(v, sin_[i])));
		Point2f pixel;
		if (!project_point(camera, p, pixel))
			continue;
		const Point2f roi = eye_image_to_roi(obs, pixel);
		float distance;
		if (visible_distance(obs, roi.x, roi.y, distance))
			distances[visible++] = distance / obs.roi_scale;
	}
	e.visible_points = visible;
	if (visible < 4) {
		e.edge = 1.0;    // the iris would be hidden: one iris radius, a penalty
		return e;
	}
	const int keep = std::max(1, static_cast<int>(std::ceil(config_.edge_alpha * visible)));
	std::nth_element(distances.begin(), distances.begin() + (keep - 1), distances.begin() + visible);
	double sum = 0.0;
	for (int i = 0; i < keep; ++i)
		sum += distances[i];
	e.edge = sum / keep / r_px;
	return e;
}

double GazeTracker::log_weight(const EyeObservation &obs, const CameraIntrinsics &camera,
			       const Eyeball &eyeball, double phi, double theta, bool use_edge,
			       bool dynamic) const
{
	const GazeEnergies e = energies(obs, camera, eyeball, phi, theta);
	double lw = 0.0;
	if (config_.use_centre && obs.pupil_valid)
		lw -= config_.w_centre * e.centre;
	if (use_edge)
		lw -= config_.w_edge * e.edge;
	if (dynamic) {
		const double dp = phi - phi_, dt = theta - theta_;
		lw -= (dp * dp + dt * dt) / (2.0 * config_.dynamic_sigma * config_.dynamic_sigma);
	}
	return lw;
}

bool GazeTracker::update(const EyeObservation &obs, const CameraIntrinsics &camera,
			 const Eyeball &eyeball, std::uint64_t seed, GazeEstimate &out)
{
	out = GazeEstimate{};
	const bool use_edge = config_.use_edge && obs.valid &&
			      obs.edge_count >= config_.min_edge_points;
	const bool use_centre = config_.use_centre && obs.pupil_valid;
	if (!obs.valid || (!use_centre && !use_edge))
		return false;

	// Where sampling starts: the back-projected mean-shift centre, else (edge
	// term only, no centre) the previous state or straight ahead.
	double phi_c = has_state_ ? phi_ : 0.0, theta_c = has_state_ ? theta_ : 0.0;
	if (obs.pupil_valid &&
	    !back_project_iris_centre(camera, eyeball, observed_iris_centre(obs, config_.centre), phi_c,
				      theta_c))
		return false;
	out.observed_phi = phi_c;
	out.observed_theta = theta_c;
	bool dynamic = false;
	if (config_.use_dynamic && has_state_) {
		const double dp = phi_c - phi_, dt = theta_c - theta_;
		dynamic = std::sqrt(dp * dp + dt * dt) < config_.dynamic_threshold;
	}

	Normal normal{ SplitMix64{ seed } };
	const int n = config_.samples;
	double best = -1e300;
	for (int i = 0; i < n; ++i) {
		sample_phi_[i] = phi_c + config_.sample_sd * normal.next();
		sample_theta_[i] = theta_c + config_.sample_sd * normal.next();
		weight_[i] = log_weight(obs, camera, eyeball, sample_phi_[i], sample_theta_[i],
					use_edge, dynamic);
		best = std::max(best, weight_[i]);
	}
	double total = 0.0;
	for (int i = 0; i < n; ++i) {
		weight_[i] = std::exp(weight_[i] - best);
		total += weight_[i];
	}

	// Round 2: systematic resampling of round 1, then a small perturbation.
	// Parents are taken in index order, so the new set can be written over the
	// old one only through a copy of the parents' coordinates.
	std::array<double, kMaxGazeSamples> parent_phi, parent_theta;
	{
		const double step = total / n;
		double target = step * normal.rng.uniform();
		double cumulative = weight_[0];
		int j = 0;
		for (int i = 0; i < n; ++i) {
			while (cumulative < target && j + 1 < n)
				cumulative += weight_[++j];
			parent_phi[i] = sample_phi_[j];
			parent_theta[i] = sample_theta_[j];
			target += step;
		}
	}
	best = -1e300;
	for (int i = 0; i < n; ++i) {
		sample_phi_[i] = parent_phi[i] + config_.refine_sd * normal.next();
		sample_theta_[i] = parent_theta[i] + config_.refine_sd * normal.next();
		weight_[i] = log_weight(obs, camera, eyeball, sample_phi_[i], sample_theta_[i],
					use_edge, dynamic);
		best = std::max(best, weight_[i]);
	}
	double sum_w = 0.0, sum_phi = 0.0, sum_theta = 0.0;
	for (int i = 0; i < n; ++i) {
		const double w = std::exp(weight_[i] - best);
		sum_w += w;
		sum_phi += w * sample_phi_[i];
		sum_theta += w * sample_theta_[i];
	}
	const double phi = sum_phi / sum_w, theta = sum_theta / sum_w;
	finish_gaze_estimate(camera, eyeball, phi, theta, out);
	out.observed_phi = phi_c;
	out.observed_theta = theta_c;
	out.fixation = dynamic;
	if (!out.valid)
		return false;
	set_state(phi, theta);
	return true;
}

bool GazeTracker::held(const CameraIntrinsics &camera, const Eyeball &eyeball,
		       GazeEstimate &out) const
{
	out = GazeEstimate{};
	if (!has_state_)
		return false;
	finish_gaze_estimate(camera, eyeball, phi_, theta_, out);
	return out.valid;
}

} // namespace gazed::algo
