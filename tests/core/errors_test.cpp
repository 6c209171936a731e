#include "core/errors.h"

#include <gtest/gtest.h>

namespace voxcam {

TEST(Errors, LineFormatsWhatAndWhere) {
  InputError e("unknown word 'Q'", SourceLocation{"a.ngc", 12, 5});
  EXPECT_EQ(e.line(), "voxcam: error: unknown word 'Q' (a.ngc:12:5)");
  EXPECT_EQ(e.exitCode(), 2);
  EXPECT_EQ(InternalError("x").exitCode(), 3);
  EXPECT_EQ(InputError("bad").line(), "voxcam: error: bad");
}

TEST(Errors, FormatBytes) {
  EXPECT_EQ(formatBytes(512), "512 B");
  EXPECT_EQ(formatBytes(1.5 * 1024 * 1024 * 1024), "1.50 GiB");
}

}  // namespace voxcam
