#include "daemon/pointer_output.h"

#include <cstdio>
#include <fstream>
#include <sstream>
#include <tuple>

#include "daemon/log.h"

namespace gazed::daemon {

namespace {

// A trigger key's result field ("": none); false with an error naming key.
bool trigger_field(const std::string &name, const char *key, bool &has, ResultField &field,
		   std::string &error)
{
	has = !name.empty();
	if (has && !parse_result_field(name, field)) {
		error = std::string("key 'pointer.") + key + "': names no result field: \"" + name + "\"";
		return false;
	}
	return true;
}

} // namespace

bool PointerOutput::load_fit(const std::string &path, algo::PointerFit &fit, std::string &error)
{
	std::ifstream file(path, std::ios::binary);
	if (!file) {
		error = path + ": cannot open pointer calibration file";
		return false;
	}
	std::ostringstream text;
	text << file.rdbuf();
	if (file.bad()) {
		error = path + ": cannot read pointer calibration file";
		return false;
	}
	if (!algo::parse_pointer_fit(text.str(), fit, error)) {
		error = path + ": " + error;
		return false;
	}
	return true;
}

bool PointerOutput::save_fit(const std::string &path, const algo::PointerFit &fit,
			     std::string &error)
{
	// Written beside and renamed: a crash never leaves half a calibration.
	const std::string temp = path + ".tmp";
	{
		std::ofstream file(temp, std::ios::binary | std::ios::trunc);
		if (!file) {
			error = temp + ": cannot create pointer calibration file";
			return false;
		}
		file << algo::format_pointer_fit(fit);
		file.flush();
		if (!file) {
			error = temp + ": cannot write pointer calibration file";
			return false;
		}
	}
	if (std::rename(temp.c_str(), path.c_str()) != 0) {
		error = path + ": cannot replace pointer calibration file";
		std::remove(temp.c_str());
		return false;
	}
	return true;
}

bool PointerOutput::configure(const PointerSettings &settings, const algo::ScreenGeometry &screen,
			      std::string &error)
{
	settings_ = settings;
	screen_ = screen;
	pointer_.configure(settings.pointer, screen);
	calibrator_.configure(settings.calibration, screen, settings.pointer.source);
	if (!trigger_field(settings.calibrate_field, "calibrate_field", has_field_, field_, error) ||
	    !trigger_field(settings.drift_field, "drift_field", has_drift_field_, drift_field_, error))
		return false;
	if (!settings.enabled || settings.calibration_file.empty())
		return true;
	std::ifstream probe(settings.calibration_file);
	if (!probe) {
		GAZED_LOG_INFO("pointer: no calibration in %s yet; uncalibrated until one runs",
			       settings.calibration_file.c_str());
		return true;
	}
	algo::PointerFit fit;
	std::string why;
	if (!load_fit(settings.calibration_file, fit, why)) {
		GAZED_LOG_ERROR("pointer: %s; running uncalibrated", why.c_str());
		return true;
	}
	if (fit.source != settings.pointer.source) {
		GAZED_LOG_WARN("pointer: %s holds a %s calibration, pointer.source is %s; "
			       "running uncalibrated",
			       settings.calibration_file.c_str(), algo::pointer_source_name(fit.source),
			       algo::pointer_source_name(settings.pointer.source));
		return true;
	}
	pointer_.set_fit(fit);
	GAZED_LOG_INFO("pointer: calibration %s loaded (%s, %d targets, fit %.2f deg, validation "
		       "%.2f deg / %.1f px)",
		       settings.calibration_file.c_str(), algo::calibration_model_name(fit.model),
		       fit.targets, fit.fit_rms_deg,
		       fit.validation_deg, fit.validation_px);
	return true;
}

bool PointerOutput::reconfigure(const PointerSettings &settings, const algo::ScreenGeometry &screen,
				std::string &error)
{
	// Checked before anything changes.
	bool has;
	ResultField field;
	if (!trigger_field(settings.calibrate_field, "calibrate_field", has, field, error) ||
	    !trigger_field(settings.drift_field, "drift_field", has, field, error))
		return false;
	const algo::ScreenGeometry &a = screen_, &b = screen;
	const bool same_screen =
		std::tie(a.width_mm, a.height_mm, a.width_px, a.height_px, a.centre_mm, a.tilt_deg) ==
		std::tie(b.width_mm, b.height_mm, b.width_px, b.height_px, b.centre_mm, b.tilt_deg);
	const algo::PointerFit fit = pointer_.fit();
	const bool keep_fit = fit.valid && same_screen &&
			      settings.pointer.source == settings_.pointer.source &&
			      settings.calibration_file == settings_.calibration_file;
	if (calibrator_.running())
		GAZED_LOG_WARN("pointer: the calibration in progress is cancelled by the new settings");
	const bool was_enabled = settings_.enabled;
	// The file is loaded again only when the fit in use is not kept.
	// Otherwise no fit of the old settings (another profile's) stays.
	PointerSettings applied = settings;
	if (keep_fit)
		applied.calibration_file.clear();
	else
		pointer_.set_fit(algo::PointerFit{});
	if (!configure(applied, screen, error))
		return false;
	settings_.calibration_file = settings.calibration_file;
	if (keep_fit)
		pointer_.set_fit(fit);
	if (was_enabled || settings.enabled)
		GAZED_LOG_INFO("pointer: reconfigured (%s, source %s): %s", settings.enabled ? "on" : "off",
			       algo::pointer_source_name(settings.pointer.source),
			       keep_fit ? "calibration kept"
			       : pointer_.fit().valid ? "calibration loaded from the file"
						      : "uncalibrated");
	return true;
}

void PointerOutput::update(algo::FrameResult &result, std::uint64_t button_presses)
{
	if (!settings_.enabled)
		return;
	bool start = start_requested_.exchange(false) || (first_frame_ && settings_.calibrate_on_start);
	// drift_on_start: once the head pose and (gaze source) the gaze have
	// settled; a correction on the first frames measures a look that reads
	// degrees apart a second later (docs/POINTER.md, "Drift correction").
	if (first_frame_ && settings_.drift_on_start)
		drift_on_settle_ = true;
	bool drift = drift_requested_.exchange(false);
	if (drift_on_settle_ && result.face && result.head.valid && result.head.identity_fixed &&
	    (settings_.pointer.source != algo::PointerSource::Gaze || result.gaze.settled)) {
		drift = true;
		drift_on_settle_ = false;
	}
	first_frame_ = false;
	const auto rising = [&](ResultField field, bool &was_on) {
		bool valid = false;
		const bool on = result_field_value(result, field, valid) >= 0.5 && valid;
		const bool edge = on && !was_on;
		was_on = on;
		return edge;
	};
	if (has_field_)
		start = rising(field_, field_was_on_) || start;
	if (has_drift_field_)
		drift = rising(drift_field_, drift_field_was_on_) || drift;
	if (settings_.calibrate_on_button && button_presses > button_presses_)
		start = true;
	button_presses_ = button_presses;
	if (start && !calibrator_.running()) {
		calibrator_.start(result.t_ns);
		GAZED_LOG_INFO("pointer: calibration started (%d + %d targets%s)",
			       calibrator_.status().total - settings_.calibration.validation_targets,
			       settings_.calibration.validation_targets,
			       settings_.calibration.head_sweep_s > 0.0 &&
					       settings_.pointer.source == algo::PointerSource::Gaze
				       ? ", then a head sweep at the centre"
				       : "");
	} else if (drift && !calibrator_.running()) {
		// A full calibration asked on the same frame wins.
		calibrator_.start_drift(result.t_ns, pointer_.fit());
		if (calibrator_.running())
			GAZED_LOG_INFO("pointer: drift correction started: look at the centre target");
		else
			GAZED_LOG_WARN("pointer: drift correction not started: %s",
				       calibrator_.status().reason);
	}

	if (calibrator_.running() &&
	    calibrator_.update(result.t_ns, algo::pointer_ray(result, settings_.pointer.source))) {
		const algo::CalibrationStatus &s = calibrator_.status();
		++calibrations_;
		if (s.state == algo::CalibrationState::Done && s.drift) {
			GAZED_LOG_INFO("pointer: drift correction done: the calibration moved by %.2f deg "
				       "(%d samples rejected)",
				       s.drift_deg, s.rejected_samples);
		} else if (s.state == algo::CalibrationState::Done) {
			GAZED_LOG_INFO("pointer: calibration done: %s fit %.2f deg RMS, validation "
				       "%.2f deg / %.1f px, %s (%d retries, %d targets skipped, %d samples "
				       "rejected)",
				       algo::calibration_model_name(calibrator_.fit().model),
				       s.fit_rms_deg, s.validation_deg, s.validation_px,
				       s.good ? "good" : "poor", s.retries, s.skipped, s.rejected_samples);
			for (int i = 0; i < s.total; ++i)
				if (s.skipped_targets & (std::uint32_t(1) << i))
					GAZED_LOG_INFO("pointer: calibration target %d skipped: too few "
						       "fixation samples after its retries", i);
			if (s.outlier_target >= 0)
				GAZED_LOG_INFO("pointer: calibration target %d left out of the fit: %.2f deg "
					       "off the fit on the others, their median %.2f deg",
					       s.outlier_target, s.outlier_deg, s.outlier_median_deg);
			if (s.head_compensated)
				GAZED_LOG_INFO("pointer: head compensation from the sweep: %.1f deg yaw by "
					       "%.1f deg pitch, %d samples, %.2f deg RMS left",
					       s.sweep_yaw_deg, s.sweep_pitch_deg, s.sweep_samples,
					       s.head_residual_deg);
			else if (s.head_note[0])
				GAZED_LOG_WARN("pointer: %s", s.head_note);
		} else {
			++failures_;
			GAZED_LOG_WARN("pointer: %s failed: %s; keeping the previous mapping",
				       s.drift ? "drift correction" : "calibration", s.reason);
		}
		if (s.state == algo::CalibrationState::Done) {
			pointer_.set_fit(calibrator_.fit());
			std::string error;
			if (!settings_.calibration_file.empty() &&
			    !save_fit(settings_.calibration_file, calibrator_.fit(), error))
				GAZED_LOG_ERROR("pointer: %s", error.c_str());
		}
	}
	std::array<double, 2> target;
	const bool calibrating = calibrator_.running();
	if (calibrating)
		target = calibrator_.target_px();
	pointer_.update(result, calibrating ? &target : nullptr, result.pointer);
	if (calibrating)
		result.pointer.target = calibrator_.status().target;
}

std::string PointerOutput::summary() const
{
	char text[200];
	const algo::PointerFit &f = pointer_.fit();
	std::snprintf(text, sizeof(text), "pointer: %s, %d calibrations (%d failed), %s", 
		      algo::pointer_source_name(settings_.pointer.source), calibrations_, failures_,
		      f.valid ? "calibrated" : "uncalibrated");
	return text;
}

} // namespace gazed::daemon
