// The eyeball model and its calibration (Wang et al. 2016, section 6.1-6.2).
//
// Geometry (all mm, camera coordinates x right, y down, z forward unless said):
//   - the eyeball is a sphere of radius kEyeballRadiusMm (12.5) rigidly
//     attached to the head. Its centre, in the head frame of
//     algo/face_model.h, is the mean of the eye's six eyelid landmarks of the
//     identity-fitted neutral model (no expression, so a blink does not move
//     it) plus 12.5 mm along the head's depth axis (+z, into the head).
//   - the gaze (optical axis) is a unit vector d. Its head-frame spherical
//     coordinates (phi, theta):
//         d_head = (sin phi cos theta, sin theta, -cos phi cos theta)
//     phi > 0 turns the eye towards the head's +x (the subject's left, the
//     image's right for a face looking into the camera), theta > 0 looks
//     down. (0, 0) looks straight out of the face; for a frontal face that is
//     d_camera = (0, 0, -1), into the camera.
//   - the iris is a circle of radius r_iris (calibrated; population value
//     kPopulationIrisRadiusMm = 6 until then) in the plane perpendicular to d
//     where that plane cuts the sphere: its centre is
//         C + sqrt(12.5^2 - r_iris^2) d     (10.97 mm for r_iris = 6).
//     The "pupil" everywhere in the eye stage is this iris-disc centre: it is
//     what the iris classifier's mean shift finds (the region the classifier
//     marks is the iris disc seen through the clear cornea), and back-
//     projecting onto the 12.5 mm sphere instead would put a 1.5 mm parallax
//     error (about 2.4 degrees at 20 degrees off-axis) into every estimate.
//
// Iris radius calibration (IrisCalibrator): one measurement per open eye per
// frame until calibration_frames frames (20) have given at least one; each is
// a circular Hough transform over the observed iris edge points, run after
// undoing the foreshortening that the current gaze implies, back-projected to
// mm at the iris-disc depth. Robustness where the user does not look into the
// camera in those frames:
//   1. foreshortening: an iris turned by gamma from the viewing ray projects
//      as an ellipse whose minor axis (along the projected gaze) is cos(gamma)
//      times the radius; a circle fit there underestimates the radius (by 6 %
//      at 20 degrees, 13 % at 30). The edge points are stretched by
//      1 / cos(gamma) along that axis before the Hough vote, with gamma from
//      the back-projected mean-shift centre (which does not depend on the
//      iris radius), and frames with gamma > 35 degrees are not used.
//   2. eyelid occlusion and stray edges: the Hough vote takes partial arcs;
//      a fit with fewer than 12 inlier edge points, or whose inliers cover
//      less than 100 degrees of arc, is refused.
//   3. the final radius is a robust average: the mean of the per-frame radii
//      (both eyes) within 12 % of their median, clamped to 4.5 .. 7.5 mm.
// Until then the population radius is used and results say "uncalibrated".
//
// Allocation: none (fixed-size arrays). configure() takes no allocation.
#pragma once

#include <array>
#include <cstdint>

#include "algo/eye_types.h"
#include "algo/face_model.h"
#include "algo/frame_result.h"

