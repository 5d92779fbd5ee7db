#include "algo/pointer.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>

#include <Eigen/Dense>

namespace gazed::algo {

namespace {

constexpr double kDeg = M_PI / 180.0;

using Vec3 = std::array<double, 3>;
using Mat3 = std::array<double, 9>;

Vec3 mul(const Mat3 &m, const Vec3 &v)
{
	return { m[0] * v[0] + m[1] * v[1] + m[2] * v[2], m[3] * v[0] + m[4] * v[1] + m[5] * v[2],
		 m[6] * v[0] + m[7] * v[1] + m[8] * v[2] };
}

Vec3 mul_transposed(const Mat3 &m, const Vec3 &v)
{
	return { m[0] * v[0] + m[3] * v[1] + m[6] * v[2], m[1] * v[0] + m[4] * v[1] + m[7] * v[2],
		 m[2] * v[0] + m[5] * v[1] + m[8] * v[2] };
}

double dot(const Vec3 &a, const Vec3 &b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }

Vec3 unit(const Vec3 &v)
{
	const double n = std::sqrt(dot(v, v));
	return n > 0.0 ? Vec3{ v[0] / n, v[1] / n, v[2] / n } : Vec3{ 0.0, 0.0, -1.0 };
}

double angle_deg(const Vec3 &a, const Vec3 &b)
{
	return std::acos(std::clamp(dot(unit(a), unit(b)), -1.0, 1.0)) / kDeg;
}

constexpr Mat3 kIdentity{ 1, 0, 0, 0, 1, 0, 0, 0, 1 };

// The direction from origin to a screen pixel, in the fit frame.
Angles target_angles(const ScreenGeometry &screen, const PointerRay &ray, double x_px, double y_px)
{
	const Vec3 p = screen_pixel_to_camera(screen, x_px, y_px);
	const Vec3 d = unit({ p[0] - ray.origin_mm[0], p[1] - ray.origin_mm[1], p[2] - ray.origin_mm[2] });
	return direction_angles(mul_transposed(ray.frame, d));
}

ScreenPoint corrected_point(const ScreenGeometry &screen, const PointerFit &fit, const Vec3 &origin,
			    const Mat3 &frame, const Angles &measured, const Angles &head)
{
	const Angles a = fit.valid ? corrected_angles(fit, measured, head) : measured;
	return intersect_screen(screen, origin, mul(frame, angles_direction(a)));
}

bool parse_numbers(std::string_view text, double *out, int n)
{
	std::string copy(text);
	const char *p = copy.c_str();
	for (int i = 0; i < n; ++i) {
		char *end = nullptr;
		out[i] = std::strtod(p, &end);
		if (end == p || !std::isfinite(out[i]))
			return false;
		p = end;
	}
	while (*p == ' ' || *p == '\t' || *p == '\r')
		++p;
	return *p == '\0';
}

} // namespace

const char *pointer_source_name(PointerSource source)
{
	return source == PointerSource::Head ? "head" : "gaze";
}

bool parse_pointer_source(std::string_view text, PointerSource &source)
{
	if (text == "gaze")
		source = PointerSource::Gaze;
	else if (text == "head")
		source = PointerSource::Head;
	else
		return false;
	return true;
}

Angles direction_angles(const std::array<double, 3> &d)
{
	return { std::atan2(d[0], -d[2]), std::asin(std::clamp(d[1], -1.0, 1.0)) };
}

std::array<double, 3> angles_direction(const Angles &a)
{
	return { std::cos(a.pitch) * std::sin(a.yaw), std::sin(a.pitch),
		 -std::cos(a.pitch) * std::cos(a.yaw) };
}

const char *calibration_model_name(CalibrationModel model)
{
	return model == CalibrationModel::Bilinear ? "bilinear" : "affine";
}

bool parse_calibration_model(std::string_view text, CalibrationModel &model)
{
	if (text == "affine")
		model = CalibrationModel::Affine;
	else if (text == "bilinear")
		model = CalibrationModel::Bilinear;
	else
		return false;
	return true;
}

Angles apply_fit(const PointerFit &fit, const Angles &m)
{
	const double cross = m.yaw * m.pitch;
	return { fit.yaw[0] + fit.yaw[1] * m.yaw + fit.yaw[2] * m.pitch + fit.yaw[3] * cross,
		 fit.pitch[0] + fit.pitch[1] * m.yaw + fit.pitch[2] * m.pitch + fit.pitch[3] * cross };
}

Angles head_angles(const std::array<double, 9> &r)
{
	return direction_angles({ -r[2], -r[5], -r[8] });
}

namespace {

// The compensation's terms at a turn (dy, dp), rad.
std::array<double, 5> head_terms(double dy, double dp)
{
	return { dy, dp, dy * dy, dp * dp, dy * dp };
}

} // namespace

Angles head_compensation_error(const HeadCompensation &h, const Angles &head)
{
	if (!h.valid)
		return {};
	const std::array<double, 5> x =
		head_terms(std::clamp(head.yaw - h.reference.yaw, h.low.yaw, h.high.yaw),
			   std::clamp(head.pitch - h.reference.pitch, h.low.pitch, h.high.pitch));
	Angles e;
	for (int i = 0; i < 5; ++i) {
		e.yaw += h.yaw[i] * x[i];
		e.pitch += h.pitch[i] * x[i];
	}
	return e;
}

Angles corrected_angles(const PointerFit &fit, const Angles &measured, const Angles &head)
{
	Angles a = apply_fit(fit, measured);
	const Angles e = head_compensation_error(fit.head, head);
	a.yaw -= e.yaw;
	a.pitch -= e.pitch;
	return a;
}

namespace {

// d(corrected) / d(measured) of the map at m.
double fit_jacobian_determinant(const PointerFit &fit, const Angles &m)
{
	const double yy = fit.yaw[1] + fit.yaw[3] * m.pitch, yp = fit.yaw[2] + fit.yaw[3] * m.yaw;
	const double py = fit.pitch[1] + fit.pitch[3] * m.pitch,
		     pp = fit.pitch[2] + fit.pitch[3] * m.yaw;
	return yy * pp - yp * py;
}

} // namespace

bool fit_pointer_map(const Angles *measured, const Angles *target, int n, CalibrationModel model,
		     PointerFit &fit, std::string &error)
{
	const bool bilinear = model == CalibrationModel::Bilinear;
	const int min_n = min_fit_targets(model);
	if (n < min_n) {
		error = std::string("an ") + (bilinear ? "bilinear" : "affine") + " fit needs at least " +
			std::to_string(min_n) + " fixations, got " + std::to_string(n);
		return false;
	}
	// Normal equations over (1, yaw, pitch, yaw pitch): fixed size, nothing
	// allocated. The cross term is taken about the fixations' mean, so its
	// column is not nearly the constant's for fixations off the centre.
	Eigen::Vector2d mean = Eigen::Vector2d::Zero();
	for (int i = 0; i < n; ++i)
		mean += Eigen::Vector2d(measured[i].yaw, measured[i].pitch) / n;
	Eigen::Matrix4d ata = Eigen::Matrix4d::Zero();
	Eigen::Matrix<double, 4, 2> atb = Eigen::Matrix<double, 4, 2>::Zero();
	for (int i = 0; i < n; ++i) {
		const double y = measured[i].yaw, p = measured[i].pitch;
		const Eigen::Vector4d row(1.0, y, p, bilinear ? (y - mean(0)) * (p - mean(1)) : 0.0);
		ata += row * row.transpose();
		atb += row * Eigen::RowVector2d(target[i].yaw, target[i].pitch);
	}
	// Spread of the measured angles: a pointer that did not move between
	// the targets (or only along a line) has nothing to fit.
	Eigen::Matrix2d cov = ata.block<2, 2>(1, 1) / n - mean * mean.transpose();
	const double spread = std::sqrt(std::max(0.0,
		Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d>(cov).eigenvalues()(0)));
	if (spread < 0.2 * kDeg) {
		char text[160];
		std::snprintf(text, sizeof(text),
			      "the measured directions of the %d fixations do not spread in 2D "
			      "(smallest spread %.2f deg): did the pointer follow the targets?",
			      n, spread / kDeg);
		error = text;
		return false;
	}
	// The cross term needs fixations off both axes (the corners); its
	// column's spread, in rad^2, against the square of the 2D spread.
	if (bilinear && !(ata(3, 3) / n > 0.05 * spread * spread * spread * spread)) {
		error = "the measured directions of the " + std::to_string(n) +
			" fixations leave the bilinear term undetermined (no fixations towards the "
			"corners): use calibration_model = \"affine\"";
		return false;
	}
	Eigen::Matrix<double, 4, 2> x = Eigen::Matrix<double, 4, 2>::Zero();
	if (bilinear)
		x = ata.ldlt().solve(atb);
	else
		x.topRows<3>() = ata.topLeftCorner<3, 3>().ldlt().solve(atb.topRows<3>());
	// Back from the centred cross term: c3 (y - my)(p - mp) expands into the
	// constant and linear coefficients.
	PointerFit result = fit;
	result.model = model;
	for (int j = 0; j < 2; ++j) {
		std::array<double, 4> &c = j == 0 ? result.yaw : result.pitch;
		const double c3 = x(3, j);
		c = { x(0, j) + c3 * mean(0) * mean(1), x(1, j) - c3 * mean(1), x(2, j) - c3 * mean(0),
		      c3 };
	}
	for (int i = 0; i < n; ++i)
		if (!(std::fabs(fit_jacobian_determinant(result, measured[i])) > 1e-3)) {
			error = "the fitted map folds at fixation " + std::to_string(i) +
				" (the measured directions cross each other)";
			return false;
		}
	result.valid = true;
	result.targets = n;
	double sum = 0.0;
	for (int i = 0; i < n; ++i) {
		const Angles c = apply_fit(result, measured[i]);
		const double e = angle_deg(angles_direction(c), angles_direction(target[i]));
		sum += e * e;
	}
	result.fit_rms_deg = std::sqrt(sum / n);
	fit = result;
	return true;
}

std::string format_pointer_fit(const PointerFit &fit)
{
	// A bilinear fit writes its cross-term coefficient as a fourth number.
	char cross_yaw[32] = "", cross_pitch[32] = "";
	if (fit.model == CalibrationModel::Bilinear) {
		std::snprintf(cross_yaw, sizeof(cross_yaw), " %.9g", fit.yaw[3]);
		std::snprintf(cross_pitch, sizeof(cross_pitch), " %.9g", fit.pitch[3]);
	}
	// A head compensation: three more lines, before the end.
	char head[400] = "";
	const HeadCompensation &h = fit.head;
	if (h.valid)
		std::snprintf(head, sizeof(head),
			      "head_reference %.9g %.9g %.9g %.9g %.9g %.9g\n"
			      "head_yaw %.9g %.9g %.9g %.9g %.9g\n"
			      "head_pitch %.9g %.9g %.9g %.9g %.9g\n",
			      h.reference.yaw, h.reference.pitch, h.low.yaw, h.high.yaw, h.low.pitch,
			      h.high.pitch, h.yaw[0], h.yaw[1], h.yaw[2], h.yaw[3], h.yaw[4], h.pitch[0],
			      h.pitch[1], h.pitch[2], h.pitch[3], h.pitch[4]);
	char centre[80] = "";
	if (fit.has_centre_residual)
		std::snprintf(centre, sizeof(centre), "centre_residual %.9g %.9g\n",
			      fit.centre_residual.yaw, fit.centre_residual.pitch);
	char text[1100];
	std::snprintf(text, sizeof(text),
		      "# gazed pointer calibration (docs/POINTER.md); angles in radians\n"
		      "gazed-pointer-calibration 1\n"
		      "source %s\n"
		      "yaw %.9g %.9g %.9g%s\n"
		      "pitch %.9g %.9g %.9g%s\n"
		      "targets %d\n"
		      "fit_rms_deg %.4f\n"
		      "validation_deg %.4f\n"
		      "validation_px %.2f\n"
		      "%s%s"
		      "end\n",
		      pointer_source_name(fit.source), fit.yaw[0], fit.yaw[1], fit.yaw[2],
		      cross_yaw, fit.pitch[0], fit.pitch[1], fit.pitch[2], cross_pitch, fit.targets,
		      fit.fit_rms_deg, fit.validation_deg, fit.validation_px, centre, head);
	return text;
}

bool parse_pointer_fit(std::string_view text, PointerFit &fit, std::string &error)
{
	PointerFit parsed;
	// The first 7 are required; the head compensation's 3 go together.
	constexpr int kRequired = 7, kKeys = 11;
	const char *keys[kKeys] = { "source",	    "yaw",	      "pitch",	  "targets",
				    "fit_rms_deg",  "validation_deg", "validation_px",
				    "head_reference", "head_yaw",      "head_pitch",
				    "centre_residual" };
	bool seen[kKeys] = {};
	bool header = false, end = false;
	int coefficients = 0;   // per angle: 3 or 4, the same for both
	int line_no = 0;
	std::size_t pos = 0;
	auto fail = [&](const std::string &why) {
		error = "line " + std::to_string(line_no) + ": " + why;
		return false;
	};
	while (pos < text.size()) {
		std::size_t eol = text.find('\n', pos);
		if (eol == std::string_view::npos)
			eol = text.size();
		std::string_view line = text.substr(pos, eol - pos);
		pos = eol + 1;
		++line_no;
		while (!line.empty() && (line.back() == '\r' || line.back() == ' ' || line.back() == '\t'))
			line.remove_suffix(1);
		if (line.empty() || line[0] == '#')
			continue;
		if (end)
			return fail("text after 'end'");
		if (!header) {
			if (line.rfind("gazed-pointer-calibration ", 0) != 0)
				return fail("not a gazed pointer calibration (expected "
					    "'gazed-pointer-calibration 1')");
			if (line != "gazed-pointer-calibration 1")
				return fail("unsupported version '" +
					    std::string(line.substr(26)) + "' (this gazed reads 1)");
			header = true;
			continue;
		}
		if (line == "end") {
			end = true;
			continue;
		}
		const std::size_t space = line.find(' ');
		const std::string_view key = line.substr(0, space);
		const std::string_view value =
			space == std::string_view::npos ? std::string_view() : line.substr(space + 1);
		int k = -1;
		for (int i = 0; i < kKeys; ++i)
			if (key == keys[i])
				k = i;
		if (k < 0)
			return fail("unknown key '" + std::string(key) + "'");
		if (seen[k])
			return fail(std::string(keys[k]) + " given twice");
		seen[k] = true;
		double v[6];
		switch (k) {
		case 0:
			if (!parse_pointer_source(value, parsed.source))
				return fail("source must be gaze or head, not '" + std::string(value) + "'");
			break;
		case 1:
		case 2:
		{
			// Three numbers: affine; four: bilinear (the cross term last).
			const int count = parse_numbers(value, v, 4) ? 4 : parse_numbers(value, v, 3) ? 3 : 0;
			if (count == 0)
				return fail(std::string(key) + " needs three numbers (affine) or four "
					    "(bilinear)");
			if (coefficients != 0 && count != coefficients)
				return fail("yaw and pitch need the same number of coefficients");
			coefficients = count;
			for (int i = 0; i < count; ++i)
				if (std::fabs(v[i]) > 100.0)
					return fail(std::string(key) + " coefficient out of range: " +
						    std::to_string(v[i]));
			std::array<double, 4> &c = k == 1 ? parsed.yaw : parsed.pitch;
			c = { v[0], v[1], v[2], count == 4 ? v[3] : 0.0 };
			parsed.model = count == 4 ? CalibrationModel::Bilinear : CalibrationModel::Affine;
			break;
		}
		case 3:
			if (!parse_numbers(value, v, 1) || v[0] != std::floor(v[0]) || v[0] < 3 ||
			    v[0] > kMaxCalibrationTargets)
				return fail("targets must be an integer 3.." +
					    std::to_string(kMaxCalibrationTargets));
			parsed.targets = int(v[0]);
			break;
		case 7:
		case 8:
		case 9:
		{
			const int count = k == 7 ? 6 : 5;
			if (!parse_numbers(value, v, count))
				return fail(std::string(key) + " needs " + std::to_string(count) +
					    " numbers");
			HeadCompensation &h = parsed.head;
			for (int i = 0; i < count; ++i)
				if (std::fabs(v[i]) > (k == 7 ? 2.0 : 100.0))
					return fail(std::string(key) + " number out of range: " +
						    std::to_string(v[i]));
			if (k == 7) {
				h.reference = { v[0], v[1] };
				h.low = { v[2], v[4] };
				h.high = { v[3], v[5] };
				if (!(h.low.yaw <= h.high.yaw && h.low.pitch <= h.high.pitch))
					return fail("head_reference: a range's low end is above its high end");
			} else {
				std::array<double, 5> &c = k == 8 ? h.yaw : h.pitch;
				std::copy(v, v + 5, c.begin());
			}
			break;
		}
		case 10:
			if (!parse_numbers(value, v, 2) || std::fabs(v[0]) > 1.0 || std::fabs(v[1]) > 1.0)
				return fail("centre_residual needs two numbers (rad, within +-1)");
			parsed.has_centre_residual = true;
			parsed.centre_residual = { v[0], v[1] };
			break;
		default:
			if (!parse_numbers(value, v, 1))
				return fail(std::string(key) + " needs a number");
			(k == 4 ? parsed.fit_rms_deg : k == 5 ? parsed.validation_deg : parsed.validation_px) = v[0];
			break;
		}
	}
	if (!header)
		return fail("empty: no 'gazed-pointer-calibration 1' line");
	for (int i = 0; i < kRequired; ++i)
		if (!seen[i])
			return fail("truncated: no '" + std::string(keys[i]) + "' line");
	const int head_lines = seen[7] + seen[8] + seen[9];
	if (head_lines != 0 && head_lines != 3)
		return fail("a head compensation needs all of head_reference, head_yaw and head_pitch");
	if (head_lines == 3 && parsed.source != PointerSource::Gaze)
		return fail("a head compensation is for the gaze source only");
	parsed.head.valid = head_lines == 3;
	if (!end)
		return fail("truncated: no 'end' line");
	// A map that folds the plane (or nearly) cannot come from a calibration.
	const double det = parsed.yaw[1] * parsed.pitch[2] - parsed.yaw[2] * parsed.pitch[1];
	if (!(std::fabs(det) > 1e-3))
		return fail("the yaw and pitch coefficients are singular (determinant " +
			    std::to_string(det) + ")");
	parsed.valid = true;
	fit = parsed;
	return true;
}

PointerRay pointer_ray(const FrameResult &result, PointerSource source)
{
	PointerRay ray;
	const HeadPose &head = result.head;
	if (!result.face || !head.valid)
		return ray;
	const EyeResult &right = result.eyes[kEyeRight];
	const EyeResult &left = result.eyes[kEyeLeft];
	const bool eyes_closed = right.observed && right.closed && left.closed;
	// Until the identity and focal length are fixed (the first frames of a
	// run) the head pose, and the eyeballs placed by it, move by degrees
	// when they are: a fixation then would not be one afterwards.
	const bool settled = head.identity_fixed;
	if (source == PointerSource::Gaze) {
		const GazeResult &gaze = result.gaze;
		if (!right.observed || !gaze.valid)
			return ray;
		ray.valid = true;
		ray.fixation_ok = settled && !gaze.held && !right.closed && !left.closed &&
				  !right.outlier && !left.outlier;
		ray.origin_mm = gaze.origin_mm;
		ray.dir = unit(gaze.dir);
		ray.frame = head.rotation;
	} else {
		const Mat3 &r = head.rotation;
		ray.valid = true;
		ray.fixation_ok = settled && !eyes_closed;
		ray.origin_mm = head.t_mm;
		ray.dir = unit({ -r[2], -r[5], -r[8] });
		ray.frame = kIdentity;
	}
	return ray;
}

std::array<double, 2> calibration_target(const CalibrationConfig &config, int index)
{
	const double m = config.margin, f = 1.0 - config.margin;
	const std::array<std::array<double, 2>, kMaxCalibrationTargets> layout = { {
		{ 0.5, 0.5 }, { m, m }, { f, m }, { f, f }, { m, f },
		{ 0.5, m }, { f, 0.5 }, { 0.5, f }, { m, 0.5 },
	} };
	return layout[std::clamp(index, 0, kMaxCalibrationTargets - 1)];
}

std::array<double, 2> validation_target(const CalibrationConfig &config, int index)
{
	const double m = config.margin + 0.5 * (0.5 - config.margin);
	const double f = 1.0 - m;
	const std::array<std::array<double, 2>, kMaxValidationTargets> layout = { {
		{ m, m }, { f, m }, { f, f }, { m, f },
	} };
	return layout[std::clamp(index, 0, kMaxValidationTargets - 1)];
}

void Calibrator::configure(const CalibrationConfig &config, const ScreenGeometry &screen,
			   PointerSource source)
{
	config_ = config;
	config_.targets = std::clamp(config_.targets, 3, kMaxCalibrationTargets);
	config_.validation_targets = std::clamp(config_.validation_targets, 0, kMaxValidationTargets);
	config_.max_skipped = std::max(config_.max_skipped, 0);
	screen_ = screen;
	source_ = source;
	status_ = CalibrationStatus();
}

void Calibrator::start(std::int64_t t_ns)
{
	status_ = CalibrationStatus();
	status_.state = CalibrationState::Running;
	status_.total = config_.targets + config_.validation_targets;
	fit_ = PointerFit();
	sweep_n_ = 0;
	begin_target(0, t_ns);
}

void Calibrator::start_drift(std::int64_t t_ns, const PointerFit &current)
{
	status_ = CalibrationStatus();
	status_.drift = true;
	status_.total = 1;
	fit_ = PointerFit();
	drift_base_ = current;
	if (!current.valid || current.source != source_) {
		status_.state = CalibrationState::Failed;
		std::snprintf(status_.reason, sizeof(status_.reason),
			      "a drift correction needs a %s calibration to correct: run a full one",
			      pointer_source_name(source_));
		return;
	}
	status_.state = CalibrationState::Running;
	begin_target(0, t_ns);
}

void Calibrator::cancel()
{
	if (running())
		fail("cancelled");
}

void Calibrator::begin_target(int index, std::int64_t t_ns)
{
	if (index != status_.target)
		retry_ = 0;
	status_.target = index;
	target_start_ns_ = t_ns;
	collected_[index] = Collected();
}

void Calibrator::fail(const char *why)
{
	status_.state = CalibrationState::Failed;
	std::snprintf(status_.reason, sizeof(status_.reason), "%s", why);
}

std::array<double, 2> Calibrator::target_px() const
{
	const int i = std::max(status_.target, 0);
	const std::array<double, 2> t = status_.drift || status_.sweeping
						? std::array<double, 2>{ 0.5, 0.5 }
					: i < config_.targets ? calibration_target(config_, i)
							      : validation_target(config_, i - config_.targets);
	return { t[0] * screen_.width_px, t[1] * screen_.height_px };
}

bool Calibrator::update(std::int64_t t_ns, const PointerRay &ray)
{
	if (!running())
		return false;
	// Angular speed of the measured ray: a saccade or a head jerk is no fixation.
	bool slow = false;
	if (ray.valid) {
		if (have_last_ && t_ns > last_ns_)
			slow = angle_deg(ray.dir, last_dir_) / (double(t_ns - last_ns_) * 1e-9) <=
			       config_.saccade_deg_s;
		have_last_ = true;
		last_ns_ = t_ns;
		last_dir_ = ray.dir;
	} else {
		have_last_ = false;
	}
	// Whole nanoseconds: a window of N frame periods ends on frame N, no drift.
	const std::int64_t elapsed = t_ns - target_start_ns_;
	const std::int64_t settle = std::llround(config_.settle_s * 1e9);
	if (elapsed < settle)
		return false;
	const int index = status_.target;
	const double collect_s = status_.sweeping ? config_.head_sweep_s : config_.collect_s;
	if (elapsed < settle + std::llround(collect_s * 1e9)) {
		if (!ray.valid || !ray.fixation_ok || !slow) {
			++status_.rejected_samples;
			return false;
		}
		const std::array<double, 2> px = target_px();
		const Angles m = direction_angles(mul_transposed(ray.frame, ray.dir));
		const Angles t = target_angles(screen_, ray, px[0], px[1]);
		const Angles h = head_angles(ray.frame);
		if (status_.sweeping) {
			if (sweep_n_ < kMaxHeadSweepSamples)
				sweep_[sweep_n_++] = { m, t, h };
			return false;
		}
		Collected &c = collected_[index];
		++c.n;
		c.head_sum.yaw += h.yaw;
		c.head_sum.pitch += h.pitch;
		c.measured_sum.yaw += m.yaw;
		c.measured_sum.pitch += m.pitch;
		c.target_sum.yaw += t.yaw;
		c.target_sum.pitch += t.pitch;
		for (int i = 0; i < 3; ++i)
			c.origin_sum[i] += ray.origin_mm[i];
		c.frame = ray.frame;
		return false;
	}
	if (status_.sweeping)
		return finish();
	if (collected_[index].n < config_.min_samples) {
		if (retry_ < config_.max_retries) {
			++retry_;
			++status_.retries;
			begin_target(index, t_ns);
			return false;
		}
		// A drift correction has its one target only.
		if (!status_.drift && status_.skipped < config_.max_skipped) {
			++status_.skipped;
			status_.skipped_targets |= std::uint32_t(1) << index;
		} else {
			std::snprintf(status_.reason, sizeof(status_.reason),
				      "target %d: %d fixation samples after %d retries, need %d "
				      "(blinks, saccades or no gaze)",
				      index, collected_[index].n, retry_, config_.min_samples);
			status_.state = CalibrationState::Failed;
			return true;
		}
	}
	if (index + 1 < status_.total) {
		begin_target(index + 1, t_ns);
		return false;
	}
	if (!status_.drift && source_ == PointerSource::Gaze && config_.head_sweep_s > 0.0) {
		// The sweep: back to the centre, a settle, then head_sweep_s of samples.
		status_.sweeping = true;
		status_.target = status_.total;
		target_start_ns_ = t_ns;
		sweep_n_ = 0;
		return false;
	}
	return status_.drift ? finish_drift() : finish();
}

bool Calibrator::finish_drift()
{
	const Collected &c = collected_[0];
	const Angles measured{ c.measured_sum.yaw / c.n, c.measured_sum.pitch / c.n };
	const Angles target{ c.target_sum.yaw / c.n, c.target_sum.pitch / c.n };
	const Angles head{ c.head_sum.yaw / c.n, c.head_sum.pitch / c.n };
	Angles mapped = corrected_angles(drift_base_, measured, head);
	// A constant added to the map's output: exact for affine and bilinear.
	PointerFit fit = drift_base_;
	// The map's own error at the centre stays: only its change is drift.
	const Angles r = drift_base_.has_centre_residual ? drift_base_.centre_residual : Angles{};
	mapped.yaw -= r.yaw;
	mapped.pitch -= r.pitch;
	fit.yaw[0] += target.yaw - mapped.yaw;
	fit.pitch[0] += target.pitch - mapped.pitch;
	status_.drift_deg = angle_deg(angles_direction(mapped), angles_direction(target));
	return done(fit);
}

bool Calibrator::done(const PointerFit &fit)
{
	fit_ = fit;
	status_.state = CalibrationState::Done;
	status_.fit_rms_deg = fit.fit_rms_deg;
	status_.validation_deg = fit.validation_deg;
	status_.validation_px = fit.validation_px;
	status_.good = (fit.validation_deg >= 0.0 ? fit.validation_deg : fit.fit_rms_deg) <=
		       config_.good_deg;
	return true;
}

int Calibrator::outlier(const Angles *measured, const Angles *target, int n)
{
	const int min_n = min_fit_targets(config_.model);
	// Two targets out of the layout leave a side of the screen to
	// extrapolation: with one skipped, none is taken out.
	if (!(config_.outlier_factor > 0.0) || n < config_.targets || n - 1 < min_n + 2)
		return -1;
	std::array<double, kMaxCalibrationTargets> loo{};
	std::array<Angles, kMaxCalibrationTargets> m, t;
	for (int i = 0; i < n; ++i) {
		int k = 0;
		for (int j = 0; j < n; ++j)
			if (j != i) {
				m[k] = measured[j];
				t[k] = target[j];
				++k;
			}
		PointerFit fit;
		std::string error;
		if (!fit_pointer_map(m.data(), t.data(), k, config_.model, fit, error))
			return -1;
		loo[i] = angle_deg(angles_direction(apply_fit(fit, measured[i])),
				   angles_direction(target[i]));
	}
	const int worst = int(std::max_element(loo.begin(), loo.begin() + n) - loo.begin());
	std::array<double, kMaxCalibrationTargets> rest{};
	int k = 0;
	for (int i = 0; i < n; ++i)
		if (i != worst)
			rest[k++] = loo[i];
	std::nth_element(rest.begin(), rest.begin() + k / 2, rest.begin() + k);
	const double median = k % 2 ? rest[k / 2]
				    : 0.5 * (rest[k / 2] + *std::max_element(rest.begin(),
									       rest.begin() + k / 2));
	if (loo[worst] <= kOutlierMinDeg || loo[worst] <= config_.outlier_factor * median)
		return -1;
	status_.outlier_deg = loo[worst];
	status_.outlier_median_deg = median;
	return worst;
}

bool Calibrator::finish()
{
	std::array<Angles, kMaxCalibrationTargets + kMaxValidationTargets> measured, target, head;
	std::array<Vec3, kMaxCalibrationTargets + kMaxValidationTargets> origin;
	// The kept targets, calibration first: index into collected_.
	std::array<int, kMaxCalibrationTargets + kMaxValidationTargets> kept_index;
	int kept = 0, kept_calibration = 0;
	for (int i = 0; i < status_.total; ++i) {
		if (status_.skipped_targets & (std::uint32_t(1) << i))
			continue;
		const Collected &c = collected_[i];
		measured[kept] = { c.measured_sum.yaw / c.n, c.measured_sum.pitch / c.n };
		target[kept] = { c.target_sum.yaw / c.n, c.target_sum.pitch / c.n };
		head[kept] = { c.head_sum.yaw / c.n, c.head_sum.pitch / c.n };
		origin[kept] = { c.origin_sum[0] / c.n, c.origin_sum[1] / c.n, c.origin_sum[2] / c.n };
		kept_index[kept] = i;
		kept_calibration += i < config_.targets;
		++kept;
	}
	const int out = outlier(measured.data(), target.data(), kept_calibration);
	if (out >= 0) {
		status_.outlier_target = kept_index[out];
		// Out of the fit and out of the validation: rotate it past the rest.
		std::rotate(measured.begin() + out, measured.begin() + out + 1, measured.begin() + kept);
		std::rotate(target.begin() + out, target.begin() + out + 1, target.begin() + kept);
		std::rotate(head.begin() + out, head.begin() + out + 1, head.begin() + kept);
		std::rotate(origin.begin() + out, origin.begin() + out + 1, origin.begin() + kept);
		std::rotate(kept_index.begin() + out, kept_index.begin() + out + 1,
			    kept_index.begin() + kept);
		--kept_calibration;
		--kept;
	}
	std::string error;
	PointerFit fit;
	if (!fit_pointer_map(measured.data(), target.data(), kept_calibration, config_.model, fit,
			     error)) {
		if (status_.skipped > 0)
			error += " (after skipping " + std::to_string(status_.skipped) + " targets)";
		fail(error.c_str());
		return true;
	}
	fit.source = source_;
	if (status_.sweeping) {
		status_.sweeping = false;
		// The head pose the compensation is relative to: the calibration
		// targets' mean.
		Angles reference;
		for (int k = 0; k < kept_calibration; ++k) {
			reference.yaw += head[k].yaw / kept_calibration;
			reference.pitch += head[k].pitch / kept_calibration;
		}
		double spread = 0.0;
		for (int k = 0; k < kept_calibration; ++k)
			spread = std::max(spread, std::hypot(head[k].yaw - reference.yaw,
							     head[k].pitch - reference.pitch));
		const bool still = spread <= kHeadSweepMaxTargetSpreadDeg * kDeg;
		if (!still)
			std::snprintf(status_.head_note, sizeof(status_.head_note),
				      "no head compensation: the head moved %.1f deg between the "
				      "calibration targets, a compensation needs it within %.0f (keep it "
				      "still for the targets)",
				      spread / kDeg, kHeadSweepMaxTargetSpreadDeg);
		// The map and the compensation in turn, twice: the map refitted on
		// targets moved by the compensation's error at each target's head
		// pose, so that the two do not both take a share of one error (the
		// head pose estimate moves a little with the eyes even when the
		// head does not).
		PointerFit compensated = fit;
		HeadCompensation h;
		for (int pass = 0; pass < 2 && still; ++pass) {
			if (!fit_head_compensation(compensated, reference, h))
				break;
			std::array<Angles, kMaxCalibrationTargets> moved;
			for (int k = 0; k < kept_calibration; ++k) {
				const Angles e = head_compensation_error(h, head[k]);
				moved[k] = { target[k].yaw + e.yaw, target[k].pitch + e.pitch };
			}
			PointerFit refit;
			if (!fit_pointer_map(measured.data(), moved.data(), kept_calibration,
					     config_.model, refit, error)) {
				std::snprintf(status_.head_note, sizeof(status_.head_note),
					      "no head compensation: the map refitted with it: %s",
					      error.c_str());
				h.valid = false;
				break;
			}
			compensated = refit;
		}
		status_.head_compensated = h.valid;
		if (h.valid) {
			fit = compensated;
			fit.source = source_;
			fit.head = h;
		}
	}
	// The centre target (index 0 of the layout) when it was kept in the fit.
	if (kept_calibration > 0 && kept_index[0] == 0) {
		const Angles c = corrected_angles(fit, measured[0], head[0]);
		fit.has_centre_residual = true;
		fit.centre_residual = { c.yaw - target[0].yaw, c.pitch - target[0].pitch };
	}
	if (kept > kept_calibration) {
		double deg = 0.0, px = 0.0;
		for (int k = kept_calibration; k < kept; ++k) {
			const int v = kept_index[k] - config_.targets;
			const Angles c = corrected_angles(fit, measured[k], head[k]);
			deg += angle_deg(angles_direction(c), angles_direction(target[k]));
			const ScreenPoint p = corrected_point(screen_, fit, origin[k],
							      collected_[kept_index[k]].frame, measured[k],
							      head[k]);
			const std::array<double, 2> t = validation_target(config_, v);
			px += p.hit ? std::hypot(p.x_px - t[0] * screen_.width_px,
						 p.y_px - t[1] * screen_.height_px)
				    : 1e6;
		}
		fit.validation_deg = deg / (kept - kept_calibration);
		fit.validation_px = px / (kept - kept_calibration);
	}
	return done(fit);
}

bool Calibrator::fit_head_compensation(const PointerFit &fit, const Angles &reference,
				       HeadCompensation &out)
{
	out = HeadCompensation();
	const int n = sweep_n_;
	Angles low{ 1e9, 1e9 }, high{ -1e9, -1e9 };
	for (int i = 0; i < n; ++i) {
		const double dy = sweep_[i].head.yaw - reference.yaw;
		const double dp = sweep_[i].head.pitch - reference.pitch;
		low = { std::min(low.yaw, dy), std::min(low.pitch, dp) };
		high = { std::max(high.yaw, dy), std::max(high.pitch, dp) };
	}
	status_.sweep_samples = n;
	status_.sweep_yaw_deg = n > 0 ? (high.yaw - low.yaw) / kDeg : 0.0;
	status_.sweep_pitch_deg = n > 0 ? (high.pitch - low.pitch) / kDeg : 0.0;
	if (n < kHeadSweepMinSamples || status_.sweep_yaw_deg < kHeadSweepMinYawDeg ||
	    status_.sweep_pitch_deg < kHeadSweepMinPitchDeg) {
		std::snprintf(status_.head_note, sizeof(status_.head_note),
			      "no head compensation: the sweep turned the head %.1f deg in yaw and "
			      "%.1f in pitch over %d samples, it needs %.0f, %.0f and %d",
			      status_.sweep_yaw_deg, status_.sweep_pitch_deg, n, kHeadSweepMinYawDeg,
			      kHeadSweepMinPitchDeg, kHeadSweepMinSamples);
		return false;
	}
	// Least squares of the sweep's error (the map's output less the centre
	// target) over (1, turn terms); the constant is the map's own error at
	// the centre and stays with the map. A second pass leaves out samples
	// over three times the first's RMS (a tracking glitch) and 1 deg.
	using Vec6 = Eigen::Matrix<double, 6, 1>;
	// Sample i's error and its row of the least squares.
	const auto sample = [&](int i, Eigen::RowVector2d &e, Vec6 &row) {
		const SweepSample &s = sweep_[i];
		const Angles c = apply_fit(fit, s.measured);
		e = { c.yaw - s.target.yaw, c.pitch - s.target.pitch };
		const std::array<double, 5> t =
			head_terms(s.head.yaw - reference.yaw, s.head.pitch - reference.pitch);
		row << 1.0, t[0], t[1], t[2], t[3], t[4];
	};
	Eigen::Matrix<double, 6, 2> x = Eigen::Matrix<double, 6, 2>::Zero();
	double limit = 1e9, rms = 0.0;
	for (int pass = 0; pass < 2; ++pass) {
		Eigen::Matrix<double, 6, 6> ata = Eigen::Matrix<double, 6, 6>::Zero();
		Eigen::Matrix<double, 6, 2> atb = Eigen::Matrix<double, 6, 2>::Zero();
		int used = 0;
		Eigen::RowVector2d e;
		Vec6 row;
		for (int i = 0; i < n; ++i) {
			sample(i, e, row);
			if (pass > 0 && (e - row.transpose() * x).norm() > limit)
				continue;
			ata += row * row.transpose();
			atb += row * e;
			++used;
		}
		if (used < kHeadSweepMinSamples) {
			std::snprintf(status_.head_note, sizeof(status_.head_note),
				      "no head compensation: %d of the sweep's %d samples agree", used, n);
			return false;
		}
		x = ata.ldlt().solve(atb);
		double sum = 0.0;
		int kept = 0;
		for (int i = 0; i < n; ++i) {
			sample(i, e, row);
			const double r = (e - row.transpose() * x).norm();
			if (r <= limit) {
				sum += r * r;
				++kept;
			}
		}
		rms = std::sqrt(sum / std::max(kept, 1));
		limit = std::max(3.0 * rms, kDeg);
	}
	if (!x.allFinite()) {
		std::snprintf(status_.head_note, sizeof(status_.head_note),
			      "no head compensation: the sweep's fit is singular");
		return false;
	}
	out.valid = true;
	out.reference = reference;
	out.low = low;
	out.high = high;
	for (int i = 0; i < 5; ++i) {
		out.yaw[i] = x(i + 1, 0);
		out.pitch[i] = x(i + 1, 1);
	}
	status_.head_residual_deg = rms / kDeg;
	status_.head_note[0] = '\0';
	return true;
}

void FixationStabiliser::configure(double radius_px, int frames)
{
	radius_px_ = std::max(0.0, radius_px);
	frames_ = std::clamp(frames, 1, kMaxFrames);
	reset();
}

std::array<double, 2> FixationStabiliser::update(double x, double y, double smooth_x,
						  double smooth_y)
{
	if (!(radius_px_ > 0.0))
		return { smooth_x, smooth_y };
	// No fixation yet (a start, or the end of a calibration, often mid-
	// saccade): the candidate makes the first one and the filter shows
	// the way there.
	const bool fixed = n_ > 0;
	const double mean_x = fixed ? sum_x_ / n_ : x, mean_y = fixed ? sum_y_ / n_ : y;
	if (fixed && std::hypot(x - mean_x, y - mean_y) <= radius_px_) {
		if (n_ == kMaxSamples) {
			sum_x_ -= mean_x;
			sum_y_ -= mean_y;
			--n_;
		}
		sum_x_ += x;
		sum_y_ += y;
		++n_;
		candidate_n_ = 0;
		outside_ = 0;
		if (fixations_ == 1 && n_ <= kYoungFrames && frames_ >= 2 &&
		    moved_inside_radius(x, y)) {
			n_ = recent_n_;
			sum_x_ = recent_x_;
			sum_y_ = recent_y_;
			clear_recent();
		}
		return { sum_x_ / n_, sum_y_ / n_ };
	}
	++outside_;
	if (candidate_n_ > 0 && std::hypot(x - candidate_x_ / candidate_n_,
					   y - candidate_y_ / candidate_n_) <= radius_px_) {
		candidate_x_ += x;
		candidate_y_ += y;
		++candidate_n_;
	} else {
		candidate_x_ = x;
		candidate_y_ = y;
		candidate_n_ = 1;
		first_x_ = x;
		first_y_ = y;
	}
	if (candidate_n_ >= frames_) {
		// The first point outside is usually caught mid-saccade, short of
		// the target; the new fixation's mean starts without it.
		const bool drop_first = candidate_n_ >= 3;
		n_ = candidate_n_ - drop_first;
		sum_x_ = candidate_x_ - (drop_first ? first_x_ : 0.0);
		sum_y_ = candidate_y_ - (drop_first ? first_y_ : 0.0);
		++fixations_;
		clear_recent();
		candidate_n_ = 0;
		outside_ = 0;
		return { sum_x_ / n_, sum_y_ / n_ };
	}
	// Moving: follow the filter; a shorter excursion is noise and holds.
	if (!fixed || outside_ >= frames_)
		return { smooth_x, smooth_y };
	return { mean_x, mean_y };
}

bool FixationStabiliser::moved_inside_radius(double x, double y)
{
	if (recent_n_ == frames_) {
		recent_x_ -= recent_[recent_next_][0];
		recent_y_ -= recent_[recent_next_][1];
		--recent_n_;
	}
	recent_[recent_next_] = { x, y };
	recent_next_ = (recent_next_ + 1) % frames_;
	recent_x_ += x;
	recent_y_ += y;
	++recent_n_;
	const int earlier = n_ - recent_n_;
	return recent_n_ == frames_ && earlier >= frames_ &&
	       std::hypot(recent_x_ / recent_n_ - (sum_x_ - recent_x_) / earlier,
			  recent_y_ / recent_n_ - (sum_y_ - recent_y_) / earlier) >
		       kMoveRadiusShare * radius_px_;
}

void Pointer::configure(const PointerConfig &config, const ScreenGeometry &screen)
{
	config_ = config;
	screen_ = screen;
	filter_x_.configure(config.filter);
	filter_y_.configure(config.filter);
	stabiliser_.configure(config.fixation_radius_px, config.fixation_frames);
	have_output_ = false;
	dwell_armed_ = false;
}

bool Pointer::map(const PointerRay &ray, ScreenPoint &point) const
{
	if (!ray.valid)
		return false;
	const Angles m = direction_angles(mul_transposed(ray.frame, ray.dir));
	point = corrected_point(screen_, fit_, ray.origin_mm, ray.frame, m, head_angles(ray.frame));
	return point.hit;
}

void Pointer::update(const FrameResult &result, const std::array<double, 2> *calibration_px,
		     PointerResult &out)
{
	out = PointerResult();
	out.calibrated = fit_.valid;
	const std::int64_t t_ns = result.t_ns;

	const PointerRay joy = pointer_ray(result, config_.joystick_source);
	if (joy.valid) {
		const Angles a = direction_angles(joy.dir);
		auto axis = [&](double deg) {
			const double beyond = std::max(0.0, std::fabs(deg) - config_.joystick_dead_zone_deg);
			return std::clamp(std::copysign(beyond * config_.joystick_gain, deg), -1.0, 1.0);
		};
		// Yaw > 0 looks (or turns) towards the image's right, the user's left.
		out.joystick_valid = true;
		out.joystick_x = axis(-a.yaw / kDeg);
		out.joystick_y = axis(a.pitch / kDeg);
	}

	if (calibration_px) {
		// The host cursor shows the target; the filter starts afresh after.
		out.valid = true;
		out.calibrating = true;
		out.x_px = (*calibration_px)[0];
		out.y_px = (*calibration_px)[1];
		out.x = std::clamp(out.x_px / screen_.width_px, 0.0, 1.0);
		out.y = std::clamp(out.y_px / screen_.height_px, 0.0, 1.0);
		out.on_screen = true;
		filter_x_.reset();
		filter_y_.reset();
		stabiliser_.reset();
		have_output_ = false;
		dwell_armed_ = false;
		return;
	}
	const PointerRay ray = pointer_ray(result, config_.source);
	ScreenPoint point;
	if (!map(ray, point)) {
		dwell_armed_ = false;
		return;
	}
	const double t_s = double(t_ns) * 1e-9;
	const std::array<double, 2> f = stabiliser_.update(point.x_px, point.y_px,
							    filter_x_.filter(point.x_px, t_s),
							    filter_y_.filter(point.y_px, t_s));
	const double fx = f[0], fy = f[1];
	if (!have_output_ || std::hypot(fx - out_x_, fy - out_y_) > config_.dead_zone_px) {
		out_x_ = fx;
		out_y_ = fy;
		have_output_ = true;
	}
	out.valid = true;
	out.on_screen = point.inside;
	out.x_px = out_x_;
	out.y_px = out_y_;
	out.x = std::clamp(out_x_ / screen_.width_px, 0.0, 1.0);
	out.y = std::clamp(out_y_ / screen_.height_px, 0.0, 1.0);

	if (config_.dwell_s > 0.0) {
		if (!dwell_armed_ ||
		    std::hypot(out_x_ - dwell_x_, out_y_ - dwell_y_) > config_.dwell_radius_px) {
			dwell_armed_ = true;
			dwell_clicked_ = false;
			dwell_x_ = out_x_;
			dwell_y_ = out_y_;
			dwell_start_ns_ = t_ns;
		} else if (!dwell_clicked_ &&
			   double(t_ns - dwell_start_ns_) * 1e-9 >= config_.dwell_s) {
			// One click per dwell: the pointer must leave the radius to re-arm.
			dwell_clicked_ = true;
			click_end_ns_ = t_ns + std::int64_t(config_.click_s * 1e9);
		}
		out.dwell = dwell_clicked_ ? 1.0
					   : std::min(1.0, double(t_ns - dwell_start_ns_) * 1e-9 /
								   config_.dwell_s);
		out.dwell_click = dwell_clicked_ && t_ns < click_end_ns_;
	}
}

} // namespace gazed::algo
