// gazed-make-sequence end to end: a short scenario on the Debian photo; the
// recording and its ground truth agree with each other and with the pixels.
// Skipped (77) when the photo, the dlib model or the tool is missing.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "hal/replay/recording.h"


namespace {

const char *kPhoto = "/usr/share/matplotlib/mpl-data/sample_data/grace_hopper.jpg";

// The number after "key": in a JSON line (the file is ours, flat enough).
bool json_number(const std::string &line, const std::string &key, std::size_t from, double &value,
		 std::size_t *at = nullptr)
{
	std::size_t p = line.find("\"" + key + "\":", from);
	if (p == std::string::npos)
		return false;
	p += key.size() + 3;
	while (p < line.size() && (line[p] == '[' || line[p] == ' '))
		p++;
	value = std::strtod(line.c_str() + p, nullptr);
	if (at)
		*at = p;
	return true;
}

// The 68 points of "landmarks_px" in a truth line.
bool json_landmarks(const std::string &line, std::vector<std::array<double, 2>> &points)
{
	std::size_t p = line.find("\"landmarks_px\":[");
	if (p == std::string::npos)
		return false;
	const char *s = line.c_str() + p + 16;
	points.clear();
	for (int i = 0; i < 68; i++) {
		while (*s == '[' || *s == ',')
			s++;
		char *end = nullptr;
		const double x = std::strtod(s, &end);
		if (end == s || *end != ',')
			return false;
		s = end + 1;
		const double y = std::strtod(s, &end);
		if (end == s)
			return false;
		s = end + 1;
		points.push_back({x, y});
	}
	return true;
}

// gazed-make-sequence's path; the test is skipped (exit 77) when the photo,
// the dlib model or the tool is missing.
std::string sequence_tool_or_skip()
{
	const std::string tool = std::string(GAZED_BINARY_DIR) + "/tools/gazed-make-sequence";
	if (!std::filesystem::exists(kPhoto) || !std::filesystem::exists(tool) ||
	    !std::filesystem::exists(GAZED_DLIB_LANDMARK_MODEL)) {
		std::printf("skipped: %s, the dlib model or %s missing\n", kPhoto, tool.c_str());
		std::exit(77);
	}
	return tool;
}

} // namespace

