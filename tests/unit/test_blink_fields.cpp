// The blink switch's result fields (daemon/result_fields.h) and its object in
// the results JSON (daemon/results_json.cpp).
#include <string>

#include <gtest/gtest.h>

#include "daemon/result_fields.h"
#include "daemon/results_json.h"

using namespace gazed;
using namespace gazed::daemon;

TEST(BlinkFields, PressedGestureReadsOneOnlyOnItsField)
{
	algo::FrameResult r;
	bool valid = true;
	ResultField field;
	ASSERT_TRUE(parse_result_field("gesture.blink", field));
	// Switch off: invalid, 0.
	EXPECT_EQ(result_field_value(r, field, valid), 0.0);
	EXPECT_FALSE(valid);

	r.gestures.state = algo::GestureState::Open;
	r.gestures.pressed = algo::Gesture::WinkLeft;
	const struct {
		const char *name;
		double value;
	} expect[] = { { "gesture.blink", 0 }, { "gesture.wink_left", 1 }, { "gesture.wink_right", 0 },
		       { "gesture.double_blink", 0 }, { "gesture.eyes_open", 0 }, { "gesture.any", 1 },
		       { "gesture.armed", 0 } };
	for (const auto &e : expect) {
		ASSERT_TRUE(parse_result_field(e.name, field)) << e.name;
		EXPECT_EQ(result_field_value(r, field, valid), e.value) << e.name;
		EXPECT_TRUE(valid) << e.name;
		EXPECT_STREQ(result_field_name(field), e.name);
	}
	// A press outlasts a lost face; armed follows the state.
	r.face = false;
	r.gestures.state = algo::GestureState::Armed;
	ASSERT_TRUE(parse_result_field("gesture.any", field));
	EXPECT_EQ(result_field_value(r, field, valid), 1.0);
	EXPECT_TRUE(valid);
	ASSERT_TRUE(parse_result_field("gesture.armed", field));
	EXPECT_EQ(result_field_value(r, field, valid), 1.0);
}

TEST(BlinkFields, ResultsJsonHasTheGesturesObjectOnlyWhileOn)
{
	algo::FrameResult r;
	char line[kResultLineCapacity];
	std::size_t n = format_result_line(r, line, sizeof(line));
	ASSERT_GT(n, 0u);
	EXPECT_EQ(std::string(line, n).find("gestures"), std::string::npos);

	r.gestures.state = algo::GestureState::Open;
	r.gestures.fired = algo::Gesture::DoubleBlink;
	r.gestures.pressed = algo::Gesture::DoubleBlink;
	r.gestures.duration_ms = 412.4f;
	r.gestures.count = 3;
	r.gestures.refractory = true;
	n = format_result_line(r, line, sizeof(line));
	ASSERT_GT(n, 0u);
	EXPECT_NE(std::string(line, n).find(",\"gestures\":{\"state\":\"open\",\"fired\":\"double_blink\","
					     "\"pressed\":\"double_blink\",\"closed_ms\":0,"
					     "\"refractory\":true,\"count\":3,\"duration_ms\":412}}"),
		  std::string::npos)
		<< std::string(line, n);
}
