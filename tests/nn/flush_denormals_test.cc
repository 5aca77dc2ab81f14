#include "common/nn/flush_denormals.h"

#include <limits>

#include <gtest/gtest.h>

namespace es::nn {
namespace {

// Half the smallest normal float: subnormal, unless the thread flushes it. volatile keeps it computed at run time.
float half_of_smallest_normal() {
  volatile float smallest = std::numeric_limits<float>::min();
  volatile float two = 2.0f;
  return smallest / two;
}

TEST(ScopedFlushDenormals, FlushesInsideTheScopeAndRestoresTheThreadsModeAfter) {
#if !defined(__SSE__)
  GTEST_SKIP() << "flushing is an x86 MXCSR mode; elsewhere the scope does nothing";
#endif
  ASSERT_GT(half_of_smallest_normal(), 0.0f) << "the test thread already flushes subnormals";
  {
    const ScopedFlushDenormals flush;
    EXPECT_EQ(half_of_smallest_normal(), 0.0f);
    {
      const ScopedFlushDenormals nested;
      EXPECT_EQ(half_of_smallest_normal(), 0.0f);
    }
    EXPECT_EQ(half_of_smallest_normal(), 0.0f) << "the inner scope restored the outer scope's mode";
  }
  EXPECT_GT(half_of_smallest_normal(), 0.0f);
}

}  // namespace
}  // namespace es::nn
