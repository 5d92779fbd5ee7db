// gazed-make-sequence: a semi-synthetic test sequence from one real face
// photo. The face's landmarks and head pose come from the project's own
// tracker; both eyes are erased and re-rendered (tools/eyesynth) at a
// scripted gaze and eyelid opening in every frame, the head is moved by
// warping the photo, and the frames go into a gazed recording with a
// ground-truth JSON Lines file beside it. See docs/SYNTHETIC_SEQUENCES.md.
#include <algorithm>
#include <array>
#include <cerrno>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <limits>
#include <sstream>
#include <string>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "algo/dlib_face_detector.h"
#include "algo/face_model.h"
#include "algo/splitmix.h"
#include "algo/tracker.h"
#include "daemon/landmark_model.h"
#include "hal/frame.h"
#include "hal/replay/recording.h"
#include "tools/eyesynth/eye_synth.h"

using namespace gazed;
using eyesynth::Point3d;

namespace {

constexpr double kPi = 3.14159265358979323846;
// The iris-disc centre's distance from the eyeball centre (12.5 mm sphere,
// 6 mm iris radius): where the truth's pupil_px is.
const double kIrisDiscDepthMm = std::sqrt(12.5 * 12.5 - 6.0 * 6.0);

// ---- Script ----------------------------------------------------------------

enum class SegmentKind { Fixate, Saccade, Blink, Wink, DoubleBlink, Head, Lost };

struct Target {
	bool point = false;        // a 3D point (camera mm) both eyes look at
	double yaw = 0.0, pitch = 0.0;
	Point3d p{};
};

struct Segment {
	SegmentKind kind = SegmentKind::Fixate;
	double duration = 1.0;
	bool has_target = false;
	Target target;
	int wink_eye = 0;          // 0 right, 1 left (the subject's)
	double gap = 0.12;         // double blink: open time between the two
	double head[6] = {};       // yaw, pitch, roll deg, x, y, z mm (offsets from the photo)
	bool lost_out = false;     // lost: face moved out of the frame (else blank frames)
	int line = 0;
};

struct Script {
	double fps = 30.0;
	int width = 640, height = 480;
	std::uint64_t seed = 1;
	double noise = 1.5;
	// Lid-eye coupling (`lids_follow UPPER LOWER`): the share of the iris
	// centre's vertical travel that each lid follows. 0 0 keeps the photo's
	// lids whatever the gaze.
	double lid_follow_upper = 0.0, lid_follow_lower = 0.0;
	std::vector<Segment> segments;
};

bool parse_double(const std::string &text, double &value)
{
	char *end = nullptr;
	errno = 0;
	value = std::strtod(text.c_str(), &end);
	return errno == 0 && end != text.c_str() && *end == '\0' && std::isfinite(value);
}

bool parse_script(std::istream &in, const std::string &where, Script &script, std::string &error)
{
	std::string raw;
	int line_no = 0;
	while (std::getline(in, raw)) {
		line_no++;
		std::string text = raw.substr(0, raw.find('#'));
		std::istringstream words(text);
		std::string command;
		if (!(words >> command))
			continue;
		auto fail = [&](const std::string &what) {
			error = where + ":" + std::to_string(line_no) + ": " + what;
			return false;
		};
		std::vector<std::string> flags;
		std::vector<std::pair<std::string, double>> values;
		std::string word;
		while (words >> word) {
			auto eq = word.find('=');
			if (eq == std::string::npos) {
				flags.push_back(word);
				continue;
			}
			double v = 0.0;
			if (!parse_double(word.substr(eq + 1), v))
				return fail("bad number in '" + word + "'");
			values.emplace_back(word.substr(0, eq), v);
		}
		auto get = [&](const char *key, double &out) {
			for (auto &kv : values)
				if (kv.first == key) {
					out = kv.second;
					return true;
				}
			return false;
		};
		auto only = [&](std::initializer_list<const char *> keys) -> std::string {
			for (auto &kv : values) {
				bool known = false;
				for (const char *k : keys)
					known = known || kv.first == k;
				if (!known)
					return kv.first;
			}
			return "";
		};
		Segment seg;
		seg.line = line_no;
		std::string unknown;
		if (command == "fps" || command == "noise" || command == "seed") {
			double v = 0.0;
			if (flags.size() != 1 || !parse_double(flags[0], v))
				return fail(command + " needs one number");
			if (command == "fps") {
				if (v <= 0.0 || v > 1000.0)
					return fail("fps must be in (0, 1000]");
				script.fps = v;
			} else if (command == "noise") {
				if (v < 0.0 || v > 50.0)
					return fail("noise must be in 0..50 grey levels");
				script.noise = v;
			} else {
				if (v < 0.0)
					return fail("seed must be >= 0");
				script.seed = static_cast<std::uint64_t>(v);
			}
			continue;
		}
		if (command == "lids_follow") {
			double u = 0, l = 0;
			if (flags.size() != 2 || !parse_double(flags[0], u) ||
			    !parse_double(flags[1], l) || u < 0.0 || u > 1.5 || l < 0.0 || l > 1.5)
				return fail("lids_follow needs UPPER LOWER in 0..1.5");
			script.lid_follow_upper = u;
			script.lid_follow_lower = l;
			continue;
		}
		if (command == "size") {
			double w = 0, h = 0;
			if (flags.size() != 2 || !parse_double(flags[0], w) || !parse_double(flags[1], h) ||
			    w < 64 || h < 64 || w > 4096 || h > 4096)
				return fail("size needs WIDTH HEIGHT in 64..4096");
			script.width = static_cast<int>(w);
			script.height = static_cast<int>(h);
			continue;
		}
		get("dur", seg.duration);
		if (command == "fixate" || command == "saccade") {
			seg.kind = command == "fixate" ? SegmentKind::Fixate : SegmentKind::Saccade;
			if (command == "saccade")
				seg.duration = 0.05;
			get("dur", seg.duration);
			unknown = only({"dur", "yaw", "pitch", "x", "y", "z"});
			double a = 0, b = 0;
			bool has_yaw = get("yaw", a), has_pitch = get("pitch", b);
			double x = 0, y = 0, z = 0;
			bool has_point = get("x", x) | get("y", y) | get("z", z);
			if (has_point && (has_yaw || has_pitch))
				return fail("give the target either as yaw/pitch or as x/y/z, not both");
			if (has_point) {
				if (!get("z", z))
					return fail("a point target needs z (camera mm)");
				seg.has_target = true;
				seg.target.point = true;
				seg.target.p = {x, y, z};
			} else if (has_yaw || has_pitch) {
				if (std::fabs(a) > 60 || std::fabs(b) > 50)
					return fail("gaze yaw must be within +-60 and pitch within +-50 deg");
				seg.has_target = true;
				seg.target.yaw = a;
				seg.target.pitch = b;
			} else if (seg.kind == SegmentKind::Saccade) {
				return fail("saccade needs a target (yaw= pitch= or x= y= z=)");
			}
		} else if (command == "blink") {
			seg.kind = SegmentKind::Blink;
			seg.duration = 0.2;
			get("dur", seg.duration);
			unknown = only({"dur"});
		} else if (command == "wink") {
			seg.kind = SegmentKind::Wink;
			seg.duration = 0.5;
			get("dur", seg.duration);
			unknown = only({"dur"});
			if (flags.size() != 1 || (flags[0] != "left" && flags[0] != "right"))
				return fail("wink needs 'left' or 'right' (the subject's eye)");
			seg.wink_eye = flags[0] == "left" ? 1 : 0;
		} else if (command == "double_blink") {
			seg.kind = SegmentKind::DoubleBlink;
			double each = 0.15;
			get("dur", each);
			get("gap", seg.gap);
			unknown = only({"dur", "gap"});
			if (each < 0.05 || each > 0.35 || seg.gap < 0.0 || seg.gap > 1.0)
				return fail("double_blink: dur (each blink) in 0.05..0.35 s, gap in 0..1 s");
			seg.duration = 2.0 * each + seg.gap;
		} else if (command == "head") {
			seg.kind = SegmentKind::Head;
			unknown = only({"dur", "yaw", "pitch", "roll", "x", "y", "z"});
			get("yaw", seg.head[0]);
			get("pitch", seg.head[1]);
			get("roll", seg.head[2]);
			get("x", seg.head[3]);
			get("y", seg.head[4]);
			get("z", seg.head[5]);
			if (std::fabs(seg.head[0]) > 20 || std::fabs(seg.head[1]) > 20 ||
			    std::fabs(seg.head[2]) > 30)
				return fail("head: a warped photo allows |yaw|, |pitch| <= 20 and |roll| <= 30 deg");
		} else if (command == "lost") {
			seg.kind = SegmentKind::Lost;
			seg.duration = 0.5;
			get("dur", seg.duration);
			unknown = only({"dur"});
			for (auto &f : flags) {
				if (f == "out")
					seg.lost_out = true;
				else if (f != "blank")
					return fail("lost takes 'blank' or 'out', not '" + f + "'");
			}
		} else {
			return fail("unknown command '" + command +
				    "' (fps, size, seed, noise, lids_follow, fixate, saccade, blink, wink, "
				    "double_blink, head, lost)");
		}
		if (!unknown.empty())
			return fail(command + " has no parameter '" + unknown + "'");
		if (!(seg.duration > 0.0) || seg.duration > 600.0)
			return fail("dur must be in (0, 600] s");
		if (seg.kind == SegmentKind::Blink && (seg.duration < 0.05 || seg.duration > 2.0))
			return fail("blink dur must be in 0.05..2 s (< 0.35 ordinary, >= 0.35 deliberate)");
		script.segments.push_back(seg);
	}
	if (script.segments.empty()) {
		error = where + ": no segments (fixate, saccade, blink, ...)";
		return false;
	}
	return true;
}

const char *kDefaultScript =
	"# default scenario\n"
	"fixate x=0 y=0 z=0 dur=1.0       # the camera\n"
	"saccade x=150 y=0 z=0\n"
	"fixate dur=0.6\n"
	"blink dur=0.15\n"
	"fixate dur=0.4\n"
	"saccade x=-120 y=80 z=0\n"
	"fixate dur=0.6\n"
	"blink dur=0.6\n"
	"fixate dur=0.3\n"
	"wink left dur=0.5\n"
	"fixate x=0 y=0 z=300 dur=0.6\n"
	"double_blink dur=0.15 gap=0.12\n"
	"head yaw=6 roll=4 x=10 dur=1.0\n"
	"fixate x=0 y=0 z=0 dur=0.5\n"
	"wink right dur=0.5\n"
	"lost dur=0.4\n"
	"head yaw=0 roll=0 x=0 dur=0.5\n"
	"fixate dur=0.5\n";

// ---- Per-frame state ---------------------------------------------------------

// Openness of a blink of duration d at time t in it: closing, shut, opening.
double blink_openness(double t, double d, bool deliberate)
{
	double close = deliberate ? 0.15 : 0.3, hold = deliberate ? 0.7 : 0.15;
	double x = t / d;
	if (x < close)
		return 0.5 + 0.5 * std::cos(kPi * x / close);
	if (x < close + hold)
		return 0.0;
	double r = (x - close - hold) / (1.0 - close - hold);
	return 0.5 - 0.5 * std::cos(kPi * std::min(1.0, r));
}

double smooth(double x)
{
	x = std::clamp(x, 0.0, 1.0);
	return x * x * (3.0 - 2.0 * x);
}

struct FrameState {
	bool face = true;
	double openness[2] = {1.0, 1.0};
	Target target;
	Target from;               // saccade start
	double saccade_t = -1.0;   // 0..1 within a saccade, else < 0
	double head[6] = {};
	std::vector<std::string> events;
};

std::array<double, 9> mat_mul(const std::array<double, 9> &a, const std::array<double, 9> &b)
{
	std::array<double, 9> o{};
	for (int i = 0; i < 3; i++)
		for (int j = 0; j < 3; j++)
			o[i * 3 + j] = a[i * 3] * b[j] + a[i * 3 + 1] * b[3 + j] + a[i * 3 + 2] * b[6 + j];
	return o;
}

Point3d mat_vec(const std::array<double, 9> &r, const Point3d &p)
{
	return {r[0] * p.x + r[1] * p.y + r[2] * p.z, r[3] * p.x + r[4] * p.y + r[5] * p.z,
		r[6] * p.x + r[7] * p.y + r[8] * p.z};
}

Point3d mat_vec_transposed(const std::array<double, 9> &r, const Point3d &p)
{
	return {r[0] * p.x + r[3] * p.y + r[6] * p.z, r[1] * p.x + r[4] * p.y + r[7] * p.z,
		r[2] * p.x + r[5] * p.y + r[8] * p.z};
}

Point3d unit(const Point3d &p)
{
	double n = std::sqrt(p.x * p.x + p.y * p.y + p.z * p.z);
	return n > 0 ? Point3d{p.x / n, p.y / n, p.z / n} : p;
}

// How far above the photo's upper lid the erased region reaches, in eye
// widths: for an open eye just past the aperture (the photo's lid margin and
// lashes stay, above the rendered eye); for a closed one past the margin and
// lashes too, onto lid skin (the closing lid covers them; filled from them, a
// closed lid kept a dark eye-shaped patch).
constexpr double kEraseAboveOpen = 0.05;
constexpr double kEraseAboveClosed = 0.14;

// Vertical interpolation fill of the eye aperture (dilated): the photo's
// own eye is replaced by skin from just above and below it.
void erase_eye(cv::Mat &grey, const std::array<algo::Point2f, 6> &lids, double above,
	       std::uint64_t seed)
{
	double ex = lids[3].x - lids[0].x, ey = lids[3].y - lids[0].y;
	double w = std::hypot(ex, ey);
	if (w < 4)
		return;
	double ux = ex / w, uy = ey / w;
	// The eye frame: u along the corners, v down.
	std::array<algo::Point2f, 6> grown = lids;
	double cx = 0.5 * (lids[0].x + lids[3].x), cy = 0.5 * (lids[0].y + lids[3].y);
	for (int k = 0; k < 6; k++) {
		double dx = lids[k].x - cx, dy = lids[k].y - cy;
		double u = dx * ux + dy * uy, v = -dx * uy + dy * ux;
		u *= 1.12;
		v = v * 1.25 + (v < 0 ? -above : 0.05) * w;
		grown[k] = {static_cast<float>(cx + u * ux - v * uy), static_cast<float>(cy + u * uy + v * ux)};
	}
	cv::Mat src = grey.clone();
	algo::SplitMix64 rng{seed};
	int x0 = std::max(0, static_cast<int>(cx - 0.8 * w)), x1 = std::min(grey.cols - 1, static_cast<int>(cx + 0.8 * w));
	int y0 = std::max(0, static_cast<int>(cy - 0.6 * w)), y1 = std::min(grey.rows - 1, static_cast<int>(cy + 0.6 * w));
	auto inside = [&](double x, double y) {
		return eyesynth::lid_aperture_distance(grown, algo::EyeSide::Right, {static_cast<float>(x), static_cast<float>(y)}) < 0.0f;
	};
	auto sample = [&](double x, double y) {
		int xi = std::clamp(static_cast<int>(std::lround(x)), 0, grey.cols - 1);
		int yi = std::clamp(static_cast<int>(std::lround(y)), 0, grey.rows - 1);
		return static_cast<double>(src.at<std::uint8_t>(yi, xi));
	};
	for (int y = y0; y <= y1; y++)
		for (int x = x0; x <= x1; x++) {
			if (!inside(x, y))
				continue;
			// Walk along -v and +v to the aperture's edge.
			double a = 0, b = 0;
			while (a < w && inside(x + a * uy, y - a * ux))
				a += 0.5;
			while (b < w && inside(x - b * uy, y + b * ux))
				b += 0.5;
			a += 1.0;
			b += 1.0;
			double top = sample(x + a * uy, y - a * ux), bottom = sample(x - b * uy, y + b * ux);
			double v = (top * b + bottom * a) / (a + b);
			v += (rng.uniform() - 0.5) * 3.0;
			grey.at<std::uint8_t>(y, x) = static_cast<std::uint8_t>(std::clamp(v, 0.0, 255.0));
		}
	// Soften the fill's streaks.
	cv::Rect roi(x0, y0, x1 - x0 + 1, y1 - y0 + 1);
	cv::Mat blurred;
	// Along the eye (streaks run across it) more than across it.
	cv::GaussianBlur(grey(roi), blurred, cv::Size(0, 0), std::max(1.2, 0.09 * w), std::max(0.6, 0.03 * w));
	for (int y = y0; y <= y1; y++)
		for (int x = x0; x <= x1; x++)
			if (inside(x, y))
				grey.at<std::uint8_t>(y, x) = blurred.at<std::uint8_t>(y - y0, x - x0);
}

// ---- Depth-aware warp --------------------------------------------------------

// A triangle mesh over the photo whose vertices have a 3D position (camera
// mm, at the photo's pose): the 68 landmarks at the face model's depths,
// forehead and temple anchors of the face model, and an outer ring on
// a plane behind the face (hair, ears, neck). A head offset moves every
// vertex in 3D and the photo is warped piecewise affinely; the nose then
// moves against the cheeks and the face outline as it does on a real head
// (a single plane homography has no such parallax).
struct WarpMesh {
	std::vector<Point3d> points;     // camera mm, photo pose
	std::vector<cv::Point2f> pixels; // in the photo
	std::vector<cv::Vec3i> triangles;
	double plane_z = 0.0;            // head-frame depth of the outer ring's plane
};

// The outer ring's plane, head +z from the eyes: about the depth of the face
// outline at the cheeks (the model's jaw points 0 and 16 lie 48 mm behind
// the canthi), so the outline and what surrounds it move together.
constexpr double kOuterPlaneZ = 50.0;

Point3d head_to_camera(const std::array<double, 9> &r0, const Point3d &t0, const Point3d &p)
{
	const Point3d q = mat_vec(r0, p);
	return {q.x + t0.x, q.y + t0.y, q.z + t0.z};
}

bool build_warp_mesh(const algo::Point2f *landmarks, const algo::ModelShape &shape,
		     const std::array<double, 9> &r0, const Point3d &t0,
		     const eyesynth::PinholeCamera &camera, WarpMesh &mesh, std::string &error)
{
	mesh = WarpMesh{};
	mesh.plane_z = kOuterPlaneZ;
	auto add = [&](const Point3d &p, cv::Point2f px) {
		// Coincident points (a closed mouth's inner lips) would make
		// degenerate triangles: the first one stands for both.
		for (const cv::Point2f &q : mesh.pixels)
			if (std::hypot(q.x - px.x, q.y - px.y) < 1.0)
				return;
		mesh.points.push_back(p);
		mesh.pixels.push_back(px);
	};
	// The landmarks where the tracker saw them, at the depth of the face
	// model at the photo's pose (the fit's own projection is some px off;
	// back-projecting keeps the photo unchanged at zero offset).
	for (int i = 0; i < algo::kNumLandmarks; i++) {
		const double z = head_to_camera(r0, t0, shape[i]).z;
		if (!(z > 1.0))
			return error = "face fit depth not positive", false;
		const algo::Point2f l = landmarks[i];
		add({(l.x - camera.cx) * z / camera.focal_px, (l.y - camera.cy) * z / camera.focal_px, z}, {l.x, l.y});
	}
	// Forehead and temples (the 68 points stop at the brows), head frame:
	// two rows above the brows receding as they rise and towards the sides
	// (estimate from lateral photographs, as the model's contour depths).
	auto anchor = [&](const Point3d &head) {
		const Point3d p = head_to_camera(r0, t0, head);
		const algo::Point2f px = eyesynth::project(camera, p);
		add(p, {px.x, px.y});
	};
	for (int b : {17, 19, 21, 22, 24, 26}) {
		const Point3d &p = shape[b];
		anchor({p.x, p.y - 20.0, p.z + 4.0 + 0.003 * p.x * p.x});
		anchor({p.x * 0.95, p.y - 42.0, p.z + 10.0 + 0.006 * p.x * p.x});
	}
	for (int j : {0, 16}) {
		const Point3d &p = shape[j];
		anchor({p.x, p.y - 22.0, p.z});
		anchor({p.x * 0.95, p.y - 44.0, p.z + 4.0});
	}
	// The outer ring: an ellipse around the face on the plane.
	constexpr int kRing = 20;
	for (int k = 0; k < kRing; k++) {
		const double a = 2.0 * kPi * k / kRing;
		anchor({105.0 * std::cos(a), 25.0 + 125.0 * std::sin(a), kOuterPlaneZ});
	}

	float minx = 1e9f, miny = 1e9f, maxx = -1e9f, maxy = -1e9f;
	for (const cv::Point2f &p : mesh.pixels) {
		if (!std::isfinite(p.x) || !std::isfinite(p.y))
			return error = "mesh point not finite", false;
		minx = std::min(minx, p.x);
		miny = std::min(miny, p.y);
		maxx = std::max(maxx, p.x);
		maxy = std::max(maxy, p.y);
	}
	cv::Subdiv2D subdiv(cv::Rect(static_cast<int>(std::floor(minx)) - 2, static_cast<int>(std::floor(miny)) - 2,
				     static_cast<int>(maxx - minx) + 6, static_cast<int>(maxy - miny) + 6));
	std::vector<int> index_of_vertex;
	for (std::size_t i = 0; i < mesh.pixels.size(); i++) {
		const int v = subdiv.insert(mesh.pixels[i]);
		if (v >= static_cast<int>(index_of_vertex.size()))
			index_of_vertex.resize(v + 1, -1);
		index_of_vertex[v] = static_cast<int>(i);
	}
	std::vector<cv::Vec6f> list;
	subdiv.getTriangleList(list);
	for (const cv::Vec6f &t : list) {
		cv::Vec3i tri;
		bool ok = true;
		for (int k = 0; k < 3 && ok; k++) {
			int edge = 0, vertex = 0;
			const int where = subdiv.locate({t[2 * k], t[2 * k + 1]}, edge, vertex);
			ok = where == cv::Subdiv2D::PTLOC_VERTEX && vertex < static_cast<int>(index_of_vertex.size()) &&
			     index_of_vertex[vertex] >= 0;
			if (ok)
				tri[k] = index_of_vertex[vertex];
		}
		if (ok)
			mesh.triangles.push_back(tri);
	}
	if (mesh.triangles.size() < 100)
		return error = "triangulation has only " + std::to_string(mesh.triangles.size()) + " triangles", false;
	return true;
}

// Barycentric coordinates of p in triangle (a, b, c); false when degenerate.
bool barycentric(const cv::Point2f &a, const cv::Point2f &b, const cv::Point2f &c, double px, double py,
		 double &l0, double &l1, double &l2)
{
	const double det = (b.y - c.y) * (a.x - c.x) + (c.x - b.x) * (a.y - c.y);
	if (std::fabs(det) < 1e-6)
		return false;
	l0 = ((b.y - c.y) * (px - c.x) + (c.x - b.x) * (py - c.y)) / det;
	l1 = ((c.y - a.y) * (px - c.x) + (a.x - c.x) * (py - c.y)) / det;
	l2 = 1.0 - l0 - l1;
	return true;
}

// The per-pixel source map of a frame: inside the mesh the piecewise-affine
// inverse of the moved triangles, the nearest one where they overlap (the
// nose over the far cheek on a turn); outside it the plane homography of
// the outer ring (its vertices lie on that plane, so the two meet).
void build_warp_map(const WarpMesh &mesh, const std::vector<cv::Point2f> &dst, const std::vector<float> &depth,
		    const cv::Matx33d &outside, cv::Mat &map_x, cv::Mat &map_y, cv::Mat &zbuf)
{
	const cv::Matx33d inv = outside.inv();
	for (int y = 0; y < map_x.rows; y++) {
		float *mx = map_x.ptr<float>(y), *my = map_y.ptr<float>(y);
		for (int x = 0; x < map_x.cols; x++) {
			const double u = inv(0, 0) * x + inv(0, 1) * y + inv(0, 2);
			const double v = inv(1, 0) * x + inv(1, 1) * y + inv(1, 2);
			const double w = inv(2, 0) * x + inv(2, 1) * y + inv(2, 2);
			mx[x] = static_cast<float>(u / w);
			my[x] = static_cast<float>(v / w);
		}
	}
	zbuf.setTo(cv::Scalar(std::numeric_limits<float>::infinity()));
	constexpr double kEdge = -1e-4; // shared edges belong to both triangles: no cracks
	for (const cv::Vec3i &t : mesh.triangles) {
		const cv::Point2f &a = dst[t[0]], &b = dst[t[1]], &c = dst[t[2]];
		const int x0 = std::max(0, static_cast<int>(std::floor(std::min({a.x, b.x, c.x}))));
		const int x1 = std::min(map_x.cols - 1, static_cast<int>(std::ceil(std::max({a.x, b.x, c.x}))));
		const int y0 = std::max(0, static_cast<int>(std::floor(std::min({a.y, b.y, c.y}))));
		const int y1 = std::min(map_x.rows - 1, static_cast<int>(std::ceil(std::max({a.y, b.y, c.y}))));
		const cv::Point2f &sa = mesh.pixels[t[0]], &sb = mesh.pixels[t[1]], &sc = mesh.pixels[t[2]];
		double l0, l1, l2;
		if (!barycentric(a, b, c, a.x, a.y, l0, l1, l2))
			continue; // folded flat: its neighbours cover the pixels
		for (int y = y0; y <= y1; y++)
			for (int x = x0; x <= x1; x++) {
				barycentric(a, b, c, x, y, l0, l1, l2);
				if (l0 < kEdge || l1 < kEdge || l2 < kEdge)
					continue;
				const float z = static_cast<float>(l0 * depth[t[0]] + l1 * depth[t[1]] + l2 * depth[t[2]]);
				float &zb = zbuf.at<float>(y, x);
				if (z >= zb)
					continue;
				zb = z;
				map_x.at<float>(y, x) = static_cast<float>(l0 * sa.x + l1 * sb.x + l2 * sc.x);
				map_y.at<float>(y, x) = static_cast<float>(l0 * sa.y + l1 * sb.y + l2 * sc.y);
			}
	}
}

// Where the warp puts a photo pixel: through its source triangle, or the
// outside homography beyond the mesh.
algo::Point2f warp_mesh_point(const WarpMesh &mesh, const std::vector<cv::Point2f> &dst,
			      const cv::Matx33d &outside, algo::Point2f p)
{
	for (const cv::Vec3i &t : mesh.triangles) {
		double l0, l1, l2;
		if (!barycentric(mesh.pixels[t[0]], mesh.pixels[t[1]], mesh.pixels[t[2]], p.x, p.y, l0, l1, l2))
			continue;
		if (l0 < -1e-6 || l1 < -1e-6 || l2 < -1e-6)
			continue;
		return {static_cast<float>(l0 * dst[t[0]].x + l1 * dst[t[1]].x + l2 * dst[t[2]].x),
			static_cast<float>(l0 * dst[t[0]].y + l1 * dst[t[1]].y + l2 * dst[t[2]].y)};
	}
	const cv::Vec3d q = outside * cv::Vec3d(p.x, p.y, 1.0);
	return {static_cast<float>(q[0] / q[2]), static_cast<float>(q[1] / q[2])};
}

std::string json_vec(const Point3d &p)
{
	char b[128];
	std::snprintf(b, sizeof b, "[%.6f,%.6f,%.6f]", p.x, p.y, p.z);
	return b;
}

int usage(const char *why)
{
	std::fprintf(stderr,
		     "gazed-make-sequence: %s\n"
		     "usage: gazed-make-sequence --photo FACE.jpg --out FILE.gzrec [--truth FILE.jsonl]\n"
		     "         [--script FILE | --scenario 'cmd; cmd; ...'] [--fps N] [--size W H]\n"
		     "         [--seed N] [--model shape_predictor_68_face_landmarks.dat] [--png-dir DIR]\n"
		     "         [--warp depth|plane]\n"
		     "script commands (one per line, # comments): see docs/SYNTHETIC_SEQUENCES.md\n",
		     why);
	return 2;
}

} // namespace

