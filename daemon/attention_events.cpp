#include "daemon/attention_events.h"

#include <cerrno>
#include <cstdarg>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <fcntl.h>
#include <memory>
#include <tuple>
#include <unistd.h>

#include "daemon/log.h"
#include "daemon/mqtt_publisher.h"

namespace gazed::daemon {

namespace {

double finite(double v) { return v == v && v - v == 0.0 ? v : 0.0; }

struct Line {
	char *out;
	std::size_t capacity;
	std::size_t length = 0;
	bool overflow = false;
	void add(const char *format, ...) __attribute__((format(printf, 2, 3)))
	{
		if (overflow)
			return;
		va_list args;
		va_start(args, format);
		const int n = std::vsnprintf(out + length, capacity - length, format, args);
		va_end(args);
		if (n < 0 || std::size_t(n) >= capacity - length)
			overflow = true;
		else
			length += std::size_t(n);
	}
};

std::int64_t realtime_ms()
{
	timespec ts{};
	clock_gettime(CLOCK_REALTIME, &ts);
	return std::int64_t(ts.tv_sec) * 1000 + ts.tv_nsec / 1000000;
}

} // namespace

const char *attention_event_subtopic(int which)
{
	switch (which) {
	case 0: return "event/attention/start";
	case 1: return "event/attention/end";
	default: return "event/attention/counts";
	}
}

std::size_t format_attention_event(const algo::FrameResult &frame, int which, std::uint64_t seq,
				   std::int64_t frame_unix_ms, algo::AttentionSource source,
				   char *out, std::size_t capacity)
{
	const algo::AttentionResult &a = frame.attention;
	Line line{ out, capacity };
	// Wall time of an event that happened at t (ns, the frame clock).
	auto unix_ms = [&](std::int64_t t) { return frame_unix_ms - (frame.t_ns - t) / 1000000; };
	const unsigned long long s = seq;
	if (which == 0 && a.started) {
		line.add("{\"seq\":%llu,\"type\":\"attention_start\",\"look\":%llu,\"source\":\"%s\","
			 "\"t_ns\":%lld,\"frame\":%llu,\"unix_ms\":%lld,\"confirmed_t_ns\":%lld,"
			 "\"confirmed_frame\":%llu",
			 s, (unsigned long long)a.look, algo::attention_source_name(source),
			 (long long)a.start_t_ns, (unsigned long long)a.start_frame,
			 (long long)unix_ms(a.start_t_ns), (long long)frame.t_ns,
			 (unsigned long long)frame.frame);
		if (a.point.hit)
			line.add(",\"screen_mm\":[%.1f,%.1f]", finite(a.point.x_mm), finite(a.point.y_mm));
		line.add("}");
	} else if (which == 1 && a.ended) {
		line.add("{\"seq\":%llu,\"type\":\"attention_end\",\"look\":%llu,\"source\":\"%s\","
			 "\"t_ns\":%lld,\"frame\":%llu,\"unix_ms\":%lld,\"start_t_ns\":%lld,"
			 "\"start_frame\":%llu,\"duration_ms\":%.1f,\"reported_t_ns\":%lld,"
			 "\"reported_frame\":%llu}",
			 s, (unsigned long long)a.look, algo::attention_source_name(source),
			 (long long)a.end_t_ns, (unsigned long long)a.end_frame,
			 (long long)unix_ms(a.end_t_ns), (long long)a.start_t_ns,
			 (unsigned long long)a.start_frame, finite(a.duration_ms), (long long)frame.t_ns,
			 (unsigned long long)frame.frame);
	} else if (which == 2 && a.counts) {
		// The tracked face's state (its look, 0 or 1) plus, with count_others,
		// the others whose head pointed at the screen on the last detection
		// pass; people_in_view counts every face found there.
		line.add("{\"seq\":%llu,\"type\":\"attention_counts\",\"source\":\"%s\","
			 "\"period_start_t_ns\":%lld,\"period_end_t_ns\":%lld,\"unix_ms\":%lld,"
			 "\"looks_started\":%u,\"looks_ended\":%u,\"dwell_ms\":%.1f,\"looking\":%s,"
			 "\"people_looking\":%d,\"people_in_view\":%d,\"people_counted\":\"%s\","
			 "\"total_looks\":%llu,\"total_dwell_ms\":%.1f}",
			 s, algo::attention_source_name(source), (long long)a.period_start_t_ns,
			 (long long)a.period_end_t_ns, (long long)frame_unix_ms, a.period_started,
			 a.period_ended, finite(a.period_dwell_ms), a.active ? "true" : "false",
			 algo::people_looking(frame), algo::people_in_view(frame),
			 frame.people.valid ? "tracked_face_and_others_head_pose" : "tracked_face",
			 (unsigned long long)a.total_looks, finite(a.total_dwell_ms));
	} else {
		return 0;
	}
	return line.overflow ? 0 : line.length;
}

AttentionEvents::~AttentionEvents() { close(); }

bool AttentionEvents::open_events(const std::string &events, int &fd, bool &own,
				  std::string &error)
{
	fd = -1;
	own = false;
	if (events == "-") {
		fd = STDOUT_FILENO;
	} else if (!events.empty()) {
		fd = ::open(events.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
		if (fd < 0) {
			error = "attention.events: cannot open " + events + ": " +
				std::strerror(errno);
			return false;
		}
		own = true;
	}
	return true;
}

bool AttentionEvents::open(const AttentionSettings &settings, const algo::ScreenGeometry &screen,
			   MqttPublisher *mqtt, std::string &error)
{
	close();
	settings_ = settings;
	screen_ = screen;
	attention_.configure(settings.algo, screen);
	mqtt_ = settings.mqtt ? mqtt : nullptr;
	if (!open_events(settings.events, fd_, own_fd_, error))
		return false;
	open_ = true;
	GAZED_LOG_INFO("attention: source %s, margin %.0f mm, min look %d ms, grace %d ms, "
		       "counts every %.0f s, events to %s%s",
		       algo::attention_source_name(settings.algo.source), settings.algo.margin_mm,
		       settings.algo.min_look_ms, settings.algo.end_grace_ms, settings.algo.period_s,
		       settings.events.empty() ? "(no file)" : settings.events.c_str(),
		       mqtt_ ? " and mqtt" : "");
	return true;
}

bool AttentionEvents::reconfigure(const AttentionSettings &settings,
				  const algo::ScreenGeometry &screen, MqttPublisher *mqtt,
				  std::string &error)
{
	if (!open_)
		return !settings.enabled || open(settings, screen, mqtt, error);
	// The new file first: if it cannot be opened, nothing changes.
	const bool new_file = settings.enabled && settings.events != settings_.events;
	int fd = -1;
	bool own = false;
	if (new_file && !open_events(settings.events, fd, own, error))
		return false;
	const algo::AttentionConfig &a = settings_.algo, &b = settings.algo;
	const algo::ScreenGeometry &s = screen_, &t = screen;
	const bool same_rules =
		std::tie(a.source, a.margin_mm, a.eyes_open, a.min_look_ms, a.end_grace_ms,
			 a.period_s) ==
			std::tie(b.source, b.margin_mm, b.eyes_open, b.min_look_ms, b.end_grace_ms,
				 b.period_s) &&
		std::tie(s.width_mm, s.height_mm, s.width_px, s.height_px, s.centre_mm,
			 s.tilt_deg) ==
			std::tie(t.width_mm, t.height_mm, t.width_px, t.height_px, t.centre_mm,
				 t.tilt_deg);
	if (!same_rules || !settings.enabled) {
		// Not per frame: a reload may allocate.
		auto frame = std::make_unique<algo::FrameResult>();
		frame->t_ns = last_t_ns_;
		frame->frame = last_frame_;
		if (attention_.reconfigure(b, screen, last_t_ns_, last_frame_, frame->attention)) {
			emit(*frame, 1);
			GAZED_LOG_INFO("attention: look %llu ended by the reload (%.0f ms)",
				       (unsigned long long)frame->attention.look,
				       frame->attention.duration_ms);
		}
	}
	if (!settings.enabled) {
		close();
		settings_ = settings;
		GAZED_LOG_INFO("attention: off");
		return true;
	}
	if (new_file) {
		if (own_fd_ && fd_ >= 0)
			::close(fd_);
		fd_ = fd;
		own_fd_ = own;
	}
	settings_ = settings;
	screen_ = screen;
	mqtt_ = settings.mqtt ? mqtt : nullptr;
	GAZED_LOG_INFO("attention: reconfigured: source %s, margin %.0f mm, min look %d ms, grace %d "
		       "ms, counts every %.0f s, events to %s%s; %s",
		       algo::attention_source_name(b.source), b.margin_mm, b.min_look_ms,
		       b.end_grace_ms, b.period_s,
		       settings.events.empty() ? "(no file)" : settings.events.c_str(),
		       mqtt_ ? " and mqtt" : "",
		       same_rules ? "a look in progress goes on" : "new look rules from now");
	return true;
}

void AttentionEvents::close()
{
	if (own_fd_ && fd_ >= 0)
		::close(fd_);
	fd_ = -1;
	own_fd_ = false;
	open_ = false;
}

void AttentionEvents::update(algo::FrameResult &result)
{
	if (!open_)
		return;
	attention_.update(result, result.attention);
	last_t_ns_ = result.t_ns;
	last_frame_ = result.frame;
	const algo::AttentionResult &a = result.attention;
	// An end and a start cannot share a frame (a new look needs min_look_ms),
	// but the order is end, start, counts should they ever.
	if (a.ended)
		emit(result, 1);
	if (a.started)
		emit(result, 0);
	if (a.counts)
		emit(result, 2);
}

void AttentionEvents::emit(const algo::FrameResult &result, int which)
{
	const std::size_t n = format_attention_event(result, which, seq_, realtime_ms(),
						     settings_.algo.source, line_, sizeof(line_) - 1);
	if (n == 0)
		return;
	++seq_;
	(which == 0 ? starts_ : which == 1 ? ends_ : counts_)++;
#if GAZED_WITH_MQTT
	if (mqtt_ && !mqtt_->publish(attention_event_subtopic(which), std::string_view(line_, n)))
		++mqtt_refused_;
#endif
	if (fd_ >= 0) {
		line_[n] = '\n';
		std::size_t done = 0;
		while (done < n + 1) {
			const ssize_t w = ::write(fd_, line_ + done, n + 1 - done);
			if (w < 0 && errno == EINTR)
				continue;
			if (w <= 0) {
				if (write_errors_++ == 0)
					GAZED_LOG_WARN("attention.events: write to %s failed: %s",
						       settings_.events.c_str(), std::strerror(errno));
				break;
			}
			done += std::size_t(w);
		}
	}
}

std::string AttentionEvents::summary() const
{
	char s[256];
	std::snprintf(s, sizeof(s),
		      "attention: %llu looks started, %llu ended, %llu counts events; %llu write errors, "
		      "%llu refused or pushed out by mqtt",
		      (unsigned long long)starts_, (unsigned long long)ends_,
		      (unsigned long long)counts_, (unsigned long long)write_errors_,
		      (unsigned long long)mqtt_refused_);
	return s;
}

} // namespace gazed::daemon
