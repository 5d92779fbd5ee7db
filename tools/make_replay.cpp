// gazed-make-replay: animates a real face photo into a short gazed recording,
// so that the daemon and the tests have a replay with a moving head.
//
// The photo is converted to grey, scaled so that it fills the canvas height,
// and placed into a grey canvas. A smooth head-motion path (sums of slow
// sinusoids with seeded frequencies and phases: roll up to ~8 degrees,
// translations, scale +-10%) moves it with one cv::warpAffine (INTER_LINEAR,
// constant border) per frame, then seeded sensor noise is added. Everything is
// derived from --seed with our own generator, so the output is byte-identical
// on every run and platform (std distributions are not).
#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <string>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "algo/splitmix.h"
#include "hal/frame.h"
#include "hal/replay/recording.h"

namespace {

struct Options {
	std::string photo;
	std::string out;
	std::string png_dir;
	int frames = 90;
	double fps = 30.0;
	int width = 640;
	int height = 480;
	std::uint64_t seed = 1;
};

constexpr std::uint8_t kBackground = 110;
constexpr double kPi = 3.14159265358979323846;

using Random = gazed::algo::SplitMix64;

// A smooth signal in [-1, 1]: two sinusoids of seeded frequency and phase.
struct Wave {
	double frequency[2];
	double phase[2];

	explicit Wave(Random &random)
	{
		for (int i = 0; i < 2; i++) {
			// Cycles per second: slow head motion.
			frequency[i] = random.range(0.12, 0.45) * (i + 1);
			phase[i] = random.range(0.0, 2.0 * kPi);
		}
	}
	double at(double t) const
	{
		return 0.65 * std::sin(2.0 * kPi * frequency[0] * t + phase[0]) +
		       0.35 * std::sin(2.0 * kPi * frequency[1] * t + phase[1]);
	}
};

void usage()
{
	std::fprintf(stderr,
		     "usage: gazed-make-replay --photo PATH --out FILE.gzrec [--frames 90]\n"
		     "         [--fps 30] [--width 640 --height 480] [--seed 1] [--png-dir DIR]\n");
}

bool parse_number(const char *text, double &value)
{
	char *end = nullptr;
	errno = 0;
	value = std::strtod(text, &end);
	return errno == 0 && end != text && *end == '\0' && std::isfinite(value);
}

bool parse_integer(const char *text, long long low, long long high, long long &value)
{
	char *end = nullptr;
	errno = 0;
	value = std::strtoll(text, &end, 10);
	return errno == 0 && end != text && *end == '\0' && value >= low && value <= high;
}

bool parse_options(int argc, char **argv, Options &options)
{
	for (int i = 1; i < argc; i++) {
		const std::string flag = argv[i];
		if (flag == "--help" || flag == "-h") {
			usage();
			std::exit(0);
		}
		if (i + 1 >= argc) {
			std::fprintf(stderr, "gazed-make-replay: %s needs a value\n", flag.c_str());
			return false;
		}
		const char *value = argv[++i];
		double number = 0.0;
		long long integer = 0;
		if (flag == "--photo") {
			options.photo = value;
		} else if (flag == "--out") {
			options.out = value;
		} else if (flag == "--png-dir") {
			options.png_dir = value;
		} else if (flag == "--frames" && parse_integer(value, 1, 100000, integer)) {
			options.frames = static_cast<int>(integer);
		} else if (flag == "--fps" && parse_number(value, number) && number > 0 &&
			   number <= 1000) {
			options.fps = number;
		} else if (flag == "--width" && parse_integer(value, 64, 8192, integer)) {
			options.width = static_cast<int>(integer);
		} else if (flag == "--height" && parse_integer(value, 64, 8192, integer)) {
			options.height = static_cast<int>(integer);
		} else if (flag == "--seed" && parse_integer(value, 0, INT64_MAX, integer)) {
			options.seed = static_cast<std::uint64_t>(integer);
		} else {
			std::fprintf(stderr, "gazed-make-replay: bad option or value: %s %s\n",
				     flag.c_str(), value);
			return false;
		}
	}
	if (options.photo.empty() || options.out.empty()) {
		usage();
		return false;
	}
	return true;
}

} // namespace

