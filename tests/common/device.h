#pragma once
// GPU tests skip without a device (label gpu, tests/CMakeLists.txt): the one skip line, saying
// whether CUDA was built at all.
#include <gtest/gtest.h>

#include "core/parallel.h"

#define VOXCAM_SKIP_WITHOUT_CUDA()                                                           \
  do {                                                                                       \
    if (!::voxcam::cudaAvailable())                                                          \
      GTEST_SKIP() << (::voxcam::cudaBuilt() ? "no CUDA device" : "built without CUDA"); \
  } while (0)
