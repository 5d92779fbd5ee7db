#include "daemon/results_json.h"

#include <cerrno>
#include <cstdarg>
#include <cstdio>
#include <cstring>
#include <fcntl.h>
#include <unistd.h>

namespace gazed::daemon {

namespace {

class LineBuilder {
public:
	LineBuilder(char *out, std::size_t capacity) : out_(out), capacity_(capacity) {}

	void add(const char *format, ...) __attribute__((format(printf, 2, 3)))
	{
		if (overflow_)
			return;
		va_list args;
		va_start(args, format);
		const int n = std::vsnprintf(out_ + length_, capacity_ - length_, format, args);
		va_end(args);
		if (n < 0 || static_cast<std::size_t>(n) >= capacity_ - length_) {
			overflow_ = true;
			return;
		}
		length_ += static_cast<std::size_t>(n);
	}
	std::size_t finish() { return overflow_ ? 0 : length_; }

private:
	char *out_;
	std::size_t capacity_;
	std::size_t length_ = 0;
	bool overflow_ = false;
};

const char *state_name(algo::TrackState state)
{
	switch (state) {
	case algo::TrackState::NoFace: return "none";
	case algo::TrackState::Acquired: return "acquired";
	case algo::TrackState::Tracked: return "tracked";
	}
	return "none";
}

// JSON has no NaN or infinity; a non-finite value is a bug upstream, written
// as 0 so the line stays parseable.
double finite(double v) { return v == v && v - v == 0.0 ? v : 0.0; }

} // namespace

std::size_t format_result_line(const algo::FrameResult &r, char *out, std::size_t capacity)
{
	LineBuilder line(out, capacity);
	line.add("{\"frame\":%llu,\"t_ns\":%lld,\"seq\":%llu,\"face\":%s",
		 static_cast<unsigned long long>(r.frame), static_cast<long long>(r.t_ns),
		 static_cast<unsigned long long>(r.sequence), r.face ? "true" : "false");
	if (r.face) {
		line.add(",\"state\":\"%s\",\"fit_quality\":%.3f,\"box\":[%ld,%ld,%ld,%ld]",
			 state_name(r.state), finite(r.fit_quality), r.face_box.left,
			 r.face_box.top, r.face_box.right, r.face_box.bottom);
		line.add(",\"landmarks\":[");
		for (int i = 0; i < algo::kNumLandmarks; ++i)
			line.add("%s[%.2f,%.2f]", i ? "," : "", finite(r.landmarks[i].x),
				 finite(r.landmarks[i].y));
		line.add("]");
		if (r.head.valid) {
			const algo::HeadPose &h = r.head;
			line.add(",\"head\":{\"yaw_deg\":%.2f,\"pitch_deg\":%.2f,\"roll_deg\":%.2f,"
				 "\"t_mm\":[%.1f,%.1f,%.1f],\"focal_px\":%.1f,\"calibrated\":%s,"
				 "\"rms_px\":%.2f}",
				 finite(h.yaw_deg), finite(h.pitch_deg), finite(h.roll_deg),
				 finite(h.t_mm[0]), finite(h.t_mm[1]), finite(h.t_mm[2]),
				 finite(h.focal_px), h.identity_fixed ? "true" : "false",
				 finite(h.rms_residual_px));
		}
		if (r.eyes[algo::kEyeRight].observed) {
			// The subject's own right and left: the right eye is on the image's left.
			line.add(",\"eyes\":{");
			for (int eye = 0; eye < 2; ++eye) {
				const algo::EyeResult &e = r.eyes[eye];
				line.add("%s\"%s\":{\"open\":%.3f,\"closed\":%s,\"valid\":%s,"
					 "\"held\":%s,\"outlier\":%s,\"forest_open\":%.3f,"
					 "\"ear_ratio\":%.3f,\"iris_ratio\":%.3f,\"iris_edges\":%d",
					 eye ? "," : "", eye == algo::kEyeRight ? "right" : "left",
					 finite(e.open), e.closed ? "true" : "false",
					 e.valid ? "true" : "false", e.held ? "true" : "false",
					 e.outlier ? "true" : "false", finite(e.forest_open),
					 finite(e.ear_ratio), finite(e.iris_ratio), e.iris_edges);
				if (e.observed_pupil_valid)
					line.add(",\"observed_pupil\":[%.2f,%.2f]",
						 finite(e.observed_pupil.x), finite(e.observed_pupil.y));
				if (e.valid)
					line.add(",\"pupil\":[%.2f,%.2f],\"gaze\":[%.4f,%.4f,%.4f]",
						 finite(e.pupil.x), finite(e.pupil.y), finite(e.gaze[0]),
						 finite(e.gaze[1]), finite(e.gaze[2]));
				line.add("}");
			}
			const algo::GazeResult &g = r.gaze;
			line.add("},\"gaze\":{\"valid\":%s,\"held\":%s,\"calibrated\":%s,"
				 "\"iris_radius_mm\":%.2f,\"origin_mm\":[%.1f,%.1f,%.1f]",
				 g.valid ? "true" : "false", g.held ? "true" : "false",
				 g.calibrated ? "true" : "false", finite(g.iris_radius_mm),
				 finite(g.origin_mm[0]), finite(g.origin_mm[1]), finite(g.origin_mm[2]));
			if (g.valid)
				line.add(",\"dir\":[%.4f,%.4f,%.4f],\"yaw_deg\":%.2f,\"pitch_deg\":%.2f",
					 finite(g.dir[0]), finite(g.dir[1]), finite(g.dir[2]),
					 finite(g.yaw_deg), finite(g.pitch_deg));
			line.add("}");
		}
	}
	// [pointer]: only when it produced something (the pointer is off otherwise).
	const algo::PointerResult &p = r.pointer;
	if (p.valid || p.calibrating || p.calibrated || p.joystick_valid) {
		line.add(",\"pointer\":{\"valid\":%s,\"calibrating\":%s,\"calibrated\":%s",
			 p.valid ? "true" : "false", p.calibrating ? "true" : "false",
			 p.calibrated ? "true" : "false");
		if (p.calibrating)
			line.add(",\"target\":%d", p.target);
		if (p.valid)
			line.add(",\"x\":%.4f,\"y\":%.4f,\"x_px\":%.1f,\"y_px\":%.1f,"
				 "\"on_screen\":%s,\"dwell\":%.2f,\"dwell_click\":%s",
				 finite(p.x), finite(p.y), finite(p.x_px), finite(p.y_px),
				 p.on_screen ? "true" : "false", finite(p.dwell),
				 p.dwell_click ? "true" : "false");
		if (p.joystick_valid)
			line.add(",\"joystick\":[%.3f,%.3f]", finite(p.joystick_x), finite(p.joystick_y));
		line.add("}");
	}
	if (r.gestures.state != algo::GestureState::Off) {
		// The blink switch, with or without a face (a press outlasts it).
		const algo::GestureResult &g = r.gestures;
		line.add(",\"gestures\":{\"state\":\"%s\",\"fired\":\"%s\",\"pressed\":\"%s\","
			 "\"closed_ms\":%.0f,\"refractory\":%s,\"count\":%u",
			 algo::gesture_state_name(g.state), algo::gesture_name(g.fired),
			 algo::gesture_name(g.pressed), finite(g.closed_ms),
			 g.refractory ? "true" : "false", g.count);
		if (g.fired != algo::Gesture::None)
			line.add(",\"duration_ms\":%.0f", finite(g.duration_ms));
		line.add("}");
	}
	// [attention] (docs/ATTENTION.md), on every frame while it runs.
	const algo::AttentionResult &a = r.attention;
	if (a.enabled) {
		line.add(",\"attention\":{\"looking\":%s,\"active\":%s,\"started\":%s,\"ended\":%s,"
			 "\"look\":%llu",
			 a.looking ? "true" : "false", a.active ? "true" : "false",
			 a.started ? "true" : "false", a.ended ? "true" : "false",
			 static_cast<unsigned long long>(a.look));
		if (a.active || a.ended)
			line.add(",\"start_t_ns\":%lld,\"duration_ms\":%.1f",
				 static_cast<long long>(a.start_t_ns), finite(a.duration_ms));
		if (a.ended)
			line.add(",\"end_t_ns\":%lld", static_cast<long long>(a.end_t_ns));
		if (a.point.hit)
			line.add(",\"screen_mm\":[%.1f,%.1f]", finite(a.point.x_mm), finite(a.point.y_mm));
		line.add("}");
	}
	line.add("}\n");
	return line.finish();
}

ResultWriter::~ResultWriter() { close(); }

bool ResultWriter::open(const std::string &path, std::string &error)
{
	close();
	if (path == "-") {
		fd_ = STDOUT_FILENO;
		owns_fd_ = false;
		return true;
	}
	fd_ = ::open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
	if (fd_ < 0) {
		error = path + ": cannot open results file: " + std::strerror(errno);
		return false;
	}
	owns_fd_ = true;
	return true;
}

void ResultWriter::write(const algo::FrameResult &result)
{
	length_ = format_result_line(result, buffer_, sizeof(buffer_));
	if (length_ == 0) {
		++errors_;
		return;
	}
	write_line(buffer_, length_);
}

void ResultWriter::write_line(const char *line, std::size_t length)
{
	if (fd_ < 0)
		return;
	std::size_t done = 0;
	while (done < length) {
		const ssize_t n = ::write(fd_, line + done, length - done);
		if (n < 0) {
			if (errno == EINTR)
				continue;
			++errors_;
			return;
		}
		done += static_cast<std::size_t>(n);
	}
	++lines_;
}

void ResultWriter::close()
{
	if (fd_ >= 0 && owns_fd_)
		::close(fd_);
	fd_ = -1;
	owns_fd_ = false;
}

} // namespace gazed::daemon
