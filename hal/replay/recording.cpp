// The gazed recording format; see docs/RECORDING_FORMAT.md for the layout.
#include "hal/replay/recording.h"

#include <algorithm>
#include <bit>
#include <cerrno>
#include <cmath>
#include <cstring>

#include <fcntl.h>
#include <sys/stat.h>
#include <sys/uio.h>
#include <unistd.h>

namespace gazed::hal {

namespace {

constexpr std::array<std::uint32_t, 256> make_crc32_table()
{
	std::array<std::uint32_t, 256> table{};
	for (std::uint32_t n = 0; n < 256; n++) {
		std::uint32_t c = n;
		for (int k = 0; k < 8; k++)
			c = (c & 1) ? 0xedb88320u ^ (c >> 1) : c >> 1;
		table[n] = c;
	}
	return table;
}

constexpr std::array<std::uint32_t, 256> kCrc32Table = make_crc32_table();

// Fixed little-endian encoding, whatever the host's byte order.
void put_u32(std::uint8_t *out, std::uint32_t value)
{
	for (int i = 0; i < 4; i++)
		out[i] = static_cast<std::uint8_t>(value >> (8 * i));
}

void put_u64(std::uint8_t *out, std::uint64_t value)
{
	for (int i = 0; i < 8; i++)
		out[i] = static_cast<std::uint8_t>(value >> (8 * i));
}

std::uint32_t get_u32(const std::uint8_t *in)
{
	std::uint32_t value = 0;
	for (int i = 0; i < 4; i++)
		value |= static_cast<std::uint32_t>(in[i]) << (8 * i);
	return value;
}

std::uint64_t get_u64(const std::uint8_t *in)
{
	std::uint64_t value = 0;
	for (int i = 0; i < 8; i++)
		value |= static_cast<std::uint64_t>(in[i]) << (8 * i);
	return value;
}

// File header offsets.
constexpr std::size_t kFileVersion = 8;
constexpr std::size_t kFileHeaderSize = 12;
constexpr std::size_t kFileWidth = 16;
constexpr std::size_t kFileHeight = 20;
constexpr std::size_t kFileFormat = 24;
constexpr std::size_t kFileFps = 28;
constexpr std::size_t kFileCrc = 36;

// Chunk header offsets.
constexpr std::size_t kChunkSequence = 4;
constexpr std::size_t kChunkTimestamp = 12;
constexpr std::size_t kChunkDropped = 20;
constexpr std::size_t kChunkPixelBytes = 28;
constexpr std::size_t kChunkTextBytes = 32;
constexpr std::size_t kChunkCrc = 36;

constexpr std::size_t kScanBytes = 64 * 1024;

std::string errno_text(int error_number)
{
	return std::string(std::strerror(error_number));
}

bool write_all(int fd, struct iovec *parts, int count, std::string &error)
{
	while (count > 0) {
		ssize_t written = ::writev(fd, parts, count);
		if (written < 0) {
			if (errno == EINTR)
				continue;
			error = errno_text(errno);
			return false;
		}
		std::size_t left = static_cast<std::size_t>(written);
		while (count > 0 && left >= parts->iov_len) {
			left -= parts->iov_len;
			parts++;
			count--;
		}
		if (count > 0) {
			parts->iov_base = static_cast<std::uint8_t *>(parts->iov_base) + left;
			parts->iov_len -= left;
		}
	}
	return true;
}

} // namespace

std::uint32_t crc32(std::span<const std::uint8_t> data, std::uint32_t crc)
{
	crc = ~crc;
	for (std::uint8_t byte : data)
		crc = kCrc32Table[(crc ^ byte) & 0xff] ^ (crc >> 8);
	return ~crc;
}

const char *recording_status_name(RecordingStatus status)
{
	switch (status) {
	case RecordingStatus::Ok:
		return "ok";
	case RecordingStatus::EndOfStream:
		return "end of stream";
	case RecordingStatus::Corrupt:
		return "corrupt";
	case RecordingStatus::Truncated:
		return "truncated";
	case RecordingStatus::Error:
		return "error";
	}
	return "unknown";
}

/* -------------------------------------------------------------------------- */

RecordingWriter::~RecordingWriter()
{
	std::string ignored;
	close(ignored);
}

bool RecordingWriter::open(const std::string &path, int width, int height, PixelFormat format,
			   double fps, std::string &error)
{
	std::string ignored;
	close(ignored);

	if (format != PixelFormat::Gray8) {
		error = "recording " + path + ": pixel format " + pixel_format_name(format) +
			" is not supported by format version 1 (Gray8 only)";
		return false;
	}
	if (width <= 0 || height <= 0 || width > kRecordingMaxDimension ||
	    height > kRecordingMaxDimension) {
		error = "recording " + path + ": invalid frame size " + std::to_string(width) +
			"x" + std::to_string(height);
		return false;
	}
	if (!std::isfinite(fps) || fps < 0.0) {
		error = "recording " + path + ": invalid frame rate " + std::to_string(fps);
		return false;
	}

	int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
	if (fd < 0) {
		error = "recording " + path + ": cannot create: " + errno_text(errno);
		return false;
	}

	std::array<std::uint8_t, kRecordingFileHeaderBytes> file_header{};
	std::memcpy(file_header.data(), kRecordingMagic.data(), kRecordingMagic.size());
	put_u32(&file_header[kFileVersion], kRecordingVersion);
	put_u32(&file_header[kFileHeaderSize], kRecordingFileHeaderBytes);
	put_u32(&file_header[kFileWidth], static_cast<std::uint32_t>(width));
	put_u32(&file_header[kFileHeight], static_cast<std::uint32_t>(height));
	put_u32(&file_header[kFileFormat], static_cast<std::uint32_t>(format));
	put_u64(&file_header[kFileFps], std::bit_cast<std::uint64_t>(fps));
	put_u32(&file_header[kFileCrc], crc32({ file_header.data(), kFileCrc }));

	struct iovec part = { file_header.data(), file_header.size() };
	std::string write_error;
	if (!write_all(fd, &part, 1, write_error)) {
		error = "recording " + path + ": cannot write the header: " + write_error;
		::close(fd);
		return false;
	}

	fd_ = fd;
	path_ = path;
	header_ = RecordingHeader{ kRecordingVersion, width, height, format, fps };
	frame_bytes_ = static_cast<std::size_t>(width) * static_cast<std::size_t>(height);
	frames_written_ = 0;
	offset_ = kRecordingFileHeaderBytes;
	packed_.assign(frame_bytes_, 0);
	return true;
}

bool RecordingWriter::write_frame(const FrameView &frame, std::string_view result_text,
				  std::string &error)
{
	if (fd_ < 0) {
		error = "recording: write_frame() on a writer that is not open";
		return false;
	}
	if (frame.format != header_.format || frame.width != header_.width ||
	    frame.height != header_.height) {
		error = "recording " + path_ + ": frame " + std::to_string(frames_written_) +
			" is " +
			pixel_format_name(frame.format) + " " + std::to_string(frame.width) + "x" +
			std::to_string(frame.height) + ", the recording is " +
			pixel_format_name(header_.format) + " " + std::to_string(header_.width) +
			"x" + std::to_string(header_.height);
		return false;
	}
	const std::size_t width = static_cast<std::size_t>(frame.width);
	const std::size_t height = static_cast<std::size_t>(frame.height);
	const std::size_t stride = static_cast<std::size_t>(frame.stride);
	if (!frame.data || frame.stride < frame.width ||
	    frame.bytes < stride * (height - 1) + width) {
		error = "recording " + path_ + ": frame " + std::to_string(frames_written_) +
			": no pixel data or stride/bytes too small";
		return false;
	}
	if (result_text.size() > kRecordingMaxTextBytes) {
		error = "recording " + path_ + ": frame " + std::to_string(frames_written_) +
			": text of " + std::to_string(result_text.size()) + " bytes exceeds " +
			std::to_string(kRecordingMaxTextBytes);
		return false;
	}

	const std::uint8_t *pixels = frame.data;
	if (stride != width) {
		for (std::size_t y = 0; y < height; y++)
			std::memcpy(&packed_[y * width], frame.data + y * stride, width);
		pixels = packed_.data();
	}

	std::uint8_t *header = chunk_header_.data();
	std::memcpy(header, kRecordingChunkMagic.data(), kRecordingChunkMagic.size());
	put_u64(header + kChunkSequence, frame.sequence);
	put_u64(header + kChunkTimestamp, static_cast<std::uint64_t>(frame.t_ns));
	put_u64(header + kChunkDropped, frame.dropped);
	put_u32(header + kChunkPixelBytes, static_cast<std::uint32_t>(frame_bytes_));
	put_u32(header + kChunkTextBytes, static_cast<std::uint32_t>(result_text.size()));
	put_u32(header + kChunkCrc, crc32({ header, kChunkCrc }));

	const auto *text = reinterpret_cast<const std::uint8_t *>(result_text.data());
	std::uint32_t payload_crc = crc32({ pixels, frame_bytes_ });
	payload_crc = crc32({ text, result_text.size() }, payload_crc);
	std::array<std::uint8_t, kRecordingChunkTrailerBytes> trailer;
	put_u32(trailer.data(), payload_crc);

	std::array<struct iovec, 4> parts = { {
		{ header, kRecordingChunkHeaderBytes },
		{ const_cast<std::uint8_t *>(pixels), frame_bytes_ },
		{ const_cast<std::uint8_t *>(text), result_text.size() },
		{ trailer.data(), trailer.size() },
	} };
	const std::uint64_t chunk_bytes = kRecordingChunkHeaderBytes + frame_bytes_ +
					  result_text.size() + kRecordingChunkTrailerBytes;
	std::string write_error;
	if (!write_all(fd_, parts.data(), static_cast<int>(parts.size()), write_error)) {
		error = "recording " + path_ + ": frame " + std::to_string(frames_written_) +
			" at byte offset " + std::to_string(offset_) + ": write failed: " +
			write_error;
		// Cut a partial chunk so that the file stays well formed.
		if (::ftruncate(fd_, static_cast<off_t>(offset_)) == 0)
			::lseek(fd_, static_cast<off_t>(offset_), SEEK_SET);
		return false;
	}
	offset_ += chunk_bytes;
	frames_written_++;
	return true;
}

bool RecordingWriter::close(std::string &error)
{
	if (fd_ < 0)
		return true;
	int result = ::close(fd_);
	fd_ = -1;
	if (result != 0) {
		error = "recording " + path_ + ": close failed: " + errno_text(errno);
		return false;
	}
	return true;
}

/* -------------------------------------------------------------------------- */

RecordingReader::~RecordingReader()
{
	close();
}

void RecordingReader::close()
{
	if (fd_ >= 0)
		::close(fd_);
	fd_ = -1;
}

bool RecordingReader::read_at(std::uint64_t offset, std::uint8_t *data, std::size_t size,
			      std::string &error)
{
	while (size > 0) {
		ssize_t got = ::pread(fd_, data, size, static_cast<off_t>(offset));
		if (got < 0) {
			if (errno == EINTR)
				continue;
			error = errno_text(errno);
			return false;
		}
		if (got == 0) {
			error = "unexpected end of file";
			return false;
		}
		data += got;
		size -= static_cast<std::size_t>(got);
		offset += static_cast<std::uint64_t>(got);
	}
	return true;
}

bool RecordingReader::open(const std::string &path, std::string &error)
{
	close();
	path_ = path;
	offset_ = kRecordingFileHeaderBytes;
	frame_index_ = 0;
	finished_ = false;

	int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
	if (fd < 0) {
		error = "recording " + path + ": cannot open: " + errno_text(errno);
		return false;
	}
	struct stat status;
	if (::fstat(fd, &status) != 0 || !S_ISREG(status.st_mode)) {
		error = "recording " + path + ": not a regular file";
		::close(fd);
		return false;
	}
	fd_ = fd;
	file_bytes_ = static_cast<std::uint64_t>(status.st_size);

	std::array<std::uint8_t, kRecordingFileHeaderBytes> file_header{};
	std::string read_error;
	if (file_bytes_ < kRecordingFileHeaderBytes ||
	    !read_at(0, file_header.data(), file_header.size(), read_error)) {
		error = "recording " + path + ": truncated file header (" +
			std::to_string(file_bytes_) + " bytes, needs " +
			std::to_string(kRecordingFileHeaderBytes) + ")";
		close();
		return false;
	}
	if (std::memcmp(file_header.data(), kRecordingMagic.data(), kRecordingMagic.size()) != 0) {
		error = "recording " + path + ": not a gazed recording (no GAZEDREC magic)";
		close();
		return false;
	}
	if (get_u32(&file_header[kFileCrc]) != crc32({ file_header.data(), kFileCrc })) {
		error = "recording " + path + ": file header CRC mismatch at byte offset 0";
		close();
		return false;
	}
	RecordingHeader header;
	header.version = get_u32(&file_header[kFileVersion]);
	const std::uint32_t header_bytes = get_u32(&file_header[kFileHeaderSize]);
	const std::uint32_t width = get_u32(&file_header[kFileWidth]);
	const std::uint32_t height = get_u32(&file_header[kFileHeight]);
	const std::uint32_t format = get_u32(&file_header[kFileFormat]);
	header.fps = std::bit_cast<double>(get_u64(&file_header[kFileFps]));
	if (header.version != kRecordingVersion || header_bytes != kRecordingFileHeaderBytes) {
		error = "recording " + path + ": format version " + std::to_string(header.version) +
			" (header " + std::to_string(header_bytes) + " bytes) is not supported; " +
			"this build reads version " + std::to_string(kRecordingVersion);
		close();
		return false;
	}
	if (format != static_cast<std::uint32_t>(PixelFormat::Gray8)) {
		error = "recording " + path + ": pixel format " + std::to_string(format) +
			" is not supported (Gray8 only)";
		close();
		return false;
	}
	if (width == 0 || height == 0 || width > kRecordingMaxDimension ||
	    height > kRecordingMaxDimension || !std::isfinite(header.fps) || header.fps < 0.0) {
		error = "recording " + path + ": invalid header: " + std::to_string(width) + "x" +
			std::to_string(height) + " at " + std::to_string(header.fps) + " fps";
		close();
		return false;
	}
	header.width = static_cast<int>(width);
	header.height = static_cast<int>(height);
	header.format = PixelFormat::Gray8;
	header_ = header;
	frame_bytes_ = static_cast<std::size_t>(width) * height;
	text_.assign(kRecordingMaxTextBytes, 0);
	scan_.assign(kScanBytes, 0);
	return true;
}

void RecordingReader::rewind()
{
	offset_ = kRecordingFileHeaderBytes;
	frame_index_ = 0;
	finished_ = false;
}

bool RecordingReader::chunk_header_valid(const std::uint8_t *bytes) const
{
	return std::memcmp(bytes, kRecordingChunkMagic.data(), kRecordingChunkMagic.size()) == 0 &&
	       get_u32(bytes + kChunkCrc) == crc32({ bytes, kChunkCrc });
}

void RecordingReader::describe_chunk(std::string &error, std::uint64_t index,
				     std::uint64_t offset, std::string_view what) const
{
	error = "recording " + path_ + ": frame " + std::to_string(index) + " at byte offset " +
		std::to_string(offset) + ": ";
	error += what;
}

// Finds the next chunk header with a valid magic and CRC at or after from;
// the end of the file if there is none.
void RecordingReader::resync(std::uint64_t from)
{
	std::string ignored;
	std::uint64_t position = from;
	while (position + kRecordingChunkHeaderBytes <= file_bytes_) {
		const std::size_t count = static_cast<std::size_t>(
			std::min<std::uint64_t>(scan_.size(), file_bytes_ - position));
		if (!read_at(position, scan_.data(), count, ignored))
			break;
		for (std::size_t i = 0; i + kRecordingChunkMagic.size() <= count; i++) {
			if (std::memcmp(&scan_[i], kRecordingChunkMagic.data(),
					kRecordingChunkMagic.size()) != 0)
				continue;
			const std::uint64_t candidate = position + i;
			if (candidate + kRecordingChunkHeaderBytes > file_bytes_)
				break;
			std::array<std::uint8_t, kRecordingChunkHeaderBytes> header;
			if (read_at(candidate, header.data(), header.size(), ignored) &&
			    chunk_header_valid(header.data())) {
				offset_ = candidate;
				return;
			}
		}
		if (count < scan_.size())
			break;
		// Overlap so that a magic across two windows is still seen.
		position += count - (kRecordingChunkMagic.size() - 1);
	}
	offset_ = file_bytes_;
}

RecordingStatus RecordingReader::read_next(RecordedFrame &frame, std::span<std::uint8_t> pixels,
					   std::string &error)
{
	if (fd_ < 0) {
		error = "recording: read_next() on a reader that is not open";
		return RecordingStatus::Error;
	}
	if (finished_)
		return RecordingStatus::EndOfStream;
	if (pixels.size() < frame_bytes_) {
		error = "recording " + path_ + ": pixel buffer of " +
			std::to_string(pixels.size()) + " bytes, frames need " +
			std::to_string(frame_bytes_);
		return RecordingStatus::Error;
	}

	const std::uint64_t index = frame_index_;
	const std::uint64_t offset = offset_;
	std::string read_error;

	// The file may still be growing (a live recording): look again before
	// calling it short.
	auto available = [this, offset](std::uint64_t needed) {
		if (offset + needed <= file_bytes_)
			return true;
		struct stat status;
		if (::fstat(fd_, &status) == 0)
			file_bytes_ = static_cast<std::uint64_t>(status.st_size);
		return offset + needed <= file_bytes_;
	};

	if (!available(1))
		return RecordingStatus::EndOfStream;
	if (!available(kRecordingChunkHeaderBytes)) {
		describe_chunk(error, index, offset,
			       "truncated: chunk header needs " +
				       std::to_string(kRecordingChunkHeaderBytes) +
				       " bytes, the file has " +
				       std::to_string(file_bytes_ - offset) + " left");
		finished_ = true;
		return RecordingStatus::Truncated;
	}

	std::array<std::uint8_t, kRecordingChunkHeaderBytes> header;
	if (!read_at(offset, header.data(), header.size(), read_error)) {
		describe_chunk(error, index, offset, "read failed: " + read_error);
		return RecordingStatus::Error;
	}
	const std::size_t pixel_bytes = get_u32(&header[kChunkPixelBytes]);
	const std::size_t text_bytes = get_u32(&header[kChunkTextBytes]);
	if (!chunk_header_valid(header.data()) || pixel_bytes != frame_bytes_ ||
	    text_bytes > kRecordingMaxTextBytes) {
		describe_chunk(error, index, offset,
			       chunk_header_valid(header.data())
				       ? "chunk header sizes do not match the file header"
				       : "chunk header magic or CRC mismatch");
		resync(offset + 1);
		frame_index_++;
		if (offset_ < file_bytes_)
			error += "; resynchronised at byte offset " + std::to_string(offset_);
		return RecordingStatus::Corrupt;
	}

	const std::uint64_t payload_bytes = pixel_bytes + text_bytes;
	const std::uint64_t chunk_bytes =
		kRecordingChunkHeaderBytes + payload_bytes + kRecordingChunkTrailerBytes;
	if (!available(chunk_bytes)) {
		describe_chunk(error, index, offset,
			       "truncated: chunk needs " + std::to_string(chunk_bytes) +
				       " bytes, the file has " +
				       std::to_string(file_bytes_ - offset) + " left");
		finished_ = true;
		return RecordingStatus::Truncated;
	}

	std::array<std::uint8_t, kRecordingChunkTrailerBytes> trailer;
	auto *text = reinterpret_cast<std::uint8_t *>(text_.data());
	const std::uint64_t payload = offset + kRecordingChunkHeaderBytes;
	if (!read_at(payload, pixels.data(), pixel_bytes, read_error) ||
	    !read_at(payload + pixel_bytes, text, text_bytes, read_error) ||
	    !read_at(payload + payload_bytes, trailer.data(), trailer.size(), read_error)) {
		describe_chunk(error, index, offset, "read failed: " + read_error);
		return RecordingStatus::Error;
	}

	offset_ = offset + chunk_bytes;
	frame_index_++;

	const std::uint32_t stored_crc = get_u32(trailer.data());
	std::uint32_t computed_crc = crc32({ pixels.data(), pixel_bytes });
	computed_crc = crc32({ text, text_bytes }, computed_crc);
	if (stored_crc != computed_crc) {
		describe_chunk(error, index, offset, "payload CRC mismatch");
		return RecordingStatus::Corrupt;
	}

	frame.sequence = get_u64(&header[kChunkSequence]);
	frame.t_ns = static_cast<std::int64_t>(get_u64(&header[kChunkTimestamp]));
	frame.dropped = get_u64(&header[kChunkDropped]);
	frame.pixel_bytes = pixel_bytes;
	frame.text = std::string_view(text_.data(), text_bytes);
	frame.frame_index = index;
	frame.offset = offset;
	return RecordingStatus::Ok;
}

} // namespace gazed::hal
