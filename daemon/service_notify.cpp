#include "daemon/service_notify.h"

#ifdef GAZED_WITH_SYSTEMD
#include <systemd/sd-daemon.h>
#endif

namespace gazed::daemon {

ServiceNotifier::ServiceNotifier()
{
#ifdef GAZED_WITH_SYSTEMD
	std::uint64_t usec = 0;
	if (sd_watchdog_enabled(0, &usec) > 0)
		watchdog_interval_ns_ = static_cast<std::int64_t>(usec) * 1000;
#endif
}

void ServiceNotifier::ready()
{
	if (ready_sent_)
		return;
	ready_sent_ = true;
#ifdef GAZED_WITH_SYSTEMD
	sd_notify(0, "READY=1\nSTATUS=tracking");
#endif
}

void ServiceNotifier::frame_processed(std::int64_t now_ns)
{
	if (watchdog_interval_ns_ <= 0 || now_ns - last_ping_ns_ < watchdog_interval_ns_ / 2)
		return;
	last_ping_ns_ = now_ns;
#ifdef GAZED_WITH_SYSTEMD
	sd_notify(0, "WATCHDOG=1");
#endif
}

void ServiceNotifier::reloading()
{
#ifdef GAZED_WITH_SYSTEMD
	sd_notify(0, "RELOADING=1");
#endif
}

void ServiceNotifier::reload_done()
{
#ifdef GAZED_WITH_SYSTEMD
	sd_notify(0, "READY=1");
#endif
}

void ServiceNotifier::stopping()
{
#ifdef GAZED_WITH_SYSTEMD
	sd_notify(0, "STOPPING=1");
#endif
}

void ServiceNotifier::status(const char *text)
{
#ifdef GAZED_WITH_SYSTEMD
	sd_notifyf(0, "STATUS=%s", text);
#else
	(void)text;
#endif
}

} // namespace gazed::daemon