int main(int argc, char **argv)
{
	std::string photo_path, out_path, truth_path, script_path, scenario, png_dir;
	std::string model_path = GAZED_DLIB_LANDMARK_MODEL;
	std::string warp_mode = "depth";
	double fps_override = 0.0, seed_override = -1.0;
	int width_override = 0, height_override = 0;
	for (int i = 1; i < argc; i++) {
		std::string a = argv[i];
		auto need = [&](int n) {
			if (i + n >= argc) {
				std::fprintf(stderr, "gazed-make-sequence: %s needs %d value(s)\n", a.c_str(), n);
				std::exit(2);
			}
		};
		if (a == "--help" || a == "-h")
			return usage("help");
		need(1);
		if (a == "--photo")
			photo_path = argv[++i];
		else if (a == "--out")
			out_path = argv[++i];
		else if (a == "--truth")
			truth_path = argv[++i];
		else if (a == "--script")
			script_path = argv[++i];
		else if (a == "--scenario")
			scenario = argv[++i];
		else if (a == "--model")
			model_path = argv[++i];
		else if (a == "--png-dir")
			png_dir = argv[++i];
		else if (a == "--warp") {
			warp_mode = argv[++i];
			if (warp_mode != "depth" && warp_mode != "plane")
				return usage("--warp is depth or plane");
		}
		else if (a == "--fps") {
			if (!parse_double(argv[++i], fps_override) || fps_override <= 0 || fps_override > 1000)
				return usage("--fps must be in (0, 1000]");
		} else if (a == "--seed") {
			if (!parse_double(argv[++i], seed_override) || seed_override < 0)
				return usage("--seed must be >= 0");
		} else if (a == "--size") {
			need(2);
			double w = 0, h = 0;
			if (!parse_double(argv[i + 1], w) || !parse_double(argv[i + 2], h) || w < 64 || h < 64 ||
			    w > 4096 || h > 4096)
				return usage("--size needs WIDTH HEIGHT in 64..4096");
			width_override = static_cast<int>(w);
			height_override = static_cast<int>(h);
			i += 2;
		} else
			return usage(("unknown option " + a).c_str());
	}
	if (photo_path.empty() || out_path.empty())
		return usage("--photo and --out are required");
	if (!script_path.empty() && !scenario.empty())
		return usage("give --script or --scenario, not both");
	if (truth_path.empty())
		truth_path = out_path + ".truth.jsonl";

	std::string error;
	Script script;
	if (!script_path.empty()) {
		std::ifstream in(script_path);
		if (!in)
			return std::fprintf(stderr, "gazed-make-sequence: cannot read script %s\n", script_path.c_str()), 2;
		if (!parse_script(in, script_path, script, error))
			return std::fprintf(stderr, "gazed-make-sequence: %s\n", error.c_str()), 2;
	} else {
		std::string text = scenario.empty() ? kDefaultScript : scenario;
		if (!scenario.empty())
			std::replace(text.begin(), text.end(), ';', '\n');
		std::istringstream in(text);
		if (!parse_script(in, scenario.empty() ? "default scenario" : "--scenario", script, error))
			return std::fprintf(stderr, "gazed-make-sequence: %s\n", error.c_str()), 2;
	}
	if (fps_override > 0)
		script.fps = fps_override;
	if (seed_override >= 0)
		script.seed = static_cast<std::uint64_t>(seed_override);
	if (width_override > 0) {
		script.width = width_override;
		script.height = height_override;
	}
	const int W = script.width, H = script.height;

	// The photo, scaled to cover the frame and centre-cropped.
	cv::Mat photo = cv::imread(photo_path, cv::IMREAD_GRAYSCALE);
	if (photo.empty())
		return std::fprintf(stderr, "gazed-make-sequence: cannot read photo %s\n", photo_path.c_str()), 3;
	// Scaled to fill the frame height (as gazed-make-replay), centred; a
	// narrow photo is widened with its replicated border.
	double s = double(H) / photo.rows;
	cv::Mat scaled;
	cv::resize(photo, scaled, cv::Size(), s, s, s < 1 ? cv::INTER_AREA : cv::INTER_LINEAR);
	cv::Mat base;
	if (scaled.cols >= W) {
		base = scaled(cv::Rect((scaled.cols - W) / 2, 0, W, H)).clone();
	} else {
		int left = (W - scaled.cols) / 2;
		cv::copyMakeBorder(scaled, base, 0, 0, left, W - scaled.cols - left, cv::BORDER_REPLICATE);
	}

	// Landmarks and head pose with the project's tracker (the identity and
	// focal estimation wants a few frames: feed the photo repeatedly).
	algo::ShapePredictorModel model;
	if (!daemon::load_dlib_landmark_model(model_path, model, error))
		return std::fprintf(stderr, "gazed-make-sequence: %s\n", error.c_str()), 4;
	algo::DlibFaceDetector detector(1);
	algo::Tracker tracker;
	algo::TrackerConfig tracker_config;
	if (!tracker.configure(tracker_config, model, detector, W, H, error))
		return std::fprintf(stderr, "gazed-make-sequence: %s\n", error.c_str()), 4;
	algo::FrameResult result;
	algo::GrayImageView view{base.data, W, H, static_cast<int>(base.step)};
	for (int k = 0; k < tracker_config.head_pose.calibration_frames + 5; k++)
		tracker.process(view, k, k * 33333333LL, k, result);
	if (!result.face || !result.head.valid)
		return std::fprintf(stderr, "gazed-make-sequence: no face (or no head pose) found in %s\n",
				    photo_path.c_str()), 5;
	const algo::HeadPoseEstimator &hp = tracker.head_pose();
	const double focal = hp.focal_px();
	const eyesynth::PinholeCamera camera{focal, W / 2.0, H / 2.0};
	std::array<double, 9> r0{};
	std::copy(result.head.rotation.begin(), result.head.rotation.end(), r0.begin());
	const Point3d t0{result.head.t_mm[0], result.head.t_mm[1], result.head.t_mm[2]};

	// Eyeball centres: mean of the identity-fitted neutral eyelid points +
	// 12.5 mm along the head's +z (algo/eyeball.h), in camera coordinates.
	std::array<double, algo::kNumIdentityModes> identity{};
	for (int k = 0; k < algo::kNumIdentityModes; k++)
		identity[k] = hp.identity()[k];
	algo::ModelShape neutral;
	algo::face_synthesize(identity.data(), nullptr, neutral);
	Point3d centre0[2];
	std::array<algo::Point2f, 6> lids0[2];
	for (int e = 0; e < 2; e++) {
		int first = e == 0 ? algo::kRightEyeFirstLandmark : algo::kLeftEyeFirstLandmark;
		Point3d m{};
		for (int k = 0; k < 6; k++) {
			m.x += neutral[first + k].x / 6;
			m.y += neutral[first + k].y / 6;
			m.z += neutral[first + k].z / 6;
			lids0[e][k] = result.landmarks[first + k];
		}
		m.z += eyesynth::kEyeballRadiusMm;
		Point3d c = mat_vec(r0, m);
		centre0[e] = {c.x + t0.x, c.y + t0.y, c.z + t0.z};
	}

	// The depth-aware warp's mesh; without one, the face plane's homography.
	WarpMesh mesh;
	bool depth_warp = warp_mode == "depth";
	// The mean shape's depths, not the identity fit's: a single photo does
	// not constrain depth (the fit of grace_hopper.jpg put its nose tip
	// 94 mm behind the eyes, nose_protrusion -129 mm at sigma 2.5).
	if (depth_warp && !build_warp_mesh(result.landmarks.data(), algo::face_mean_shape(), r0, t0, camera,
					   mesh, error)) {
		std::fprintf(stderr, "gazed-make-sequence: no depth warp (%s): warping with the face plane\n",
			     error.c_str());
		depth_warp = false;
	}
	std::vector<cv::Point2f> mesh_dst(mesh.points.size());
	std::vector<float> mesh_depth(mesh.points.size());
	cv::Mat map_x(H, W, CV_32FC1), map_y(H, W, CV_32FC1), zbuf(H, W, CV_32FC1);

	// Appearance measured from the photo's own eyes: sclera and iris grey.
	algo::SplitMix64 rng{script.seed * 0x9e3779b97f4a7c15ull + 3};
	eyesynth::EyeAppearance appearance[2];
	for (int e = 0; e < 2; e++) {
		std::vector<int> inside;
		for (int y = 0; y < H; y++)
			for (int x = 0; x < W; x++) {
				float dx = x - 0.5f * (lids0[e][0].x + lids0[e][3].x);
				if (std::fabs(dx) > 60)
					continue;
				if (eyesynth::lid_aperture_distance(lids0[e], algo::EyeSide::Right,
								    {float(x), float(y)}) < -0.5f)
					inside.push_back(base.at<std::uint8_t>(y, x));
			}
		std::sort(inside.begin(), inside.end());
		double bright = inside.empty() ? 170 : inside[inside.size() * 9 / 10];
		double dark = inside.empty() ? 40 : inside[inside.size() / 10];
		eyesynth::EyeAppearance &ap = appearance[e];
		ap.light_level = 1.0;
		ap.sclera_level = std::clamp(bright / 255.0 * 1.05, 0.3, 0.95);
		ap.iris_level = std::clamp(dark / 255.0 * 1.4, 0.04, 0.6);
		ap.pupil_level = std::min(0.05, ap.iris_level * 0.4);
		ap.iris_texture = 0.3;
		ap.lash_amount = 0.5;
		ap.lash_darkness = 0.55;
		ap.glint = 0.8;
		ap.light_x = 0.3;
		ap.light_y = -1.0;
		ap.vein_amount = 0.15;
		ap.texture_seed = rng.next();
	}
	// The photo with its eyes erased for open lids, and for shut ones; a
	// frame blends the two over each eye by its closure (1 - openness).
	cv::Mat erased = base.clone(), erased_shut = base.clone();
	cv::Rect eye_box[2];
	for (int e = 0; e < 2; e++) {
		const std::uint64_t seed = rng.next();
		erase_eye(erased, lids0[e], kEraseAboveOpen, seed);
		erase_eye(erased_shut, lids0[e], kEraseAboveClosed, seed);
		float minx = 1e9f, maxx = -1e9f, miny = 1e9f, maxy = -1e9f;
		for (const auto &p : lids0[e]) {
			minx = std::min(minx, p.x);
			maxx = std::max(maxx, p.x);
			miny = std::min(miny, p.y);
			maxy = std::max(maxy, p.y);
		}
		const float ew = maxx - minx;
		eye_box[e] = cv::Rect(static_cast<int>(minx - ew), static_cast<int>(miny - ew),
				      static_cast<int>(3 * ew), static_cast<int>(maxy - miny + 2 * ew)) &
			     cv::Rect(0, 0, base.cols, base.rows);
	}
	cv::Mat blended = erased.clone();

	// The face plane for the warp: through the head origin, facing the camera.
	const Point3d n0 = mat_vec(r0, Point3d{0, 0, -1});
	const double d0 = n0.x * t0.x + n0.y * t0.y + n0.z * t0.z;

	hal::RecordingWriter writer;
	if (!writer.open(out_path, W, H, hal::PixelFormat::Gray8, script.fps, error))
		return std::fprintf(stderr, "gazed-make-sequence: %s\n", error.c_str()), 6;
	std::FILE *truth = std::fopen(truth_path.c_str(), "w");
	if (!truth)
		return std::fprintf(stderr, "gazed-make-sequence: cannot create %s\n", truth_path.c_str()), 6;
	std::fprintf(truth,
		     "{\"header\":true,\"format\":\"gazed-sequence-truth\",\"version\":1,\"photo\":\"%s\","
		     "\"width\":%d,\"height\":%d,\"fps\":%.6f,\"seed\":%llu,\"focal_px\":%.4f,\"cx\":%.4f,"
		     "\"cy\":%.4f,\"eyeball_radius_mm\":12.5,\"iris_radius_mm\":6.0,\"pupil_radius_mm\":2.0,"
		     "\"warp\":\"%s\",\"photo_head\":{\"yaw_deg\":%.4f,\"pitch_deg\":%.4f,\"roll_deg\":%.4f,\"t_mm\":%s}}\n",
		     photo_path.c_str(), W, H, script.fps, (unsigned long long)script.seed, focal, camera.cx,
		     camera.cy, depth_warp ? "depth" : "plane", result.head.yaw_deg, result.head.pitch_deg, result.head.roll_deg,
		     json_vec(t0).c_str());

	// Walk the segments frame by frame.
	FrameState state;
	state.target.yaw = 0;
	state.target.pitch = 0;
	double total = 0.0;
	for (const Segment &seg : script.segments)
		total += seg.duration;
	const long frames = std::max(1L, static_cast<long>(std::floor(total * script.fps + 1e-9)));
	double head_from[6] = {};
	int fixation_index = -1;
	std::size_t current = static_cast<std::size_t>(-1);
	double seg_start = 0.0;
	cv::Mat frame(H, W, CV_8UC1);
	std::uint64_t noise_seed = rng.next();
	long written = 0;
	for (long f = 0; f < frames; f++) {
		const double t = f / script.fps;
		// Segment of this frame.
		double acc = 0.0;
		std::size_t idx = 0;
		for (; idx < script.segments.size(); idx++) {
			if (t < acc + script.segments[idx].duration)
				break;
			acc += script.segments[idx].duration;
		}
		idx = std::min(idx, script.segments.size() - 1);
		const Segment &seg = script.segments[idx];
		if (idx != current) {
			// Entering: finish the previous segment's effect.
			if (current != static_cast<std::size_t>(-1)) {
				const Segment &prev = script.segments[current];
				if (prev.kind == SegmentKind::Head)
					std::copy(prev.head, prev.head + 6, state.head);
				if (prev.kind == SegmentKind::Saccade)
					state.target = prev.target;
			}
			current = idx;
			seg_start = acc;
			std::copy(state.head, state.head + 6, head_from);
			if (seg.kind == SegmentKind::Fixate) {
				fixation_index++;
				if (seg.has_target)
					state.target = seg.target;
			}
			if (seg.kind == SegmentKind::Saccade)
				state.from = state.target;
		}
		const double local = t - seg_start, x = local / seg.duration;
		state.events.clear();
		state.face = true;
		state.openness[0] = state.openness[1] = 1.0;
		state.saccade_t = -1.0;
		char label[64];
		switch (seg.kind) {
		case SegmentKind::Fixate:
			std::snprintf(label, sizeof label, "fixation %d", fixation_index);
			state.events.push_back(label);
			break;
		case SegmentKind::Saccade:
			state.saccade_t = smooth(x);
			state.events.push_back("saccade");
			break;
		case SegmentKind::Blink: {
			bool deliberate = seg.duration >= 0.35;
			double o = blink_openness(local, seg.duration, deliberate);
			state.openness[0] = state.openness[1] = o;
			state.events.push_back(deliberate ? "blink_deliberate" : "blink_ordinary");
			break;
		}
		case SegmentKind::Wink:
			state.openness[seg.wink_eye] = blink_openness(local, seg.duration, true);
			state.events.push_back(seg.wink_eye == 1 ? "wink_left" : "wink_right");
			break;
		case SegmentKind::DoubleBlink: {
			double each = 0.5 * (seg.duration - seg.gap);
			double o = 1.0;
			if (local < each)
				o = blink_openness(local, each, false);
			else if (local >= each + seg.gap)
				o = blink_openness(local - each - seg.gap, each, false);
			state.openness[0] = state.openness[1] = o;
			state.events.push_back("double_blink");
			state.events.push_back("blink_ordinary");
			break;
		}
		case SegmentKind::Head:
			for (int k = 0; k < 6; k++)
				state.head[k] = head_from[k] + (seg.head[k] - head_from[k]) * smooth(x);
			state.events.push_back("head_motion");
			break;
		case SegmentKind::Lost:
			state.face = false;
			state.events.push_back("face_lost");
			break;
		}

		// Head motion about the head origin: p' = Rm (p - t0) + t0 + dt.
		eyesynth::HeadPoseSpec motion;
		motion.yaw_deg = state.head[0];
		motion.pitch_deg = state.head[1];
		motion.roll_deg = state.head[2];
		const std::array<double, 9> rm = eyesynth::head_rotation(motion);
		const Point3d dt{state.head[3], state.head[4], state.head[5]};
		if (seg.kind == SegmentKind::Lost && seg.lost_out)
			state.face = true; // the face slides out sideways and back (warp)
		auto move = [&](const Point3d &p) {
			Point3d q = mat_vec(rm, Point3d{p.x - t0.x, p.y - t0.y, p.z - t0.z});
			return Point3d{q.x + t0.x + dt.x, q.y + t0.y + dt.y, q.z + t0.z + dt.z};
		};
		// Plane homography H = K (Rm + tau n^T / d) K^-1, tau = t0 + dt - Rm t0.
		Point3d rt0 = mat_vec(rm, t0);
		Point3d tau{t0.x + dt.x - rt0.x, t0.y + dt.y - rt0.y, t0.z + dt.z - rt0.z};
		double out_shift = 0.0;
		if (seg.kind == SegmentKind::Lost && seg.lost_out)
			out_shift = 1.5 * W * smooth(std::min(1.0, 4.0 * x)) * (1.0 - smooth((x - 0.75) * 4.0));
		const cv::Matx33d K(focal, 0, camera.cx, 0, focal, camera.cy, 0, 0, 1);
		const cv::Matx33d shift(1, 0, out_shift, 0, 1, 0, 0, 0, 1);
		// The plane n0 . X = d, facing along the head's -z.
		auto plane_homography = [&](double d) {
			cv::Matx33d M(rm[0] + tau.x * n0.x / d, rm[1] + tau.x * n0.y / d, rm[2] + tau.x * n0.z / d,
				      rm[3] + tau.y * n0.x / d, rm[4] + tau.y * n0.y / d, rm[5] + tau.y * n0.z / d,
				      rm[6] + tau.z * n0.x / d, rm[7] + tau.z * n0.y / d, rm[8] + tau.z * n0.z / d);
			return shift * K * M * K.inv();
		};
		// The plane warp: the face plane through the head origin. The
		// depth warp: its mesh, the outer ring's plane beyond it. Without
		// an offset both are the identity: such frames take the plane
		// path, so they stay exactly what they were.
		bool offset = out_shift != 0.0;
		for (int k = 0; k < 6; k++)
			offset = offset || state.head[k] != 0.0;
		const bool mesh_warp = depth_warp && offset;
		const cv::Matx33d Hm = mesh_warp ? plane_homography(d0 - mesh.plane_z) : plane_homography(d0);
		if (mesh_warp)
			for (std::size_t k = 0; k < mesh.points.size(); k++) {
				const Point3d q = move(mesh.points[k]);
				const algo::Point2f px = eyesynth::project(camera, q);
				mesh_dst[k] = {static_cast<float>(px.x + out_shift), px.y};
				mesh_depth[k] = static_cast<float>(q.z);
			}
		auto warp_pt = [&](algo::Point2f p) {
			if (mesh_warp)
				return warp_mesh_point(mesh, mesh_dst, Hm, p);
			cv::Vec3d q = Hm * cv::Vec3d(p.x, p.y, 1.0);
			return algo::Point2f{static_cast<float>(q[0] / q[2]), static_cast<float>(q[1] / q[2])};
		};

		std::string line;
		char buf[512];
		std::snprintf(buf, sizeof buf, "{\"frame\":%ld,\"t_ns\":%lld", f,
			      static_cast<long long>(std::llround(t * 1e9)));
		line += buf;
		bool face_visible = state.face;
		if (!state.face) {
			frame.setTo(cv::Scalar(118));
		} else {
			const cv::Mat *source = &erased;
			for (int e = 0; e < 2; e++) {
				const double shut = std::clamp(1.0 - state.openness[e], 0.0, 1.0);
				if (shut <= 0.0 || eye_box[e].empty())
					continue;
				if (source == &erased)
					erased.copyTo(blended);
				cv::addWeighted(erased(eye_box[e]), 1.0 - shut, erased_shut(eye_box[e]), shut, 0.0,
						blended(eye_box[e]));
				source = &blended;
			}
			const int border = out_shift != 0.0 ? cv::BORDER_CONSTANT : cv::BORDER_REPLICATE;
			if (mesh_warp) {
				build_warp_map(mesh, mesh_dst, mesh_depth, Hm, map_x, map_y, zbuf);
				cv::remap(*source, frame, map_x, map_y, cv::INTER_LINEAR, border, cv::Scalar(118));
			} else {
				cv::warpPerspective(*source, frame, Hm, frame.size(), cv::INTER_LINEAR, border,
						    cv::Scalar(118));
			}
			// A face sliding out has no eye truth for the whole segment
			// (the shift is not a 3D motion).
			if (seg.kind == SegmentKind::Lost)
				face_visible = false;
		}
		std::string eyes_json;
		if (face_visible) {
			for (int e = 0; e < 2; e++) {
				eyesynth::EyeScene scene;
				scene.camera = camera;
				scene.camera.cx += out_shift;
				scene.side = e == 0 ? algo::EyeSide::Right : algo::EyeSide::Left;
				scene.eyeball_centre_mm = move(centre0[e]);
				// Gaze: towards the point, or the scripted direction.
				auto dir_of = [&](const Target &tg) {
					if (tg.point)
						return unit(Point3d{tg.p.x - scene.eyeball_centre_mm.x, tg.p.y - scene.eyeball_centre_mm.y,
								    tg.p.z - scene.eyeball_centre_mm.z});
					return eyesynth::gaze_direction(tg.yaw, tg.pitch);
				};
				Point3d g = dir_of(state.target);
				if (state.saccade_t >= 0.0) {
					Point3d a = dir_of(state.from), b = dir_of(seg.target);
					double k = state.saccade_t;
					g = unit(Point3d{a.x + (b.x - a.x) * k, a.y + (b.y - a.y) * k, a.z + (b.z - a.z) * k});
				}
				scene.gaze = g;
				// Lids: the photo's, moved with the gaze's elevation (lids_follow),
				// closing the upper lid onto the lower one (the face model's
				// eyelid mode: up 1, lower 0.15), then warped.
				double o = state.openness[e];
				const int up[2] = {1, 2}, lo[2] = {5, 4};
				std::array<algo::Point2f, 6> open_lids = lids0[e];
				const double follow_up = script.lid_follow_upper,
					     follow_low = script.lid_follow_lower;
				if (follow_up != 0.0 || follow_low != 0.0) {
					// Real lids ride on the eye: with fixed ones the narrow eyes
					// of grace_hopper.jpg, looking down at a screen below the
					// camera, hide their iris centres under the lower lid. The
					// travel is the iris centre's on the eyeball, in the head
					// frame, from the photo's gaze (at the camera), drawn at the
					// photo's scale across the corner line.
					const Point3d &c0 = centre0[e];
					const std::array<double, 9> rh = mat_mul(rm, r0);
					const Point3d gh = mat_vec_transposed(rh, g);
					const Point3d ref =
						mat_vec_transposed(r0, unit(Point3d{-c0.x, -c0.y, -c0.z}));
					const double travel = kIrisDiscDepthMm * (gh.y - ref.y) * focal / c0.z;
					const algo::Point2f &a = lids0[e][0], &b = lids0[e][3];
					double nx = -(b.y - a.y), ny = b.x - a.x;
					const double len = std::hypot(nx, ny);
					if (ny < 0.0)
						nx = -nx, ny = -ny;
					nx /= len;
					ny /= len;
					for (int k = 0; k < 2; k++) {
						algo::Point2f &pu = open_lids[up[k]], &pl = open_lids[lo[k]];
						pu.x += static_cast<float>(follow_up * travel * nx);
						pu.y += static_cast<float>(follow_up * travel * ny);
						pl.x += static_cast<float>(follow_low * travel * nx);
						pl.y += static_cast<float>(follow_low * travel * ny);
					}
				}
				std::array<algo::Point2f, 6> lids = open_lids;
				for (int k = 0; k < 2; k++) {
					algo::Point2f pu = open_lids[up[k]], pl = open_lids[lo[k]];
					double c = (1.0 - o) / 1.15;
					algo::Point2f nu{static_cast<float>(pu.x + c * (pl.x - pu.x)), static_cast<float>(pu.y + c * (pl.y - pu.y))};
					algo::Point2f nl{static_cast<float>(pl.x - 0.15 * c * (pl.x - pu.x)), static_cast<float>(pl.y - 0.15 * c * (pl.y - pu.y))};
					if (o <= 0.0)
						nu = nl;
					lids[up[k]] = nu;
					lids[lo[k]] = nl;
				}
				for (auto &p : lids)
					p = warp_pt(p);
				scene.lids = lids;
				scene.appearance = appearance[e];
				float minx = 1e9f, maxx = -1e9f, miny = 1e9f, maxy = -1e9f;
				for (auto &p : lids) {
					minx = std::min(minx, p.x);
					maxx = std::max(maxx, p.x);
					miny = std::min(miny, p.y);
					maxy = std::max(maxy, p.y);
				}
				float ew = maxx - minx;
				algo::RectI region{static_cast<long>(minx - 0.3f * ew), static_cast<long>(miny - 0.3f * ew),
						   static_cast<long>(maxx + 0.3f * ew), static_cast<long>(maxy + 0.3f * ew)};
				eyesynth::MutableGrayView target{frame.data, W, H, static_cast<int>(frame.step)};
				if (eyesynth::render_eye_scene(scene, eyesynth::SkinMode::KeepImage, target, nullptr, 0,
							       region, error) < 0)
					return std::fprintf(stderr, "gazed-make-sequence: frame %ld: %s\n", f, error.c_str()), 7;
				const Point3d &c = scene.eyeball_centre_mm;
				const double disc = kIrisDiscDepthMm;
				algo::Point2f pupil = eyesynth::project(scene.camera, Point3d{c.x + disc * g.x, c.y + disc * g.y, c.z + disc * g.z});
				bool visible = eyesynth::lid_aperture_distance(lids, scene.side, pupil) < 0.0f;
				bool closed = o < eyesynth::kClosedOpenness || !visible;
				std::snprintf(buf, sizeof buf,
					      ",\"%s\":{\"gaze\":%s,\"pupil_px\":[%.3f,%.3f],\"pupil_visible\":%s,"
					      "\"openness\":%.4f,\"closed\":%s,\"eyeball_centre_mm\":%s,\"lids_px\":[",
					      e == 0 ? "right" : "left", json_vec(g).c_str(), pupil.x, pupil.y,
					      visible ? "true" : "false", o, closed ? "true" : "false", json_vec(c).c_str());
				eyes_json += buf;
				for (int k = 0; k < 6; k++) {
					std::snprintf(buf, sizeof buf, "%s[%.3f,%.3f]", k ? "," : "", lids[k].x, lids[k].y);
					eyes_json += buf;
				}
				eyes_json += "]}";
			}
		}
		// Sensor noise, different in every frame.
		if (script.noise > 0.0) {
			algo::SplitMix64 nrng{noise_seed + static_cast<std::uint64_t>(f) * 0x9e3779b97f4a7c15ull};
			for (int y = 0; y < H; y++) {
				std::uint8_t *row = frame.ptr<std::uint8_t>(y);
				for (int xx = 0; xx < W; xx++) {
					std::uint64_t r = nrng.next();
					double n = (static_cast<double>((r & 0xffff) + ((r >> 16) & 0xffff) + ((r >> 32) & 0xffff) + (r >> 48)) / 65536.0 - 2.0) * 1.7320508;
					int v = static_cast<int>(std::lround(row[xx] + script.noise * n));
					row[xx] = static_cast<std::uint8_t>(std::clamp(v, 0, 255));
				}
			}
		}
		std::array<double, 9> rf = mat_mul(rm, r0);
		double pitch = std::asin(std::clamp(rf[7], -1.0, 1.0)) * 180.0 / kPi;
		double yaw = std::atan2(rf[6], rf[8]) * 180.0 / kPi;
		double roll = std::atan2(-rf[1], rf[4]) * 180.0 / kPi;
		Point3d tf{t0.x + dt.x, t0.y + dt.y, t0.z + dt.z};
		std::snprintf(buf, sizeof buf, ",\"face\":%s", face_visible ? "true" : "false");
		line += buf;
		line += ",\"events\":[";
		for (std::size_t k = 0; k < state.events.size(); k++)
			line += (k ? ",\"" : "\"") + state.events[k] + "\"";
		line += "]";
		if (face_visible) {
			std::snprintf(buf, sizeof buf,
				      ",\"head\":{\"yaw_deg\":%.4f,\"pitch_deg\":%.4f,\"roll_deg\":%.4f,\"t_mm\":%s}",
				      yaw, pitch, roll, json_vec(tf).c_str());
			line += buf;
			line += eyes_json;
			// Where the warp put the photo's 68 landmarks (the tracker's
			// estimate on the photo, moved).
			line += ",\"landmarks_px\":[";
			for (int k = 0; k < algo::kNumLandmarks; k++) {
				const algo::Point2f q = warp_pt(result.landmarks[k]);
				std::snprintf(buf, sizeof buf, "%s[%.2f,%.2f]", k ? "," : "", q.x, q.y);
				line += buf;
			}
			line += "]";
		}
		line += "}\n";
		std::fputs(line.c_str(), truth);

		hal::FrameView fv;
		fv.data = frame.data;
		fv.bytes = static_cast<std::size_t>(W) * H;
		fv.format = hal::PixelFormat::Gray8;
		fv.width = W;
		fv.height = H;
		fv.stride = static_cast<int>(frame.step);
		fv.t_ns = static_cast<std::int64_t>(std::llround(t * 1e9));
		fv.sequence = static_cast<std::uint64_t>(f);
		if (!writer.write_frame(fv, {}, error))
			return std::fprintf(stderr, "gazed-make-sequence: %s\n", error.c_str()), 6;
		if (!png_dir.empty()) {
			char name[64];
			std::snprintf(name, sizeof name, "/frame_%05ld.png", f);
			cv::imwrite(png_dir + name, frame);
		}
		written++;
	}
	if (!writer.close(error))
		return std::fprintf(stderr, "gazed-make-sequence: %s\n", error.c_str()), 6;
	if (std::fclose(truth) != 0)
		return std::fprintf(stderr, "gazed-make-sequence: write failed for %s\n", truth_path.c_str()), 6;
	std::printf("gazed-make-sequence: %ld frames (%.2f s at %.2f fps) to %s, truth %s; focal %.1f px, "
		    "head yaw %.1f pitch %.1f roll %.1f deg\n",
		    written, total, script.fps, out_path.c_str(), truth_path.c_str(), focal,
		    result.head.yaw_deg, result.head.pitch_deg, result.head.roll_deg);
	return 0;
}
