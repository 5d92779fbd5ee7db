#include "algo/eyeball.h"

#include <algorithm>
#include <cmath>

namespace gazed::algo {

Point3d normalized(const Point3d &a)
{
	const double n = std::sqrt(dot(a, a));
	return n > 0.0 ? scale(a, 1.0 / n) : Point3d{ 0.0, 0.0, 0.0 };
}

Point3d rotate(const std::array<double, 9> &r, const Point3d &a)
{
	return { r[0] * a.x + r[1] * a.y + r[2] * a.z, r[3] * a.x + r[4] * a.y + r[5] * a.z,
		 r[6] * a.x + r[7] * a.y + r[8] * a.z };
}

Point3d rotate_transposed(const std::array<double, 9> &r, const Point3d &a)
{
	return { r[0] * a.x + r[3] * a.y + r[6] * a.z, r[1] * a.x + r[4] * a.y + r[7] * a.z,
		 r[2] * a.x + r[5] * a.y + r[8] * a.z };
}

Point3d gaze_direction_head(double phi, double theta)
{
	const double ct = std::cos(theta);
	return { std::sin(phi) * ct, std::sin(theta), -std::cos(phi) * ct };
}

void gaze_angles_head(const Point3d &d, double &phi, double &theta)
{
	const Point3d u = normalized(d);
	phi = std::atan2(u.x, -u.z);
	theta = std::asin(std::clamp(u.y, -1.0, 1.0));
}

bool project_point(const CameraIntrinsics &camera, const Point3d &p, Point2f &pixel)
{
	if (!(p.z > 1e-6))
		return false;
	pixel.x = static_cast<float>(camera.focal_px * p.x / p.z + camera.cx);
	pixel.y = static_cast<float>(camera.focal_px * p.y / p.z + camera.cy);
	return true;
}

double Eyeball::iris_centre_distance() const
{
	const double r = std::clamp(iris_radius_mm, 0.0, kEyeballRadiusMm - 1.0);
	return std::sqrt(kEyeballRadiusMm * kEyeballRadiusMm - r * r);
}

Point3d Eyeball::direction_camera(double phi, double theta) const
{
	return rotate(rotation, gaze_direction_head(phi, theta));
}

Point3d Eyeball::iris_centre(double phi, double theta) const
{
	return add(centre, scale(direction_camera(phi, theta), iris_centre_distance()));
}

Point3d eyeball_centre_head(const ModelShape &neutral, EyeSide side)
{
	const int first = side == EyeSide::Right ? kRightEyeFirstLandmark : kLeftEyeFirstLandmark;
	Point3d mean;
	for (int i = first; i < first + kEyeLandmarkCount; ++i)
		mean = add(mean, neutral[i]);
	mean = scale(mean, 1.0 / kEyeLandmarkCount);
	mean.z += kEyeballDepthOffsetMm;
	return mean;
}

Point3d head_point_in_camera(const HeadPose &head, const Point3d &point_head)
{
	return add(rotate(head.rotation, point_head), Point3d{ head.t_mm[0], head.t_mm[1], head.t_mm[2] });
}

Eyeball eyeball_in_camera(const HeadPose &head, const Point3d &centre_head, double iris_radius_mm)
{
	Eyeball eye;
	eye.rotation = head.rotation;
	eye.centre = head_point_in_camera(head, centre_head);
	eye.iris_radius_mm = iris_radius_mm;
	return eye;
}

bool back_project_iris_centre(const CameraIntrinsics &camera, const Eyeball &eyeball,
			      Point2f pixel, double &phi, double &theta)
{
	if (!(camera.focal_px > 0.0))
		return false;
	const Point3d ray = normalized(Point3d{ (pixel.x - camera.cx) / camera.focal_px,
						(pixel.y - camera.cy) / camera.focal_px, 1.0 });
	const Point3d &c = eyeball.centre;
	const double radius = eyeball.iris_centre_distance();
	const double along = dot(ray, c);
	const double miss2 = dot(c, c) - along * along;     // squared ray-to-centre distance
	Point3d hit;
	if (miss2 <= radius * radius)
		hit = scale(ray, along - std::sqrt(radius * radius - miss2));
	else
		hit = add(c, scale(normalized(sub(scale(ray, along), c)), radius));
	const Point3d d_head = rotate_transposed(eyeball.rotation, normalized(sub(hit, c)));
	gaze_angles_head(d_head, phi, theta);
	return true;
}

double viewing_angle(const Eyeball &eyeball, double phi, double theta)
{
	const Point3d d = eyeball.direction_camera(phi, theta);
	const Point3d to_camera = normalized(scale(eyeball.iris_centre(phi, theta), -1.0));
	return std::acos(std::clamp(dot(d, to_camera), -1.0, 1.0));
}

namespace {

constexpr int kHoughCentres = 17;   // per axis, over +-0.5 expected radius
constexpr int kHoughRadii = 45;     // over 0.5 .. 1.6 expected radius
constexpr int kArcBins = 36;

} // namespace

IrisMeasurement measure_iris_radius(const EyeObservation &obs, const CameraIntrinsics &camera,
				    const Eyeball &eyeball, double phi, double theta,
				    const IrisCalibrationConfig &config)
{
	IrisMeasurement m;
	if (!obs.valid || obs.edge_count < config.min_inliers || !(camera.focal_px > 0.0)) {
		m.rejected = "too few edge points";
		return m;
	}
	const Point3d iris = eyeball.iris_centre(phi, theta);
	Point2f c0;
	if (!project_point(camera, iris, c0)) {
		m.rejected = "behind the camera";
		return m;
	}
	if (obs.pupil_valid)
		c0 = obs.pupil_mean_shift;
	const double gamma = viewing_angle(eyeball, phi, theta);
	m.gamma_deg = gamma * 180.0 / M_PI;
	if (m.gamma_deg > config.max_gamma_deg) {
		m.rejected = "looking too far from the camera";
		return m;
	}
	const double expected_px = kPopulationIrisRadiusMm * camera.focal_px / iris.z;
	if (!(expected_px >= 2.0)) {
		m.rejected = "iris too small in the image";
		return m;
	}

	// The minor axis of the projected iris lies along the projected gaze.
	double ax = 0.0, ay = 0.0, stretch = 1.0;
	if (config.correct_foreshortening) {
		Point2f tip;
		const Point3d d = eyeball.direction_camera(phi, theta);
		if (project_point(camera, add(iris, d), tip)) {
			Point2f base;
			project_point(camera, iris, base);
			ax = tip.x - base.x;
			ay = tip.y - base.y;
			const double n = std::hypot(ax, ay);
			if (n > 1e-9) {
				ax /= n;
				ay /= n;
				stretch = 1.0 / std::max(std::cos(gamma), 0.5);
			} else {
				ax = ay = 0.0;
			}
		}
	}

	// Rectified edge points around c0.
	const int n = std::min(obs.edge_count, kMaxIrisEdgePoints);
	std::array<Point2f, kMaxIrisEdgePoints> points;
	for (int i = 0; i < n; ++i) {
		const Point2f p = eye_roi_to_image(obs, obs.edges[i]);
		double qx = p.x - c0.x, qy = p.y - c0.y;
		const double along = qx * ax + qy * ay;
		qx += ax * along * (stretch - 1.0);
		qy += ay * along * (stretch - 1.0);
		points[i] = { static_cast<float>(qx), static_cast<float>(qy) };
	}

	const double centre_step = expected_px / (kHoughCentres - 1);
	const double r_min = 0.5 * expected_px, r_max = 1.6 * expected_px;
	const double r_step = (r_max - r_min) / (kHoughRadii - 1);
	std::array<float, kHoughRadii> votes;
	double best_score = -1.0, best_cx = 0.0, best_cy = 0.0, best_r = expected_px;
	for (int j = 0; j < kHoughCentres; ++j) {
		const double cy = (j - (kHoughCentres - 1) / 2) * centre_step;
		for (int i = 0; i < kHoughCentres; ++i) {
			const double cx = (i - (kHoughCentres - 1) / 2) * centre_step;
			votes.fill(0.0f);
			for (int k = 0; k < n; ++k) {
				const double r = std::hypot(points[k].x - cx, points[k].y - cy);
				const double b = (r - r_min) / r_step;
				if (b < 0.0 || b >= kHoughRadii - 1)
					continue;
				const int lo = static_cast<int>(b);
				const float w = static_cast<float>(b - lo);
				votes[lo] += 1.0f - w;
				votes[lo + 1] += w;
			}
			for (int b = 1; b + 1 < kHoughRadii; ++b) {
				const double score = 0.25 * votes[b - 1] + 0.5 * votes[b] + 0.25 * votes[b + 1];
				if (score > best_score) {
					best_score = score;
					best_cx = cx;
					best_cy = cy;
					best_r = r_min + b * r_step;
				}
			}
		}
	}

	// Refine the radius on the inliers of the best circle; measure their arc.
	const double band = std::max(0.6, 0.08 * best_r);
	double sum = 0.0;
	int inliers = 0;
	std::array<bool, kArcBins> arc{};
	for (int k = 0; k < n; ++k) {
		const double dx = points[k].x - best_cx, dy = points[k].y - best_cy;
		const double r = std::hypot(dx, dy);
		if (std::fabs(r - best_r) > band)
			continue;
		sum += r;
		++inliers;
		const double a = std::atan2(dy, dx) + M_PI;
		arc[std::min(kArcBins - 1, static_cast<int>(a / (2.0 * M_PI) * kArcBins))] = true;
	}
	m.inliers = inliers;
	m.arc_deg = 360.0 / kArcBins * static_cast<double>(std::count(arc.begin(), arc.end(), true));
	if (inliers < config.min_inliers) {
		m.rejected = "too few inliers on the fitted circle";
		return m;
	}
	if (m.arc_deg < config.min_arc_deg) {
		m.rejected = "the fitted circle's inliers cover too little arc";
		return m;
	}
	m.radius_px = sum / inliers;
	m.radius_mm = m.radius_px * iris.z / camera.focal_px;
	m.valid = true;
	return m;
}

void IrisCalibrator::configure(const IrisCalibrationConfig &config)
{
	config_ = config;
	reset();
}

void IrisCalibrator::reset()
{
	count_ = 0;
	frames_ = 0;
	done_ = false;
	radius_ = kPopulationIrisRadiusMm;
}

void IrisCalibrator::add_frame(const IrisMeasurement &right, const IrisMeasurement &left)
{
	if (done_ || (!right.valid && !left.valid))
		return;
	for (const IrisMeasurement *m : { &right, &left })
		if (m->valid && count_ < kMaxSamples)
			samples_[count_++] = m->radius_mm;
	if (++frames_ >= std::max(1, config_.frames))
		finish();
}

void IrisCalibrator::set_radius(double radius_mm)
{
	radius_ = std::clamp(radius_mm, kMinIrisRadiusMm, kMaxIrisRadiusMm);
	done_ = true;
}

void IrisCalibrator::finish()
{
	std::array<double, kMaxSamples> sorted = samples_;
	std::sort(sorted.begin(), sorted.begin() + count_);
	const double median = count_ % 2 ? sorted[count_ / 2]
					 : 0.5 * (sorted[count_ / 2 - 1] + sorted[count_ / 2]);
	double sum = 0.0;
	int kept = 0;
	for (int i = 0; i < count_; ++i) {
		if (std::fabs(sorted[i] - median) <= config_.trim_fraction * median) {
			sum += sorted[i];
			++kept;
		}
	}
	radius_ = std::clamp(kept ? sum / kept : median, kMinIrisRadiusMm, kMaxIrisRadiusMm);
	done_ = true;
}

} // namespace gazed::algo
