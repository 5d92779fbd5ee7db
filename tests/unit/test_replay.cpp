// The replay backend and the recording format: round trips, damage handling,
// every source kind, loop and realtime modes, determinism, and the absence of
// allocation per frame.
#include <gtest/gtest.h>

#include <atomic>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <new>
#include <string>
#include <time.h>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "hal/camera.h"
#include "hal/replay/recording.h"
#include "hal/replay/replay_camera.h"

// Allocation counting: every operator new of the process goes through here;
// only allocations made while counting is on are counted.
namespace {
std::atomic<bool> g_counting{ false };
std::atomic<std::uint64_t> g_allocations{ 0 };

void *counted_allocation(std::size_t size)
{
	if (g_counting.load(std::memory_order_relaxed))
		g_allocations.fetch_add(1, std::memory_order_relaxed);
	void *memory = std::malloc(size ? size : 1);
	if (!memory)
		throw std::bad_alloc();
	return memory;
}

void *counted_aligned_allocation(std::size_t size, std::align_val_t alignment)
{
	if (g_counting.load(std::memory_order_relaxed))
		g_allocations.fetch_add(1, std::memory_order_relaxed);
	const std::size_t align = static_cast<std::size_t>(alignment);
	void *memory = std::aligned_alloc(align, (size + align - 1) / align * align);
	if (!memory)
		throw std::bad_alloc();
	return memory;
}
} // namespace

void *operator new(std::size_t size) { return counted_allocation(size); }
void *operator new[](std::size_t size) { return counted_allocation(size); }
void *operator new(std::size_t size, const std::nothrow_t &) noexcept
{
	try {
		return counted_allocation(size);
	} catch (...) {
		return nullptr;
	}
}
void *operator new[](std::size_t size, const std::nothrow_t &) noexcept
{
	try {
		return counted_allocation(size);
	} catch (...) {
		return nullptr;
	}
}
void *operator new(std::size_t size, std::align_val_t alignment)
{
	return counted_aligned_allocation(size, alignment);
}
void *operator new[](std::size_t size, std::align_val_t alignment)
{
	return counted_aligned_allocation(size, alignment);
}
void operator delete(void *memory) noexcept { std::free(memory); }
void operator delete[](void *memory) noexcept { std::free(memory); }
void operator delete(void *memory, std::size_t) noexcept { std::free(memory); }
void operator delete[](void *memory, std::size_t) noexcept { std::free(memory); }
void operator delete(void *memory, std::align_val_t) noexcept { std::free(memory); }
void operator delete[](void *memory, std::align_val_t) noexcept { std::free(memory); }
void operator delete(void *memory, std::size_t, std::align_val_t) noexcept { std::free(memory); }
void operator delete[](void *memory, std::size_t, std::align_val_t) noexcept
{
	std::free(memory);
}

