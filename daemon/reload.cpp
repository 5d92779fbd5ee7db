#include "daemon/reload.h"

#include <tuple>

namespace gazed::daemon {

namespace {

// Field by field: the config structs (several in algo/) have no operator==.
bool same(const hal::CameraConfig &a, const hal::CameraConfig &b)
{
	return std::tie(a.width, a.height, a.fps, a.buffer_count, a.realtime, a.loop) ==
	       std::tie(b.width, b.height, b.fps, b.buffer_count, b.realtime, b.loop);
}

bool same(const algo::HeadPoseConfig &a, const algo::HeadPoseConfig &b)
{
	return std::tie(a.focal_px, a.has_principal_point, a.cx, a.cy, a.calibration_frames,
			a.jaw_weight, a.w_identity, a.w_expression, a.w_expression_smooth,
			a.w_rotation_smooth, a.w_translation_smooth, a.w_focal, a.max_iterations,
			a.calibration_iterations, a.max_rms_px, a.max_rms_eye_distance) ==
	       std::tie(b.focal_px, b.has_principal_point, b.cx, b.cy, b.calibration_frames,
			b.jaw_weight, b.w_identity, b.w_expression, b.w_expression_smooth,
			b.w_rotation_smooth, b.w_translation_smooth, b.w_focal, b.max_iterations,
			b.calibration_iterations, b.max_rms_px, b.max_rms_eye_distance);
}

bool same(const EyesConfig &a, const EyesConfig &b)
{
	return std::tie(a.enabled, a.iris_model, a.eye_close_model, a.binocular_model,
			a.closed_threshold, a.ear_fusion, a.ear_closed_ratio, a.ear_baseline_frames,
			a.iris_fusion, a.iris_closed_ratio, a.iris_open_ratio,
			a.failure_handling, a.calibration_frames, a.eyeball_corner_anchor, a.eyeball_depth_mm,
			a.gaze_edge_weight, a.gaze_centre, a.two_eye_disparity_frames) ==
	       std::tie(b.enabled, b.iris_model, b.eye_close_model, b.binocular_model,
			b.closed_threshold, b.ear_fusion, b.ear_closed_ratio, b.ear_baseline_frames,
			b.iris_fusion, b.iris_closed_ratio, b.iris_open_ratio,
			b.failure_handling, b.calibration_frames, b.eyeball_corner_anchor, b.eyeball_depth_mm,
			b.gaze_edge_weight, b.gaze_centre, b.two_eye_disparity_frames);
}

bool same(const MqttConfig &a, const MqttConfig &b)
{
	return std::tie(a.enabled, a.host, a.port, a.device_id, a.topic_prefix, a.keepalive_s,
			a.username, a.password, a.password_file, a.tls_ca_file, a.tls_cert_file,
			a.tls_key_file, a.buffer_events, a.reconnect_min_s, a.reconnect_max_s) ==
	       std::tie(b.enabled, b.host, b.port, b.device_id, b.topic_prefix, b.keepalive_s,
			b.username, b.password, b.password_file, b.tls_ca_file, b.tls_cert_file,
			b.tls_key_file, b.buffer_events, b.reconnect_min_s, b.reconnect_max_s);
}

bool same(const algo::ScreenGeometry &a, const algo::ScreenGeometry &b)
{
	return std::tie(a.width_mm, a.height_mm, a.width_px, a.height_px, a.centre_mm, a.tilt_deg) ==
	       std::tie(b.width_mm, b.height_mm, b.width_px, b.height_px, b.centre_mm, b.tilt_deg);
}

bool same(const algo::BlinkGestureConfig &a, const algo::BlinkGestureConfig &b)
{
	return std::tie(a.enabled, a.blink, a.hold_ms, a.max_ms, a.wink, a.wink_hold_ms,
			a.wink_max_ms, a.double_blink, a.double_window_ms, a.eyes_open,
			a.eyes_open_rest_ms, a.eyes_open_hold_ms, a.flicker_frames, a.refractory_ms,
			a.press_ms) ==
	       std::tie(b.enabled, b.blink, b.hold_ms, b.max_ms, b.wink, b.wink_hold_ms,
			b.wink_max_ms, b.double_blink, b.double_window_ms, b.eyes_open,
			b.eyes_open_rest_ms, b.eyes_open_hold_ms, b.flicker_frames, b.refractory_ms,
			b.press_ms);
}

bool same(const algo::AttentionConfig &a, const algo::AttentionConfig &b)
{
	return std::tie(a.source, a.margin_mm, a.eyes_open, a.min_look_ms, a.end_grace_ms,
			a.period_s) ==
	       std::tie(b.source, b.margin_mm, b.eyes_open, b.min_look_ms, b.end_grace_ms,
			b.period_s);
}

bool same(const algo::OneEuroConfig &a, const algo::OneEuroConfig &b)
{
	return std::tie(a.min_cutoff_hz, a.beta, a.d_cutoff_hz) ==
	       std::tie(b.min_cutoff_hz, b.beta, b.d_cutoff_hz);
}

bool same(const PointerSettings &a, const PointerSettings &b)
{
	const algo::PointerConfig &p = a.pointer, &q = b.pointer;
	const algo::CalibrationConfig &c = a.calibration, &d = b.calibration;
	return same(p.filter, q.filter) &&
	       std::tie(a.enabled, a.calibration_file, a.calibrate_on_start, a.calibrate_field,
			a.calibrate_on_button, a.drift_on_start, a.drift_field) ==
		       std::tie(b.enabled, b.calibration_file, b.calibrate_on_start, b.calibrate_field,
				b.calibrate_on_button, b.drift_on_start, b.drift_field) &&
	       std::tie(p.source, p.fixation_radius_px, p.fixation_frames, p.dead_zone_px,
			p.dwell_s, p.dwell_radius_px, p.click_s, p.joystick_source, p.joystick_gain,
			p.joystick_dead_zone_deg) ==
		       std::tie(q.source, q.fixation_radius_px, q.fixation_frames, q.dead_zone_px,
				q.dwell_s, q.dwell_radius_px, q.click_s, q.joystick_source,
				q.joystick_gain, q.joystick_dead_zone_deg) &&
	       std::tie(c.targets, c.model, c.validation_targets, c.margin, c.settle_s, c.collect_s,
			c.min_samples, c.max_retries, c.max_skipped, c.saccade_deg_s, c.good_deg,
			c.outlier_factor, c.head_sweep_s) ==
		       std::tie(d.targets, d.model, d.validation_targets, d.margin, d.settle_s,
				d.collect_s, d.min_samples, d.max_retries, d.max_skipped, d.saccade_deg_s,
				d.good_deg, d.outlier_factor, d.head_sweep_s);
}

std::string join(const std::vector<std::string> &parts)
{
	std::string out;
	for (const std::string &part : parts)
		out += (out.empty() ? "" : ", ") + part;
	return out;
}

} // namespace

void CommandLineOverrides::apply(Config &config) const
{
	if (camera)
		config.camera = *camera;
	if (max_frames)
		config.max_frames = *max_frames;
	if (results)
		config.results = *results;
	if (record)
		config.record = *record;
	if (annotate_dir)
		config.annotate_dir = *annotate_dir;
	if (annotate_every)
		config.annotate_every = *annotate_every;
	if (realtime)
		config.camera_config.realtime = true;
	if (loop)
		config.camera_config.loop = true;
	if (no_eyes)
		config.eyes.enabled = false;
	if (log_level)
		config.log_level = *log_level;
}

ReloadChanges compare_configs(const Config &running, const Config &fresh)
{
	ReloadChanges c;
	c.thresholds = running.tracker.min_fit_quality != fresh.tracker.min_fit_quality ||
		       running.tracker.min_face_px != fresh.tracker.min_face_px ||
		       running.tracker.box_hold_px != fresh.tracker.box_hold_px ||
		       running.tracker.reframe_iou != fresh.tracker.reframe_iou;
	c.log_level = running.log_level != fresh.log_level;
	c.screen = !same(running.screen, fresh.screen);
	c.blink = !same(running.blink, fresh.blink);
	const AttentionSettings &ra = running.attention, &fa = fresh.attention;
	c.attention_rules = ra.enabled && fa.enabled && (!same(ra.algo, fa.algo) || c.screen);
	c.attention = ra.enabled != fa.enabled || ra.events != fa.events || ra.mqtt != fa.mqtt ||
		      ra.count_others != fa.count_others ||
		      !same(ra.algo, fa.algo) || (fa.enabled && c.screen);
	c.pointer = !same(running.pointer, fresh.pointer) || (fresh.pointer.enabled && c.screen);
	c.hid = !(running.hid == fresh.hid);
	c.gpio = !(running.gpio == fresh.gpio);
	const bool record_rules = running.control.allow_record != fresh.control.allow_record ||
				  running.control.record_dir != fresh.control.record_dir ||
				  running.control.max_record_seconds != fresh.control.max_record_seconds;
	c.other_live = running.annotate_every != fresh.annotate_every ||
		       running.camera_timeout_ms != fresh.camera_timeout_ms || record_rules;

	std::vector<std::string> &l = c.live;
	if (running.tracker.min_fit_quality != fresh.tracker.min_fit_quality)
		l.push_back("[tracker] min_fit_quality");
	if (running.tracker.min_face_px != fresh.tracker.min_face_px)
		l.push_back("[tracker] min_face_px");
	if (running.tracker.box_hold_px != fresh.tracker.box_hold_px)
		l.push_back("[tracker] box_hold_px");
	if (running.tracker.reframe_iou != fresh.tracker.reframe_iou)
		l.push_back("[tracker] reframe_iou");
	if (c.log_level)
		l.push_back("[daemon] log_level");
	if (c.screen)
		l.push_back("[screen]");
	if (c.blink)
		l.push_back("[blink]");
	if (c.attention)
		l.push_back("[attention]");
	if (c.pointer)
		l.push_back("[pointer]");
	if (c.hid)
		l.push_back("[hid]");
	if (c.gpio)
		l.push_back("[gpio]");
	if (running.annotate_every != fresh.annotate_every)
		l.push_back("[output] annotate_every");
	if (running.camera_timeout_ms != fresh.camera_timeout_ms)
		l.push_back("[camera] timeout_ms");
	if (record_rules)
		l.push_back("[control] allow_record, record_dir, max_record_seconds");

	std::vector<std::string> &r = c.restart;
	if (running.camera != fresh.camera || !same(running.camera_config, fresh.camera_config))
		r.push_back("[camera]");
	if (running.landmark_model != fresh.landmark_model)
		r.push_back("[tracker] landmark_model");
	if (running.detector_upsample != fresh.detector_upsample)
		r.push_back("[tracker] detector_upsample");
	if (running.verify_interval != fresh.verify_interval)
		r.push_back("[tracker] verify_interval");
	if (running.tracker.landmark_inits != fresh.tracker.landmark_inits ||
	    running.tracker.landmark_init_spread != fresh.tracker.landmark_init_spread)
		r.push_back("[tracker] landmark_inits, landmark_init_spread");
	if (running.principal_x != fresh.principal_x || running.principal_y != fresh.principal_y ||
	    !same(running.tracker.head_pose, fresh.tracker.head_pose))
		r.push_back("[head_pose]");
	if (!same(running.eyes, fresh.eyes))
		r.push_back("[eyes]");
	if (running.results != fresh.results)
		r.push_back("[output] results");
	if (running.record != fresh.record)
		r.push_back("[output] record");
	if (running.annotate_dir != fresh.annotate_dir)
		r.push_back("[output] annotate_dir");
	if (!same(running.mqtt, fresh.mqtt))
		r.push_back("[mqtt]");
	if (running.control.socket != fresh.control.socket ||
	    running.control.mode != fresh.control.mode || running.control.group != fresh.control.group)
		r.push_back("[control] socket, mode, group");
	if (running.profiles.dir != fresh.profiles.dir ||
	    running.profiles.remember != fresh.profiles.remember)
		r.push_back("[profiles]");
	if (running.max_frames != fresh.max_frames)
		r.push_back("[daemon] max_frames");
	return c;
}

bool check_reload(const Config &running, const Config &fresh, std::string &error)
{
	const AttentionSettings &a = fresh.attention;
	const std::string file = fresh.source_path.empty() ? "the config" : fresh.source_path;
	if (a.enabled && !running.eyes.enabled &&
	    (a.algo.source == algo::AttentionSource::Gaze || a.algo.eyes_open)) {
		error = file + ": [attention] with source = \"gaze\" or eyes_open = true needs the eye "
			       "stage, which this gazed runs without (--no-eyes or eyes.enabled = false "
			       "at start; it changes on restart); use source = \"head\" and eyes_open = "
			       "false";
		return false;
	}
	if (a.enabled && a.events == "-" && running.results == "-") {
		error = file + ": key 'attention.events' cannot be \"-\" (stdout): the results go there";
		return false;
	}
	return true;
}

std::string live_sections(const ReloadChanges &c) { return join(c.live); }

std::string restart_sections(const ReloadChanges &c) { return join(c.restart); }

} // namespace gazed::daemon