int main(int argc, char **argv)
{
	Options options;
	if (!parse_options(argc, argv, options))
		return 2;

	cv::Mat photo;
	try {
		photo = cv::imread(options.photo, cv::IMREAD_COLOR);
	} catch (const cv::Exception &exception) {
		std::fprintf(stderr, "gazed-make-replay: %s: %s\n", options.photo.c_str(),
			     exception.what());
		return 1;
	}
	if (photo.empty()) {
		std::fprintf(stderr, "gazed-make-replay: cannot read the photo %s\n",
			     options.photo.c_str());
		return 1;
	}
	cv::Mat photo_gray;
	cv::cvtColor(photo, photo_gray, cv::COLOR_BGR2GRAY);

	if (!options.png_dir.empty()) {
		std::error_code code;
		std::filesystem::create_directories(options.png_dir, code);
		if (code) {
			std::fprintf(stderr, "gazed-make-replay: cannot create %s: %s\n",
				     options.png_dir.c_str(), code.message().c_str());
			return 1;
		}
	}

	// The photo fills the canvas height: for the 512x600 Grace Hopper
	// portrait at 480 rows that is a face about 200 px wide.
	const double base_scale = static_cast<double>(options.height) / photo_gray.rows;
	const cv::Point2d photo_center(photo_gray.cols / 2.0, photo_gray.rows / 2.0);
	const cv::Point2d canvas_center(options.width / 2.0, options.height / 2.0);

	Random random{ options.seed };
	const Wave roll(random), shift_x(random), shift_y(random), zoom(random);
	const double max_roll_deg = 8.0;
	const double max_shift_x = 0.06 * options.width;
	const double max_shift_y = 0.04 * options.height;
	const double max_zoom = 0.10;
	const double noise_sigma = 2.0;

	// Written aside and renamed at the end, so that a failed run never
	// leaves a plausible but short recording for the build to pick up.
	const std::string partial = options.out + ".partial";
	gazed::hal::RecordingWriter writer;
	std::string error;
	if (!writer.open(partial, options.width, options.height, gazed::hal::PixelFormat::Gray8,
			 options.fps, error)) {
		std::fprintf(stderr, "gazed-make-replay: %s\n", error.c_str());
		return 1;
	}

	cv::Mat canvas(options.height, options.width, CV_8UC1);
	char text[256];
	char png_name[64];
	for (int index = 0; index < options.frames; index++) {
		const double t = index / options.fps;
		// Ease in from rest so that the first frame is the upright photo.
		const double ease = std::min(1.0, t / 0.5);
		const double roll_deg = max_roll_deg * ease * roll.at(t);
		const double dx = max_shift_x * ease * shift_x.at(t);
		const double dy = max_shift_y * ease * shift_y.at(t);
		const double scale = base_scale * (1.0 + max_zoom * ease * zoom.at(t));

		// Rotate and scale about the photo centre, then place it at the
		// canvas centre plus the shift.
		cv::Mat transform = cv::getRotationMatrix2D(photo_center, roll_deg, scale);
		transform.at<double>(0, 2) += canvas_center.x + dx - photo_center.x;
		transform.at<double>(1, 2) += canvas_center.y + dy - photo_center.y;
		cv::warpAffine(photo_gray, canvas, transform, canvas.size(), cv::INTER_LINEAR,
			       cv::BORDER_CONSTANT, cv::Scalar(kBackground));

		// Sensor noise: sum of four uniforms, roughly Gaussian.
		for (int y = 0; y < canvas.rows; y++) {
			std::uint8_t *row = canvas.ptr<std::uint8_t>(y);
			for (int x = 0; x < canvas.cols; x++) {
				const std::uint64_t bits = random.next();
				double sum = 0.0;
				for (int k = 0; k < 4; k++) {
					const std::uint64_t part = (bits >> (16 * k)) & 0xffff;
					sum += static_cast<double>(part) / 65535.0;
				}
				// Four uniforms: variance 4/12, so scale to sigma.
				const double value =
					row[x] + (sum - 2.0) * noise_sigma * std::sqrt(3.0);
				row[x] = static_cast<std::uint8_t>(
					std::lround(std::clamp(value, 0.0, 255.0)));
			}
		}

		gazed::hal::FrameView frame;
		frame.data = canvas.data;
		frame.bytes = canvas.total();
		frame.format = gazed::hal::PixelFormat::Gray8;
		frame.width = canvas.cols;
		frame.height = canvas.rows;
		frame.stride = static_cast<int>(canvas.step[0]);
		frame.t_ns = std::llround(index * 1e9 / options.fps);
		frame.sequence = static_cast<std::uint64_t>(index);
		frame.dropped = 0;
		// The true motion, for whoever wants to check a tracker against it.
		std::snprintf(text, sizeof(text),
			      "{\"source\":\"gazed-make-replay\",\"frame\":%d,\"roll_deg\":%.4f,"
			      "\"dx_px\":%.3f,\"dy_px\":%.3f,\"scale\":%.5f}",
			      index, roll_deg, dx, dy, scale / base_scale);
		if (!writer.write_frame(frame, text, error)) {
			std::fprintf(stderr, "gazed-make-replay: %s\n", error.c_str());
			return 1;
		}
		if (!options.png_dir.empty()) {
			std::snprintf(png_name, sizeof(png_name), "frame_%05d.png", index);
			const std::string png_path =
				(std::filesystem::path(options.png_dir) / png_name).string();
			if (!cv::imwrite(png_path, canvas)) {
				std::fprintf(stderr, "gazed-make-replay: cannot write %s\n",
					     png_path.c_str());
				return 1;
			}
		}
	}
	if (!writer.close(error)) {
		std::fprintf(stderr, "gazed-make-replay: %s\n", error.c_str());
		return 1;
	}
	std::error_code code;
	std::filesystem::rename(partial, options.out, code);
	if (code) {
		std::fprintf(stderr, "gazed-make-replay: cannot rename %s to %s: %s\n",
			     partial.c_str(), options.out.c_str(), code.message().c_str());
		return 1;
	}
	std::printf("gazed-make-replay: wrote %d frames %dx%d at %g fps to %s\n", options.frames,
		    options.width, options.height, options.fps, options.out.c_str());
	return 0;
}
