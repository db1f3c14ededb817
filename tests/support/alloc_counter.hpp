// Counts heap allocations made by this process, for tests that prove a per-frame call
// allocates nothing. Linking alloc_counter.cpp replaces the global operator new/delete.
//
//   sqgrasp::testing::AllocationScope scope;
//   stage.Run(...);
//   EXPECT_EQ(scope.count(), 0u);
#pragma once

#include <cstddef>

namespace sqgrasp::testing {

// Total allocations through operator new (all forms) and malloc-family calls routed
// through it, since process start.
std::size_t AllocationCount();

class AllocationScope {
 public:
  AllocationScope() : start_(AllocationCount()) {}
  std::size_t count() const { return AllocationCount() - start_; }

 private:
  std::size_t start_;
};

}  // namespace sqgrasp::testing
