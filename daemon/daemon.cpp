#include "daemon/daemon.h"

#include <algorithm>
#include <atomic>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <vector>
#include <time.h>

#include "daemon/annotate.h"
#include "daemon/control_session.h"
#include "daemon/blink_switch.h"
#include "daemon/attention_events.h"
#include "daemon/eye_models.h"
#include "daemon/frame_processor.h"
#include "daemon/gpio_output.h"
#include "daemon/hid_output.h"
#include "daemon/landmark_model.h"
#include "daemon/log.h"
#include "daemon/profiles.h"
#include "daemon/pointer_output.h"
#include "daemon/reload.h"
#include "daemon/mqtt_publisher.h"
#include "daemon/results_json.h"
#include "daemon/service_notify.h"
#include "hal/camera.h"
#include "hal/replay/recording.h"
#if GAZED_WITH_V4L2
#include "hal/v4l2/v4l2_camera.h"
#endif

namespace gazed::daemon {

namespace {

std::atomic<bool> g_stop{ false };
std::atomic<bool> g_reload{ false };

std::int64_t monotonic_ns()
{
	timespec ts;
	clock_gettime(CLOCK_MONOTONIC, &ts);
	return static_cast<std::int64_t>(ts.tv_sec) * 1000000000 + ts.tv_nsec;
}

std::vector<std::string> camera_devices()
{
	std::vector<std::string> devices;
	std::error_code ec;
	for (const auto &entry : std::filesystem::directory_iterator("/dev", ec)) {
		const std::string name = entry.path().filename().string();
		if (name.rfind("video", 0) == 0)
			devices.push_back(entry.path().string());
	}
	std::sort(devices.begin(), devices.end());
	return devices;
}

bool make_directory(const std::string &path, std::string &error)
{
	std::error_code ec;
	std::filesystem::create_directories(path, ec);
	if (ec) {
		error = path + ": cannot create directory: " + ec.message();
		return false;
	}
	return true;
}

// The frame processor's settings; a reload changes only the thresholds.
FrameProcessorConfig processor_config(const Config &config)
{
	FrameProcessorConfig out;
	out.tracker = config.tracker;
	out.detector_upsample = config.detector_upsample;
	out.verify_interval = config.verify_interval;
	out.count_people = config.attention.enabled && config.attention.count_others;
	out.screen = config.screen;
	out.people_margin_mm = config.attention.algo.margin_mm;
	return out;
}

// A live camera that failed (unplugged, driver unbound): try to reopen it
// with backoff until it is back or a stop is asked for. While it is away no
// frame flows, so the systemd watchdog is not fed: a supervisor that wants
// the service restarted after WatchdogSec gets that. Returns false on stop.
bool wait_for_camera(hal::Camera &camera, const std::string &spec)
{
	const std::int64_t start = monotonic_ns();
	std::int64_t backoff_ms = 250;
	while (!g_stop.load()) {
		timespec pause = { static_cast<time_t>(backoff_ms / 1000),
				   static_cast<long>(backoff_ms % 1000) * 1000000 };
		nanosleep(&pause, nullptr);
		if (g_stop.load())
			break;
		if (camera.reopen()) {
			GAZED_LOG_INFO("camera %s is back after %.1f s", spec.c_str(),
				       double(monotonic_ns() - start) * 1e-9);
			return true;
		}
		GAZED_LOG_DEBUG("camera %s not back: %s", spec.c_str(), camera.last_error().c_str());
		backoff_ms = std::min<std::int64_t>(backoff_ms * 2, 8000);
	}
	return false;
}

// Calibrations are kept per profile (DIR/PROFILE.calibration) when no file
// is named and the profiles folder exists (never created here: a gazed
// started by hand must not write into /var/lib).
PointerSettings pointer_settings(const Config &config)
{
	PointerSettings settings = config.pointer;
	std::error_code no_dir;
	if (settings.calibration_file.empty() &&
	    std::filesystem::is_directory(config.profiles.dir, no_dir))
		settings.calibration_file = profile_state_path(config, "calibration");
	return settings;
}

// The pointer calibration as `gazectl status` shows it: a calibration
// running or just ended, else the fit in use (loaded or fitted), else none.
CalibrationStatus control_calibration(const PointerOutput &pointer)
{
	CalibrationStatus out;
	const algo::CalibrationStatus &running = pointer.calibration_status();
	const algo::PointerFit &fit = pointer.fit();
	const char *state = "none";
	if (running.state == algo::CalibrationState::Running) {
		state = "running";
	} else if (running.state == algo::CalibrationState::Failed && !fit.valid) {
		state = "failed";
	} else if (fit.valid) {
		// "fitted": no validation targets, so no residual to judge it by.
		const bool poor = running.state == algo::CalibrationState::Done && !running.good;
		state = fit.validation_deg < 0.0 ? "fitted" : poor ? "poor" : "calibrated";
		out.residual_deg = fit.validation_deg;
		out.residual_px = fit.validation_px;
		out.head_compensated = fit.head.valid;
	}
	std::snprintf(out.state, sizeof(out.state), "%s", state);
	return out;
}

// The parts a reload reconfigures (run_daemon owns them).
struct LiveParts {
	FrameProcessor *processor = nullptr;
	BlinkSwitch *blink = nullptr;
	PointerOutput *pointer = nullptr;
	AttentionEvents *attention = nullptr;
	MqttPublisher *publisher = nullptr;
	HidOutput *hid = nullptr;
	GpioOutputs *gpio = nullptr;
	const CommandLineOverrides *overrides = nullptr;
};

// The one reload path: SIGHUP, `gazectl reload` and `gazectl profile NAME`
// (docs/CONTROL.md "Reload"). The config file is read again with the real
// parser, profile layered over it, the command line over that, and the
// result checked against the running daemon; any error refuses the whole
// reload (nothing changes). Then what changed is applied between two
// frames: thresholds, log level, [blink], [pointer], [attention], [screen],
// [hid]/[gpio] (reopened), a few plain values; what cannot change live is
// named (log and reply). Not per frame: it may allocate.
ReloadOutcome reload_config(const std::string &profile, Config &active, LiveParts &live,
			    std::string &message)
{
	if (active.source_path.empty()) {
		message = "no config file was given (gazed --config FILE); nothing to reload";
		return ReloadOutcome::Refused;
	}
	Config fresh;
	std::string error;
	if (!load_config_file(active.source_path, fresh, error) ||
	    !apply_profile(profile, fresh, error)) {
		message = error;
		return ReloadOutcome::Refused;
	}
	if (live.overrides)
		live.overrides->apply(fresh);
	fresh.pointer = pointer_settings(fresh);
	if (!check_reload(active, fresh, error)) {
		message = error;
		return ReloadOutcome::Refused;
	}

	const ReloadChanges changes = compare_configs(active, fresh);
	std::string failures;
	auto failed = [&](const std::string &why) {
		failures += (failures.empty() ? "" : "; ") + why;
	};
	active.profiles.active = fresh.profiles.active;
	active.tracker.min_fit_quality = fresh.tracker.min_fit_quality;
	active.tracker.min_face_px = fresh.tracker.min_face_px;
	active.tracker.box_hold_px = fresh.tracker.box_hold_px;
	active.tracker.reframe_iou = fresh.tracker.reframe_iou;
	live.processor->update_thresholds(processor_config(active));
	active.log_level = fresh.log_level;
	set_log_level(active.log_level);
	active.annotate_every = fresh.annotate_every;
	active.camera_timeout_ms = fresh.camera_timeout_ms;
	active.control.allow_record = fresh.control.allow_record;
	active.control.record_dir = fresh.control.record_dir;
	active.control.max_record_seconds = fresh.control.max_record_seconds;
	if (changes.blink) {
		live.blink->reconfigure(fresh.blink);
		active.blink = fresh.blink;
	}
	if (changes.pointer) {
		if (live.pointer->reconfigure(fresh.pointer, fresh.screen, error))
			active.pointer = fresh.pointer;
		else
			failed("pointer: " + error);
	}
	if (changes.attention) {
		if (live.attention->reconfigure(fresh.attention, fresh.screen, live.publisher,
						error))
			active.attention = fresh.attention;
		else
			failed(error + " (the previous [attention] stays)");
	}
	active.screen = fresh.screen;
	live.processor->set_people_counting(active.attention.enabled && active.attention.count_others,
					    active.screen, active.attention.algo.margin_mm);
	if ((changes.hid || changes.gpio) &&
	    !switch_outputs(fresh, active, *live.hid, *live.gpio, error))
		failed(error);

	const std::string applied = live_sections(changes);
	const std::string restart = restart_sections(changes);
	message = "reloaded " + active.source_path + " with profile " + active.profiles.active +
		  ": " + (applied.empty() ? "no live setting changed" : "applied live: " + applied);
	if (!restart.empty())
		message += "; changed but needing a restart: " + restart;
	if (!failures.empty())
		message += "; failed: " + failures;
	return failures.empty() ? ReloadOutcome::Applied : ReloadOutcome::Partly;
}

} // namespace

void request_stop() { g_stop = true; }
void request_reload() { g_reload = true; }

std::vector<std::string> camera_candidates(const std::string &spec)
{
	if (spec != "auto")
		return { spec };
	// Live cameras first (where this build has a backend for them), then the
	// bundled replay. Plain V4L2 nodes (a UVC webcam) go through v4l2:, the
	// leaner path (no extra threads, MJPEG); media-controller nodes (vimc, a
	// Raspberry Pi's unicam, ISPs) stream nothing useful that way, so they
	// are left to libcamera:, tried after them. libcamera lists UVC webcams
	// too; they are simply taken by v4l2: first.
	std::vector<std::string> candidates;
	for (const std::string &device : camera_devices()) {
#if GAZED_WITH_V4L2 && GAZED_WITH_LIBCAMERA
		if (hal::v4l2_node_is_media_controlled(device))
			continue;
#endif
		candidates.push_back("v4l2:" + device);
	}
#if GAZED_WITH_LIBCAMERA
	candidates.push_back("libcamera:");
#endif
	candidates.push_back("replay:" + std::string(GAZED_BUNDLED_REPLAY));
	return candidates;
}

int run_daemon(const Config &initial_config, RunSummary &summary,
	       const CommandLineOverrides &overrides)
{
	Config config = initial_config;
	set_log_level(config.log_level);
	g_stop = false;
	g_reload = false;

	std::string error;

	// GPIO lines first: a missing chip or a held line fails fast, before
	// the model load.
	GpioOutputs gpio;
	if (!gpio.open(config.gpio, error)) {
		GAZED_LOG_ERROR("%s", error.c_str());
		return kExitOutput;
	}

	algo::ShapePredictorModel model;
	const std::int64_t load_start = monotonic_ns();
	if (!load_dlib_landmark_model(config.landmark_model, model, error)) {
		GAZED_LOG_ERROR("%s", error.c_str());
		return kExitModel;
	}
	GAZED_LOG_INFO("landmark model %s loaded in %.2f s", config.landmark_model.c_str(),
		       double(monotonic_ns() - load_start) * 1e-9);

	// The eye stage's models (eyes.enabled = false runs without them).
	auto eye_models = std::make_unique<EyeModels>();
	if (config.eyes.enabled) {
		if (!load_eye_models(config.eyes, *eye_models, error)) {
			GAZED_LOG_ERROR("%s", error.c_str());
			return kExitModel;
		}
		GAZED_LOG_INFO("eye models loaded: %s, %s, %s", config.eyes.iris_model.c_str(),
			       config.eyes.eye_close_model.c_str(), config.eyes.binocular_model.c_str());
	}

	std::unique_ptr<hal::Camera> camera;
	std::string camera_spec;
	const std::vector<std::string> candidates = camera_candidates(config.camera);
	for (std::size_t i = 0; i < candidates.size() && !camera; ++i) {
		const bool last = i + 1 == candidates.size();
		camera = hal::create_camera(candidates[i], error);
		if (camera && (!camera->configure(config.camera_config) || !camera->start())) {
			error = "camera " + candidates[i] + ": " + camera->last_error();
			camera.reset();
		}
		if (!camera) {
			if (last) {
				GAZED_LOG_ERROR("%s", error.c_str());
				return kExitInput;
			}
			GAZED_LOG_WARN("%s; trying %s", error.c_str(), candidates[i + 1].c_str());
		} else {
			camera_spec = candidates[i];
		}
	}
	summary.camera = camera_spec;
	GAZED_LOG_INFO("camera %s: %dx%d at %.2f fps", camera->describe().c_str(), camera->width(),
		       camera->height(), camera->frame_rate());

	auto processor = std::make_unique<FrameProcessor>();
	FrameProcessorConfig processing = processor_config(config);
	// Only a replay run as fast as possible waits for the verifier (results
	// that depend on the frames alone); frames that come in time do not.
	processing.verify_waits = !camera->live() && !config.camera_config.realtime;
	if (!processor->configure(processing, model, camera->width(), camera->height(), error)) {
		GAZED_LOG_ERROR("%s", error.c_str());
		return kExitConfig;
	}
	if (config.eyes.enabled &&
	    !processor->configure_eyes(eye_stage_config(config.eyes, *eye_models), *eye_models, error)) {
		GAZED_LOG_ERROR("%s", error.c_str());
		return kExitModel;
	}

	auto results = std::make_unique<ResultWriter>();
	if (!config.results.empty() && !results->open(config.results, error)) {
		GAZED_LOG_ERROR("%s", error.c_str());
		return kExitOutput;
	}
	hal::RecordingWriter recording;
	if (!config.record.empty() &&
	    !recording.open(config.record, camera->width(), camera->height(), hal::PixelFormat::Gray8,
			    camera->frame_rate(), error)) {
		GAZED_LOG_ERROR("%s", error.c_str());
		return kExitOutput;
	}
	if (!config.annotate_dir.empty() && !make_directory(config.annotate_dir, error)) {
		GAZED_LOG_ERROR("%s", error.c_str());
		return kExitOutput;
	}
	// HID reports (config [hid]); a device that is there but has no host
	// reading is fine, reports are dropped until one reads.
	HidOutput hid;
	if (!hid.open(config.hid, error)) {
		GAZED_LOG_ERROR("%s", error.c_str());
		return kExitOutput;
	}
	// [pointer]: the gaze/head pointer and its calibration (docs/POINTER.md).
	config.pointer = pointer_settings(config);
	auto pointer = std::make_unique<PointerOutput>();
	if (!pointer->configure(config.pointer, config.screen, error)) {
		GAZED_LOG_ERROR("%s", error.c_str());
		return kExitConfig;
	}
	// The blink switch ([blink]): gestures as result fields for the sinks.
	BlinkSwitch blink;
	blink.configure(config.blink);
	// [mqtt] publisher and [attention] events (docs/ATTENTION.md). The
	// publisher's own thread talks to the broker; publish() never waits.
	MqttPublisher *publisher = nullptr;
#if GAZED_WITH_MQTT
	auto mqtt = std::make_unique<MqttPublisher>();
	if (config.mqtt.enabled) {
		if (!mqtt->start(config.mqtt, error)) {
			GAZED_LOG_ERROR("%s", error.c_str());
			return kExitConfig;
		}
		publisher = mqtt.get();
	}
#else
	if (config.mqtt.enabled) {
		GAZED_LOG_ERROR("mqtt.enabled = true, but this gazed is built without libmosquitto (GAZED_WITH_MQTT OFF)");
		return kExitConfig;
	}
#endif
	auto attention = std::make_unique<AttentionEvents>();
	if (config.attention.enabled) {
		if (config.attention.events == "-" && config.results == "-") {
			GAZED_LOG_ERROR("attention.events and the results cannot both go to stdout (\"-\")");
			return kExitConfig;
		}
		if (!attention->open(config.attention, config.screen, publisher, error)) {
			GAZED_LOG_ERROR("%s", error.c_str());
			return kExitOutput;
		}
	}
	const bool has_principal_point = config.tracker.head_pose.has_principal_point;
	const double cx = has_principal_point ? config.tracker.head_pose.cx : 0.5 * camera->width();
	const double cy = has_principal_point ? config.tracker.head_pose.cy : 0.5 * camera->height();

	ServiceNotifier notifier;
	// The control socket ([control], docs/CONTROL.md): commands are applied
	// between frames, in control.poll().
	ControlSession control;
	if (!control.open(config, camera_spec, camera->live(), camera->width(), camera->height(),
			  camera->frame_rate(), error)) {
		GAZED_LOG_ERROR("%s", error.c_str());
		return kExitOutput;
	}
	LiveParts live{ processor.get(), &blink, pointer.get(), attention.get(),
			publisher,       &hid,   &gpio,         &overrides };
	// A profile switch is a reload with another profile: the same path.
	control.set_reload_handler([&](const std::string &profile, std::string &message) {
		notifier.reloading();
		const ReloadOutcome outcome = reload_config(profile, config, live, message);
		notifier.reload_done();
		return outcome;
	});
	control.set_calibrate_handler([&](const std::string &argument, std::string &message) {
		if (!pointer->enabled()) {
			message = "the pointer is off ([pointer] enabled = false)";
			return false;
		}
		if (argument == "drift") {
			if (!pointer->fit().valid) {
				message = "no calibration to correct: run `gazectl calibrate` first";
				return false;
			}
			pointer->start_drift();
			message = "drift correction starts on the next frame: look at the centre target";
			return true;
		}
		if (!argument.empty()) {
			message = "calibrate takes no argument or \"drift\", not \"" + argument + "\"";
			return false;
		}
		pointer->start_calibration();
		message = "calibration starts on the next frame: look at each target the cursor shows";
		return true;
	});
	algo::FrameResult result;
	double process_ms_sum = 0.0;
	const std::int64_t run_start = monotonic_ns();
	std::int64_t last_frame_ns = run_start;
	int exit_code = kExitOk;

	while (!g_stop.load()) {
		if (config.max_frames > 0 && static_cast<std::int64_t>(summary.frames) >= config.max_frames)
			break;
		if (g_reload.exchange(false))
			control.reload_from_signal();
		control.poll();

		hal::FrameView frame;
		const hal::CaptureStatus status = camera->acquire(frame, 100);
		if (status == hal::CaptureStatus::EndOfStream)
			break;
		if (status == hal::CaptureStatus::Timeout) {
			if (monotonic_ns() - last_frame_ns > std::int64_t(config.camera_timeout_ms) * 1000000) {
				GAZED_LOG_WARN("camera %s: no frame for %d ms", camera_spec.c_str(),
					       config.camera_timeout_ms);
				last_frame_ns = monotonic_ns();
			}
			continue;
		}
		if (status == hal::CaptureStatus::Skipped) {
			GAZED_LOG_WARN("skipped a frame: %s", camera->last_error().c_str());
			continue;
		}
		if (status == hal::CaptureStatus::Error) {
			GAZED_LOG_ERROR("camera %s failed: %s", camera_spec.c_str(),
					camera->last_error().c_str());
			if (!camera->live() || !wait_for_camera(*camera, camera_spec)) {
				exit_code = camera->live() ? kExitOk : kExitRuntime;
				break;
			}
			// A different scene may come back: start from acquisition.
			processor->tracker().reset();
			++summary.camera_reopens;
			continue;
		}
		if (frame.format != hal::PixelFormat::Gray8) {
			GAZED_LOG_ERROR("camera %s delivered %s; the tracker needs Gray8",
					camera_spec.c_str(), hal::pixel_format_name(frame.format));
			camera->release(frame);
			exit_code = kExitRuntime;
			break;
		}

		const algo::GrayImageView image{ frame.data, frame.width, frame.height, frame.stride };
		const std::int64_t t0 = monotonic_ns();
		processor->process(image, summary.frames, frame.t_ns, frame.sequence, result);
		const double process_ms = double(monotonic_ns() - t0) * 1e-6;
		process_ms_sum += process_ms;
		summary.max_process_ms = std::max(summary.max_process_ms, process_ms);
		// Gestures before the sinks, so a completing frame reaches them at
		// once, and before the pointer, whose calibrate_field may be one.
		const std::int64_t processed_ns = blink.active() ? monotonic_ns() : 0;
		blink.update(result);
		if (pointer->enabled()) {
			pointer->update(result, gpio.active() ? gpio.stats().button_presses : 0);
			control.set_calibration(control_calibration(*pointer));
		}
		if (attention->active())
			attention->update(result);
		if (hid.active())
			hid.write(result, monotonic_ns());
		if (gpio.active())
			gpio.update(result, monotonic_ns());
#if GAZED_WITH_MQTT
		if (publisher && control.is_open())
			control.set_mqtt(publisher->stats());
#endif
		control.after_frame(frame, result, process_ms, summary, hid, gpio,
				    camera->skipped_frames());
		if (result.gestures.fired != algo::Gesture::None)
			blink.outputs_written(result, t0, processed_ns, monotonic_ns());

		if (results->is_open() || recording.is_open()) {
			results->write(result);
			if (recording.is_open() &&
			    !recording.write_frame(frame,
						   std::string_view(results->last_line(),
								    results->last_line_length()),
						   error)) {
				GAZED_LOG_ERROR("%s", error.c_str());
				camera->release(frame);
				exit_code = kExitOutput;
				break;
			}
		}
		if (!config.annotate_dir.empty() && summary.frames % config.annotate_every == 0) {
			char name[64];
			std::snprintf(name, sizeof(name), "/frame_%06llu.png",
				      static_cast<unsigned long long>(summary.frames));
			if (!write_annotated_frame(image, result, cx, cy, config.annotate_dir + name, error))
				GAZED_LOG_WARN("%s", error.c_str());
		}
		summary.dropped_frames = frame.dropped;
		camera->release(frame);

		++summary.frames;
		if (result.face)
			++summary.frames_with_face;
		last_frame_ns = monotonic_ns();
		notifier.ready();
		notifier.frame_processed(last_frame_ns);
	}

	notifier.stopping();
	control.close();
	camera->stop();
	if (pointer->enabled())
		GAZED_LOG_INFO("%s", pointer->summary().c_str());
	if (hid.active())
		GAZED_LOG_INFO("%s", hid.summary().c_str());
	hid.close();
	if (blink.active())
		GAZED_LOG_INFO("%s", blink.summary().c_str());
	if (gpio.active())
		GAZED_LOG_INFO("gpio: %s", gpio.summary().c_str());
	gpio.close();
	if (attention->active())
		GAZED_LOG_INFO("%s", attention->summary().c_str());
	attention->close();
#if GAZED_WITH_MQTT
	if (config.mqtt.enabled) {
		// Waits a little for the broker to acknowledge what is buffered.
		mqtt->stop(3000);
		const MqttStats m = mqtt->stats();
		GAZED_LOG_INFO("mqtt: %llu queued, %llu acknowledged, %llu dropped, %llu unacknowledged at stop, "
			       "%llu connects, %llu connect failures",
			       (unsigned long long)m.queued, (unsigned long long)m.acknowledged,
			       (unsigned long long)m.dropped, (unsigned long long)m.buffered,
			       (unsigned long long)m.connects, (unsigned long long)m.connect_failures);
	}
#endif
	if (recording.is_open() && !recording.close(error)) {
		GAZED_LOG_ERROR("%s", error.c_str());
		if (exit_code == kExitOk)
			exit_code = kExitOutput;
	}
	const VerifyStats &verified = processor->verify_stats();
	GAZED_LOG_INFO("face verifier (%s): %llu detections, %llu applied, %llu late, %llu waited for",
		       processing.verify_waits ? "waits" : "never waits",
		       (unsigned long long)verified.submitted, (unsigned long long)verified.applied,
		       (unsigned long long)verified.late, (unsigned long long)verified.waited);
	summary.skipped_frames = camera->skipped_frames();
	summary.acquisitions = processor->tracker().acquisitions();
	summary.losses = processor->tracker().losses();
	summary.result_write_errors = results->write_errors();
	summary.mean_process_ms = summary.frames ? process_ms_sum / double(summary.frames) : 0.0;
	summary.wall_seconds = double(monotonic_ns() - run_start) * 1e-9;
	return exit_code;
}

} // namespace gazed::daemon