TEST(EyeSynthSequence, TruthMatchesRecording)
{
	const std::string tool = sequence_tool_or_skip();
	const std::string dir = std::string(GAZED_BINARY_DIR) + "/test_eyesynth_sequence";
	std::filesystem::create_directories(dir);
	const std::string out = dir + "/seq.gzrec", truth = dir + "/seq.truth.jsonl";
	// A cross build runs the tool through the same emulator as this test.
	const std::string cmd = std::string(GAZED_TOOL_EMULATOR) + tool + " --photo " + kPhoto + " --out " + out + " --truth " + truth +
				" --size 640 480 --fps 30 --seed 3 --scenario 'fixate x=0 y=0 z=0 dur=0.5; "
				"blink dur=0.2; saccade x=120 y=0 z=0; fixate dur=0.3; wink left dur=0.5; "
				"lost dur=0.2' > " + dir + "/log.txt 2>&1";
	ASSERT_EQ(std::system(cmd.c_str()), 0) << cmd;

	std::ifstream in(truth);
	std::vector<std::string> lines;
	for (std::string l; std::getline(in, l);)
		lines.push_back(l);
	ASSERT_GT(lines.size(), 2u);
	EXPECT_NE(lines[0].find("\"header\":true"), std::string::npos);
	double focal = 0;
	ASSERT_TRUE(json_number(lines[0], "focal_px", 0, focal));
	EXPECT_GT(focal, 100);

	gazed::hal::RecordingReader reader;
	std::string error;
	ASSERT_TRUE(reader.open(out, error)) << error;
	const int w = reader.header().width, h = reader.header().height;
	ASSERT_EQ(w, 640);
	ASSERT_EQ(h, 480);
	std::vector<std::uint8_t> pixels(reader.frame_bytes());
	gazed::hal::RecordedFrame frame;
	std::size_t n = 0;
	int checked_open = 0, shut_blink = 0, shut_wink = 0, lost = 0;
	while (reader.read_next(frame, pixels, error) == gazed::hal::RecordingStatus::Ok) {
		ASSERT_LT(n + 1, lines.size());
		const std::string &line = lines[n + 1];
		double fno = -1, t_ns = -1;
		ASSERT_TRUE(json_number(line, "frame", 0, fno));
		ASSERT_TRUE(json_number(line, "t_ns", 0, t_ns));
		EXPECT_EQ(static_cast<std::size_t>(fno), n);
		EXPECT_NEAR(t_ns, static_cast<double>(frame.t_ns), 1.0);
		if (line.find("\"face\":false") != std::string::npos) {
			lost++;
			EXPECT_NE(line.find("face_lost"), std::string::npos);
			EXPECT_EQ(line.find("\"right\""), std::string::npos);
		} else {
			for (const char *eye : {"right", "left"}) {
				std::size_t at = line.find(std::string("\"") + eye + "\":{");
				ASSERT_NE(at, std::string::npos) << line;
				double px = 0, py = 0, openness = 1;
				std::size_t p = 0;
				ASSERT_TRUE(json_number(line, "pupil_px", at, px, &p));
				py = std::strtod(line.c_str() + line.find(',', p) + 1, nullptr);
				ASSERT_TRUE(json_number(line, "openness", at, openness));
				bool visible = line.find("\"pupil_visible\":true", at) < line.find("}", at);
				bool closed = line.find("\"closed\":true", at) < line.find("}", at);
				EXPECT_EQ(closed, openness < 0.2 || !visible);
				int xi = static_cast<int>(std::lround(px)), yi = static_cast<int>(std::lround(py));
				ASSERT_TRUE(xi > 2 && yi > 2 && xi < w - 3 && yi < h - 3);
				int darkest = 255;
				for (int dy = -1; dy <= 1; dy++)
					for (int dx = -1; dx <= 1; dx++)
						darkest = std::min<int>(darkest, pixels[(yi + dy) * w + xi + dx]);
				if (openness >= 0.99 && visible) {
					// The rendered pupil is dark where the truth says it is.
					EXPECT_LT(darkest, 80) << "frame " << n << " " << eye;
					checked_open++;
				}
				if (openness <= 0.0) {
					if (line.find("blink_ordinary") != std::string::npos)
						shut_blink++;
					if (line.find("wink_left") != std::string::npos) {
						EXPECT_EQ(std::string(eye), "left");
						shut_wink++;
					}
				}
			}
		}
		n++;
	}
	EXPECT_EQ(n + 1, lines.size());
	EXPECT_GT(checked_open, 20);
	EXPECT_GT(shut_blink, 0);
	EXPECT_GT(shut_wink, 3);
	EXPECT_GE(lost, 4);
}