namespace gazed::hal {
namespace {

namespace fs = std::filesystem;

class AllocationCounter {
public:
	AllocationCounter()
	{
		g_allocations = 0;
		g_counting = true;
	}
	~AllocationCounter() { g_counting = false; }
	std::uint64_t count() const { return g_allocations.load(); }
};

// A temporary folder under /tmp, removed with everything in it.
class TempDir {
public:
	TempDir()
	{
		char pattern[] = "/tmp/gazed_test_replay_XXXXXX";
		const char *made = ::mkdtemp(pattern);
		if (made)
			path_ = made;
	}
	~TempDir()
	{
		std::error_code code;
		if (!path_.empty())
			fs::remove_all(path_, code);
	}
	bool ok() const { return !path_.empty(); }
	std::string file(const std::string &name) const { return path_ + "/" + name; }
	const std::string &path() const { return path_; }

private:
	std::string path_;
};

std::int64_t monotonic_ns()
{
	struct timespec now;
	clock_gettime(CLOCK_MONOTONIC, &now);
	return static_cast<std::int64_t>(now.tv_sec) * 1000000000 + now.tv_nsec;
}

// Frame i of a synthetic sequence: a gradient that moves with i, so that
// every frame differs and a wrong order or stale buffer shows.
std::vector<std::uint8_t> synthetic_pixels(int width, int height, int index)
{
	std::vector<std::uint8_t> pixels(static_cast<std::size_t>(width) * height);
	for (int y = 0; y < height; y++)
		for (int x = 0; x < width; x++)
			pixels[static_cast<std::size_t>(y) * width + x] =
				static_cast<std::uint8_t>((x * 3 + y * 5 + index * 17) & 0xff);
	return pixels;
}

cv::Mat synthetic_bgr(int width, int height, int index)
{
	cv::Mat image(height, width, CV_8UC3);
	for (int y = 0; y < height; y++)
		for (int x = 0; x < width; x++)
			image.at<cv::Vec3b>(y, x) = cv::Vec3b(
				static_cast<std::uint8_t>((x * 4 + index * 20) & 0xff),
				static_cast<std::uint8_t>((y * 4 + index * 10) & 0xff),
				static_cast<std::uint8_t>(((x + y) * 2 + index * 30) & 0xff));
	return image;
}

std::vector<std::uint8_t> bytes_of(const cv::Mat &image)
{
	return std::vector<std::uint8_t>(image.data, image.data + image.total() * image.elemSize());
}

struct RecordedInput {
	std::vector<std::vector<std::uint8_t>> pixels;
	std::vector<std::string> texts;
	std::vector<std::int64_t> t_ns;
	std::vector<std::uint64_t> sequence;
	std::vector<std::uint64_t> dropped;
};

constexpr int kWidth = 64;
constexpr int kHeight = 48;

// Writes count frames with gaps in sequence and time (as a real camera with
// drops) and varied texts, including an empty one.
RecordedInput write_recording(const std::string &path, int count, double fps = 30.0,
			      std::int64_t period_ns = 33'333'333)
{
	RecordedInput input;
	RecordingWriter writer;
	std::string error;
	EXPECT_TRUE(writer.open(path, kWidth, kHeight, PixelFormat::Gray8, fps, error)) << error;
	std::uint64_t sequence = 7;
	std::uint64_t dropped = 0;
	std::int64_t t_ns = 1'000'000'000'123;
	for (int i = 0; i < count; i++) {
		if (i == 3) {
			sequence += 2;  // two frames lost before this one
			dropped += 2;
			t_ns += 2 * period_ns;
		}
		input.pixels.push_back(synthetic_pixels(kWidth, kHeight, i));
		input.texts.push_back(i == 1 ? std::string()
					     : "{\"frame\":" + std::to_string(i) +
						       ",\"é\":\"ü\"}");
		input.t_ns.push_back(t_ns);
		input.sequence.push_back(sequence);
		input.dropped.push_back(dropped);

		FrameView frame;
		frame.data = input.pixels.back().data();
		frame.bytes = input.pixels.back().size();
		frame.width = kWidth;
		frame.height = kHeight;
		frame.stride = kWidth;
		frame.t_ns = t_ns;
		frame.sequence = sequence;
		frame.dropped = dropped;
		EXPECT_TRUE(writer.write_frame(frame, input.texts.back(), error)) << error;
		sequence++;
		t_ns += period_ns;
	}
	EXPECT_TRUE(writer.close(error)) << error;
	return input;
}

std::size_t chunk_bytes(std::size_t text_bytes)
{
	return kRecordingChunkHeaderBytes + kWidth * kHeight + text_bytes +
	       kRecordingChunkTrailerBytes;
}

std::vector<char> read_whole(const std::string &path)
{
	std::ifstream in(path, std::ios::binary);
	return std::vector<char>(std::istreambuf_iterator<char>(in), {});
}

void write_whole(const std::string &path, const char *data, std::size_t size)
{
	std::ofstream out(path, std::ios::binary | std::ios::trunc);
	out.write(data, static_cast<std::streamsize>(size));
}

struct Delivered {
	std::vector<std::vector<std::uint8_t>> pixels;
	std::vector<std::int64_t> t_ns;
	std::vector<std::uint64_t> sequence;
	std::vector<std::uint64_t> dropped;
	std::vector<CaptureStatus> statuses;  // of every acquire() but the last
	std::string last_error;
	std::uint64_t skipped = 0;
};

// Runs a camera to EndOfStream (or max_frames delivered).
Delivered run_camera(Camera &camera, std::size_t max_frames = 100000)
{
	Delivered delivered;
	for (int guard = 0; guard < 100000 && delivered.pixels.size() < max_frames; guard++) {
		FrameView frame;
		CaptureStatus status = camera.acquire(frame, 1000);
		if (status == CaptureStatus::EndOfStream || status == CaptureStatus::Error) {
			delivered.last_error = camera.last_error();
			if (status == CaptureStatus::Error)
				ADD_FAILURE() << "acquire() failed: " << camera.last_error();
			break;
		}
		delivered.statuses.push_back(status);
		if (status != CaptureStatus::Ok) {
			delivered.last_error = camera.last_error();
			continue;
		}
		EXPECT_EQ(frame.format, PixelFormat::Gray8);
		EXPECT_EQ(frame.stride, frame.width);
		EXPECT_EQ(frame.bytes, static_cast<std::size_t>(frame.width) * frame.height);
		delivered.pixels.emplace_back(frame.data, frame.data + frame.bytes);
		delivered.t_ns.push_back(frame.t_ns);
		delivered.sequence.push_back(frame.sequence);
		delivered.dropped.push_back(frame.dropped);
		camera.release(frame);
	}
	delivered.skipped = camera.skipped_frames();
	return delivered;
}

std::unique_ptr<Camera> open_replay(const std::string &path, CameraConfig config = {})
{
	std::string error;
	std::unique_ptr<Camera> camera = create_camera("replay:" + path, error);
	EXPECT_TRUE(camera) << error;
	if (!camera)
		return nullptr;
	EXPECT_TRUE(camera->configure(config)) << camera->last_error();
	EXPECT_TRUE(camera->start()) << camera->last_error();
	return camera;
}

// The configure() error for path, or "" if it configured.
std::string configure_error(const std::string &path, CameraConfig config = {})
{
	std::string error;
	std::unique_ptr<Camera> camera = create_camera("replay:" + path, error);
	if (!camera)
		return "create_camera: " + error;
	if (camera->configure(config))
		return "";
	return camera->last_error();
}

/* ---- recording format ---------------------------------------------------- */

TEST(Crc32, MatchesTheStandardCheckValue)
{
	const char *check = "123456789";
	EXPECT_EQ(crc32({ reinterpret_cast<const std::uint8_t *>(check), 9 }), 0xcbf43926u);
	// Continuing over pieces equals one pass.
	std::uint32_t crc = crc32({ reinterpret_cast<const std::uint8_t *>(check), 4 });
	crc = crc32({ reinterpret_cast<const std::uint8_t *>(check) + 4, 5 }, crc);
	EXPECT_EQ(crc, 0xcbf43926u);
}

TEST(Recording, RoundTripIsByteIdentical)
{
	TempDir dir;
	ASSERT_TRUE(dir.ok());
	const std::string path = dir.file("round.gzrec");
	const RecordedInput input = write_recording(path, 6, 29.97);

	RecordingReader reader;
	std::string error;
	ASSERT_TRUE(reader.open(path, error)) << error;
	EXPECT_EQ(reader.header().width, kWidth);
	EXPECT_EQ(reader.header().height, kHeight);
	EXPECT_EQ(reader.header().format, PixelFormat::Gray8);
	EXPECT_EQ(reader.header().fps, 29.97);
	EXPECT_EQ(reader.header().version, kRecordingVersion);
	ASSERT_EQ(reader.frame_bytes(), static_cast<std::size_t>(kWidth * kHeight));

	std::vector<std::uint8_t> pixels(reader.frame_bytes());
	for (std::size_t i = 0; i < input.pixels.size(); i++) {
		RecordedFrame frame;
		ASSERT_EQ(reader.read_next(frame, pixels, error), RecordingStatus::Ok) << error;
		EXPECT_EQ(pixels, input.pixels[i]) << "frame " << i;
		EXPECT_EQ(std::string(frame.text), input.texts[i]);
		EXPECT_EQ(frame.t_ns, input.t_ns[i]);
		EXPECT_EQ(frame.sequence, input.sequence[i]);
		EXPECT_EQ(frame.dropped, input.dropped[i]);
		EXPECT_EQ(frame.frame_index, i);
	}
	RecordedFrame frame;
	EXPECT_EQ(reader.read_next(frame, pixels, error), RecordingStatus::EndOfStream);
	EXPECT_EQ(reader.read_next(frame, pixels, error), RecordingStatus::EndOfStream);

	// rewind() reads the same again.
	reader.rewind();
	ASSERT_EQ(reader.read_next(frame, pixels, error), RecordingStatus::Ok) << error;
	EXPECT_EQ(pixels, input.pixels[0]);
}

TEST(Recording, WriterPacksStridedFramesAndRejectsMismatches)
{
	TempDir dir;
	ASSERT_TRUE(dir.ok());
	const std::string path = dir.file("strided.gzrec");
	RecordingWriter writer;
	std::string error;
	ASSERT_TRUE(writer.open(path, 4, 2, PixelFormat::Gray8, 30.0, error)) << error;
	const std::uint8_t padded[] = { 1, 2, 3, 4, 99, 99, 5, 6, 7, 8, 99, 99 };
	FrameView frame;
	frame.data = padded;
	frame.bytes = sizeof(padded);
	frame.width = 4;
	frame.height = 2;
	frame.stride = 6;
	ASSERT_TRUE(writer.write_frame(frame, "", error)) << error;

	FrameView wrong = frame;
	wrong.width = 3;
	EXPECT_FALSE(writer.write_frame(wrong, "", error));
	EXPECT_NE(error.find(path), std::string::npos) << error;
	wrong = frame;
	wrong.format = PixelFormat::YUYV;
	EXPECT_FALSE(writer.write_frame(wrong, "", error));
	const std::string too_long(kRecordingMaxTextBytes + 1, 'x');
	EXPECT_FALSE(writer.write_frame(frame, too_long, error));
	ASSERT_TRUE(writer.close(error));

	EXPECT_FALSE(writer.open(dir.file("bgr.gzrec"), 4, 2, PixelFormat::BGR24, 30.0, error));
	EXPECT_NE(error.find("BGR24"), std::string::npos) << error;
	EXPECT_FALSE(writer.open(dir.file("no/such/dir.gzrec"), 4, 2, PixelFormat::Gray8, 30.0,
				 error));

	RecordingReader reader;
	ASSERT_TRUE(reader.open(path, error)) << error;
	std::vector<std::uint8_t> pixels(reader.frame_bytes());
	RecordedFrame read;
	ASSERT_EQ(reader.read_next(read, pixels, error), RecordingStatus::Ok) << error;
	EXPECT_EQ(pixels, (std::vector<std::uint8_t>{ 1, 2, 3, 4, 5, 6, 7, 8 }));
	// Only the three rejected frames were not written.
	EXPECT_EQ(reader.read_next(read, pixels, error), RecordingStatus::EndOfStream);
}

TEST(Recording, TruncatedFileDeliversEveryCompleteFrameThenSaysTruncated)
{
	TempDir dir;
	ASSERT_TRUE(dir.ok());
	const std::string path = dir.file("full.gzrec");
	const RecordedInput input = write_recording(path, 5);
	const std::vector<char> bytes = read_whole(path);

	// Chunk start offsets.
	std::vector<std::size_t> starts;
	std::size_t offset = kRecordingFileHeaderBytes;
	for (const std::string &text : input.texts) {
		starts.push_back(offset);
		offset += chunk_bytes(text.size());
	}
	ASSERT_EQ(offset, bytes.size());

	// Cut inside the header, the pixels, the text and the CRC of chunk 3,
	// and one byte into chunk 4.
	const std::size_t third = starts[3];
	const std::size_t cuts[] = {
		third + 1,
		third + kRecordingChunkHeaderBytes - 1,
		third + kRecordingChunkHeaderBytes + 100,
		third + kRecordingChunkHeaderBytes + kWidth * kHeight + 2,
		starts[4] - 1,
		starts[4] + 1,
	};
	for (std::size_t cut : cuts) {
		SCOPED_TRACE("cut at " + std::to_string(cut));
		const std::string cut_path = dir.file("cut.gzrec");
		write_whole(cut_path, bytes.data(), cut);
		const std::size_t complete = cut > starts[4] ? 4 : 3;

		RecordingReader reader;
		std::string error;
		ASSERT_TRUE(reader.open(cut_path, error)) << error;
		std::vector<std::uint8_t> pixels(reader.frame_bytes());
		RecordedFrame frame;
		for (std::size_t i = 0; i < complete; i++) {
			ASSERT_EQ(reader.read_next(frame, pixels, error), RecordingStatus::Ok)
				<< error;
			EXPECT_EQ(pixels, input.pixels[i]);
			EXPECT_EQ(std::string(frame.text), input.texts[i]);
		}
		ASSERT_EQ(reader.read_next(frame, pixels, error), RecordingStatus::Truncated);
		EXPECT_NE(error.find(cut_path), std::string::npos) << error;
		EXPECT_NE(error.find("frame " + std::to_string(complete)), std::string::npos)
			<< error;
		EXPECT_NE(error.find("byte offset " + std::to_string(starts[complete])),
			  std::string::npos)
			<< error;
		EXPECT_NE(error.find("truncated"), std::string::npos) << error;
		EXPECT_EQ(reader.read_next(frame, pixels, error), RecordingStatus::EndOfStream);
	}

	// A file cut inside its header is refused at open().
	write_whole(dir.file("stub.gzrec"), bytes.data(), 20);
	RecordingReader reader;
	std::string error;
	EXPECT_FALSE(reader.open(dir.file("stub.gzrec"), error));
	EXPECT_NE(error.find("truncated file header"), std::string::npos) << error;
}

TEST(Recording, FlippedPayloadByteIsCorruptAndTheNextFramesStillRead)
{
	TempDir dir;
	ASSERT_TRUE(dir.ok());
	const std::string path = dir.file("flip.gzrec");
	const RecordedInput input = write_recording(path, 5);
	std::vector<char> bytes = read_whole(path);
	std::size_t chunk2 = kRecordingFileHeaderBytes;
	for (int i = 0; i < 2; i++)
		chunk2 += chunk_bytes(input.texts[static_cast<std::size_t>(i)].size());
	bytes[chunk2 + kRecordingChunkHeaderBytes + 500] ^= 0x10;
	write_whole(path, bytes.data(), bytes.size());

	RecordingReader reader;
	std::string error;
	ASSERT_TRUE(reader.open(path, error)) << error;
	std::vector<std::uint8_t> pixels(reader.frame_bytes());
	RecordedFrame frame;
	for (int i = 0; i < 5; i++) {
		RecordingStatus status = reader.read_next(frame, pixels, error);
		if (i == 2) {
			EXPECT_EQ(status, RecordingStatus::Corrupt);
			EXPECT_NE(error.find("frame 2"), std::string::npos) << error;
			EXPECT_NE(error.find("byte offset " + std::to_string(chunk2)),
				  std::string::npos)
				<< error;
			EXPECT_NE(error.find("CRC"), std::string::npos) << error;
			continue;
		}
		ASSERT_EQ(status, RecordingStatus::Ok) << "frame " << i << ": " << error;
		EXPECT_EQ(pixels, input.pixels[static_cast<std::size_t>(i)]);
		EXPECT_EQ(frame.sequence, input.sequence[static_cast<std::size_t>(i)]);
	}
	EXPECT_EQ(reader.read_next(frame, pixels, error), RecordingStatus::EndOfStream);
}

TEST(Recording, FlippedHeaderByteResynchronisesAtTheNextChunk)
{
	TempDir dir;
	ASSERT_TRUE(dir.ok());
	const std::string path = dir.file("flip_header.gzrec");
	const RecordedInput input = write_recording(path, 4);
	std::vector<char> bytes = read_whole(path);
	const std::size_t chunk1 = kRecordingFileHeaderBytes + chunk_bytes(input.texts[0].size());
	bytes[chunk1 + 29] ^= 0x01;  // the pixel size field
	write_whole(path, bytes.data(), bytes.size());

	RecordingReader reader;
	std::string error;
	ASSERT_TRUE(reader.open(path, error)) << error;
	std::vector<std::uint8_t> pixels(reader.frame_bytes());
	RecordedFrame frame;
	ASSERT_EQ(reader.read_next(frame, pixels, error), RecordingStatus::Ok) << error;
	ASSERT_EQ(reader.read_next(frame, pixels, error), RecordingStatus::Corrupt);
	EXPECT_NE(error.find("frame 1"), std::string::npos) << error;
	EXPECT_NE(error.find("resynchronised"), std::string::npos) << error;
	for (std::size_t i = 2; i < 4; i++) {
		ASSERT_EQ(reader.read_next(frame, pixels, error), RecordingStatus::Ok) << error;
		EXPECT_EQ(pixels, input.pixels[i]);
		EXPECT_EQ(frame.sequence, input.sequence[i]);
	}
	EXPECT_EQ(reader.read_next(frame, pixels, error), RecordingStatus::EndOfStream);
}

TEST(Recording, OpenRejectsWhatIsNotARecording)
{
	TempDir dir;
	ASSERT_TRUE(dir.ok());
	RecordingReader reader;
	std::string error;
	EXPECT_FALSE(reader.open(dir.file("missing.gzrec"), error));
	EXPECT_NE(error.find("missing.gzrec"), std::string::npos) << error;

	const std::string text = std::string(64, 'a');
	write_whole(dir.file("text.gzrec"), text.data(), text.size());
	EXPECT_FALSE(reader.open(dir.file("text.gzrec"), error));
	EXPECT_NE(error.find("GAZEDREC"), std::string::npos) << error;

	write_recording(dir.file("header.gzrec"), 1);
	std::vector<char> bytes = read_whole(dir.file("header.gzrec"));
	bytes[16] ^= 0x01;  // width
	write_whole(dir.file("header.gzrec"), bytes.data(), bytes.size());
	EXPECT_FALSE(reader.open(dir.file("header.gzrec"), error));
	EXPECT_NE(error.find("CRC"), std::string::npos) << error;
}

TEST(Recording, NoAllocationPerFrame)
{
	// The counter sees allocations at all.
	{
		AllocationCounter counter;
		std::string probe(200, 'p');
		volatile char sink = probe[100];
		(void)sink;
		EXPECT_GE(counter.count(), 1u);
	}

	TempDir dir;
	ASSERT_TRUE(dir.ok());
	const std::string path = dir.file("alloc.gzrec");
	std::vector<std::uint8_t> pixels = synthetic_pixels(kWidth, kHeight, 0);
	const std::string text(300, 't');
	RecordingWriter writer;
	std::string error;
	ASSERT_TRUE(writer.open(path, kWidth, kHeight, PixelFormat::Gray8, 30.0, error));
	FrameView frame;
	frame.data = pixels.data();
	frame.bytes = pixels.size();
	frame.width = kWidth;
	frame.height = kHeight;
	frame.stride = kWidth;

	constexpr int kFrames = 50;
	int written = 0;
	std::uint64_t write_allocations = 0;
	{
		AllocationCounter counter;
		for (int i = 0; i < kFrames; i++) {
			frame.sequence = static_cast<std::uint64_t>(i);
			written += writer.write_frame(frame, text, error) ? 1 : 0;
		}
		write_allocations = counter.count();
	}
	EXPECT_EQ(written, kFrames) << error;
	EXPECT_EQ(write_allocations, 0u);
	ASSERT_TRUE(writer.close(error));

	RecordingReader reader;
	ASSERT_TRUE(reader.open(path, error)) << error;
	std::vector<std::uint8_t> read_pixels(reader.frame_bytes());
	RecordedFrame read;
	int read_ok = 0;
	std::uint64_t read_allocations = 0;
	{
		AllocationCounter counter;
		for (int i = 0; i < kFrames; i++)
			read_ok += reader.read_next(read, read_pixels, error) ==
				   RecordingStatus::Ok;
		RecordingStatus end = reader.read_next(read, read_pixels, error);
		read_allocations = counter.count();
		EXPECT_EQ(end, RecordingStatus::EndOfStream);
	}
	EXPECT_EQ(read_ok, kFrames) << error;
	EXPECT_EQ(read_allocations, 0u);

	// The replay camera's per-frame path over a recording is as clean.
	CameraConfig config;
	auto camera = open_replay(path, config);
	ASSERT_TRUE(camera);
	int delivered = 0;
	std::uint64_t camera_allocations = 0;
	{
		AllocationCounter counter;
		for (int i = 0; i < kFrames; i++) {
			FrameView out;
			if (camera->acquire(out, 0) == CaptureStatus::Ok) {
				delivered++;
				camera->release(out);
			}
		}
		camera_allocations = counter.count();
	}
	EXPECT_EQ(delivered, kFrames) << camera->last_error();
	EXPECT_EQ(camera_allocations, 0u);
}

/* ---- replay camera --------------------------------------------------------- */

TEST(ReplayCamera, RecordingSourceDeliversTheStoredFrames)
{
	TempDir dir;
	ASSERT_TRUE(dir.ok());
	const std::string path = dir.file("camera.gzrec");
	const RecordedInput input = write_recording(path, 6, 25.0);

	auto camera = open_replay(path);
	ASSERT_TRUE(camera);
	EXPECT_EQ(camera->width(), kWidth);
	EXPECT_EQ(camera->height(), kHeight);
	EXPECT_EQ(camera->frame_rate(), 25.0);
	EXPECT_NE(camera->describe().find("recording"), std::string::npos) << camera->describe();
	const Delivered delivered = run_camera(*camera);
	EXPECT_EQ(delivered.pixels, input.pixels);
	EXPECT_EQ(delivered.t_ns, input.t_ns);
	EXPECT_EQ(delivered.sequence, input.sequence);
	EXPECT_EQ(delivered.dropped, input.dropped);
	EXPECT_EQ(delivered.skipped, 0u);
}

TEST(ReplayCamera, CorruptAndTruncatedRecordingChunksAreSkipped)
{
	TempDir dir;
	ASSERT_TRUE(dir.ok());
	const std::string path = dir.file("damaged.gzrec");
	const RecordedInput input = write_recording(path, 5);
	std::vector<char> bytes = read_whole(path);
	std::size_t chunk1 = kRecordingFileHeaderBytes + chunk_bytes(input.texts[0].size());
	bytes[chunk1 + kRecordingChunkHeaderBytes + 7] ^= 0x80;
	// Cut the last chunk short.
	bytes.resize(bytes.size() - 10);
	write_whole(path, bytes.data(), bytes.size());

	auto camera = open_replay(path);
	ASSERT_TRUE(camera);
	const Delivered delivered = run_camera(*camera);
	ASSERT_EQ(delivered.pixels.size(), 3u);
	EXPECT_EQ(delivered.pixels[0], input.pixels[0]);
	EXPECT_EQ(delivered.pixels[1], input.pixels[2]);
	EXPECT_EQ(delivered.pixels[2], input.pixels[3]);
	EXPECT_EQ(delivered.skipped, 2u);
	ASSERT_EQ(delivered.statuses.size(), 5u);
	EXPECT_EQ(delivered.statuses[1], CaptureStatus::Skipped);
	EXPECT_EQ(delivered.statuses[4], CaptureStatus::Skipped);
	EXPECT_NE(delivered.last_error.find("truncated"), std::string::npos)
		<< delivered.last_error;
	EXPECT_NE(delivered.last_error.find("frame 4"), std::string::npos) << delivered.last_error;
}

TEST(ReplayCamera, VideoFile)
{
	TempDir dir;
	ASSERT_TRUE(dir.ok());
	const std::string path = dir.file("clip.avi");
	constexpr int kFrames = 12;
	constexpr double kFps = 15.0;
	{
		cv::VideoWriter writer(path, cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), kFps,
				       cv::Size(80, 60));
		ASSERT_TRUE(writer.isOpened());
		for (int i = 0; i < kFrames; i++)
			writer.write(synthetic_bgr(80, 60, i));
	}

