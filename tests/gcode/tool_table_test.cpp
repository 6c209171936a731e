// LinuxCNC tool tables (gcode/tool_table.h): entries, comments, and errors naming the line.
#include <gtest/gtest.h>

#include "core/errors.h"
#include "gcode/tool_table.h"

using namespace voxcam;
using namespace voxcam::gcode;

TEST(ToolTable, ReadsEntriesAndNamesBadLines) {
  const auto t = parseToolTable(
      "; comment\n\nT1 P1 D6 Z50.5 ;end mill\nT7 P2 Z-3 X1 D0.5\nt9 p3 d2\n", "tool.tbl");
  ASSERT_EQ(t.size(), 3u);
  EXPECT_DOUBLE_EQ(t.at(1).diameter, 6);
  EXPECT_DOUBLE_EQ(t.at(1).lengthOffset, 50.5);
  EXPECT_EQ(t.at(1).description, "end mill");
  EXPECT_DOUBLE_EQ(t.at(7).diameter, 0.5);
  EXPECT_DOUBLE_EQ(t.at(7).lengthOffset, -3);
  EXPECT_DOUBLE_EQ(t.at(9).diameter, 2);
  const auto lineOf = [](const std::string& text) {
    try {
      parseToolTable(text, "tool.tbl");
    } catch (const InputError& e) {
      return e.location().line;
    }
    return -1;
  };
  EXPECT_EQ(lineOf("T1 D6\nP2 D3\n"), 2);      // no T word
  EXPECT_EQ(lineOf("T1 D6\nT2 Dx\n"), 2);      // not a number
  EXPECT_EQ(lineOf("T1.5 D6\n"), 1);           // T not whole
  EXPECT_EQ(lineOf("T1 D-6\n"), 1);            // negative diameter
  EXPECT_THROW(readToolTable("/nonexistent/tool.tbl"), InputError);
}
