// gazed's own 3D model of the 68 iBUG/Multi-PIE landmarks (dlib's numbering),
// in millimetres, with linear identity and expression modes. Written from
// published adult anthropometry (Farkas-style soft-tissue measurements, means
// of male and female adults); no coordinates are taken from other projects.
//
// Head frame: the frame of a face looking straight into the camera, aligned
// with the camera frame (see algo/frame_result.h):
//   x towards the subject's left (the image's right when facing the camera),
//   y down (towards the chin),
//   z from the face towards the back of the head (the nose tip has z < 0).
// Origin: the midpoint between the two eye centres, an eye centre being the
// midpoint of its two canthi (36-39, 42-45) in the mean shape.
//
// Shape = mean + sum_k identity[k] * identity_modes()[k].unit
//              + sum_j expression[j] * expression_modes()[j].unit.
// Each mode's unit displacement moves its reference point(s) by 1 mm, so a
// coefficient is in mm and std_mm is its standard deviation.
//
// Identity modes are scale neutral: none of them (nor the mean) is a global
// scaling, since size and distance are exactly ambiguous under perspective.
// The overall size is fixed by the mean biocular and intercanthal widths.
#pragma once

#include <array>

#include "algo/frame_result.h"

namespace gazed::algo {

struct Point3d {
	double x = 0.0;
	double y = 0.0;
	double z = 0.0;
};

using ModelShape = std::array<Point3d, kNumLandmarks>;

struct ShapeMode {
	const char *name = "";
	double std_mm = 1.0;
	ModelShape unit{};     // displacement per coefficient unit, mm
};

inline constexpr int kNumIdentityModes = 10;
inline constexpr int kNumExpressionModes = 5;

// Expression mode indices.
inline constexpr int kExprRightEyelidClose = 0;  // subject's right eye (36-41)
inline constexpr int kExprLeftEyelidClose = 1;   // subject's left eye (42-47)
inline constexpr int kExprBrowRaise = 2;
inline constexpr int kExprMouthOpen = 3;
inline constexpr int kExprMouthWidth = 4;        // smile: corners out and up

const ModelShape &face_mean_shape();
const std::array<ShapeMode, kNumIdentityModes> &face_identity_modes();
const std::array<ShapeMode, kNumExpressionModes> &face_expression_modes();

// Index of the mirror-symmetric landmark (subject's left <-> right).
int face_mirror_landmark(int landmark);

// shape = mean + modes; identity has kNumIdentityModes entries and
// expression kNumExpressionModes, either may be null (= zeros).
void face_synthesize(const double *identity, const double *expression, ModelShape &shape);

} // namespace gazed::algo
