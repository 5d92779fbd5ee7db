// systemd service notifications (Type=notify): READY=1 once frames flow,
// WATCHDOG=1 from the frame loop while frames arrive. No-ops outside systemd
// or in a build without libsystemd.
#pragma once

#include <cstdint>

namespace gazed::daemon {

class ServiceNotifier {
public:
	ServiceNotifier();

	void ready();
	// Call after each processed frame; pings at half the watchdog interval.
	void frame_processed(std::int64_t now_ns);
	void reloading();
	void reload_done();
	void stopping();
	void status(const char *text);

	bool watchdog_enabled() const { return watchdog_interval_ns_ > 0; }

private:
	bool ready_sent_ = false;
	std::int64_t watchdog_interval_ns_ = 0;
	std::int64_t last_ping_ns_ = 0;
};

} // namespace gazed::daemon
