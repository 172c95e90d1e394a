#include "ilot/util/large_buffers.h"

#include <gtest/gtest.h>

#include <cstring>
#include <memory>

namespace ilot::util {
namespace {

// After KeepLargeBuffers a 1.2 MB depth frame comes from the heap, not from its own mmap (which
// is faulted in page by page on every frame), and a freed one is reused.
TEST(KeepLargeBuffers, DepthFrameSizedBlocksAreNotMapped) {
  ASSERT_TRUE(KeepLargeBuffers());
  constexpr std::size_t kFrame = 640 * 480 * sizeof(float);
  for (int i = 0; i < 4; ++i) {
    auto a = std::make_unique<char[]>(kFrame);
    auto b = std::make_unique<char[]>(kFrame);
    std::memset(a.get(), 1, kFrame);
    std::memset(b.get(), 2, kFrame);
    EXPECT_EQ(mallinfo2().hblks, 0u) << "a frame-sized block was mmapped";
  }
}

}  // namespace
}  // namespace ilot::util
