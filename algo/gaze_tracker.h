// Per-eye gaze tracking by MAP with importance sampling (Wang et al. 2016,
// section 6.3). Geometry and angles: algo/eyeball.h.
//
// State: the head-frame spherical coordinates (phi, theta) of the iris-disc
// centre on the calibrated eyeball.
//
// One update:
//   x_c = the mean-shift centre back-projected onto the eyeball.
//   Round 1: `samples` (200) candidates x ~ N(x_c, sample_sd^2 I), sd 0.2 rad,
//   each weighted by
//       w(x) = exp(-w_cen E_cen(x) - w_edge E_edge(x)) * D(x)
//   E_cen  = |proj(iris centre(x)) - mean-shift centre|^2 / u^2, with the
//            unit u = energy_unit (0.25) x the iris radius projected to
//            pixels, so the weights mean the same at every distance and
//            resolution.
//   E_edge = the trimmed chamfer distance (the paper's Eq. 15-16): the iris
//            circle of x is rendered as kIrisContourPoints points; the ones
//            inside the eye mask (not under the eyelids) look up the
//            observed edge distance transform; the mean of the smallest
//            alpha (0.6) share of those distances, over u. w_edge is 0 when
//            fewer than min_edge_points (15) edge pixels are observed.
//   The unit decides how sharp the posterior is against the proposal (sd
//   0.2 rad, about 2 px at 600 mm) and how the quadratic centre term weighs
//   against the linear edge term. Measured on geometric fixtures (iris radius
//   6 px; median single-frame error in degrees, both terms / centre only /
//   edge only): mean-shift noise 0.3 px: u = 0.12 r 1.49 / 1.70 / 1.33,
//   0.25 r 1.51 / 1.81 / 1.72, 0.5 r 1.54 / 1.78 / 1.72; noise 0.8 px:
//   0.25 r 4.11 / 4.46 / 3.27, 1 r 4.34 / 4.70 / 4.20 (at 1 r the posterior
//   is wider than the proposal and the estimate stays near the noisy centre).
//   (Measured with 32 contour points; the 16 used now give the same within
//   0.01 deg at a third of the cost.) 0.25 r: both terms beat the centre
//   alone at both noise levels, and the
//   dynamic prior lowers the fixation error from 2.19 to 1.70 deg RMS
//   (tests/unit/test_gaze_tracker.cpp).
//   D(x)   = the dynamic term (Eq. 17): exp(-|x - x_prev|^2 / (2 sigma^2)),
//            sigma = 0.1 rad, applied only when |x_c - x_prev| is below
//            dynamic_threshold (a fixation); above it (a saccade) D = 1 so the
//            state may jump. The paper's threshold reads "0.01 rad or 8 degree";
//            we measured both (tests/unit/test_gaze_tracker.cpp,
//            DynamicThresholdByMeasurement; docs/EYE_PIPELINE.md): with
//            0.01 rad the prior almost never engages (the back-projected
//            centre moves by more than that between frames from noise alone),
//            so fixations keep the observation's jitter; 8 degrees
//            (0.14 rad) engages it on fixations and releases it on saccades.
//            Default: 8 degrees.
//   Round 2: `samples` candidates drawn from the weighted round-1 set
//   (systematic resampling) plus N(0, refine_sd^2) (0.05 rad), weighted by the
//   same w. The state is their weighted mean. Round 2's samples already
//   follow the posterior and are weighted by it again, which moves the mean
//   towards the mode: this is our reading of "MAP" with a weighted mean.
//
// Deterministic: the generator is seeded per update by the caller (frame
// index and eye), so the same frames give the same gaze. No allocation.
#pragma once

#include <array>
#include <cstdint>

#include "algo/eye_types.h"
#include "algo/eyeball.h"

