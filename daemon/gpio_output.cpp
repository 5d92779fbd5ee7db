#include "daemon/gpio_output.h"

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <poll.h>
#include <pthread.h>
#include <sched.h>
#include <sys/eventfd.h>
#include <sys/timerfd.h>
#include <time.h>
#include <unistd.h>

#include "daemon/log.h"

namespace gazed::daemon {

namespace {

std::int64_t now_ns()
{
	timespec ts;
	clock_gettime(CLOCK_MONOTONIC, &ts);
	return static_cast<std::int64_t>(ts.tv_sec) * 1000000000 + ts.tv_nsec;
}

void signal_fd(int fd)
{
	const std::uint64_t one = 1;
	(void)!::write(fd, &one, sizeof(one));
}

void drain_fd(int fd)
{
	std::uint64_t count;
	(void)!::read(fd, &count, sizeof(count));
}

void close_fd(int &fd)
{
	if (fd >= 0)
		::close(fd);
	fd = -1;
}

hal::GpioLineOptions line_options(bool active_low)
{
	hal::GpioLineOptions options;
	options.active_low = active_low;
	options.initial_active = false;
	return options;
}

} // namespace

GpioOutputs::~GpioOutputs() { close(); }

bool GpioOutputs::open(const GpioConfig &config, std::string &error)
{
	close();
	config_ = config;
	if (!config.pulse_line.empty()) {
		if (!parse_result_field(config.pulse_field, pulse_field_)) {
			error = "key 'gpio.pulse_field': no result field \"" + config.pulse_field + "\"";
			return false;
		}
		pulse_ = hal::create_gpio_output(config.pulse_line, line_options(config.pulse_active_low),
						 error);
		if (!pulse_) {
			error = "key 'gpio.pulse_line': " + error;
			return false;
		}
		trigger_fd_ = eventfd(0, EFD_NONBLOCK | EFD_CLOEXEC);
		timer_fd_ = timerfd_create(CLOCK_MONOTONIC, TFD_NONBLOCK | TFD_CLOEXEC);
		if (trigger_fd_ < 0 || timer_fd_ < 0) {
			error = std::string("gpio pulse: cannot create eventfd/timerfd: ") + std::strerror(errno);
			close();
			return false;
		}
	}
	if (!config.level_line.empty()) {
		if (!parse_result_field(config.level_field, level_field_)) {
			error = "key 'gpio.level_field': no result field \"" + config.level_field + "\"";
			close();
			return false;
		}
		level_ = hal::create_gpio_output(config.level_line, line_options(config.level_active_low),
						 error);
		if (!level_) {
			error = "key 'gpio.level_line': " + error;
			close();
			return false;
		}
	}
	if (!config.button_line.empty()) {
		hal::GpioLineOptions options = line_options(config.button_active_low);
		options.debounce_ms = config.button_debounce_ms;
		options.bias = config.button_bias;
		button_ = hal::create_gpio_input(config.button_line, options, error);
		if (!button_) {
			error = "key 'gpio.button_line': " + error;
			close();
			return false;
		}
	}
	stop_fd_ = eventfd(0, EFD_NONBLOCK | EFD_CLOEXEC);
	if (stop_fd_ < 0) {
		error = std::string("gpio: cannot create an eventfd: ") + std::strerror(errno);
		close();
		return false;
	}
	if (pulse_) {
		GAZED_LOG_INFO("gpio: pulse output %s: %d ms when %s becomes true, at most one per %d ms",
			       pulse_->describe().c_str(), config.pulse_width_ms,
			       config.pulse_field.c_str(), config.pulse_min_interval_ms);
		pulse_worker_ = std::thread([this] { pulse_thread(); });
		// The pulse's end is only as punctual as this thread's wake-up: ask
		// for a real-time slot (root or CAP_SYS_NICE); on a busy machine
		// without it a pulse runs late by a time slice or more.
		sched_param param{};
		param.sched_priority = 10;
		const int rc = pthread_setschedparam(pulse_worker_.native_handle(), SCHED_FIFO, &param);
		if (rc != 0)
			GAZED_LOG_DEBUG("gpio: pulse thread stays SCHED_OTHER (SCHED_FIFO: %s); "
					"pulse ends may run late under load", std::strerror(rc));
	}
	if (level_)
		GAZED_LOG_INFO("gpio: level output %s follows %s", level_->describe().c_str(),
			       config.level_field.c_str());
	if (button_) {
		GAZED_LOG_INFO("gpio: button input %s (debounce %d ms) is %s", button_->describe().c_str(),
			       config.button_debounce_ms, button_->active() ? "pressed" : "released");
		button_worker_ = std::thread([this] { button_thread(); });
	}
	return true;
}

void GpioOutputs::close()
{
	if (stop_fd_ >= 0)
		signal_fd(stop_fd_);
	if (pulse_worker_.joinable())
		pulse_worker_.join();
	if (button_worker_.joinable())
		button_worker_.join();
	if (level_ && level_on_)
		level_->set(false);
	pulse_.reset();
	level_.reset();
	button_.reset();
	close_fd(trigger_fd_);
	close_fd(timer_fd_);
	close_fd(stop_fd_);
	pulse_was_on_ = false;
	level_on_ = false;
	pulsed_ = false;
	pulse_busy_ = false;
}

bool GpioOutputs::field_on(const algo::FrameResult &result, ResultField field) const
{
	bool valid = false;
	const double value = result_field_value(result, field, valid);
	return valid && value >= 0.5;
}

void GpioOutputs::update(const algo::FrameResult &result, std::int64_t t_ns)
{
	if (pulse_) {
		const bool on = field_on(result, pulse_field_);
		if (on && !pulse_was_on_) {
			const bool too_soon =
				pulsed_ && t_ns - last_pulse_start_ns_ <
						   std::int64_t(config_.pulse_min_interval_ms) * 1000000;
			if (too_soon || pulse_busy_.load()) {
				suppressed_.fetch_add(1, std::memory_order_relaxed);
			} else {
				pulse_busy_ = true;
				pulsed_ = true;
				last_pulse_start_ns_ = t_ns;
				signal_fd(trigger_fd_);
			}
		}
		pulse_was_on_ = on;
	}
	if (level_) {
		const bool on = field_on(result, level_field_);
		if (on != level_on_) {
			if (level_->set(on)) {
				level_on_ = on;
				level_failed_ = false;
				level_changes_.fetch_add(1, std::memory_order_relaxed);
			} else {
				level_errors_.fetch_add(1, std::memory_order_relaxed);
				if (!level_failed_)
					GAZED_LOG_ERROR("gpio: level output: %s", level_->last_error().c_str());
				level_failed_ = true;
			}
		}
	}
}

// Starts a pulse on a trigger and ends it when the timerfd fires; the width
// is measured between the midpoints of the two set() calls, and the longest
// call is kept: it bounds how far a midpoint is from the edge. The end is timed
// from the return of the first set(), when the line has certainly risen, so
// that a slow set() never makes the pulse on the line shorter than
// pulse_width_ms (under emulation one came out 15.4 ms short); a switch input
// may need the minimum.
void GpioOutputs::pulse_thread()
{
	pollfd fds[3] = { { trigger_fd_, POLLIN, 0 }, { timer_fd_, POLLIN, 0 }, { stop_fd_, POLLIN, 0 } };
	bool in_pulse = false;
	std::int64_t start_ns = 0;
	const std::int64_t width_ns = std::int64_t(config_.pulse_width_ms) * 1000000;
	auto note_set_time = [&](std::int64_t ns) {
		if (ns > set_max_ns_.load(std::memory_order_relaxed))
			set_max_ns_.store(ns, std::memory_order_relaxed);
	};
	auto end_pulse = [&] {
		const std::int64_t t0 = now_ns();
		const bool ok = pulse_->set(false);
		const std::int64_t fallen_ns = now_ns();
		note_set_time(fallen_ns - t0);
		const std::int64_t width = (t0 + fallen_ns) / 2 - start_ns;
		in_pulse = false;
		if (!ok) {
			pulse_errors_.fetch_add(1, std::memory_order_relaxed);
			GAZED_LOG_ERROR("gpio: pulse output: %s", pulse_->last_error().c_str());
		} else {
			const std::uint64_t n = pulses_.fetch_add(1) + 1;
			if (n == 1 || width < width_min_ns_)
				width_min_ns_ = width;
			if (n == 1 || width > width_max_ns_)
				width_max_ns_ = width;
			width_sum_ns_ += width;
			GAZED_LOG_DEBUG("gpio: pulse %llu: %.3f ms", (unsigned long long)n, double(width) * 1e-6);
		}
		pulse_busy_ = false;
	};
	for (;;) {
		if (::poll(fds, 3, -1) < 0) {
			if (errno == EINTR)
				continue;
			GAZED_LOG_ERROR("gpio: pulse thread: poll: %s", std::strerror(errno));
			return;
		}
		if (fds[2].revents) {
			if (in_pulse)
				end_pulse();
			return;
		}
		if (fds[0].revents) {
			drain_fd(trigger_fd_);
			if (!in_pulse) {
				const std::int64_t t0 = now_ns();
				if (!pulse_->set(true)) {
					pulse_errors_.fetch_add(1, std::memory_order_relaxed);
					GAZED_LOG_ERROR("gpio: pulse output: %s", pulse_->last_error().c_str());
					pulse_busy_ = false;
				} else {
					const std::int64_t risen_ns = now_ns();
					note_set_time(risen_ns - t0);
					start_ns = (t0 + risen_ns) / 2;
					in_pulse = true;
					itimerspec spec{};
					const std::int64_t end = risen_ns + width_ns;
					spec.it_value.tv_sec = end / 1000000000;
					spec.it_value.tv_nsec = end % 1000000000;
					timerfd_settime(timer_fd_, TFD_TIMER_ABSTIME, &spec, nullptr);
				}
			}
		}
		if (fds[1].revents) {
			drain_fd(timer_fd_);
			if (in_pulse)
				end_pulse();
		}
	}
}

void GpioOutputs::button_thread()
{
	const std::string name = button_->describe();
	pollfd fds[2] = { { button_->fd(), POLLIN, 0 }, { stop_fd_, POLLIN, 0 } };
	std::int64_t pressed_at = 0;
	for (;;) {
		hal::GpioEvent event;
		hal::GpioWaitStatus status;
		while ((status = button_->wait(event, 0)) == hal::GpioWaitStatus::Event) {
			button_raw_edges_ = button_->raw_edges();
			if (event.active) {
				const std::uint64_t n = presses_.fetch_add(1) + 1;
				pressed_at = event.t_ns;
				GAZED_LOG_INFO("gpio: button press %llu on %s (%llu raw edges so far)",
					       (unsigned long long)n, name.c_str(),
					       (unsigned long long)button_->raw_edges());
			} else {
				releases_.fetch_add(1);
				GAZED_LOG_DEBUG("gpio: button release on %s after %.1f ms", name.c_str(),
						double(event.t_ns - pressed_at) * 1e-6);
			}
		}
		button_raw_edges_ = button_->raw_edges();
		if (status == hal::GpioWaitStatus::Error) {
			GAZED_LOG_ERROR("gpio: button input %s failed, no longer watched: %s", name.c_str(),
					button_->last_error().c_str());
			return;
		}
		if (::poll(fds, 2, -1) < 0 && errno != EINTR) {
			GAZED_LOG_ERROR("gpio: button thread: poll: %s", std::strerror(errno));
			return;
		}
		if (fds[1].revents)
			return;
	}
}

GpioStats GpioOutputs::stats() const
{
	GpioStats s;
	s.pulses = pulses_.load();
	s.suppressed = suppressed_.load();
	s.pulse_errors = pulse_errors_.load();
	s.width_min_ms = double(width_min_ns_.load()) * 1e-6;
	s.width_max_ms = double(width_max_ns_.load()) * 1e-6;
	s.width_mean_ms = s.pulses ? double(width_sum_ns_.load()) * 1e-6 / double(s.pulses) : 0.0;
	s.set_max_ms = double(set_max_ns_.load()) * 1e-6;
	s.level_changes = level_changes_.load();
	s.level_errors = level_errors_.load();
	s.button_presses = presses_.load();
	s.button_releases = releases_.load();
	s.button_raw_edges = button_raw_edges_.load();
	return s;
}

std::string GpioOutputs::summary() const
{
	const GpioStats s = stats();
	std::string out;
	char part[256];
	if (!config_.pulse_line.empty()) {
		std::snprintf(part, sizeof(part),
			      "pulse %llu pulses (width %.2f..%.2f ms, mean %.2f, target %d, set() up to %.2f ms), "
			      "%llu suppressed, %llu errors",
			      (unsigned long long)s.pulses, s.width_min_ms, s.width_max_ms, s.width_mean_ms,
			      config_.pulse_width_ms, s.set_max_ms, (unsigned long long)s.suppressed,
			      (unsigned long long)s.pulse_errors);
		out += part;
	}
	if (!config_.level_line.empty()) {
		std::snprintf(part, sizeof(part), "%slevel %llu changes, %llu errors", out.empty() ? "" : "; ",
			      (unsigned long long)s.level_changes, (unsigned long long)s.level_errors);
		out += part;
	}
	if (!config_.button_line.empty()) {
		std::snprintf(part, sizeof(part), "%sbutton %llu presses, %llu releases, %llu raw edges",
			      out.empty() ? "" : "; ", (unsigned long long)s.button_presses,
			      (unsigned long long)s.button_releases, (unsigned long long)s.button_raw_edges);
		out += part;
	}
	return out;
}

} // namespace gazed::daemon
