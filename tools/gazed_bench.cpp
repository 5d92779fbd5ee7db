// gazed-bench --input PATH [--frames N] [--repeat R] [--models-dir DIR]
//
// Decodes the input into memory first, then runs the tracker over it with
// per-stage timing and every heap allocation of the loop's thread counted
// (tracked frames are the steady state), and dlib's own
// shape_predictor on the same frames and boxes in the same process, so the
// ratio compares like with like; likewise the observation stage per eye with
// and without the limbus fit. Last line:
//   bench: N frames, landmarks X ms/frame, dlib Y ms/frame, ratio R,
//          total Z ms/frame, allocations/frame A
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <memory>
#include <string>
#include <time.h>
#include <vector>

#include <dlib/image_processing.h>

#include "algo/people_count.h"
#include "daemon/eye_models.h"
#include "daemon/frame_processor.h"
#include "daemon/frame_store.h"
#include "daemon/landmark_model.h"
#include "daemon/results_json.h"
#include "tests/support/alloc_counter.h"
#include "tools/eye_observer_bench.h"

using namespace gazed;

namespace {

std::int64_t now_ns()
{
	timespec ts;
	clock_gettime(CLOCK_MONOTONIC, &ts);
	return std::int64_t(ts.tv_sec) * 1000000000 + ts.tv_nsec;
}

// Stage times: wall time by default; with --thread-cpu the loop thread's CPU
// time, what a stage costs on one core however loaded the machine is.
class Clock final : public algo::StageClock {
public:
	bool thread_cpu = false;
	std::int64_t now_ns() override
	{
		if (!thread_cpu)
			return ::now_ns();
		timespec ts;
		clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
		return std::int64_t(ts.tv_sec) * 1000000000 + ts.tv_nsec;
	}
};

// dlib's generic image interface over our grey view, so dlib reads the very
// same pixels without a copy.
// (found by argument-dependent lookup, so they live beside the type).
struct DlibGrey {
	const algo::GrayImageView *view;
};
long num_rows(const DlibGrey &g) { return g.view->height; }
long num_columns(const DlibGrey &g) { return g.view->width; }
const void *image_data(const DlibGrey &g) { return g.view->data; }
long width_step(const DlibGrey &g) { return g.view->stride; }

} // namespace

namespace dlib {
template <> struct image_traits<DlibGrey> {
	typedef unsigned char pixel_type;
};
} // namespace dlib