	auto camera = open_replay(path);
	ASSERT_TRUE(camera);
	EXPECT_EQ(camera->width(), 80);
	EXPECT_EQ(camera->height(), 60);
	EXPECT_DOUBLE_EQ(camera->frame_rate(), kFps);
	const Delivered delivered = run_camera(*camera);
	ASSERT_EQ(delivered.pixels.size(), static_cast<std::size_t>(kFrames));
	for (std::size_t i = 0; i < delivered.pixels.size(); i++) {
		EXPECT_EQ(delivered.t_ns[i], std::llround(static_cast<double>(i) * 1e9 / kFps));
		EXPECT_EQ(delivered.sequence[i], i);
	}
	// Frames differ as the written ones do (MJPG is lossy: no exact match),
	// and each is close to the grey of its source frame.
	EXPECT_NE(delivered.pixels[0], delivered.pixels[1]);
	for (std::size_t i = 0; i < delivered.pixels.size(); i += 5) {
		cv::Mat expected;
		cv::cvtColor(synthetic_bgr(80, 60, static_cast<int>(i)), expected,
			     cv::COLOR_BGR2GRAY);
		cv::Mat got(60, 80, CV_8UC1,
			    const_cast<std::uint8_t *>(delivered.pixels[i].data()));
		EXPECT_LT(cv::norm(expected, got, cv::NORM_L1) / (80 * 60), 6.0) << "frame " << i;
	}

