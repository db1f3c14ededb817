// Status formatting; vsnprintf into the fixed buffer keeps it allocation-free.
#include "sqgrasp/base/status.hpp"

#include <cstdio>

namespace sqgrasp {

const char* ToString(StatusCode code) {
  switch (code) {
    case StatusCode::kOk:
      return "ok";
    case StatusCode::kInvalidArgument:
      return "invalid_argument";
    case StatusCode::kCapacityExceeded:
      return "capacity_exceeded";
    case StatusCode::kNotFound:
      return "not_found";
    case StatusCode::kDegenerate:
      return "degenerate";
    case StatusCode::kNotConverged:
      return "not_converged";
    case StatusCode::kTimeout:
      return "timeout";
    case StatusCode::kFault:
      return "fault";
  }
  return "unknown";
}

Status Status::Error(StatusCode code, const char* format, ...) {
  Status s;
  s.code_ = code;
  va_list args;
  va_start(args, format);
  std::vsnprintf(s.reason_, kReasonCapacity, format, args);
  va_end(args);
  return s;
}

}  // namespace sqgrasp
