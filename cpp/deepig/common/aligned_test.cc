#include "deepig/common/aligned.h"

#include <gtest/gtest.h>

#include <cstdint>

namespace deepig {
namespace {

TEST(AlignedVectorTest, EveryAllocationIsCacheLineAligned) {
  for (std::size_t n : {1, 3, 17, 1000, 123457}) {
    AlignedVector<float> v(n, 1.5f);
    EXPECT_EQ(reinterpret_cast<std::uintptr_t>(v.data()) % kCacheLine, 0u) << n;
    EXPECT_EQ(v.back(), 1.5f);
    v.resize(3 * n + 5);  // reallocation keeps the alignment and the values
    EXPECT_EQ(reinterpret_cast<std::uintptr_t>(v.data()) % kCacheLine, 0u) << n;
    EXPECT_EQ(v[n - 1], 1.5f);
    EXPECT_EQ(v.back(), 0.0f);
  }
  AlignedVector<double> d(7);
  EXPECT_EQ(reinterpret_cast<std::uintptr_t>(d.data()) % kCacheLine, 0u);
}

}  // namespace
}  // namespace deepig