	// A requested rate the file does not have is refused.
	CameraConfig config;
	config.fps = 60.0;
	EXPECT_NE(configure_error(path, config).find("fps"), std::string::npos);
}

TEST(ReplayCamera, Mp4Video)
{
	TempDir dir;
	ASSERT_TRUE(dir.ok());
	const std::string path = dir.file("clip.mp4");
	{
		cv::VideoWriter writer(path, cv::VideoWriter::fourcc('m', 'p', '4', 'v'), 25.0,
				       cv::Size(64, 48));
		if (!writer.isOpened())
			GTEST_SKIP() << "this OpenCV cannot write mp4v";
		for (int i = 0; i < 10; i++)
			writer.write(synthetic_bgr(64, 48, i));
	}
	auto camera = open_replay(path);
	ASSERT_TRUE(camera);
	EXPECT_DOUBLE_EQ(camera->frame_rate(), 25.0);
	const Delivered delivered = run_camera(*camera);
	ASSERT_EQ(delivered.pixels.size(), 10u);
	EXPECT_EQ(delivered.t_ns.back(), 9 * 40'000'000);
}

TEST(ReplayCamera, SingleImageIsConvertedWithStandardLuma)
{
	TempDir dir;
	ASSERT_TRUE(dir.ok());
	const std::string path = dir.file("face.png");
	const cv::Mat image = synthetic_bgr(40, 30, 3);
	ASSERT_TRUE(cv::imwrite(path, image));
	cv::Mat expected;
	cv::cvtColor(image, expected, cv::COLOR_BGR2GRAY);

	auto camera = open_replay(path);
	ASSERT_TRUE(camera);
	const Delivered delivered = run_camera(*camera);
	ASSERT_EQ(delivered.pixels.size(), 1u);
	EXPECT_EQ(delivered.pixels[0], bytes_of(expected));
	EXPECT_EQ(delivered.t_ns[0], 0);
}

TEST(ReplayCamera, ResizesToTheRequestedSize)
{
	TempDir dir;
	ASSERT_TRUE(dir.ok());
	const std::string path = dir.file("big.png");
	ASSERT_TRUE(cv::imwrite(path, synthetic_bgr(80, 60, 1)));
	CameraConfig config;
	config.width = 40;
	config.height = 30;
	auto camera = open_replay(path, config);
	ASSERT_TRUE(camera);
	EXPECT_EQ(camera->width(), 40);
	EXPECT_EQ(camera->height(), 30);
	const Delivered delivered = run_camera(*camera);
	ASSERT_EQ(delivered.pixels.size(), 1u);
	EXPECT_EQ(delivered.pixels[0].size(), 40u * 30u);

	config.height = 0;
	EXPECT_NE(configure_error(path, config).find("both"), std::string::npos);
}

TEST(ReplayCamera, FolderInNameOrderWithACorruptImageSkipped)
{
	TempDir dir;
	ASSERT_TRUE(dir.ok());
	// Written out of order; b_02 is garbage with an image name; notes.txt is
	// not an image and is ignored.
	const char *names[] = { "c_03.png", "a_01.png", "d_04.bmp", "b_02.png" };
	for (const char *name : names) {
		if (std::string(name) == "b_02.png") {
			const std::string junk = "not a png at all";
			write_whole(dir.file(name), junk.data(), junk.size());
			continue;
		}
		const int index = name[3] - '0';
		ASSERT_TRUE(cv::imwrite(dir.file(name), synthetic_bgr(32, 24, index)));
	}
	const std::string notes = "hello";
	write_whole(dir.file("notes.txt"), notes.data(), notes.size());

	CameraConfig config;
	config.fps = 10.0;
	auto camera = open_replay(dir.path(), config);
	ASSERT_TRUE(camera);
	const Delivered delivered = run_camera(*camera);
	ASSERT_EQ(delivered.statuses.size(), 4u);
	EXPECT_EQ(delivered.statuses[1], CaptureStatus::Skipped);
	EXPECT_EQ(delivered.skipped, 1u);
	EXPECT_EQ(camera->skipped_frames(), 1u);
	ASSERT_EQ(delivered.pixels.size(), 3u);
	const int expected_index[] = { 1, 3, 4 };
	for (std::size_t i = 0; i < 3; i++) {
		cv::Mat expected;
		cv::cvtColor(synthetic_bgr(32, 24, expected_index[i]), expected,
			     cv::COLOR_BGR2GRAY);
		EXPECT_EQ(delivered.pixels[i], bytes_of(expected))
			<< "frame " << i;
	}
	// The unreadable frame keeps its number and time: a gap, counted as dropped.
	EXPECT_EQ(delivered.sequence, (std::vector<std::uint64_t>{ 0, 2, 3 }));
	EXPECT_EQ(delivered.t_ns, (std::vector<std::int64_t>{ 0, 200'000'000, 300'000'000 }));
	EXPECT_EQ(delivered.dropped, (std::vector<std::uint64_t>{ 0, 1, 1 }));

	// The Skipped message names the file and the frame.
	std::string error;
	auto again = create_camera("replay:" + dir.path(), error);
	ASSERT_TRUE(again);
	ASSERT_TRUE(again->configure({}));
	ASSERT_TRUE(again->start());
	FrameView frame;
	ASSERT_EQ(again->acquire(frame, 0), CaptureStatus::Ok);
	again->release(frame);
	ASSERT_EQ(again->acquire(frame, 0), CaptureStatus::Skipped);
	EXPECT_NE(again->last_error().find("b_02.png"), std::string::npos) << again->last_error();
	EXPECT_NE(again->last_error().find("frame 1"), std::string::npos) << again->last_error();
}

TEST(ReplayCamera, Glob)
{
	TempDir dir;
	ASSERT_TRUE(dir.ok());
	for (int i = 0; i < 3; i++)
		ASSERT_TRUE(cv::imwrite(dir.file("frame_" + std::to_string(i) + ".png"),
					synthetic_bgr(16, 16, i)));
	ASSERT_TRUE(cv::imwrite(dir.file("other.png"), synthetic_bgr(16, 16, 9)));
	ASSERT_TRUE(cv::imwrite(dir.file("frame_9.jpg"), synthetic_bgr(16, 16, 9)));

	auto camera = open_replay(dir.file("frame_*.png"));
	ASSERT_TRUE(camera);
	const Delivered delivered = run_camera(*camera);
	ASSERT_EQ(delivered.pixels.size(), 3u);
	for (std::size_t i = 0; i < 3; i++) {
		cv::Mat expected;
		cv::cvtColor(synthetic_bgr(16, 16, static_cast<int>(i)), expected,
			     cv::COLOR_BGR2GRAY);
		EXPECT_EQ(delivered.pixels[i], bytes_of(expected));
	}
	EXPECT_EQ(delivered.t_ns[1], std::llround(1e9 / 30.0));
}

TEST(ReplayCamera, BadSourcesFailConfigureNamingThePath)
{
	TempDir dir;
	ASSERT_TRUE(dir.ok());
	const std::string missing = dir.file("nothing_here.mp4");
	std::string error = configure_error(missing);
	EXPECT_NE(error.find(missing), std::string::npos) << error;
	EXPECT_NE(error.find("no such"), std::string::npos) << error;

	fs::create_directory(dir.file("empty"));
	error = configure_error(dir.file("empty"));
	EXPECT_NE(error.find(dir.file("empty")), std::string::npos) << error;
	EXPECT_NE(error.find("no image"), std::string::npos) << error;

	const std::string text_file = dir.file("readme.txt");
	const std::string text = "this is not a video\n";
	write_whole(text_file, text.data(), text.size());
	error = configure_error(text_file);
	EXPECT_NE(error.find(text_file), std::string::npos) << error;

	const std::string fake_image = dir.file("fake.jpg");
	write_whole(fake_image, text.data(), text.size());
	error = configure_error(fake_image);
	EXPECT_NE(error.find(fake_image), std::string::npos) << error;
	EXPECT_NE(error.find("decode"), std::string::npos) << error;

	error = configure_error(dir.file("*.png"));
	EXPECT_NE(error.find(dir.file("*.png")), std::string::npos) << error;
	EXPECT_NE(error.find("matches no"), std::string::npos) << error;

	CameraConfig config;
	config.buffer_count = 0;
	EXPECT_NE(configure_error(text_file, config).find("buffer_count"), std::string::npos);

	// acquire() before start() is an error, not a crash.
	auto camera = create_camera("replay:" + text_file, error);
	ASSERT_TRUE(camera);
	FrameView frame;
	EXPECT_EQ(camera->acquire(frame, 0), CaptureStatus::Error);
	EXPECT_FALSE(camera->start());
}

TEST(ReplayCamera, LoopKeepsTimestampsAndSequenceIncreasing)
{
	TempDir dir;
	ASSERT_TRUE(dir.ok());
	const std::string path = dir.file("loop.gzrec");
	const RecordedInput input = write_recording(path, 4);
	CameraConfig config;
	config.loop = true;
	auto camera = open_replay(path, config);
	ASSERT_TRUE(camera);
	const Delivered delivered = run_camera(*camera, 10);
	ASSERT_EQ(delivered.pixels.size(), 10u);
	for (std::size_t i = 1; i < delivered.t_ns.size(); i++) {
		EXPECT_GT(delivered.t_ns[i], delivered.t_ns[i - 1]) << i;
		EXPECT_GT(delivered.sequence[i], delivered.sequence[i - 1]) << i;
		EXPECT_GE(delivered.dropped[i], delivered.dropped[i - 1]) << i;
		EXPECT_EQ(delivered.pixels[i], input.pixels[i % 4]) << i;
	}
	// The second pass continues one frame period after the first pass.
	EXPECT_EQ(delivered.t_ns[4], input.t_ns[3] + std::llround(1e9 / 30.0));
	EXPECT_EQ(delivered.sequence[4], input.sequence[3] + 1);

	// Images loop too, numbered on from the first pass.
	ASSERT_TRUE(cv::imwrite(dir.file("one.png"), synthetic_bgr(8, 8, 0)));
	ASSERT_TRUE(cv::imwrite(dir.file("two.png"), synthetic_bgr(8, 8, 1)));
	auto images = open_replay(dir.file("*.png"), config);
	ASSERT_TRUE(images);
	const Delivered looped = run_camera(*images, 5);
	EXPECT_EQ(looped.sequence, (std::vector<std::uint64_t>{ 0, 1, 2, 3, 4 }));
	EXPECT_EQ(looped.t_ns[4], std::llround(4 * 1e9 / 30.0));
	EXPECT_EQ(looped.pixels[2], looped.pixels[0]);
}

TEST(ReplayCamera, RealtimePacesAtTheFileRate)
{
	TempDir dir;
	ASSERT_TRUE(dir.ok());
	const std::string path = dir.file("paced.gzrec");
	write_recording(path, 6, 30.0);  // 5 periods + one 2-frame gap = 7 periods
	CameraConfig config;
	config.realtime = true;
	auto camera = open_replay(path, config);
	ASSERT_TRUE(camera);
	const std::int64_t begin = monotonic_ns();
	const Delivered delivered = run_camera(*camera);
	const std::int64_t elapsed = monotonic_ns() - begin;
	ASSERT_EQ(delivered.pixels.size(), 6u);
	const std::int64_t media_span = delivered.t_ns.back() - delivered.t_ns.front();
	EXPECT_EQ(media_span, 7 * 33'333'333);
	// Only a lower bound: a loaded machine may be slower, never faster.
	EXPECT_GE(elapsed, media_span - 2'000'000);

	// A frame not due within the timeout gives Timeout and comes next
	// (frames 400 ms apart: a scheduling stall cannot make it due early).
	const std::string slow_path = dir.file("slow.gzrec");
	write_recording(slow_path, 2, 2.5, 400'000'000);
	auto again = open_replay(slow_path, config);
	ASSERT_TRUE(again);
	FrameView frame;
	ASSERT_EQ(again->acquire(frame, 0), CaptureStatus::Ok);
	const std::int64_t first_t = frame.t_ns;
	const std::int64_t first_wall = monotonic_ns();
	again->release(frame);
	EXPECT_EQ(again->acquire(frame, 10), CaptureStatus::Timeout);
	ASSERT_EQ(again->acquire(frame, 5000), CaptureStatus::Ok);
	EXPECT_EQ(frame.t_ns - first_t, 400'000'000);
	EXPECT_GE(monotonic_ns() - first_wall, 390'000'000);
	again->release(frame);
	EXPECT_EQ(again->acquire(frame, 0), CaptureStatus::EndOfStream);

	// Not realtime: no pacing (loose: well under the media span).
	auto fast = open_replay(path);
	ASSERT_TRUE(fast);
	const std::int64_t fast_begin = monotonic_ns();
	run_camera(*fast);
	EXPECT_LT(monotonic_ns() - fast_begin, 10 * media_span);
}

TEST(ReplayCamera, RunsAreDeterministic)
{
	TempDir dir;
	ASSERT_TRUE(dir.ok());
	const std::string video = dir.file("clip.avi");
	{
		cv::VideoWriter writer(video, cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), 30.0,
				       cv::Size(48, 32));
		ASSERT_TRUE(writer.isOpened());
		for (int i = 0; i < 8; i++)
			writer.write(synthetic_bgr(48, 32, i));
	}
	for (int i = 0; i < 3; i++)
		ASSERT_TRUE(cv::imwrite(dir.file("img_" + std::to_string(i) + ".jpg"),
					synthetic_bgr(48, 32, i)));
	write_recording(dir.file("rec.gzrec"), 5);

