// The mean shape and the modes of algo/face_model.h.
//
// Sources of the numbers: soft-tissue anthropometry of adults as tabulated by
// Farkas (Anthropometry of the Head and Face, 1994; Farkas et al., J Craniofac
// Surg 2005), using rounded means between men and women. Widths are given
// between the named landmarks, heights along y, depths (z) relative to the
// plane of the canthi. Where the literature gives no single number (contour
// depths, lid points) the value is an estimate from lateral photographs and is
// marked "estimate".
#include "algo/face_model.h"

namespace gazed::algo {

namespace {

constexpr int kMirror[kNumLandmarks] = {
	16, 15, 14, 13, 12, 11, 10, 9, 8, 7, 6, 5, 4, 3, 2, 1, 0,   // jaw
	26, 25, 24, 23, 22, 21, 20, 19, 18, 17,                     // brows
	27, 28, 29, 30,                                             // bridge
	35, 34, 33, 32, 31,                                         // nose base
	45, 44, 43, 42, 47, 46,                                     // right eye
	39, 38, 37, 36, 41, 40,                                     // left eye
	54, 53, 52, 51, 50, 49, 48, 59, 58, 57, 56, 55,             // outer lip
	64, 63, 62, 61, 60, 67, 66, 65,                             // inner lip
};

// The subject's right half (x < 0) and the midline; the left half mirrors it.
struct Seed {
	int landmark;
	double x, y, z;
};

constexpr Seed kRightHalf[] = {
	// Jaw contour. 0 and 16 sit at the cheek just below the zygion:
	// bizygomatic width zy-zy ~ 130 mm (here 132 at 0-16). 4 and 12 near the
	// gonion: bigonial width go-go ~ 100 mm (here 102). 8 is the gnathion/
	// menton: face height n-gn ~ 120 mm, lower face height sn-gn ~ 70 mm.
	// Depths recede towards the ears (estimate): the contour seen from the
	// front lies 40-50 mm behind the canthi at cheek level, the chin just
	// behind the lower lip.
	{0, -66.0, 6.0, 48.0},
	{1, -65.5, 24.0, 46.0},
	{2, -64.0, 42.0, 42.0},
	{3, -59.0, 60.0, 36.0},
	{4, -51.0, 78.0, 28.0},
	{5, -42.0, 92.0, 18.0},
	{6, -31.0, 103.0, 8.0},
	{7, -17.0, 111.0, 0.0},
	{8, 0.0, 115.0, -3.0},
	// Brows along their upper-middle line: the head (21) above the
	// endocanthion at x ~ 14, the tail (17) ~ 10 mm lateral of the
	// exocanthion; brow-to-fissure height ~ 20-25 mm at the peak. The brow
	// ridge follows the orbital rim: its head lies forward of the canthi, its
	// tail behind them (estimate).
	{17, -55.0, -16.0, 10.0},
	{18, -46.0, -23.0, 1.0},
	{19, -36.0, -26.0, -6.0},
	{20, -25.5, -26.0, -10.5},
	{21, -14.0, -22.5, -13.5},
	// Nasal bridge: 27 at the soft-tissue nasion, ~10 mm in front of the
	// endocanthion plane; 30 the pronasale. Nose height n-sn ~ 50 mm (here
	// 51), nasal tip protrusion sn-prn ~ 20 mm (here 17 in depth, 6 in
	// height). 28-29 divide the dorsum evenly, as dlib's annotation does.
	{27, 0.0, -5.0, -15.0},
	{28, 0.0, 10.0, -20.5},
	{29, 0.0, 25.0, -26.0},
	{30, 0.0, 40.0, -32.0},
	// Nose base: 33 the subnasale, 31 at the alar base. Nose width al-al
	// ~ 32-35 mm (here 32 at the alar base); the alar base lies ~6 mm behind
	// the subnasale.
	{31, -16.0, 42.0, -9.0},
	{32, -7.5, 45.0, -13.0},
	{33, 0.0, 46.0, -15.0},
	// Right eye. Biocular width ex-ex ~ 90 mm, intercanthal width en-en
	// ~ 32 mm, so a fissure length ~ 29 mm. Canthal tilt ~ 4 deg (exocanthion
	// 2 mm higher). The exocanthion lies ~ 9 mm behind the endocanthion.
	// Lid points at thirds of the fissure; palpebral fissure height ~ 10 mm,
	// of which ~ 8 at the thirds; the lids lie on the cornea, in front of the
	// corner line (estimate).
	{36, -45.0, -1.0, 4.5},
	{37, -35.5, -4.5, -2.0},
	{38, -25.5, -4.5, -4.5},
	{39, -16.0, 1.0, -4.5},
	{40, -25.5, 3.5, -4.0},
	{41, -35.5, 3.5, -1.5},
	// Mouth. Mouth width ch-ch ~ 50 mm; upper lip height sn-sto ~ 22 mm;
	// upper vermilion ls-sto ~ 8 mm, lower vermilion sto-li ~ 10 mm. The
	// mouth arch puts the cheilion ~ 8 mm behind labrale superius (estimate).
	{48, -25.0, 68.0, -4.0},
	{49, -15.0, 63.0, -9.0},
	{50, -6.5, 59.5, -12.0},
	{51, 0.0, 60.5, -12.5},
	{57, 0.0, 78.0, -10.5},
	{58, -6.5, 77.5, -10.0},
	{59, -15.0, 74.5, -8.0},
	// Inner lip contour of a closed mouth, at the stomion.
	{60, -21.0, 68.0, -5.0},
	{61, -8.0, 67.5, -10.5},
	{62, 0.0, 67.5, -11.5},
	{66, 0.0, 68.5, -11.5},
	{67, -8.0, 68.5, -10.5},
};

constexpr ModelShape build_mean()
{
	ModelShape shape{};
	for (const Seed &seed : kRightHalf) {
		shape[seed.landmark] = {seed.x, seed.y, seed.z};
		const int other = kMirror[seed.landmark];
		shape[other] = {-seed.x, seed.y, seed.z};
	}
	return shape;
}

constexpr ModelShape kMean = build_mean();

// Sets a displacement on a right-half landmark and its mirror (x mirrored).
constexpr void set_sym(ModelShape &unit, int landmark, double dx, double dy, double dz)
{
	unit[landmark] = {dx, dy, dz};
	unit[kMirror[landmark]] = {-dx, dy, dz};
}

constexpr double sign_of(double v) { return v < 0.0 ? -1.0 : (v > 0.0 ? 1.0 : 0.0); }

constexpr std::array<ShapeMode, kNumIdentityModes> build_identity()
{
	std::array<ShapeMode, kNumIdentityModes> modes{};
	// Face width: the jaw contour widens about the midline in proportion to
	// x; reference point 0 (zy-zy sd ~ 6 mm, so ~ 3 mm per side).
	modes[0].name = "face_width";
	modes[0].std_mm = 3.0;
	for (int i = 0; i <= 16; i++)
		modes[0].unit[i] = {kMean[i].x / -kMean[0].x, 0.0, 0.0};
	// Lower face height: everything below the subnasale stretches along y;
	// reference the gnathion (sn-gn sd ~ 5 mm).
	modes[1].name = "lower_face_height";
	modes[1].std_mm = 5.0;
	for (int i = 0; i < kNumLandmarks; i++) {
		if (kMean[i].y > kMean[33].y)
			modes[1].unit[i] = {0.0, (kMean[i].y - kMean[33].y) /
					(kMean[8].y - kMean[33].y), 0.0};
	}
	// Intercanthal width with the exocanthia fixed: the endocanthion moves
	// laterally with the lids following (en-en sd ~ 3 mm, 1.5 per side).
	modes[2].name = "intercanthal_width";
	modes[2].std_mm = 1.5;
	set_sym(modes[2].unit, 39, -1.0, 0.0, 0.0);
	set_sym(modes[2].unit, 38, -2.0 / 3.0, 0.0, 0.0);
	set_sym(modes[2].unit, 40, -2.0 / 3.0, 0.0, 0.0);
	set_sym(modes[2].unit, 37, -1.0 / 3.0, 0.0, 0.0);
	set_sym(modes[2].unit, 41, -1.0 / 3.0, 0.0, 0.0);
	// Nose length: the nose below the nasion stretches; reference the
	// subnasale (n-sn sd ~ 3-4 mm).
	modes[3].name = "nose_length";
	modes[3].std_mm = 3.5;
	for (int i = 28; i <= 35; i++)
		modes[3].unit[i] = {0.0, (kMean[i].y - kMean[27].y) /
				(kMean[33].y - kMean[27].y), 0.0};
	// Nose protrusion: the tip comes forward (sn-prn sd ~ 2.5 mm).
	modes[4].name = "nose_protrusion";
	modes[4].std_mm = 2.5;
	modes[4].unit[28] = {0.0, 0.0, -1.0 / 3.0};
	modes[4].unit[29] = {0.0, 0.0, -2.0 / 3.0};
	modes[4].unit[30] = {0.0, 0.0, -1.0};
	modes[4].unit[33] = {0.0, 0.0, -0.6};
	set_sym(modes[4].unit, 32, 0.0, 0.0, -0.6);
	set_sym(modes[4].unit, 31, 0.0, 0.0, -0.3);
	// Mouth width: cheilia move out, the lips follow in proportion to x
	// (ch-ch sd ~ 4 mm, 2 per side).
	modes[5].name = "mouth_width";
	modes[5].std_mm = 2.0;
	for (int i = 48; i <= 67; i++)
		modes[5].unit[i] = {kMean[i].x / -kMean[48].x, 0.0, 0.0};
	// Jaw width at the gonia (go-go sd ~ 8 mm, 4 per side).
	modes[6].name = "jaw_width";
	modes[6].std_mm = 4.0;
	{
		constexpr double weight[] = {0.0, 0.0, 0.3, 0.7, 1.0, 0.8, 0.5, 0.25};
		for (int i = 0; i < 8; i++)
			set_sym(modes[6].unit, i, -weight[i], 0.0, 0.0);
	}
	// Face depth: every depth scales about the canthal plane; reference the
	// contour point 0 (about 10 % of the depth).
	modes[7].name = "face_depth";
	modes[7].std_mm = 4.5;
	for (int i = 0; i < kNumLandmarks; i++)
		modes[7].unit[i] = {0.0, 0.0, kMean[i].z / kMean[0].z};
	// Brow height above the fissure (sd ~ 3 mm).
	modes[8].name = "brow_height";
	modes[8].std_mm = 3.0;
	for (int i = 17; i <= 26; i++)
		modes[8].unit[i] = {0.0, -1.0, 0.0};
	// Upper lip height: the whole mouth moves along y (sn-sto sd ~ 2.5 mm).
	modes[9].name = "upper_lip_height";
	modes[9].std_mm = 2.5;
	for (int i = 48; i <= 67; i++)
		modes[9].unit[i] = {0.0, 1.0, 0.0};
	return modes;
}

constexpr std::array<ShapeMode, kNumExpressionModes> build_expression()
{
	std::array<ShapeMode, kNumExpressionModes> modes{};
	// Eyelid closure: the upper lid comes down over the cornea, the lower lid
	// rises a little. A fully closed eye is ~ 8 mm at the thirds.
	modes[kExprRightEyelidClose].name = "right_eyelid_close";
	modes[kExprRightEyelidClose].std_mm = 3.0;
	modes[kExprLeftEyelidClose].name = "left_eyelid_close";
	modes[kExprLeftEyelidClose].std_mm = 3.0;
	{
		const int upper[2][2] = {{37, 38}, {44, 43}};
		const int lower[2][2] = {{41, 40}, {46, 47}};
		for (int eye = 0; eye < 2; eye++) {
			for (int k = 0; k < 2; k++) {
				modes[eye].unit[upper[eye][k]] = {0.0, 1.0, 0.0};
				modes[eye].unit[lower[eye][k]] = {0.0, -0.15, 0.0};
			}
		}
	}
	// Brow raise (negative: frown), the tails following less.
	modes[kExprBrowRaise].name = "brow_raise";
	modes[kExprBrowRaise].std_mm = 3.0;
	set_sym(modes[kExprBrowRaise].unit, 17, 0.0, -0.7, 0.0);
	set_sym(modes[kExprBrowRaise].unit, 18, 0.0, -0.9, 0.0);
	set_sym(modes[kExprBrowRaise].unit, 19, 0.0, -1.0, 0.0);
	set_sym(modes[kExprBrowRaise].unit, 20, 0.0, -1.0, 0.0);
	set_sym(modes[kExprBrowRaise].unit, 21, 0.0, -0.9, 0.0);
	// Mouth open: the mandible drops and swings back; the lower lip and chin
	// move the full amount, the corners half, the contour fades to the ears.
	modes[kExprMouthOpen].name = "mouth_open";
	modes[kExprMouthOpen].std_mm = 6.0;
	{
		auto &unit = modes[kExprMouthOpen].unit;
		constexpr double jaw[] = {0.0, 0.0, 0.0, 0.15, 0.35, 0.55, 0.75, 0.9};
		for (int i = 0; i < 8; i++)
			set_sym(unit, i, 0.0, jaw[i], 0.3 * jaw[i]);
		unit[8] = {0.0, 1.0, 0.3};
		for (int i : {55, 56, 57, 58, 59, 65, 66, 67})
			unit[i] = {0.0, 1.0, 0.15};
		for (int i : {48, 54, 60, 64})
			unit[i] = {0.0, 0.5, 0.1};
	}
	// Mouth width / smile: the corners go out, up and back.
	modes[kExprMouthWidth].name = "mouth_width_smile";
	modes[kExprMouthWidth].std_mm = 3.0;
	{
		auto &unit = modes[kExprMouthWidth].unit;
		set_sym(unit, 48, -1.0, -0.6, 0.4);
		set_sym(unit, 60, -1.0, -0.6, 0.4);
		for (int i : {49, 59, 61, 67})
			set_sym(unit, i, -0.5, -0.3, 0.2);
	}
	return modes;
}

constexpr std::array<ShapeMode, kNumIdentityModes> kIdentity = build_identity();
constexpr std::array<ShapeMode, kNumExpressionModes> kExpression = build_expression();

} // namespace

const ModelShape &face_mean_shape() { return kMean; }

const std::array<ShapeMode, kNumIdentityModes> &face_identity_modes() { return kIdentity; }

const std::array<ShapeMode, kNumExpressionModes> &face_expression_modes() { return kExpression; }

int face_mirror_landmark(int landmark)
{
	if (landmark < 0 || landmark >= kNumLandmarks)
		return -1;
	return kMirror[landmark];
}

void face_synthesize(const double *identity, const double *expression, ModelShape &shape)
{
	shape = kMean;
	for (int i = 0; i < kNumLandmarks; i++) {
		for (int k = 0; identity && k < kNumIdentityModes; k++) {
			shape[i].x += identity[k] * kIdentity[k].unit[i].x;
			shape[i].y += identity[k] * kIdentity[k].unit[i].y;
			shape[i].z += identity[k] * kIdentity[k].unit[i].z;
		}
		for (int j = 0; expression && j < kNumExpressionModes; j++) {
			shape[i].x += expression[j] * kExpression[j].unit[i].x;
			shape[i].y += expression[j] * kExpression[j].unit[i].y;
			shape[i].z += expression[j] * kExpression[j].unit[i].z;
		}
	}
}

} // namespace gazed::algo