// A head turn with the depth warp moves the nose against the face outline
// (parallax, which a 3D face fit takes yaw from), the plane warp hardly; the
// rendered pupils stay where the truth puts them while the head turns.
TEST(EyeSynthSequence, DepthWarpHasParallax)
{
	const std::string tool = sequence_tool_or_skip();
	const std::string dir = std::string(GAZED_BINARY_DIR) + "/test_eyesynth_sequence";
	std::filesystem::create_directories(dir);
	double shift[2] = {};
	for (int w = 0; w < 2; w++) {
		const std::string warp = w == 0 ? "depth" : "plane";
		const std::string out = dir + "/turn_" + warp + ".gzrec", truth = out + ".truth.jsonl";
		const std::string cmd = std::string(GAZED_TOOL_EMULATOR) + tool + " --photo " + kPhoto +
					" --out " + out + " --warp " + warp +
					" --seed 3 --scenario 'fixate x=0 y=0 z=0 dur=0.2; head yaw=15 dur=0.4; "
					"fixate dur=0.2' > " + dir + "/turn_log.txt 2>&1";
		ASSERT_EQ(std::system(cmd.c_str()), 0) << cmd;
		std::ifstream in(truth);
		std::vector<std::string> lines;
		for (std::string l; std::getline(in, l);)
			lines.push_back(l);
		ASSERT_EQ(lines.size(), 25u);
		EXPECT_NE(lines[0].find("\"warp\":\"" + warp + "\""), std::string::npos) << lines[0];
		std::vector<std::array<double, 2>> first, last;
		ASSERT_TRUE(json_landmarks(lines[1], first)) << lines[1];
		ASSERT_TRUE(json_landmarks(lines.back(), last)) << lines.back();
		// Nose tip (30) against the middle of the outline's cheek points (0, 16).
		auto nose = [](const std::vector<std::array<double, 2>> &p) {
			return p[30][0] - 0.5 * (p[0][0] + p[16][0]);
		};
		shift[w] = nose(last) - nose(first);

		gazed::hal::RecordingReader reader;
		std::string error;
		ASSERT_TRUE(reader.open(out, error)) << error;
		const int width = reader.header().width;
		std::vector<std::uint8_t> pixels(reader.frame_bytes());
		gazed::hal::RecordedFrame frame;
		std::size_t n = 0;
		int dark = 0, checked = 0;
		while (reader.read_next(frame, pixels, error) == gazed::hal::RecordingStatus::Ok) {
			const std::string &line = lines[++n];
			for (const char *eye : {"right", "left"}) {
				const std::size_t at = line.find(std::string("\"") + eye + "\":{");
				ASSERT_NE(at, std::string::npos) << line;
				double px = 0, py = 0;
				std::size_t p = 0;
				ASSERT_TRUE(json_number(line, "pupil_px", at, px, &p));
				py = std::strtod(line.c_str() + line.find(',', p) + 1, nullptr);
				const int xi = static_cast<int>(std::lround(px)), yi = static_cast<int>(std::lround(py));
				int darkest = 255;
				for (int dy = -1; dy <= 1; dy++)
					for (int dx = -1; dx <= 1; dx++)
						darkest = std::min<int>(darkest, pixels[(yi + dy) * width + xi + dx]);
				dark += darkest < 80;
				checked++;
			}
		}
		EXPECT_EQ(n + 1, lines.size());
		EXPECT_EQ(dark, checked) << warp;
	}
	std::printf("nose against the outline after a 15 deg yaw: depth warp %+.1f px, plane %+.1f px\n",
		    shift[0], shift[1]);
	// 15 deg turns the nose tip 32 mm in front of the eyes and the cheek
	// outline 48 mm behind them about 20 mm apart: ~20 px at this distance.
	EXPECT_GT(shift[0], 12.0);
	EXPECT_LT(std::fabs(shift[1]), 4.0);
}