namespace gazed::algo {

inline constexpr int kMaxGazeSamples = 512;
inline constexpr int kIrisContourPoints = 16;

// Where E_cen's observed iris centre comes from.
enum class GazeCentre : std::uint8_t {
	MeanShift,     // the mean-shift centre (Eq. 8), the paper's
	// The mean-shift centre's x with the limbus fit's y where the fit
	// succeeded (EyeObservation::pupil). The lids cut the classifier's
	// silhouette, so the mean shift moves about a third as far as the pupil
	// vertically; the limbus fit follows the pupil's height (docs/
	// EYE_PIPELINE.md, "The limbus fit's height").
	LimbusHeight,
};

inline Point2f observed_iris_centre(const EyeObservation &obs, GazeCentre centre)
{
	if (centre == GazeCentre::LimbusHeight)
		return { obs.pupil_mean_shift.x, obs.pupil.y };
	return obs.pupil_mean_shift;
}

struct GazeTrackerConfig {
	int samples = 200;
	double sample_sd = 0.2;          // rad, round 1
	double refine_sd = 0.05;         // rad, round 2
	double w_centre = 3.0;
	double w_edge = 1.0;
	double edge_alpha = 0.6;         // share of rendered points the chamfer keeps
	int min_edge_points = 15;
	// Length unit of E_cen and E_edge as a fraction of the projected iris
	// radius (see above; chosen by measurement).
	double energy_unit = 0.25;
	GazeCentre centre = GazeCentre::MeanShift;
	double dynamic_sigma = 0.1;      // rad
	double dynamic_threshold = 8.0 * 3.14159265358979323846 / 180.0;   // rad
	// For ablations (gazed-eval pupils / synthetic): each term can be off.
	bool use_centre = true;
	bool use_edge = true;
	bool use_dynamic = true;
};

struct GazeEstimate {
	bool valid = false;
	double phi = 0.0;                // rad, head frame
	double theta = 0.0;
	Point3d direction;               // unit, camera
	Point2f pupil;                   // projected pupil, C + 12.5 mm d, image px
	double observed_phi = 0.0;       // back-projected mean-shift centre
	double observed_theta = 0.0;
	bool fixation = false;           // the dynamic term was applied
};

// The energy terms of one candidate, for tests and tools.
struct GazeEnergies {
	double centre = 0.0;
	double edge = 0.0;
	int visible_points = 0;
};

class GazeTracker {
public:
	void configure(const GazeTrackerConfig &config);
	const GazeTrackerConfig &config() const { return config_; }

	// Runs the MAP estimate for this frame and makes it the state. Returns
	// false (out.valid = false, state unchanged) when the observation has
	// neither a mean-shift centre nor enough edges.
	bool update(const EyeObservation &obs, const CameraIntrinsics &camera, const Eyeball &eyeball,
		    std::uint64_t seed, GazeEstimate &out);

	// The previous state, re-projected with this frame's eyeball (held on
	// failure). False when there is none.
	bool held(const CameraIntrinsics &camera, const Eyeball &eyeball, GazeEstimate &out) const;
	// Replaces the state (failure handling puts a held state back).
	void set_state(double phi, double theta);
	void reset() { has_state_ = false; }
	bool has_state() const { return has_state_; }
	double phi() const { return phi_; }
	double theta() const { return theta_; }

	GazeEnergies energies(const EyeObservation &obs, const CameraIntrinsics &camera,
			      const Eyeball &eyeball, double phi, double theta) const;

private:
	double log_weight(const EyeObservation &obs, const CameraIntrinsics &camera,
			  const Eyeball &eyeball, double phi, double theta, bool use_edge,
			  bool dynamic) const;

	GazeTrackerConfig config_;
	bool has_state_ = false;
	double phi_ = 0.0;
	double theta_ = 0.0;
	std::array<double, kIrisContourPoints> cos_{};
	std::array<double, kIrisContourPoints> sin_{};
	// Working sets, sized once (no allocation per frame).
	std::array<double, kMaxGazeSamples> sample_phi_{};
	std::array<double, kMaxGazeSamples> sample_theta_{};
	std::array<double, kMaxGazeSamples> weight_{};
};

// Fills estimate's direction and pupil for (phi, theta) with this eyeball.
void finish_gaze_estimate(const CameraIntrinsics &camera, const Eyeball &eyeball, double phi,
			  double theta, GazeEstimate &estimate);

} // namespace gazed::algo