namespace gazed::algo {

inline constexpr double kEyeballRadiusMm = 12.5;
inline constexpr double kEyeballDepthOffsetMm = 12.5;
inline constexpr double kPopulationIrisRadiusMm = 6.0;
inline constexpr double kMinIrisRadiusMm = 4.5;
inline constexpr double kMaxIrisRadiusMm = 7.5;

struct CameraIntrinsics {
	double focal_px = 0.0;
	double cx = 0.0;
	double cy = 0.0;
};

// Small vector helpers on Point3d (algo/face_model.h).
inline Point3d add(const Point3d &a, const Point3d &b) { return { a.x + b.x, a.y + b.y, a.z + b.z }; }
inline Point3d sub(const Point3d &a, const Point3d &b) { return { a.x - b.x, a.y - b.y, a.z - b.z }; }
inline Point3d scale(const Point3d &a, double s) { return { a.x * s, a.y * s, a.z * s }; }
inline double dot(const Point3d &a, const Point3d &b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
Point3d normalized(const Point3d &a);
// rotation row-major; rotate = R a, rotate_transposed = R^T a.
Point3d rotate(const std::array<double, 9> &r, const Point3d &a);
Point3d rotate_transposed(const std::array<double, 9> &r, const Point3d &a);

Point3d gaze_direction_head(double phi, double theta);
void gaze_angles_head(const Point3d &direction_head, double &phi, double &theta);

// Pinhole projection; false behind the camera.
bool project_point(const CameraIntrinsics &camera, const Point3d &p, Point2f &pixel);

// One eyeball in this frame.
struct Eyeball {
	Point3d centre;                         // camera mm
	std::array<double, 9> rotation{};       // camera_from_head
	double iris_radius_mm = kPopulationIrisRadiusMm;

	double iris_centre_distance() const;    // centre to iris-disc centre, mm
	Point3d direction_camera(double phi, double theta) const;
	Point3d iris_centre(double phi, double theta) const;
};

// Head-frame eyeball centre of one eye from a neutral face shape.
Point3d eyeball_centre_head(const ModelShape &neutral, EyeSide side);
// The eyeball in camera coordinates for the head pose of this frame.
Eyeball eyeball_in_camera(const HeadPose &head, const Point3d &centre_head, double iris_radius_mm);

// A head-frame point (model mm) in camera coordinates under head.
Point3d head_point_in_camera(const HeadPose &head, const Point3d &point_head);

// Back-projects an image point (the mean-shift centre) onto the sphere of the
// iris-disc centres (radius iris_centre_distance()), the nearer intersection
// with the viewing ray; a ray that misses takes the sphere point nearest to
// it (the eye's silhouette). Returns false for a degenerate camera.
bool back_project_iris_centre(const CameraIntrinsics &camera, const Eyeball &eyeball,
			      Point2f pixel, double &phi, double &theta);

// Angle between the gaze and the ray from the iris centre to the camera.
double viewing_angle(const Eyeball &eyeball, double phi, double theta);

struct IrisMeasurement {
	bool valid = false;
	double radius_mm = 0.0;
	double radius_px = 0.0;                 // after the foreshortening correction
	int inliers = 0;
	double arc_deg = 0.0;                   // angular coverage of the inliers
	double gamma_deg = 0.0;                 // viewing angle used
	const char *rejected = "";              // why, when !valid
};

struct IrisCalibrationConfig {
	int frames = 20;                        // frames that must give a measurement
	double max_gamma_deg = 35.0;
	int min_inliers = 12;
	double min_arc_deg = 100.0;
	double trim_fraction = 0.12;            // keep radii within this of the median
	bool correct_foreshortening = true;     // off only to measure what it buys
};

// One Hough measurement of the iris radius from one observation. phi, theta:
// the gaze used for the foreshortening correction.
IrisMeasurement measure_iris_radius(const EyeObservation &obs, const CameraIntrinsics &camera,
				    const Eyeball &eyeball, double phi, double theta,
				    const IrisCalibrationConfig &config);

class IrisCalibrator {
public:
	void configure(const IrisCalibrationConfig &config);
	void reset();

	// One frame: both eyes' measurements (either may be invalid). A frame
	// counts when at least one measurement is valid. Ignored once done.
	void add_frame(const IrisMeasurement &right, const IrisMeasurement &left);

	// A known radius in place of the measurement (gazed-eval synthetic's
	// --oracle-radius): done at once, clamped as a measured one would be.
	void set_radius(double radius_mm);

	bool done() const { return done_; }
	int frames_used() const { return frames_; }
	// The calibrated radius once done, the population value before.
	double iris_radius_mm() const { return done_ ? radius_ : kPopulationIrisRadiusMm; }

private:
	static constexpr int kMaxSamples = 2 * 200;
	void finish();

	IrisCalibrationConfig config_;
	std::array<double, kMaxSamples> samples_{};
	int count_ = 0;
	int frames_ = 0;
	bool done_ = false;
	double radius_ = kPopulationIrisRadiusMm;
};

} // namespace gazed::algo
