// Whether this test executable is built with AddressSanitizer (the build-asan/ suite of
// tools/sanitizer-test), for tests that run fewer iterations of the same claim there: a
// sanitized frame costs several times the CPU of a Release one. The Release suite always
// runs the full count.
#pragma once

namespace sqgrasp::testing {

// True when compiled with -fsanitize=address (GCC says so by __SANITIZE_ADDRESS__, clang by
// __has_feature).
constexpr bool UnderSanitizer() {
#if defined(__SANITIZE_ADDRESS__)
  return true;
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
  return true;
#else
  return false;
#endif
#else
  return false;
#endif
}

}  // namespace sqgrasp::testing