int main(int argc, char **argv)
{
	std::string input;
	std::size_t max_frames = 300;
	std::string models_dir;
	int repeat = 1;
	bool thread_cpu = false;
	for (int i = 1; i < argc; ++i) {
		const std::string arg = argv[i];
		if (arg == "--input" && i + 1 < argc)
			input = argv[++i];
		else if (arg == "--frames" && i + 1 < argc)
			max_frames = std::strtoul(argv[++i], nullptr, 10);
		else if (arg == "--models-dir" && i + 1 < argc)
			models_dir = argv[++i];
		else if (arg == "--repeat" && i + 1 < argc)
			repeat = std::max(1, std::atoi(argv[++i]));
		else if (arg == "--thread-cpu")
			thread_cpu = true;
		else {
			std::fprintf(stderr, "usage: gazed-bench --input PATH [--frames N] [--repeat R] [--models-dir DIR] [--thread-cpu]\n");
			return 2;
		}
	}
	if (input.empty()) {
		std::fprintf(stderr, "usage: gazed-bench --input PATH [--frames N] [--repeat R] [--models-dir DIR] [--thread-cpu]\n");
		return 2;
	}
	const std::string spec = input.find(':') == std::string::npos ? "replay:" + input : input;

	std::vector<daemon::StoredFrame> frames;
	std::string error;
	if (!daemon::load_frames(spec, max_frames, frames, error) || frames.empty()) {
		std::fprintf(stderr, "gazed-bench: %s: %s\n", input.c_str(),
			     error.empty() ? "no frames" : error.c_str());
		return 5;
	}
	algo::ShapePredictorModel model;
	if (!daemon::load_dlib_landmark_model(GAZED_DLIB_LANDMARK_MODEL, model, error)) {
		std::fprintf(stderr, "gazed-bench: %s\n", error.c_str());
		return 4;
	}
	dlib::shape_predictor dlib_predictor;
	dlib::deserialize(GAZED_DLIB_LANDMARK_MODEL) >> dlib_predictor;

	// The tracker as the daemon runs it (with its face verifier thread).
	daemon::FrameProcessor processor;
	if (!processor.configure(daemon::FrameProcessorConfig{}, model, frames[0].width,
				 frames[0].height, error)) {
		std::fprintf(stderr, "gazed-bench: %s\n", error.c_str());
		return 3;
	}
	algo::Tracker &tracker = processor.tracker();
	Clock clock;
	clock.thread_cpu = thread_cpu;
	tracker.set_clock(&clock);
	// The eye stage with the shipped models, as the daemon runs it.
	daemon::EyesConfig eyes_config;
	if (!models_dir.empty()) {
		eyes_config.iris_model = models_dir + "/iris.gzforest";
		eyes_config.eye_close_model = models_dir + "/eye-close.gzforest";
		eyes_config.binocular_model = models_dir + "/binocular.gzkmeans";
	}
	auto eye_models = std::make_unique<daemon::EyeModels>();
	std::string eyes_off;
	if (!daemon::load_eye_models(eyes_config, *eye_models, eyes_off) ||
	    !processor.configure_eyes(daemon::eye_stage_config(eyes_config, *eye_models), *eye_models,
				      eyes_off))
		std::fprintf(stderr, "gazed-bench: eye stage off: %s\n", eyes_off.c_str());
	if (processor.eye_stage())
		processor.eye_stage()->set_clock(&clock);

	struct Sums {
		double detect = 0, landmarks = 0, head = 0, eyes = 0, format = 0, total = 0;
	} sums;
	std::uint64_t processed = 0, tracked = 0, tracked_allocations = 0, all_allocations = 0;
	std::uint64_t eye_frames = 0;	// frames the eye stage worked on (a face and a head pose)
	std::vector<std::pair<std::size_t, algo::RectI>> boxes;
	std::vector<EyeBenchInput> eye_inputs;
	algo::FrameResult result;
	char line[daemon::kResultLineCapacity];

	for (int r = 0; r < repeat; ++r) {
		tracker.reset();
		for (std::size_t k = 0; k < frames.size(); ++k) {
			// Frame numbers keep increasing across repeats, as in a loop.
			const std::size_t i = k;
			const std::uint64_t number = std::uint64_t(r) * frames.size() + k;
			test::AllocationScope scope;
			const std::int64_t t0 = now_ns();
			processor.process(frames[i].view(), number, frames[i].t_ns, frames[i].sequence, result);
			const std::int64_t t1 = now_ns();
			daemon::format_result_line(result, line, sizeof(line));
			const std::int64_t t2 = now_ns();
			const std::uint64_t allocations = scope.count();

			const algo::StageTimes &st = tracker.last_stage_times();
			sums.detect += double(st.ns[int(algo::Stage::Detect)]);
			sums.landmarks += double(st.ns[int(algo::Stage::Landmarks)]);
			sums.head += double(st.ns[int(algo::Stage::HeadPose)]);
			if (processor.eye_stage())
				sums.eyes += double(processor.eye_stage()->last_ns());
			if (result.face && result.head.valid)
				++eye_frames;
			sums.format += double(t2 - t1);
			sums.total += double(t2 - t0);
			++processed;
			all_allocations += allocations;
			if (result.state == algo::TrackState::Tracked) {
				++tracked;
				tracked_allocations += allocations;
			}
			if (result.face && r == 0)
				boxes.emplace_back(i, result.face_box);
			if (result.face && result.head.valid && r == 0) {
				for (int eye = 0; eye < 2; ++eye) {
					EyeBenchInput in;
					in.image = frames[i].view();
					in.side = eye == algo::kEyeRight ? algo::EyeSide::Right : algo::EyeSide::Left;
					std::copy_n(result.landmarks.begin() + (eye == algo::kEyeRight ? 36 : 42),
						    algo::kEyeLandmarkCount, in.landmarks.begin());
					eye_inputs.push_back(in);
				}
			}
		}
	}

	// Ours and dlib's on the same frames and boxes, alternating, so that
	// both see the same cache and clock conditions.
	std::vector<algo::Point2f> points(model.num_landmarks);
	algo::ShapePredictor ours;
	if (!ours.configure(model, error)) {
		std::fprintf(stderr, "gazed-bench: %s\n", error.c_str());
		return 3;
	}
	double ours_ns = 0, dlib_ns = 0;
	std::uint64_t calls = 0;
	for (int r = 0; r < repeat; ++r) {
		for (const auto &[index, box] : boxes) {
			const algo::GrayImageView view = frames[index].view();
			const DlibGrey grey{ &view };
			const dlib::rectangle rect(box.left, box.top, box.right, box.bottom);
			std::int64_t t0 = now_ns();
			ours.predict(view, box, points.data());
			std::int64_t t1 = now_ns();
			const dlib::full_object_detection shape = dlib_predictor(grey, rect);
			std::int64_t t2 = now_ns();
			ours_ns += double(t1 - t0);
			dlib_ns += double(t2 - t1);
			++calls;
			if (shape.num_parts() != std::size_t(model.num_landmarks))
				return 1;
		}
	}

	const double n = double(processed);
	std::printf("input: %s, %zu frames x %d, %dx%d\n", input.c_str(), frames.size(), repeat,
		    frames[0].width, frames[0].height);
	std::printf("stage times: %s\n", thread_cpu ? "the loop thread's CPU time" : "wall time");
	std::printf("stage detect: %.3f ms/frame (in the loop only while no face is tracked; %llu "
		    "acquisitions; verification runs on its own thread: %llu confirmed, %llu rejected)\n",
		    sums.detect / n * 1e-6, (unsigned long long)tracker.acquisitions(),
		    (unsigned long long)tracker.verifications_confirmed(),
		    (unsigned long long)tracker.verifications_rejected());
	std::printf("stage landmarks: %.3f ms/frame\n", sums.landmarks / n * 1e-6);
	std::printf("stage head pose: %.3f ms/frame\n", sums.head / n * 1e-6);
	if (processor.eye_stage())
		std::printf("stage eyes: %.3f ms/frame (both eyes: eye-close, observation, gaze, "
			    "failure handling); %.3f ms per frame with a face (%llu frames)\n",
			    sums.eyes / n * 1e-6,
			    eye_frames ? sums.eyes / double(eye_frames) * 1e-6 : 0.0,
			    (unsigned long long)eye_frames);
	else
		std::printf("stage eyes: off (%s)\n", eyes_off.c_str());
	if (processor.eye_stage() && !eye_inputs.empty()) {
		// The limbus fit's cost: the same eyes observed with and without it,
		// alternating by eye within each run.
		algo::EyeObserverConfig with = eye_models->observer, without = eye_models->observer;
		with.limbus_fit = true;
		without.limbus_fit = false;
		algo::EyeObserver on, off;
		std::string why;
		if (on.configure(eye_models->iris, with, why) && off.configure(eye_models->iris, without, why)) {
			EyeBenchTimes a{}, b{};
			for (int k = 0; k < 3; ++k) {
				const EyeBenchTimes x = bench_eye_observer(off, eye_inputs, 3);
				const EyeBenchTimes y = bench_eye_observer(on, eye_inputs, 3);
				if (k == 0 || y.total_us < a.total_us)
					a = y;
				if (k == 0 || x.total_us < b.total_us)
					b = x;
			}
			std::printf("observation per eye: %.1f us with the limbus fit, %.1f us without "
				    "(ratio %.3f; edges step %.1f / %.1f us; %d eyes)\n",
				    a.total_us, b.total_us, b.total_us > 0 ? a.total_us / b.total_us : 0.0,
				    a.edges_us, b.edges_us, a.eyes);
			// The eye-close detector on the same eyes, fastest of 3 per eye
			// like the observation, so the two share a baseline.
			using clock = std::chrono::steady_clock;
			double close_us = 0.0;
			float sink = 0.0f;
			for (const EyeBenchInput &eye : eye_inputs) {
				double best = 1e300;
				for (int r = 0; r < 3; ++r) {
					const auto t0 = clock::now();
					sink += eye_models->close.open_probability(eye.image, eye.landmarks, eye.side);
					best = std::min(best, std::chrono::duration<double, std::micro>(clock::now() - t0).count());
				}
				close_us += best;
			}
			close_us /= double(eye_inputs.size());
			std::printf("eye-close per eye: %.1f us (%.3f of the observation with the limbus fit; "
				    "%zu eyes; mean P(open) %.2f)\n",
				    close_us, a.total_us > 0 ? close_us / a.total_us : 0.0, eye_inputs.size(),
				    sink / (3.0 * double(eye_inputs.size())));
		}
	}
	{
		// Counting the other people in view (algo/people_count.h) costs the
		// verifier thread a landmark and a head-pose fit per face, on top of
		// the detector pass it runs anyway: both on the same frames, fastest
		// of 3 each, every face counted as another (none tracked).
		using clock = std::chrono::steady_clock;
		algo::DlibFaceDetector detector(1);
		algo::PeopleCounter counter;
		std::string why;
		if (counter.configure(model, frames[0].width, frames[0].height, why)) {
			const algo::ScreenGeometry screen;
			std::array<algo::RectI, algo::PeopleCounter::kMaxFaces> boxes{};
			double detect_ms = 0.0, count_ms = 0.0;
			int faces = 0, fitted = 0, used = 0;
			const double focal = tracker.head_pose().focal_px();
			for (std::size_t f = 0; f < frames.size() && used < 20; f += std::max<std::size_t>(1, frames.size() / 20)) {
				const algo::GrayImageView view = frames[f].view();
				double best_detect = 1e300, best_count = 1e300;
				int found = 0;
				algo::PeopleCount people;
				for (int r = 0; r < 3; ++r) {
					auto t0 = clock::now();
					found = detector.detect(view, boxes.data(), int(boxes.size()));
					auto t1 = clock::now();
					counter.count(view, boxes.data(), found, algo::RectI{}, focal, screen, 50.0, f, people);
					auto t2 = clock::now();
					best_detect = std::min(best_detect, std::chrono::duration<double, std::milli>(t1 - t0).count());
					best_count = std::min(best_count, std::chrono::duration<double, std::milli>(t2 - t1).count());
				}
				if (found == 0)
					continue;
				detect_ms += best_detect;
				count_ms += best_count;
				faces += found;
				fitted += people.others_fitted;
				++used;
			}
			if (used > 0 && faces > 0)
				std::printf("people count: %.3f ms per other face (%d faces on %d frames, %d with a head "
					    "pose), the detector pass %.3f ms per frame, ratio %.3f per face\n",
					    count_ms / faces, faces, used, fitted, detect_ms / used,
					    (count_ms / faces) / (detect_ms / used));
		}
	}
	std::printf("stage result json: %.3f ms/frame\n", sums.format / n * 1e-6);
	std::printf("tracked frames: %llu of %llu, allocations in them %llu; in all frames %llu "
		    "(acquisition allocates)\n",
		    (unsigned long long)tracked, (unsigned long long)processed,
		    (unsigned long long)tracked_allocations, (unsigned long long)all_allocations);
	if (calls == 0) {
		std::fprintf(stderr, "gazed-bench: no face found; no landmark comparison\n");
		return 1;
	}
	const double x = ours_ns / double(calls) * 1e-6, y = dlib_ns / double(calls) * 1e-6;
	std::printf("paired predictor calls: %llu (same frames and boxes)\n", (unsigned long long)calls);
	std::printf("bench: %llu frames, landmarks %.3f ms/frame, dlib %.3f ms/frame, ratio %.3f, "
		    "total %.3f ms/frame, allocations/frame %.3f\n",
		    (unsigned long long)processed, x, y, x / y, sums.total / n * 1e-6,
		    tracked ? double(tracked_allocations) / double(tracked) : 0.0);
	return 0;
}