	CameraConfig config;
	config.width = 40;  // through the resize path too
	config.height = 30;
	for (const std::string &source : { video, dir.file("img_*.jpg"), dir.file("rec.gzrec") }) {
		SCOPED_TRACE(source);
		auto first = open_replay(source, config);
		auto second = open_replay(source, config);
		ASSERT_TRUE(first && second);
		const Delivered a = run_camera(*first);
		const Delivered b = run_camera(*second);
		EXPECT_FALSE(a.pixels.empty());
		EXPECT_EQ(a.pixels, b.pixels);
		EXPECT_EQ(a.t_ns, b.t_ns);
		EXPECT_EQ(a.sequence, b.sequence);

		// stop() and start() again replays the same from the beginning.
		first->stop();
		ASSERT_TRUE(first->start());
		const Delivered c = run_camera(*first);
		EXPECT_EQ(a.pixels, c.pixels);
		EXPECT_EQ(a.t_ns, c.t_ns);
	}
}

TEST(ReplayCamera, PoolBuffersAreHeldUntilReleased)
{
	TempDir dir;
	ASSERT_TRUE(dir.ok());
	const std::string path = dir.file("pool.gzrec");
	const RecordedInput input = write_recording(path, 5);
	CameraConfig config;
	config.buffer_count = 2;
	auto camera = open_replay(path, config);
	ASSERT_TRUE(camera);
	FrameView first, second, third;
	ASSERT_EQ(camera->acquire(first, 0), CaptureStatus::Ok);
	ASSERT_EQ(camera->acquire(second, 0), CaptureStatus::Ok);
	EXPECT_NE(first.buffer_index, second.buffer_index);
	EXPECT_NE(first.data, second.data);
	// Both buffers held: no frame, and the held ones are left intact.
	EXPECT_EQ(camera->acquire(third, 5), CaptureStatus::Timeout);
	EXPECT_TRUE(std::equal(input.pixels[0].begin(), input.pixels[0].end(), first.data));
	camera->release(first);
	ASSERT_EQ(camera->acquire(third, 0), CaptureStatus::Ok);
	EXPECT_EQ(third.buffer_index, first.buffer_index);
	EXPECT_TRUE(std::equal(input.pixels[1].begin(), input.pixels[1].end(), second.data));
	EXPECT_TRUE(std::equal(input.pixels[2].begin(), input.pixels[2].end(), third.data));
}

