// The gazed recording format (docs/RECORDING_FORMAT.md): a file header, then
// one chunk per frame holding the frame's metadata, its Gray8 pixels and an
// optional UTF-8 text (the daemon's result line), each part CRC32-checked.
// Writer and reader allocate in open() only; write_frame() and read_next()
// do no allocation of their own (error messages aside).
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "hal/frame.h"

namespace gazed::hal {

inline constexpr std::array<char, 8> kRecordingMagic = { 'G', 'A', 'Z', 'E', 'D', 'R', 'E', 'C' };
inline constexpr std::array<char, 4> kRecordingChunkMagic = { 'G', 'Z', 'F', 'R' };
inline constexpr std::uint32_t kRecordingVersion = 1;
inline constexpr std::size_t kRecordingFileHeaderBytes = 40;
inline constexpr std::size_t kRecordingChunkHeaderBytes = 40;
inline constexpr std::size_t kRecordingChunkTrailerBytes = 4;
// Upper bound of one frame's text payload; sizes the reader's text buffer.
inline constexpr std::size_t kRecordingMaxTextBytes = 64 * 1024;
inline constexpr int kRecordingMaxDimension = 16384;

// CRC-32 (IEEE 802.3, reflected polynomial 0xEDB88320, as zlib's crc32()).
// Pass the previous result as crc to continue over several pieces.
std::uint32_t crc32(std::span<const std::uint8_t> data, std::uint32_t crc = 0);

struct RecordingHeader {
	std::uint32_t version = kRecordingVersion;
	int width = 0;
	int height = 0;
	PixelFormat format = PixelFormat::Gray8;
	double fps = 0.0;  // nominal rate, 0 if unknown
};

// One frame as read back. text points into the reader's buffer and is valid
// until the next read_next() or close().
struct RecordedFrame {
	std::uint64_t sequence = 0;
	std::int64_t t_ns = 0;
	std::uint64_t dropped = 0;
	std::size_t pixel_bytes = 0;
	std::string_view text;
	std::uint64_t frame_index = 0;  // chunk ordinal in the file, from 0
	std::uint64_t offset = 0;       // byte offset of the chunk in the file
};

enum class RecordingStatus {
	Ok,           // frame and pixels filled
	EndOfStream,  // the file ends cleanly after the last chunk
	Corrupt,      // this chunk failed its CRC or is malformed; it is skipped and
	              // the next read_next() continues with the following chunk
	Truncated,    // the file ends inside this chunk; nothing follows
	Error,        // I/O error, reader not open, or caller buffer too small
};

const char *recording_status_name(RecordingStatus status);

class RecordingWriter {
public:
	RecordingWriter() = default;
	RecordingWriter(const RecordingWriter &) = delete;
	RecordingWriter &operator=(const RecordingWriter &) = delete;
	~RecordingWriter();

	// Creates (truncates) path and writes the file header. Only Gray8 is
	// supported by format version 1.
	bool open(const std::string &path, int width, int height, PixelFormat format,
		  double fps, std::string &error);
	// frame must match the header's size and format; result_text may be empty
	// and is at most kRecordingMaxTextBytes.
	bool write_frame(const FrameView &frame, std::string_view result_text,
			 std::string &error);
	// Closes the file; false if the last data could not be written. Safe to
	// call twice; the destructor closes too (without reporting).
	bool close(std::string &error);

	bool is_open() const { return fd_ >= 0; }
	std::uint64_t frames_written() const { return frames_written_; }

private:
	int fd_ = -1;
	std::string path_;
	RecordingHeader header_;
	std::size_t frame_bytes_ = 0;
	std::uint64_t frames_written_ = 0;
	std::uint64_t offset_ = 0;
	std::array<std::uint8_t, kRecordingChunkHeaderBytes> chunk_header_{};
	std::vector<std::uint8_t> packed_;  // rows packed when stride != width
};

class RecordingReader {
public:
	RecordingReader() = default;
	RecordingReader(const RecordingReader &) = delete;
	RecordingReader &operator=(const RecordingReader &) = delete;
	~RecordingReader();

	// Opens path and validates its header.
	bool open(const std::string &path, std::string &error);
	void close();
	bool is_open() const { return fd_ >= 0; }

	const RecordingHeader &header() const { return header_; }
	// Pixel bytes of one frame (width * height for Gray8).
	std::size_t frame_bytes() const { return frame_bytes_; }

	// Reads the next chunk. On Ok the pixels (frame_bytes(), rows packed,
	// stride = width) are in pixels, which must hold frame_bytes(); on any
	// other status error says what, naming the file, frame index and byte
	// offset. pixels may be overwritten by a chunk that turns out Corrupt.
	RecordingStatus read_next(RecordedFrame &frame, std::span<std::uint8_t> pixels,
				  std::string &error);
	// Back to the first chunk.
	void rewind();

	// Ordinal and byte offset of the chunk read_next() reads next.
	std::uint64_t next_frame_index() const { return frame_index_; }
	std::uint64_t next_offset() const { return offset_; }
	std::uint64_t file_bytes() const { return file_bytes_; }

private:
	bool read_at(std::uint64_t offset, std::uint8_t *data, std::size_t size,
		     std::string &error);
	bool chunk_header_valid(const std::uint8_t *bytes) const;
	void resync(std::uint64_t from);
	void describe_chunk(std::string &error, std::uint64_t index, std::uint64_t offset,
			    std::string_view what) const;

	int fd_ = -1;
	std::string path_;
	RecordingHeader header_;
	std::size_t frame_bytes_ = 0;
	std::uint64_t file_bytes_ = 0;
	std::uint64_t offset_ = 0;
	std::uint64_t frame_index_ = 0;
	bool finished_ = false;  // after Truncated: nothing more to read
	std::vector<char> text_;
	std::vector<std::uint8_t> scan_;  // for resynchronising after a bad header
};

} // namespace gazed::hal
