#include "daemon/annotate.h"

#include <cmath>
#include <cstdio>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

namespace gazed::daemon {

namespace {

cv::Point2d project(const algo::HeadPose &head, double cx, double cy, const double p[3])
{
	const double z = std::max(p[2], 1.0);
	return { head.focal_px * p[0] / z + cx, head.focal_px * p[1] / z + cy };
}

void draw_head_axes(cv::Mat &canvas, const algo::HeadPose &head, double cx, double cy)
{
	const double length_mm = 60.0;
	const double *t = head.t_mm.data();
	const double *r = head.rotation.data();
	const cv::Point2d origin = project(head, cx, cy, t);
	// Head x (red), y (green), z (blue): columns of camera_from_head.
	const cv::Scalar colours[3] = { { 0, 0, 255 }, { 0, 200, 0 }, { 255, 80, 0 } };
	for (int axis = 0; axis < 3; ++axis) {
		const double end[3] = { t[0] + length_mm * r[0 * 3 + axis],
					t[1] + length_mm * r[1 * 3 + axis],
					t[2] + length_mm * r[2 * 3 + axis] };
		cv::line(canvas, origin, project(head, cx, cy, end), colours[axis], 2, cv::LINE_AA);
	}
}

} // namespace

bool write_annotated_frame(const algo::GrayImageView &image, const algo::FrameResult &result,
			   double cx, double cy, const std::string &path, std::string &error)
{
	const cv::Mat grey(image.height, image.width, CV_8UC1, const_cast<std::uint8_t *>(image.data),
			   static_cast<std::size_t>(image.stride));
	cv::Mat canvas;
	cv::cvtColor(grey, canvas, cv::COLOR_GRAY2BGR);

	char text[256];
	if (result.face) {
		const algo::RectI &b = result.face_box;
		cv::rectangle(canvas, cv::Point(int(b.left), int(b.top)), cv::Point(int(b.right), int(b.bottom)),
			      cv::Scalar(255, 160, 0), 1);
		for (const algo::Point2f &p : result.landmarks)
			cv::circle(canvas, cv::Point2f(p.x, p.y), 2, cv::Scalar(0, 255, 0), cv::FILLED,
				   cv::LINE_AA);
		if (result.head.valid) {
			draw_head_axes(canvas, result.head, cx, cy);
			std::snprintf(text, sizeof(text),
				      "frame %llu  %s  yaw %.1f pitch %.1f roll %.1f  z %.0f mm",
				      static_cast<unsigned long long>(result.frame),
				      result.state == algo::TrackState::Acquired ? "acquired" : "tracked",
				      result.head.yaw_deg, result.head.pitch_deg, result.head.roll_deg,
				      result.head.t_mm[2]);
		} else {
			std::snprintf(text, sizeof(text), "frame %llu  face, no pose",
				      static_cast<unsigned long long>(result.frame));
		}
	} else {
		std::snprintf(text, sizeof(text), "frame %llu  no face",
			      static_cast<unsigned long long>(result.frame));
	}
	cv::putText(canvas, text, cv::Point(8, 20), cv::FONT_HERSHEY_SIMPLEX, 0.5,
		    cv::Scalar(0, 0, 0), 3, cv::LINE_AA);
	cv::putText(canvas, text, cv::Point(8, 20), cv::FONT_HERSHEY_SIMPLEX, 0.5,
		    cv::Scalar(255, 255, 255), 1, cv::LINE_AA);

	try {
		if (!cv::imwrite(path, canvas)) {
			error = path + ": cannot write annotated frame";
			return false;
		}
	} catch (const cv::Exception &e) {
		error = path + ": cannot write annotated frame: " + e.what();
		return false;
	}
	return true;
}

} // namespace gazed::daemon
