// gcode/stock_header.h: the stock a post's header comments describe (issue 23, item 5).
#include "gcode/stock_header.h"

#include <gtest/gtest.h>

#include "gcode/interpreter.h"

using namespace voxcam;
using namespace voxcam::gcode;

TEST(StockHeader, SketchUcamFractionsInInches) {
  StockComment s;
  EXPECT_TRUE(parseStockComment("Material Thickness: 3/4\"", s));
  EXPECT_TRUE(parseStockComment("Material length: 7\" X width: 7\"", s));
  EXPECT_FALSE(parseStockComment("Bit diameter: 1/8\"", s));
  const auto b = stockBox(s, 1.0);
  ASSERT_TRUE(b);
  EXPECT_DOUBLE_EQ(b->min.z(), -0.75 * 25.4);
  EXPECT_DOUBLE_EQ(b->max.x(), 7 * 25.4);
  EXPECT_DOUBLE_EQ(b->max.y(), 7 * 25.4);
  EXPECT_DOUBLE_EQ(b->max.z(), 0);
  EXPECT_DOUBLE_EQ(b->min.x(), 0);
}

TEST(StockHeader, MixedNumbersMillimetresAndBareNumbers) {
  StockComment s;
  parseStockComment("Material Thickness: 1 1/2\"", s);
  parseStockComment("Material length: 120mm X width: 80", s);
  const auto b = stockBox(s, 25.4);  // an inch program: the bare 80 is inches
  ASSERT_TRUE(b);
  EXPECT_DOUBLE_EQ(b->min.z(), -1.5 * 25.4);
  EXPECT_DOUBLE_EQ(b->max.x(), 120);
  EXPECT_DOUBLE_EQ(b->max.y(), 80 * 25.4);
  StockComment partial;
  parseStockComment("Material Thickness: 10mm", partial);
  EXPECT_FALSE(stockBox(partial, 1.0)) << "no length and width: not a whole stock";
}

TEST(StockHeader, VoxcamBoxComment) {
  StockComment s;
  EXPECT_TRUE(parseStockComment(" stock box:-5,-5,-20,105,85,0", s));
  const auto b = stockBox(s, 25.4);  // the box is always mm
  ASSERT_TRUE(b);
  EXPECT_DOUBLE_EQ(b->min.x(), -5);
  EXPECT_DOUBLE_EQ(b->max.y(), 85);
  EXPECT_DOUBLE_EQ(b->min.z(), -20);
}

TEST(StockHeader, TheInterpreterReadsItFromTheProgram) {
  const std::string prog =
      "(Material Thickness: 3/4\")\n(Material length: 7\" X width: 5\")\nG20 G90\nG0 Z0.25\nM2\n";
  std::istringstream in(prog);
  Interpreter interp;
  MoveCollector sink;
  interp.run(in, "prog.ngc", sink);
  const auto b = interp.headerStock();
  ASSERT_TRUE(b);
  EXPECT_NEAR(b->max.y(), 127.0, 1e-12);
  // A malformed box comment is no stock and stops nothing.
  std::istringstream bad("(stock box:1,2,3)\nG0 X1\nM2\n");
  Interpreter i2;
  MoveCollector s2;
  EXPECT_NO_THROW(i2.run(bad, "bad.ngc", s2));
  EXPECT_FALSE(i2.headerStock());
}
