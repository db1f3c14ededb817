// Mirroring the visible points through the object centre or about its vertical axis.
#include "sqgrasp/perception/mirror.hpp"

#include <algorithm>

namespace sqgrasp {

Status RunMirror(const MirrorOptions& options, const MirrorInput& input, ObjectCloud* object,
                 MirrorResult* result) {
  *result = MirrorResult{};
  const int visible = object->visible;
  object->total = visible;
  if (visible < 0 || visible > object->capacity()) {
    result->status =
        Status::Error(StatusCode::kInvalidArgument, "mirror: %d visible points in a buffer of %d",
                      visible, object->capacity());
    return result->status;
  }
  if (options.method == MirrorMethod::kNone || visible == 0) {
    result->status = Status::Ok();
    return result->status;
  }
  const int room = std::min(visible, object->capacity() - visible);
  const Eigen::Vector3f c = input.X_CO.translation().cast<float>();
  // Half turn about the object z axis: R_CO diag(-1, -1, 1) R_CO^T = 2 z z^T - I.
  const Eigen::Vector3f z = input.X_CO.linear().col(2).cast<float>();
  const Eigen::Matrix3f half_turn = 2.0f * z * z.transpose() - Eigen::Matrix3f::Identity();
  for (int k = 0; k < room; ++k) {
    const long src = static_cast<long>(k) * visible / room;
    const Point3f& p = object->points[static_cast<std::size_t>(src)];
    Point3f m;
    if (options.method == MirrorMethod::kPointReflection) {
      m = 2.0f * c - p;
    } else {
      m = c + half_turn * (p - c);
    }
    object->points[static_cast<std::size_t>(visible + k)] = m;
  }
  object->total = visible + room;
  result->mirrored = room;
  result->skipped = visible - room;
  result->status = Status::Ok();
  return result->status;
}

}  // namespace sqgrasp
