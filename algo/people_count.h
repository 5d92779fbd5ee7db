// Other people in view, for kiosk attention (issue 5: "count people looking,
// not only the tracked one"). The face verifier's full-frame detection
// (daemon/frame_processor.h) finds every face in view; for each one that is
// not the tracked face this fits the 68 landmarks (the tracker's model) and a
// head pose (the mean face, the tracked face's focal length, no temporal
// state), and tests whether the head's forward ray meets the screen grown by
// the margin (head_ray_on_screen, Attention's head source).
//
// A snapshot per detection pass (every verify_interval frames): no min look
// time, no eyes-open test and no identity across passes for the others; the
// tracked face keeps Attention's full test. No allocation in count().
#pragma once

#include <array>
#include <cstdint>
#include <string>

#include "algo/attention.h"
#include "algo/frame_result.h"
#include "algo/head_pose.h"
#include "algo/image.h"
#include "algo/screen_geometry.h"
#include "algo/shape_predictor.h"

namespace gazed::algo {

class PeopleCounter {
public:
	// model must outlive the counter. Allocates (the predictor's workspace).
	bool configure(const ShapePredictorModel &model, int image_width, int image_height,
		       std::string &error);
	bool configured() const { return predictor_.configured(); }

	// faces: the detector's boxes on image; tracked: the tracked face's box on
	// that frame (empty: none). The detection that overlaps it most, by at
	// least kSameFaceIou (as the tracker's verification), is the tracked
	// face. focal_px: the tracked face's head-pose focal length (the
	// camera's). out.valid is set.
	void count(const GrayImageView &image, const RectI *faces, int count, const RectI &tracked,
		   double focal_px, const ScreenGeometry &screen, double margin_mm, std::uint64_t frame,
		   PeopleCount &out);

	static constexpr int kMaxFaces = 16;

private:
	ShapePredictor predictor_;
	HeadPoseEstimator head_pose_;
	double focal_px_ = 0.0;         // head_pose_ configured for this focal
	int width_ = 0, height_ = 0;
	std::array<Point2f, kNumLandmarks> landmarks_{};
};

} // namespace gazed::algo
