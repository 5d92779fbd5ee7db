// The JSON Lines result format: parseable, complete, and allocation-free.
#include <cmath>
#include <cstring>
#include <string>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "daemon/results_json.h"

using gazed::algo::FrameResult;
using gazed::algo::TrackState;
using gazed::daemon::format_result_line;
using gazed::daemon::kResultLineCapacity;

namespace {

FrameResult tracked_result()
{
	FrameResult r;
	r.frame = 41;
	r.t_ns = 1366666666;
	r.sequence = 41;
	r.face = true;
	r.state = TrackState::Tracked;
	r.face_box = { 100, 80, 299, 279 };
	r.fit_quality = 0.87f;
	for (int i = 0; i < gazed::algo::kNumLandmarks; ++i)
		r.landmarks[i] = { 100.0f + 2.5f * i, 90.0f + 1.25f * i };
	r.head.valid = true;
	r.head.yaw_deg = 12.5;
	r.head.pitch_deg = -3.25;
	r.head.roll_deg = 1.0;
	r.head.t_mm = { 10.0, -20.0, 600.0 };
	r.head.focal_px = 640.0;
	r.head.identity_fixed = true;
	r.head.rms_residual_px = 1.5;
	return r;
}

nlohmann::json parse_line(const FrameResult &r)
{
	char line[kResultLineCapacity];
	const std::size_t n = format_result_line(r, line, sizeof(line));
	EXPECT_GT(n, 0u);
	EXPECT_EQ(line[n - 1], '\n');
	EXPECT_EQ(std::memchr(line, '\n', n - 1), nullptr) << "one line per frame";
	return nlohmann::json::parse(std::string(line, n));
}

} // namespace

TEST(ResultsJson, TrackedFrameHasTheDocumentedFields)
{
	const nlohmann::json j = parse_line(tracked_result());
	EXPECT_EQ(j["frame"], 41);
	EXPECT_EQ(j["t_ns"], 1366666666);
	EXPECT_EQ(j["face"], true);
	EXPECT_EQ(j["state"], "tracked");
	ASSERT_EQ(j["landmarks"].size(), 68u);
	EXPECT_NEAR(j["landmarks"][67][0].get<double>(), 100.0 + 2.5 * 67, 0.01);
	EXPECT_NEAR(j["landmarks"][67][1].get<double>(), 90.0 + 1.25 * 67, 0.01);
	EXPECT_NEAR(j["head"]["yaw_deg"].get<double>(), 12.5, 0.01);
	EXPECT_NEAR(j["head"]["pitch_deg"].get<double>(), -3.25, 0.01);
	ASSERT_EQ(j["head"]["t_mm"].size(), 3u);
	EXPECT_NEAR(j["head"]["t_mm"][2].get<double>(), 600.0, 0.01);
	EXPECT_EQ(j["head"]["calibrated"], true);
	EXPECT_EQ(j["box"][2], 299);
}

TEST(ResultsJson, EyesCarryTheirKeptIrisEdges)
{
	FrameResult r = tracked_result();
	r.eyes[gazed::algo::kEyeRight].observed = true;
	r.eyes[gazed::algo::kEyeRight].iris_edges = 31;
	r.eyes[gazed::algo::kEyeLeft].observed = true;
	const nlohmann::json j = parse_line(r);
	EXPECT_EQ(j["eyes"]["right"]["iris_edges"], 31);
	EXPECT_EQ(j["eyes"]["left"]["iris_edges"], 0);
}

TEST(ResultsJson, NoFaceFrameHasNoLandmarksOrHead)
{
	FrameResult r;
	r.frame = 3;
	const nlohmann::json j = parse_line(r);
	EXPECT_EQ(j["face"], false);
	EXPECT_FALSE(j.contains("landmarks"));
	EXPECT_FALSE(j.contains("head"));
	EXPECT_FALSE(j.contains("eyes")) << "eyes are absent until really estimated";
	EXPECT_FALSE(j.contains("gaze"));
}

TEST(ResultsJson, FaceWithoutPoseOmitsHead)
{
	FrameResult r = tracked_result();
	r.head.valid = false;
	const nlohmann::json j = parse_line(r);
	EXPECT_TRUE(j.contains("landmarks"));
	EXPECT_FALSE(j.contains("head"));
}

TEST(ResultsJson, NonFiniteValuesStayParseable)
{
	FrameResult r = tracked_result();
	r.head.yaw_deg = std::nan("");
	r.landmarks[5].x = INFINITY;
	EXPECT_NO_THROW(parse_line(r));
}

TEST(ResultsJson, TooSmallBufferReturnsZero)
{
	char line[64];
	EXPECT_EQ(format_result_line(tracked_result(), line, sizeof(line)), 0u);
}

TEST(ResultsJson, WorstCaseLineFits)
{
	FrameResult r = tracked_result();
	for (auto &p : r.landmarks)
		p = { -12345.678f, -12345.678f };
	r.frame = UINT64_MAX;
	r.t_ns = INT64_MIN;
	char line[kResultLineCapacity];
	EXPECT_GT(format_result_line(r, line, sizeof(line)), 0u);
}
