// The README's worked examples: every ```toml block in README.md parses with
// the real config parser (daemon/config.h), so a key renamed or a value out
// of range in the documentation fails here; and the sections of the three
// user modes and of gazectl each carry a config (or command) block.
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "daemon/config.h"

namespace {

struct Block {
	std::string section;   // the "## ..." heading it is under
	std::string lang;
	std::string text;
	int line = 0;
};

std::vector<Block> readme_blocks()
{
	std::ifstream file(std::string(GAZED_SOURCE_DIR) + "/README.md");
	std::vector<Block> blocks;
	std::string line, section;
	Block *open = nullptr;
	int n = 0;
	while (std::getline(file, line)) {
		++n;
		if (open) {
			if (line.rfind("```", 0) == 0)
				open = nullptr;
			else
				open->text += line + "\n";
		} else if (line.rfind("## ", 0) == 0) {
			section = line.substr(3);
		} else if (line.rfind("```", 0) == 0) {
			blocks.push_back({ section, line.substr(3), "", n + 1 });
			open = &blocks.back();
		}
	}
	return blocks;
}

} // namespace

TEST(ReadmeExamples, EveryTomlBlockParses)
{
	const std::vector<Block> blocks = readme_blocks();
	int toml = 0;
	for (const Block &b : blocks) {
		if (b.lang != "toml")
			continue;
		++toml;
		gazed::daemon::Config config;
		std::string error;
		EXPECT_TRUE(gazed::daemon::parse_config(b.text, "README.md:" + std::to_string(b.line),
							config, error))
			<< "the example under \"" << b.section << "\": " << error;
	}
	EXPECT_GE(toml, 3);
}

TEST(ReadmeExamples, TheModesAndGazectlHaveWorkedExamples)
{
	const std::vector<Block> blocks = readme_blocks();
	auto count = [&](const std::string &prefix, const std::string &lang) {
		int n = 0;
		for (const Block &b : blocks)
			n += b.section.rfind(prefix, 0) == 0 && b.lang == lang;
		return n;
	};
	// A config snippet, the commands to run it, and what one sees.
	for (const char *mode : { "A gaze or head pointer", "Example: a kiosk", "The blink switch" }) {
		EXPECT_GE(count(mode, "toml"), 1) << mode;
		EXPECT_GE(count(mode, "sh"), 1) << mode;
		EXPECT_GE(count(mode, ""), 1) << mode << ": no block showing what one sees";
	}
	EXPECT_GE(count("Controlling a running gazed", "sh"), 1);
	EXPECT_GE(count("Controlling a running gazed", ""), 1);
}

// The blink example's values mean what the text says they do.
TEST(ReadmeExamples, TheBlinkExampleTurnsTheSwitchOn)
{
	for (const Block &b : readme_blocks()) {
		if (b.section != "The blink switch" || b.lang != "toml")
			continue;
		gazed::daemon::Config config;
		std::string error;
		ASSERT_TRUE(gazed::daemon::parse_config(b.text, "README.md", config, error)) << error;
		EXPECT_TRUE(config.blink.enabled);
		EXPECT_EQ(config.blink.hold_ms, 400);
		EXPECT_EQ(config.gpio.pulse_field, "gesture.blink");
		return;
	}
	FAIL() << "no toml block under \"The blink switch\"";
}
