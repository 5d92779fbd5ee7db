// One JSON object per processed frame (JSON Lines). Schema: docs/RESULTS.md.
// Formatting writes into a caller's fixed buffer: no allocation per frame.
#pragma once

#include <cstddef>
#include <string>

#include "algo/frame_result.h"

namespace gazed::daemon {

inline constexpr std::size_t kResultLineCapacity = 16384;

// Writes the frame's JSON object and a trailing '\n' into out. Returns the
// length, or 0 if capacity was too small (a bug: the line's size is bounded).
std::size_t format_result_line(const algo::FrameResult &result, char *out, std::size_t capacity);

// Appends lines to a file descriptor ("-" is stdout). Write errors are
// counted, never fatal to the tracker.
class ResultWriter {
public:
	~ResultWriter();
	bool open(const std::string &path, std::string &error);
	bool is_open() const { return fd_ >= 0; }
	void write(const algo::FrameResult &result);
	void write_line(const char *line, std::size_t length);
	void close();

	std::uint64_t lines_written() const { return lines_; }
	std::uint64_t write_errors() const { return errors_; }
	const char *last_line() const { return buffer_; }
	std::size_t last_line_length() const { return length_; }

private:
	int fd_ = -1;
	bool owns_fd_ = false;
	char buffer_[kResultLineCapacity];
	std::size_t length_ = 0;
	std::uint64_t lines_ = 0;
	std::uint64_t errors_ = 0;
};

} // namespace gazed::daemon