// `lids_follow UPPER LOWER`: the lids ride on the eye's elevation. Looking
// into the camera (the photo's own gaze) they are the photo's; looking down
// at the middle of a screen below the camera (about 20 degrees), the upper lid
// comes down by UPPER and the lower lid by LOWER of the iris centre's travel,
// and the iris centre the fixed lids hide stays in the aperture.
TEST(EyeSynthSequence, LidsFollowTheGaze)
{
	const std::string tool = sequence_tool_or_skip();
	const std::string dir = std::string(GAZED_BINARY_DIR) + "/test_eyesynth_sequence";
	std::filesystem::create_directories(dir);
	struct Eye {
		bool visible = false;
		// upper/lower: the means of lids 1-2 and 4-5
		double pupil_y = 0, upper_y = 0, lower_y = 0;
	};
	// [follow][frame: first (at the camera), last (down)][eye]
	Eye eyes[2][2][2];
	for (int follow = 0; follow < 2; follow++) {
		const std::string out = dir + "/lids_" + std::to_string(follow) + ".gzrec";
		const std::string cmd = std::string(GAZED_TOOL_EMULATOR) + tool + " --photo " +
					kPhoto + " --out " + out + " --seed 3 --scenario '" +
					(follow ? "lids_follow 1.0 0.3; " : "") +
					"fixate x=0 y=0 z=0 dur=0.1; "
					"fixate x=0 y=165 z=0 dur=0.2' > " +
					dir + "/lids_log.txt 2>&1";
		ASSERT_EQ(std::system(cmd.c_str()), 0) << cmd;
		std::ifstream in(out + ".truth.jsonl");
		std::vector<std::string> lines;
		for (std::string l; std::getline(in, l);)
			lines.push_back(l);
		ASSERT_EQ(lines.size(), 10u);
		for (int f = 0; f < 2; f++) {
			const std::string &line = f == 0 ? lines[1] : lines.back();
			for (int e = 0; e < 2; e++) {
				const std::size_t at =
					line.find(e == 0 ? "\"right\":{" : "\"left\":{");
				ASSERT_NE(at, std::string::npos) << line;
				Eye &eye = eyes[follow][f][e];
				eye.visible = line.find("\"pupil_visible\":true", at) <
					      line.find("\"openness\"", at);
				double x = 0;
				std::size_t p = 0;
				ASSERT_TRUE(json_number(line, "pupil_px", at, x, &p));
				eye.pupil_y =
					std::strtod(line.c_str() + line.find(',', p) + 1, nullptr);
				std::size_t lids = line.find("\"lids_px\":[", at) + 11;
				double y[6];
				for (int k = 0; k < 6; k++) {
					lids = line.find(',', line.find('[', lids)) + 1;
					y[k] = std::strtod(line.c_str() + lids, nullptr);
				}
				eye.upper_y = 0.5 * (y[1] + y[2]);
				eye.lower_y = 0.5 * (y[4] + y[5]);
			}
		}
	}
	for (int e = 0; e < 2; e++) {
		const Eye &fixed_camera = eyes[0][0][e], &fixed_down = eyes[0][1][e];
		const Eye &follow_camera = eyes[1][0][e], &follow_down = eyes[1][1][e];
		EXPECT_TRUE(fixed_camera.visible && follow_camera.visible) << e;
		EXPECT_NEAR(follow_camera.upper_y, fixed_camera.upper_y, 0.01) << e;
		EXPECT_NEAR(follow_camera.lower_y, fixed_camera.lower_y, 0.01) << e;
		const double travel = follow_down.pupil_y - follow_camera.pupil_y;
		const double upper = follow_down.upper_y - fixed_down.upper_y,
			     lower = follow_down.lower_y - fixed_down.lower_y;
		std::printf("eye %d: iris centre down %.2f px; upper lid %+.2f px, lower lid %+.2f "
			    "px; iris centre visible: fixed lids %s, following %s\n",
			    e, travel, upper, lower, fixed_down.visible ? "yes" : "no",
			    follow_down.visible ? "yes" : "no");
		EXPECT_GT(travel, 2.0) << e;
		EXPECT_NEAR(upper, 1.0 * travel, 0.15 * travel) << e;
		EXPECT_NEAR(lower, 0.3 * travel, 0.15 * travel) << e;
		EXPECT_FALSE(fixed_down.visible) << e;
		EXPECT_TRUE(follow_down.visible) << e;
	}
}

// A bad lids_follow names itself and where it is.
TEST(EyeSynthSequence, BadLidsFollowIsNamed)
{
	const std::string tool = sequence_tool_or_skip();
	const std::string dir = std::string(GAZED_BINARY_DIR) + "/test_eyesynth_sequence";
	std::filesystem::create_directories(dir);
	const std::string log = dir + "/lids_bad_log.txt";
	const std::string cmd = std::string(GAZED_TOOL_EMULATOR) + tool + " --photo " + kPhoto +
				" --out " + dir + "/lids_bad.gzrec" +
				" --scenario 'lids_follow 2 0.3; fixate dur=0.1' > " + log + " 2>&1";
	EXPECT_NE(std::system(cmd.c_str()), 0);
	std::ifstream in(log);
	const std::string text((std::istreambuf_iterator<char>(in)),
			       std::istreambuf_iterator<char>());
	EXPECT_NE(text.find("lids_follow needs UPPER LOWER in 0..1.5"), std::string::npos) << text;
}
