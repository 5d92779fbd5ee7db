// Types shared by the eye stages (paper sections 5 and 6): what the
// observation stage (eye region, iris classifier, mean shift, edges) hands to
// eyeball calibration and gaze tracking. Fixed capacity: no allocation.
#pragma once

#include <array>
#include <cstdint>

#include "algo/image.h"

namespace gazed::algo {

// The subject's own eyes: the right eye is landmarks 36-41 (on the image's
// left), the left eye 42-47.
enum class EyeSide : std::uint8_t { Right = 0, Left = 1 };
inline constexpr int kEyeLandmarkCount = 6;
inline constexpr int kRightEyeFirstLandmark = 36;
inline constexpr int kLeftEyeFirstLandmark = 42;

// The per-eye maps live in a region of interest (ROI) resampled from the
// image so that a wide eye still fits: roi = (image - roi_origin) * roi_scale.
inline constexpr int kMaxEyeRoiWidth = 96;
inline constexpr int kMaxEyeRoiHeight = 64;
inline constexpr int kMaxEyeRoiPixels = kMaxEyeRoiWidth * kMaxEyeRoiHeight;
inline constexpr int kMaxIrisEdgePoints = 512;

struct EyeObservation {
	bool valid = false;               // region found and maps computed
	int roi_width = 0;
	int roi_height = 0;
	float roi_scale = 1.0f;           // ROI pixels per image pixel
	Point2f roi_origin;               // image position of ROI pixel (0, 0)

	// Row-major, roi_width * roi_height entries used.
	std::array<std::uint8_t, kMaxEyeRoiPixels> eye_mask{};     // o_eye: 1 inside the eyelids
	std::array<std::uint16_t, kMaxEyeRoiPixels> iris_probability_q16{}; // I_prob, 65536 = 1
	std::array<std::uint8_t, kMaxEyeRoiPixels> silhouette{};   // o_sil
	std::array<float, kMaxEyeRoiPixels> edge_distance{};        // DT of kept iris edges, ROI px

	// Kept iris edge pixels (Eq. 9), ROI coordinates.
	int edge_count = 0;
	std::array<Point2f, kMaxIrisEdgePoints> edges{};

	bool pupil_valid = false;
	Point2f pupil;                    // the pupil centre, image px: the limbus fit's
					  // when it succeeded, else the mean-shift centre
	Point2f pupil_mean_shift;         // the mean-shift centre (Eq. 8), image px
	bool pupil_refined = false;       // pupil is the limbus fit's
	float eye_height_px = 0.0f;       // eyelid opening, image px
};

inline Point2f eye_roi_to_image(const EyeObservation &obs, Point2f roi)
{
	return { obs.roi_origin.x + roi.x / obs.roi_scale, obs.roi_origin.y + roi.y / obs.roi_scale };
}

inline Point2f eye_image_to_roi(const EyeObservation &obs, Point2f image)
{
	return { (image.x - obs.roi_origin.x) * obs.roi_scale, (image.y - obs.roi_origin.y) * obs.roi_scale };
}

} // namespace gazed::algo
