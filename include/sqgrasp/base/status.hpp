// Status: the result every per-frame stage returns instead of throwing.
//
// A code for programs and a short reason for people ("no table: largest plane has 312
// inliers, need 5000"). The reason lives in a fixed buffer, so making a Status never
// allocates and it is safe on the per-frame path.
#pragma once

#include <cstdarg>
#include <cstddef>
#include <string_view>

namespace sqgrasp {

enum class StatusCode {
  kOk = 0,
  kInvalidArgument,   // the caller passed something outside the contract
  kCapacityExceeded,  // input larger than the storage sized at start
  kNotFound,          // a valid answer: nothing there (no plane, no object)
  kDegenerate,        // input too poor to estimate from (too few points, collinear)
  kNotConverged,      // an iterative method hit its budget
  kTimeout,           // a bounded wait expired
  kFault,             // hardware or protocol fault
};

const char* ToString(StatusCode code);

class [[nodiscard]] Status {
 public:
  static constexpr std::size_t kReasonCapacity = 200;

  Status() = default;  // OK
  static Status Ok() { return Status(); }
  // printf-style reason, truncated to kReasonCapacity - 1 characters.
  static Status Error(StatusCode code, const char* format, ...)
      __attribute__((format(printf, 2, 3)));

  bool ok() const { return code_ == StatusCode::kOk; }
  StatusCode code() const { return code_; }
  // Empty for OK.
  const char* reason() const { return reason_; }
  void IgnoreError() const {}

 private:
  StatusCode code_{StatusCode::kOk};
  char reason_[kReasonCapacity]{};
};

}  // namespace sqgrasp
