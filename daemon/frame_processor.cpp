#include "daemon/frame_processor.h"

#include <algorithm>
#include <cstring>

#include "daemon/eye_models.h"

namespace gazed::daemon {

FaceVerifier::~FaceVerifier() { stop(); }

bool FaceVerifier::start(int width, int height, int upsample, const algo::ShapePredictorModel *model,
			 std::string &error)
{
	stop();
	if (width <= 0 || height <= 0) {
		error = "face verifier: bad frame size";
		return false;
	}
	width_ = width;
	height_ = height;
	pixels_.assign(static_cast<std::size_t>(width) * height, 0);
	detector_ = std::make_unique<algo::DlibFaceDetector>(upsample);
	counter_.reset();
	if (model) {
		counter_ = std::make_unique<algo::PeopleCounter>();
		if (!counter_->configure(*model, width, height, error))
			return false;
	}
	people_ = algo::PeopleCount{};
	quit_ = false;
	job_ready_ = job_done_ = pending_ = false;
	thread_ = std::thread([this] { run(); });
	return true;
}

void FaceVerifier::stop()
{
	if (!thread_.joinable())
		return;
	{
		std::lock_guard<std::mutex> lock(mutex_);
		quit_ = true;
	}
	wake_.notify_one();
	thread_.join();
	pending_ = false;
}

void FaceVerifier::submit(std::uint64_t frame, const algo::GrayImageView &image, const PeopleJob &people)
{
	for (int y = 0; y < height_; ++y)
		std::memcpy(pixels_.data() + static_cast<std::size_t>(y) * width_,
			    image.data + static_cast<std::size_t>(y) * image.stride,
			    static_cast<std::size_t>(width_));
	{
		std::lock_guard<std::mutex> lock(mutex_);
		job_ready_ = true;
		job_done_ = false;
		people_job_ = people;
		job_frame_ = frame;
	}
	pending_ = true;
	wake_.notify_one();
}

bool FaceVerifier::done()
{
	std::lock_guard<std::mutex> lock(mutex_);
	return job_done_;
}

int FaceVerifier::collect(algo::RectI *faces, int capacity, algo::PeopleCount &people)
{
	std::unique_lock<std::mutex> lock(mutex_);
	done_.wait(lock, [this] { return job_done_; });
	pending_ = false;
	const int count = std::min(capacity, face_count_);
	std::copy_n(faces_.begin(), count, faces);
	people = people_;
	return count;
}

void FaceVerifier::run()
{
	for (;;) {
		PeopleJob job;
		std::uint64_t frame = 0;
		{
			std::unique_lock<std::mutex> lock(mutex_);
			wake_.wait(lock, [this] { return job_ready_ || quit_; });
			if (quit_)
				return;
			job_ready_ = false;
			job = people_job_;
			frame = job_frame_;
		}
		const algo::GrayImageView image{ pixels_.data(), width_, height_, width_ };
		const int count = detector_->detect(image, faces_.data(), kMaxFaces);
		algo::PeopleCount people;
		if (job.enabled && counter_)
			counter_->count(image, faces_.data(), count, job.tracked, job.focal_px, job.screen,
					job.margin_mm, frame, people);
		{
			std::lock_guard<std::mutex> lock(mutex_);
			face_count_ = count;
			people_ = people;
			job_done_ = true;
		}
		done_.notify_one();
	}
}

bool FrameProcessor::configure(const FrameProcessorConfig &config,
			       const algo::ShapePredictorModel &model, int width, int height,
			       std::string &error)
{
	config_ = config;
	width_ = width;
	height_ = height;
	verify_stats_ = VerifyStats{};
	eyes_.reset();
	detector_ = std::make_unique<algo::DlibFaceDetector>(config.detector_upsample);
	tracker_ = std::make_unique<algo::Tracker>();
	if (!tracker_->configure(config.tracker, model, *detector_, width, height, error))
		return false;
	verifier_.stop();
	people_ = algo::PeopleCount{};
	if (config.verify_interval > 0 &&
	    !verifier_.start(width, height, config.detector_upsample, &model, error))
		return false;
	return true;
}

void FrameProcessor::set_people_counting(bool enabled, const algo::ScreenGeometry &screen, double margin_mm)
{
	config_.count_people = enabled;
	config_.screen = screen;
	config_.people_margin_mm = margin_mm;
	if (!enabled)
		people_ = algo::PeopleCount{};
}

bool FrameProcessor::configure_eyes(const algo::EyeStageConfig &config, const EyeModels &models,
				    std::string &error)
{
	auto eyes = std::make_unique<algo::EyeStage>();
	if (!eyes->configure(config, models.iris, &models.close, &models.prior,
			     config_.tracker.head_pose, width_, height_, error))
		return false;
	eyes_ = std::move(eyes);
	return true;
}

void FrameProcessor::update_thresholds(const FrameProcessorConfig &config)
{
	tracker_->update_thresholds(config.tracker);
}

void FrameProcessor::process(const algo::GrayImageView &image, std::uint64_t frame,
			     std::int64_t t_ns, std::uint64_t sequence, algo::FrameResult &out)
{
	const std::uint64_t interval = static_cast<std::uint64_t>(config_.verify_interval);
	if (interval > 0 && verifier_.pending() && frame >= verifier_.pending_frame() + interval) {
		const bool done = verifier_.done();
		if (done || config_.verify_waits) {
			const std::uint64_t detected_frame = verifier_.pending_frame();
			verify_stats_.waited += !done;
			verify_stats_.late += frame > detected_frame + interval;
			++verify_stats_.applied;
			algo::PeopleCount people;
			const int count = verifier_.collect(verified_.data(), FaceVerifier::kMaxFaces, people);
			tracker_->verify(detected_frame, verified_.data(), count);
			if (people.valid)
				people_ = people;
		}
	}
	tracker_->process(image, frame, t_ns, sequence, out);
	if (eyes_)
		eyes_->process(image, tracker_->head_pose(), out);
	// With nobody tracked the last pass's others are stale: the passes run
	// only while a face is tracked.
	if (!out.face)
		people_ = algo::PeopleCount{};
	out.people = config_.count_people ? people_ : algo::PeopleCount{};
	if (interval > 0 && !verifier_.pending() && out.state == algo::TrackState::Tracked) {
		FaceVerifier::PeopleJob job;
		job.enabled = config_.count_people;
		job.tracked = out.face_box;
		job.focal_px = out.head.focal_px;
		job.screen = config_.screen;
		job.margin_mm = config_.people_margin_mm;
		verifier_.submit(frame, image, job);
		++verify_stats_.submitted;
	}
}

} // namespace gazed::daemon
