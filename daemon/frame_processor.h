// The tracker as the daemon runs it: acquisition and tracking in the frame
// loop, plus a face verifier on its own thread that runs the detector on one
// frame in every verify_interval and tells the tracker what it found
// verify_interval frames later. The loop thread allocates nothing once a face
// is tracked; the verifier thread allocates (dlib's detector does).
//
// Determinism or latency (FrameProcessorConfig::verify_waits): a replay run
// as fast as possible waits at frame k + verify_interval for frame k's
// detection, so its results depend on the frames alone, never on timing. A
// live camera (or a paced replay) never waits: a detection not done by then
// is applied at the first frame after it is, from the tracker's history of
// that frame, because a stall of a whole detection (seen: 87-292 ms on a
// loaded 2-core host, far more on a small board) would delay a blink
// switch's output by as much.
#pragma once

#include <array>
#include <condition_variable>
#include <cstdint>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "algo/dlib_face_detector.h"
#include "algo/eye_stage.h"
#include "algo/people_count.h"
#include "algo/tracker.h"

namespace gazed::daemon {

struct EyeModels;

struct FrameProcessorConfig {
	algo::TrackerConfig tracker;
	int detector_upsample = 1;
	int verify_interval = 15;       // frames; 0: no verification
	bool verify_waits = true;       // false: never block the loop on the verifier
	// Other people in view (algo/people_count.h), counted on the verifier's
	// passes: [attention] count_others with attention on. Changed live by
	// FrameProcessor::set_people_counting().
	bool count_people = false;
	algo::ScreenGeometry screen;
	double people_margin_mm = 50.0;
};

// How the verifications went (counted since configure()).
struct VerifyStats {
	std::uint64_t submitted = 0;
	std::uint64_t applied = 0;
	std::uint64_t late = 0;         // applied after frame k + verify_interval
	std::uint64_t waited = 0;       // the loop blocked for the detection (verify_waits)
};

class FaceVerifier {
public:
	static constexpr int kMaxFaces = algo::PeopleCounter::kMaxFaces;

	// What a pass counts of the other people in view, besides detecting.
	struct PeopleJob {
		bool enabled = false;
		algo::RectI tracked;            // the tracked face's box on the frame
		double focal_px = 0.0;
		algo::ScreenGeometry screen;
		double margin_mm = 50.0;
	};

	~FaceVerifier();
	// model: for counting people (landmarks of the other faces); null: never.
	bool start(int width, int height, int upsample, const algo::ShapePredictorModel *model,
		   std::string &error);
	void stop();

	bool pending() const { return pending_; }
	std::uint64_t pending_frame() const { return job_frame_; }
	// Copies the frame into the verifier's buffer and starts a detection.
	void submit(std::uint64_t frame, const algo::GrayImageView &image, const PeopleJob &people);
	// Whether the submitted detection has finished.
	bool done();
	// Waits for the submitted detection; returns the number of faces, and the
	// pass's people count (valid false when the job did not ask).
	int collect(algo::RectI *faces, int capacity, algo::PeopleCount &people);

private:
	void run();

	std::unique_ptr<algo::DlibFaceDetector> detector_;
	std::vector<std::uint8_t> pixels_;
	int width_ = 0;
	int height_ = 0;
	std::thread thread_;
	std::mutex mutex_;
	std::condition_variable wake_;
	std::condition_variable done_;
	bool job_ready_ = false;     // guarded by mutex_
	bool job_done_ = false;      // guarded by mutex_
	bool quit_ = false;          // guarded by mutex_
	bool pending_ = false;       // loop thread only
	std::uint64_t job_frame_ = 0;
	std::array<algo::RectI, kMaxFaces> faces_{};
	int face_count_ = 0;
	PeopleJob people_job_;                    // guarded by mutex_ until the thread takes it
	std::unique_ptr<algo::PeopleCounter> counter_;   // null without a model
	algo::PeopleCount people_;                // guarded by mutex_
};

class FrameProcessor {
public:
	bool configure(const FrameProcessorConfig &config, const algo::ShapePredictorModel &model,
		       int width, int height, std::string &error);
	void process(const algo::GrayImageView &image, std::uint64_t frame, std::int64_t t_ns,
		     std::uint64_t sequence, algo::FrameResult &out);
	void update_thresholds(const FrameProcessorConfig &config);

	// The eye stage (daemon/eye_models.h, algo/eye_stage.h), run after head
	// pose in every frame once configured; models must outlive the
	// processor. Without this call frames get no eyes or gaze.
	bool configure_eyes(const algo::EyeStageConfig &config, const EyeModels &models,
			    std::string &error);

	algo::Tracker &tracker() { return *tracker_; }
	const algo::Tracker &tracker() const { return *tracker_; }
	algo::EyeStage *eye_stage() { return eyes_.get(); }
	// [attention] count_others, the screen and the margin, live (a reload).
	void set_people_counting(bool enabled, const algo::ScreenGeometry &screen, double margin_mm);
	const VerifyStats &verify_stats() const { return verify_stats_; }

private:
	FrameProcessorConfig config_;
	int width_ = 0;
	int height_ = 0;
	std::unique_ptr<algo::EyeStage> eyes_;
	std::unique_ptr<algo::DlibFaceDetector> detector_;
	std::unique_ptr<algo::Tracker> tracker_;
	FaceVerifier verifier_;
	std::array<algo::RectI, FaceVerifier::kMaxFaces> verified_{};
	VerifyStats verify_stats_;
	algo::PeopleCount people_;      // the last pass's, into every frame's result
};

} // namespace gazed::daemon
