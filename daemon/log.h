// Logging to stderr. Under systemd (JOURNAL_STREAM set) each line carries a
// syslog priority prefix, so journald records its level.
#pragma once

#include "daemon/config.h"

namespace gazed::daemon {

void set_log_level(LogLevel level);
LogLevel log_level();
void log_message(LogLevel level, const char *format, ...) __attribute__((format(printf, 2, 3)));

#define GAZED_LOG_ERROR(...) ::gazed::daemon::log_message(::gazed::daemon::LogLevel::Error, __VA_ARGS__)
#define GAZED_LOG_WARN(...) ::gazed::daemon::log_message(::gazed::daemon::LogLevel::Warning, __VA_ARGS__)
#define GAZED_LOG_INFO(...) ::gazed::daemon::log_message(::gazed::daemon::LogLevel::Info, __VA_ARGS__)
#define GAZED_LOG_DEBUG(...) ::gazed::daemon::log_message(::gazed::daemon::LogLevel::Debug, __VA_ARGS__)

} // namespace gazed::daemon
