// Regression on the real pupils-dev photos (../shared/data, read in place;
// skipped where absent): gazed-eval pupils with the shipped model must keep
// its share of images with e <= 0.05 and 0.10 above a floor a little below
// what was measured (63.6% and 79.5%, docs/EYE_PIPELINE.md), and beat the
// landmark-mean baseline at 0.05 (36.4%).
#include <gtest/gtest.h>

#include <cstdio>
#include <string>
#include <sys/stat.h>

#include "tests/support/run_command.h"

namespace {

// Measured: see docs/EYE_PIPELINE.md (set a few points below).
// Measured 31.8% and 77.3% with models/iris.gzforest (layout 2: small eyes
// upsampled; 12 trees, 5000 training eyes); one image is 2.3 points.
constexpr double kFloorWithin005 = 59.0;
constexpr double kFloorWithin010 = 75.0;

bool parse_line(const std::string &out, const std::string &prefix, double shares[3])
{
	const std::size_t at = out.rfind("\n" + prefix + ": ");
	if (at == std::string::npos)
		return false;
	int n = 0;
	return std::sscanf(out.c_str() + at + 1 + prefix.size(),
			   ": %d images, e<=0.05 %lf%%, e<=0.10 %lf%%, e<=0.25 %lf%%", &n, &shares[0],
			   &shares[1], &shares[2]) == 4 && n > 0;
}

TEST(PupilsDev, MeanShiftCentreKeepsItsAccuracy)
{
	const std::string dir = std::string(GAZED_SHARED_DATA) + "/pupils-dev";
	struct stat st;
	if (stat(dir.c_str(), &st) != 0) {
		std::printf("skipped: %s is absent\n", dir.c_str());
		std::exit(77);
	}
	const auto result = gazed::test::run_command(std::string(GAZED_TOOL_EMULATOR) + GAZED_BINARY_DIR +
						     "/tools/gazed-eval pupils " + dir);
	ASSERT_EQ(result.exit_code, 0) << result.err;
	double ours[3], baseline[3];
	ASSERT_TRUE(parse_line(result.out, "pupils", ours)) << result.out;
	ASSERT_TRUE(parse_line(result.out, "landmark mean", baseline)) << result.out;
	std::printf("ours e<=0.05 %.1f%%, e<=0.10 %.1f%%; landmark mean %.1f%%, %.1f%%\n", ours[0], ours[1],
		    baseline[0], baseline[1]);
	EXPECT_GE(ours[0], kFloorWithin005);
	EXPECT_GE(ours[1], kFloorWithin010);
	EXPECT_GT(ours[0], baseline[0]);
}

} // namespace
