// gazed-eval pupils DIR [--model FILE] [--plot PNG] [--annotate DIR] [--stages]
//                       [--no-limbus-fit]
//
// Pupil localisation on photos with hand-marked pupil centres (NNNN.jpg +
// NNNN.csv: right pupil, then left pupil, "x, y" per line), as the paper's
// Fig. 15: faces by the project's dlib detector (upsampled once) and
// landmarks by our shape predictor, as the daemon finds them; then per
// method the BioID error e = max(|p_r - g_r|, |p_l - g_l|) / |g_r - g_l|.
// An image without a face (or a method that fails) counts as a failure.
// Methods: the mean of the six eye landmarks (baseline), the observation
// stage's pupil (ours: the limbus fit's where it succeeds, else the
// mean-shift centre; --no-limbus-fit: the mean-shift centre), its
// mean-shift centre alone, then any registered through
// tools/eval/pupil_methods.h. The plot is the cumulative error curve of
// every method. --stages adds per eye (r = right, l = left) where the
// observation stage stands: ROI scale, o_eye pixels, pixels above tau,
// o_sil pixels after the opening. The last line is ours:
//   pupils: N images, e<=0.05 X%, e<=0.10 Y%, e<=0.25 Z%
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <dirent.h>
#include <fstream>
#include <memory>
#include <string>
#include <vector>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "algo/dlib_face_detector.h"
#include "algo/eye_observation.h"
#include "algo/shape_predictor.h"
#include "daemon/landmark_model.h"
#include "tools/eval/eval_registry.h"
#include "tools/eval/pupil_methods.h"
#include "tools/iris_model_file.h"

