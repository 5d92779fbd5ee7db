#include "daemon/log.h"

#include <atomic>
#include <cstdarg>
#include <cstdio>
#include <cstdlib>

namespace gazed::daemon {

namespace {

std::atomic<LogLevel> g_level{ LogLevel::Info };

bool to_journal()
{
	static const bool journal = std::getenv("JOURNAL_STREAM") != nullptr;
	return journal;
}

} // namespace

void set_log_level(LogLevel level) { g_level = level; }
LogLevel log_level() { return g_level; }

void log_message(LogLevel level, const char *format, ...)
{
	if (level > g_level.load())
		return;
	// syslog priorities: err 3, warning 4, info 6, debug 7.
	static const int priority[] = { 3, 4, 6, 7 };
	static const char *label[] = { "error", "warning", "info", "debug" };
	char line[2048];
	va_list args;
	va_start(args, format);
	std::vsnprintf(line, sizeof(line), format, args);
	va_end(args);
	if (to_journal())
		std::fprintf(stderr, "<%d>%s\n", priority[static_cast<int>(level)], line);
	else
		std::fprintf(stderr, "gazed: %s: %s\n", label[static_cast<int>(level)], line);
}

} // namespace gazed::daemon