TEST(CreateCamera, BadSpecsGiveClearErrors)
{
	std::string error;
	// A backend this build does not have.
	EXPECT_FALSE(create_camera("nosuch:/dev/video0", error));
	EXPECT_NE(error.find("nosuch:/dev/video0"), std::string::npos) << error;
	EXPECT_NE(error.find("replay:"), std::string::npos) << error;

	EXPECT_FALSE(create_camera("/tmp/clip.mp4", error));
	EXPECT_NE(error.find("/tmp/clip.mp4"), std::string::npos) << error;
	EXPECT_NE(error.find("replay:"), std::string::npos) << error;

	EXPECT_FALSE(create_camera("", error));
	EXPECT_FALSE(create_camera(":x", error));
	EXPECT_FALSE(create_camera("replay:", error));
	EXPECT_NE(error.find("path"), std::string::npos) << error;

	auto camera = create_camera("replay:/some/file.mp4", error);
	ASSERT_TRUE(camera);
	EXPECT_NE(camera->describe().find("/some/file.mp4"), std::string::npos);

	EXPECT_STREQ(pixel_format_name(PixelFormat::Gray8), "Gray8");
	EXPECT_STREQ(pixel_format_name(PixelFormat::NV12), "NV12");
}

TEST(BundledReplay, IsAPlayableFaceRecording)
{
	const std::string path = std::string(GAZED_BINARY_DIR) + "/replay/grace_hopper.gzrec";
	if (!fs::exists(path))
		GTEST_SKIP() << path << " not built (target gazed_bundled_replay)";
	auto camera = open_replay(path);
	ASSERT_TRUE(camera);
	EXPECT_EQ(camera->width(), 640);
	EXPECT_EQ(camera->height(), 480);
	EXPECT_EQ(camera->frame_rate(), 30.0);
	const Delivered delivered = run_camera(*camera);
	ASSERT_EQ(delivered.pixels.size(), 90u);
	EXPECT_EQ(delivered.skipped, 0u);
	for (std::size_t i = 0; i < delivered.t_ns.size(); i++)
		EXPECT_EQ(delivered.t_ns[i], std::llround(static_cast<double>(i) * 1e9 / 30.0));
	// The head moves: frames differ from each other.
	EXPECT_NE(delivered.pixels[0], delivered.pixels[45]);
}

} // namespace
} // namespace gazed::hal