namespace gazed::eval {

namespace {

std::vector<PupilMethod> &extra_methods()
{
	static std::vector<PupilMethod> methods;
	return methods;
}

} // namespace

bool register_pupil_method(const PupilMethod &method)
{
	extra_methods().push_back(method);
	return true;
}

namespace {

using algo::Point2f;

bool landmark_mean(const PupilContext &c, Point2f out[2])
{
	for (int eye = 0; eye < 2; ++eye) {
		const int first = eye == 0 ? algo::kRightEyeFirstLandmark : algo::kLeftEyeFirstLandmark;
		Point2f sum;
		for (int i = 0; i < algo::kEyeLandmarkCount; ++i) {
			sum.x += c.landmarks[first + i].x;
			sum.y += c.landmarks[first + i].y;
		}
		out[eye] = { sum.x / algo::kEyeLandmarkCount, sum.y / algo::kEyeLandmarkCount };
	}
	return true;
}

// One of the observation's two centres of both eyes; false when an eye has none.
bool observation_centre(const PupilContext &c, Point2f algo::EyeObservation::*centre, Point2f out[2])
{
	for (int eye = 0; eye < 2; ++eye) {
		if (!c.eyes[eye] || !c.eyes[eye]->valid || !c.eyes[eye]->pupil_valid)
			return false;
		out[eye] = c.eyes[eye]->*centre;
	}
	return true;
}

bool observed_pupil(const PupilContext &c, Point2f out[2])
{
	return observation_centre(c, &algo::EyeObservation::pupil, out);
}

bool mean_shift(const PupilContext &c, Point2f out[2])
{
	return observation_centre(c, &algo::EyeObservation::pupil_mean_shift, out);
}

struct Truth {
	std::string name;
	Point2f right, left;
};

bool read_truth(const std::string &path, Point2f &right, Point2f &left, std::string &error)
{
	std::ifstream in(path);
	if (!in) {
		error = path + ": cannot be read";
		return false;
	}
	Point2f points[2];
	std::string line;
	for (int i = 0; i < 2; ++i) {
		if (!std::getline(in, line) ||
		    std::sscanf(line.c_str(), " %f , %f", &points[i].x, &points[i].y) != 2) {
			error = path + ":" + std::to_string(i + 1) + ": expected \"x, y\"";
			return false;
		}
	}
	right = points[0];
	left = points[1];
	return true;
}

double distance(Point2f a, Point2f b)
{
	return std::hypot(double(a.x) - b.x, double(a.y) - b.y);
}

double share_below(const std::vector<double> &errors, double limit)
{
	if (errors.empty())
		return 0.0;
	const auto n = std::count_if(errors.begin(), errors.end(), [limit](double e) { return e <= limit; });
	return 100.0 * double(n) / double(errors.size());
}

// Cumulative error curves, e from 0 to 0.25, like the paper's Fig. 15.
bool write_plot(const std::string &path, const std::vector<std::string> &names,
		const std::vector<std::vector<double>> &errors, std::string &error)
{
	const int width = 720, height = 520, left = 70, right = 20, top = 30, bottom = 60;
	cv::Mat canvas(height, width, CV_8UC3, cv::Scalar(255, 255, 255));
	const int pw = width - left - right, ph = height - top - bottom;
	const double e_max = 0.25;
	const auto px = [&](double e) { return left + int(std::lround(e / e_max * pw)); };
	const auto py = [&](double share) { return top + ph - int(std::lround(share / 100.0 * ph)); };
	for (int k = 0; k <= 5; ++k) {
		const double e = e_max * k / 5.0;
		cv::line(canvas, { px(e), top }, { px(e), top + ph }, cv::Scalar(225, 225, 225), 1);
		char label[16];
		std::snprintf(label, sizeof label, "%.2f", e);
		cv::putText(canvas, label, { px(e) - 16, top + ph + 20 }, cv::FONT_HERSHEY_SIMPLEX, 0.45,
			    cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
	}
	for (int k = 0; k <= 5; ++k) {
		const double share = 20.0 * k;
		cv::line(canvas, { left, py(share) }, { left + pw, py(share) }, cv::Scalar(225, 225, 225), 1);
		cv::putText(canvas, std::to_string(int(share)) + "%", { 18, py(share) + 5 },
			    cv::FONT_HERSHEY_SIMPLEX, 0.45, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
	}
	cv::rectangle(canvas, { left, top }, { left + pw, top + ph }, cv::Scalar(0, 0, 0), 1);
	cv::putText(canvas, "normalised error e (BioID)", { left + pw / 2 - 100, height - 15 },
		    cv::FONT_HERSHEY_SIMPLEX, 0.5, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
	const cv::Scalar colours[] = { { 128, 128, 128 }, { 0, 0, 220 }, { 200, 100, 0 },
				       { 0, 160, 0 },     { 160, 0, 160 }, { 0, 140, 200 } };
	for (std::size_t m = 0; m < names.size(); ++m) {
		const cv::Scalar colour = colours[m % (sizeof colours / sizeof colours[0])];
		cv::Point previous(px(0.0), py(share_below(errors[m], 0.0)));
		for (int k = 1; k <= 250; ++k) {
			const double e = e_max * k / 250.0;
			const cv::Point point(px(e), py(share_below(errors[m], e)));
			cv::line(canvas, previous, point, colour, 2, cv::LINE_AA);
			previous = point;
		}
		char label[96];
		std::snprintf(label, sizeof label, "%s: %.0f%% at e<=0.05", names[m].c_str(),
			      share_below(errors[m], 0.05));
		const int y = top + ph - 20 - 22 * int(names.size() - 1 - m);
		cv::line(canvas, { left + pw - 260, y - 4 }, { left + pw - 235, y - 4 }, colour, 2);
		cv::putText(canvas, label, { left + pw - 228, y }, cv::FONT_HERSHEY_SIMPLEX, 0.45,
			    cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
	}
	try {
		if (!cv::imwrite(path, canvas)) {
			error = path + ": cannot be written";
			return false;
		}
	} catch (const cv::Exception &e) {
		error = path + ": " + e.what();
		return false;
	}
	return true;
}

void annotate(const std::string &path, const PupilContext &c, const Truth &truth,
	      const std::vector<PupilMethod> &methods, const std::vector<std::array<Point2f, 2>> &found,
	      const std::vector<bool> &ok)
{
	const cv::Mat grey(c.image.height, c.image.width, CV_8UC1, const_cast<std::uint8_t *>(c.image.data),
			   c.image.stride);
	cv::Mat canvas;
	cv::cvtColor(grey, canvas, cv::COLOR_GRAY2BGR);
	const cv::Scalar colours[] = { { 128, 128, 128 }, { 0, 0, 255 }, { 255, 120, 0 }, { 0, 200, 0 } };
	for (int eye = 0; eye < 2; ++eye) {
		const algo::EyeObservation *obs = c.eyes[eye];
		if (obs && obs->valid) {
			for (int y = 0; y < obs->roi_height; ++y)
				for (int x = 0; x < obs->roi_width; ++x) {
					const int i = y * obs->roi_width + x;
					const Point2f p = algo::eye_roi_to_image(*obs, { float(x), float(y) });
					const cv::Point q(int(std::lround(p.x)), int(std::lround(p.y)));
					if (q.x < 0 || q.y < 0 || q.x >= canvas.cols || q.y >= canvas.rows)
						continue;
					cv::Vec3b &px = canvas.at<cv::Vec3b>(q);
					if (obs->silhouette[i])
						px[2] = std::min(255, px[2] + 90);
					else if (obs->eye_mask[i])
						px[1] = std::min(255, px[1] + 40);
				}
			for (int k = 0; k < obs->edge_count; ++k) {
				const Point2f p = algo::eye_roi_to_image(*obs, obs->edges[k]);
				const cv::Point q(int(std::lround(p.x)), int(std::lround(p.y)));
				if (q.x >= 0 && q.y >= 0 && q.x < canvas.cols && q.y < canvas.rows)
					canvas.at<cv::Vec3b>(q) = cv::Vec3b(255, 255, 0);
			}
		}
	}
	const auto cross = [&](Point2f p, const cv::Scalar &colour) {
		cv::drawMarker(canvas, cv::Point(int(std::lround(p.x)), int(std::lround(p.y))), colour,
			       cv::MARKER_CROSS, 7, 1);
	};
	cross(truth.right, cv::Scalar(255, 255, 255));
	cross(truth.left, cv::Scalar(255, 255, 255));
	for (std::size_t m = 0; m < methods.size(); ++m)
		if (ok[m])
			for (int eye = 0; eye < 2; ++eye)
				cross(found[m][eye], colours[m % 4]);
	cv::imwrite(path, canvas);
}

int run_pupils(int argc, char **argv)
{
	std::string dir, model_path = default_iris_model_path(GAZED_SOURCE_DIR), plot_path, annotate_dir;
	std::string landmark_path = GAZED_DLIB_LANDMARK_MODEL;
	bool stages = false, limbus_fit = true;
	for (int i = 1; i < argc; ++i) {
		const std::string arg = argv[i];
		const bool has_value = i + 1 < argc;
		if (arg == "--model" && has_value)
			model_path = argv[++i];
		else if (arg == "--plot" && has_value)
			plot_path = argv[++i];
		else if (arg == "--annotate" && has_value)
			annotate_dir = argv[++i];
		else if (arg == "--landmarks" && has_value)
			landmark_path = argv[++i];
		else if (arg == "--stages")
			stages = true;
		else if (arg == "--no-limbus-fit")
			limbus_fit = false;
		else if (!arg.empty() && arg[0] != '-' && dir.empty())
			dir = arg;
		else {
			std::fprintf(stderr, "gazed-eval pupils: bad argument '%s'\n", arg.c_str());
			return 2;
		}
	}
	if (dir.empty()) {
		std::fprintf(stderr, "usage: gazed-eval pupils DIR [--model FILE] [--plot PNG] "
				     "[--annotate DIR] [--landmarks FILE] [--stages] [--no-limbus-fit]\n");
		return 2;
	}
	std::string error;
	algo::ShapePredictorModel landmark_model;
	if (!daemon::load_dlib_landmark_model(landmark_path, landmark_model, error)) {
		std::fprintf(stderr, "gazed-eval pupils: %s\n", error.c_str());
		return 4;
	}
	algo::ForestModel iris_model;
	algo::EyeObserverConfig observer_config;
	if (!load_iris_model(model_path, iris_model, observer_config, error)) {
		std::fprintf(stderr, "gazed-eval pupils: %s\n", error.c_str());
		return 4;
	}
	observer_config.limbus_fit = limbus_fit;
	algo::EyeObserver observer;
	algo::ShapePredictor predictor;
	if (!observer.configure(iris_model, observer_config, error) || !predictor.configure(landmark_model, error)) {
		std::fprintf(stderr, "gazed-eval pupils: %s\n", error.c_str());
		return 4;
	}
	algo::DlibFaceDetector detector(1);

	std::vector<Truth> truths;
	DIR *d = opendir(dir.c_str());
	if (!d) {
		std::fprintf(stderr, "gazed-eval pupils: %s: cannot open the folder\n", dir.c_str());
		return 5;
	}
	while (const dirent *entry = readdir(d)) {
		const std::string name = entry->d_name;
		if (name.size() > 4 && name.compare(name.size() - 4, 4, ".jpg") == 0)
			truths.push_back({ name.substr(0, name.size() - 4), {}, {} });
	}
	closedir(d);
	std::sort(truths.begin(), truths.end(), [](const Truth &a, const Truth &b) { return a.name < b.name; });
	for (Truth &t : truths) {
		if (!read_truth(dir + "/" + t.name + ".csv", t.right, t.left, error)) {
			std::fprintf(stderr, "gazed-eval pupils: %s\n", error.c_str());
			return 5;
		}
	}
	if (truths.empty()) {
		std::fprintf(stderr, "gazed-eval pupils: %s: no .jpg images\n", dir.c_str());
		return 5;
	}

	std::vector<PupilMethod> methods = { { "landmark mean", landmark_mean }, { "observation", observed_pupil },
					     { "mean shift", mean_shift } };
	for (const PupilMethod &m : extra_methods())
		methods.push_back(m);
	std::vector<std::vector<double>> errors(methods.size());
	auto right_obs = std::make_unique<algo::EyeObservation>();
	auto left_obs = std::make_unique<algo::EyeObservation>();
	for (const Truth &truth : truths) {
		const std::string path = dir + "/" + truth.name + ".jpg";
		cv::Mat grey = cv::imread(path, cv::IMREAD_GRAYSCALE);
		if (grey.empty()) {
			std::fprintf(stderr, "gazed-eval pupils: %s: cannot be decoded\n", path.c_str());
			return 5;
		}
		PupilContext context;
		context.image = { grey.data, grey.cols, grey.rows, int(grey.step) };
		context.observer = &observer;
		algo::RectI faces[16];
		const int count = detector.detect(context.image, faces, 16);
		const double eye_distance = distance(truth.right, truth.left);
		std::printf("%s", truth.name.c_str());
		if (count == 0) {
			for (auto &e : errors)
				e.push_back(INFINITY);
			std::printf(" no face\n");
			continue;
		}
		context.face_box = faces[0];
		predictor.predict(context.image, faces[0], context.landmarks.data());
		std::array<Point2f, algo::kEyeLandmarkCount> eye;
		std::copy_n(&context.landmarks[algo::kRightEyeFirstLandmark], 6, eye.begin());
		observer.observe(context.image, eye, algo::EyeSide::Right, *right_obs);
		std::copy_n(&context.landmarks[algo::kLeftEyeFirstLandmark], 6, eye.begin());
		observer.observe(context.image, eye, algo::EyeSide::Left, *left_obs);
		context.eyes[0] = right_obs.get();
		context.eyes[1] = left_obs.get();
		std::vector<std::array<Point2f, 2>> found(methods.size());
		std::vector<bool> ok(methods.size());
		for (std::size_t m = 0; m < methods.size(); ++m) {
			Point2f out[2];
			ok[m] = methods[m].locate(context, out);
			double e = INFINITY;
			if (ok[m]) {
				found[m] = { out[0], out[1] };
				e = std::max(distance(out[0], truth.right), distance(out[1], truth.left)) / eye_distance;
			}
			errors[m].push_back(e);
			std::printf(" %s=%.3f", methods[m].name, e);
		}
		std::printf(" eye_width=%.0f", distance(context.landmarks[36], context.landmarks[39]));
		for (int eye = 0; stages && eye < 2; ++eye) {
			const algo::EyeObservation &o = *context.eyes[eye];
			const auto tau = std::uint32_t(observer_config.silhouette_threshold * 65536.0f);
			int mask = 0, above = 0, sil = 0;
			for (int i = 0; i < o.roi_width * o.roi_height; ++i) {
				mask += o.eye_mask[i];
				above += o.eye_mask[i] && o.iris_probability_q16[i] > tau;
				sil += o.silhouette[i];
			}
			std::printf(" %c[scale %.2f eye %d >tau %d sil %d]", eye == 0 ? 'r' : 'l', o.roi_scale, mask,
				    above, sil);
		}
		std::printf("\n");
		if (!annotate_dir.empty())
			annotate(annotate_dir + "/" + truth.name + ".png", context, truth, methods, found, ok);
	}
	if (!plot_path.empty()) {
		std::vector<std::string> names;
		for (const PupilMethod &m : methods)
			names.push_back(m.name);
		if (!write_plot(plot_path, names, errors, error)) {
			std::fprintf(stderr, "gazed-eval pupils: %s\n", error.c_str());
			return 6;
		}
		std::printf("plot: %s\n", plot_path.c_str());
	}
	// Ours (mean shift) last, as the summary line.
	std::vector<std::size_t> order;
	for (std::size_t m = 0; m < methods.size(); ++m)
		if (m != 1)
			order.push_back(m);
	order.push_back(1);
	for (std::size_t m : order) {
		std::printf("%s: %zu images, e<=0.05 %.1f%%, e<=0.10 %.1f%%, e<=0.25 %.1f%%\n",
			    m == 1 ? "pupils" : methods[m].name, truths.size(), share_below(errors[m], 0.05),
			    share_below(errors[m], 0.10), share_below(errors[m], 0.25));
	}
	return 0;
}

} // namespace

GAZED_EVAL_SUBCOMMAND("pupils", "DIR [--model FILE] [--plot PNG]: pupil centres, BioID error (Fig. 15)",
		      run_pupils);

} // namespace gazed::eval
