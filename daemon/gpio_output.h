// The [gpio] outputs of the daemon: a pulse line (a pulse of a fixed width
// each time a result field becomes true, at most one per minimum interval),
// a level line (follows a result field), and an optional input button
// (debounced presses, for now logged and counted).
//
// The frame loop calls update() once per frame: it reads the fields, sets the
// level line when it changes and hands a pulse to a small thread, which
// starts it and ends it from a timerfd. update() never blocks and never
// allocates. Lines are released (pulse and level lines left inactive) by
// close() or the destructor.
#pragma once

#include <atomic>
#include <cstdint>
#include <memory>
#include <string>
#include <thread>

#include "algo/frame_result.h"
#include "daemon/config.h"
#include "daemon/result_fields.h"
#include "hal/gpio.h"

namespace gazed::daemon {

struct GpioStats {
	std::uint64_t pulses = 0;             // pulses produced
	std::uint64_t suppressed = 0;         // triggers inside the minimum interval (or a pulse)
	std::uint64_t pulse_errors = 0;       // set() failures on the pulse line
	double width_min_ms = 0.0;            // measured widths of the produced pulses
	double width_max_ms = 0.0;
	double width_mean_ms = 0.0;
	// The longest set() call on the pulse line: the line changed somewhere
	// inside it, so each edge's time is known to half of it.
	double set_max_ms = 0.0;
	std::uint64_t level_changes = 0;
	std::uint64_t level_errors = 0;
	std::uint64_t button_presses = 0;
	std::uint64_t button_releases = 0;
	std::uint64_t button_raw_edges = 0;
};

class GpioOutputs {
public:
	~GpioOutputs();
	// Requests the configured lines and starts the pulse and button threads.
	// False with error naming the key, spec, chip and line.
	bool open(const GpioConfig &config, std::string &error);
	bool active() const { return pulse_ || level_ || button_; }
	// Per frame, from the frame loop; t_ns is the loop's CLOCK_MONOTONIC now.
	void update(const algo::FrameResult &result, std::int64_t t_ns);
	void close();
	GpioStats stats() const;
	// One line for the log: what ran and what it measured.
	std::string summary() const;

private:
	void pulse_thread();
	void button_thread();
	bool field_on(const algo::FrameResult &result, ResultField field) const;

	GpioConfig config_;
	std::unique_ptr<hal::GpioOutput> pulse_;
	std::unique_ptr<hal::GpioOutput> level_;
	std::unique_ptr<hal::GpioInput> button_;
	ResultField pulse_field_ = ResultField::FacePresent;
	ResultField level_field_ = ResultField::FacePresent;

	// Loop thread only.
	bool pulse_was_on_ = false;
	bool level_on_ = false;
	bool level_failed_ = false;
	std::int64_t last_pulse_start_ns_ = 0;
	bool pulsed_ = false;

	int trigger_fd_ = -1;   // eventfd: loop -> pulse thread
	int timer_fd_ = -1;     // timerfd: the end of the pulse
	int stop_fd_ = -1;      // eventfd: close() -> both threads
	std::atomic<bool> pulse_busy_{ false };
	std::thread pulse_worker_;
	std::thread button_worker_;

	std::atomic<std::uint64_t> pulses_{ 0 };
	std::atomic<std::uint64_t> suppressed_{ 0 };
	std::atomic<std::uint64_t> pulse_errors_{ 0 };
	std::atomic<std::int64_t> width_min_ns_{ 0 };
	std::atomic<std::int64_t> width_max_ns_{ 0 };
	std::atomic<std::int64_t> width_sum_ns_{ 0 };
	std::atomic<std::int64_t> set_max_ns_{ 0 };
	std::atomic<std::uint64_t> level_changes_{ 0 };
	std::atomic<std::uint64_t> level_errors_{ 0 };
	std::atomic<std::uint64_t> presses_{ 0 };
	std::atomic<std::uint64_t> releases_{ 0 };
	std::atomic<std::uint64_t> button_raw_edges_{ 0 };
};

} // namespace gazed::daemon
