// Voxel-hash density filter and detached-clump removal over one object's points.
#include "sqgrasp/perception/outliers.hpp"

#include <algorithm>
#include <cmath>

namespace sqgrasp {
namespace {

constexpr std::uint64_t kEmpty = ~std::uint64_t{0};
constexpr int kBias = 1 << 20;
constexpr int kNeighbourhood =
    27;  // a voxel and its 26 neighbours  // voxel coordinates are stored as 21-bit unsigned fields

std::uint64_t Pack(int x, int y, int z) {
  return (static_cast<std::uint64_t>(x + kBias) << 42) |
         (static_cast<std::uint64_t>(y + kBias) << 21) | static_cast<std::uint64_t>(z + kBias);
}
void Unpack(std::uint64_t key, int* x, int* y, int* z) {
  constexpr std::uint64_t kField = (1u << 21) - 1;
  *x = static_cast<int>((key >> 42) & kField) - kBias;
  *y = static_cast<int>((key >> 21) & kField) - kBias;
  *z = static_cast<int>(key & kField) - kBias;
}
// floor(x) as an int, for a finite x within the int range: the truncation, one less for a
// negative x with a fraction (std::floor without SSE4.1 is a longer sequence).
int FloorToInt(float x) {
  const int t = static_cast<int>(x);
  return t - (x < static_cast<float>(t) ? 1 : 0);
}
std::uint64_t Mix(std::uint64_t k) {
  k ^= k >> 33;
  k *= 0xFF51AFD7ED558CCDull;
  k ^= k >> 33;
  return k;
}
// The first slot probed for a voxel's key (before the table's mask): the hash of its (x, y)
// column plus its z, so that the voxels of one column above one another start in
// neighbouring slots (a 27-neighbourhood is 9 hashes and 9 short runs of slots). Which slot
// a voxel takes changes no result: only the keys, counts and links are used.
std::uint64_t ColumnSlot(std::uint64_t key) { return Mix(key >> 21) + key; }

}  // namespace

Status OutlierOptions::Validate() const {
  if (!(voxel_size >= 0.001 && voxel_size <= 0.2)) {
    return Status::Error(StatusCode::kInvalidArgument,
                         "outliers.voxel_size must be in [0.001, 0.2] m, got %g", voxel_size);
  }
  if (min_neighbors < 1 || !(keep_fraction >= 0.0 && keep_fraction <= 1.0) || max_voxels < 64) {
    return Status::Error(StatusCode::kInvalidArgument,
                         "outliers: need min_neighbors >= 1, keep_fraction in [0, 1], "
                         "max_voxels >= 64");
  }
  if (max_points != 0 && max_points < 64) {
    return Status::Error(StatusCode::kInvalidArgument,
                         "outliers.max_points must be 0 (no bound) or >= 64, got %d", max_points);
  }
  return Status::Ok();
}

OutlierWorkspace::OutlierWorkspace(const OutlierOptions& options, int max_points)
    : max_points_(max_points) {
  // The most points one call looks at: the even subset of options.max_points and the
  // silhouette beside it, at most as many again.
  const int picks = options.max_points > 0 ? std::min(max_points, options.max_points) : max_points;
  const int considered = std::max(std::min(max_points, 2 * picks), 1);
  int slots = 64;
  while (slots < 2 * options.max_voxels) slots *= 2;
  mask_ = slots - 1;
  keys_.assign(static_cast<std::size_t>(slots), kEmpty);
  counts_.assign(static_cast<std::size_t>(slots), 0);
  neighbours_.assign(static_cast<std::size_t>(slots), 0);
  parent_.assign(static_cast<std::size_t>(slots), 0);
  component_points_.assign(static_cast<std::size_t>(slots), 0);
  verdict_.assign(static_cast<std::size_t>(slots), 0);
  used_slots_.assign(static_cast<std::size_t>(options.max_voxels), 0);
  point_slot_.assign(static_cast<std::size_t>(considered), 0);
  subset_.assign(static_cast<std::size_t>(considered), 0);
  subset_pick_.assign(static_cast<std::size_t>(considered), 0);
  silhouette_.assign(static_cast<std::size_t>(considered), Point3f::Zero());
  neighbour_slots_.assign(static_cast<std::size_t>(options.max_voxels) * kNeighbourhood, 0);
  neighbour_count_.assign(static_cast<std::size_t>(options.max_voxels), 0);
}

int OutlierWorkspace::Find(int s) {
  while (parent_[s] != s) {
    parent_[s] = parent_[parent_[s]];
    s = parent_[s];
  }
  return s;
}

Status RunOutliers(const OutlierOptions& options, const OutlierInput& input, OutlierWorkspace& ws,
                   ObjectCloud* object, OutlierResult* result) {
  *result = OutlierResult{};
  object->visible = object->total = 0;
  auto fail = [result](Status s) {
    result->status = s;
    return s;
  };
  if (input.cloud == nullptr || (input.count > 0 && input.indices == nullptr)) {
    return fail(Status::Error(StatusCode::kInvalidArgument, "outliers: no input"));
  }
  // At most `limit` points are looked at: the input's budget (half the cloud's capacity, or
  // max_visible), the workspace's. Of them at most options.max_points evenly spaced ones.
  const int limit =
      std::min({input.max_visible > 0 ? input.max_visible : object->capacity() / 2,
                object->capacity(), ws.max_points_, static_cast<int>(ws.subset_.size())});
  const int picks = options.max_points > 0 ? std::min(limit, options.max_points) : limit;
  const int n = input.count;
  int m = std::min(n, picks);
  const OrganizedCloud& cloud = *input.cloud;
  // Every point when within the budget; else the subset: point k n / m for k < m and, while
  // there is room beside those, the first and the last pixel of the object in every image
  // row (its silhouette, which the pose's hull is made of), in pixel order (the object's
  // pixels are in raster order). Kept picks go to the object's cloud, kept silhouette
  // pixels that are no pick to result->silhouette only (for the hull: in the cloud they
  // would weigh the depth edges' mixed pixels several times their share).
  const bool whole = m == n;
  const int picked = m;  // the even picks (every point when whole); density counts them only
  if (!whole) {
    const int W = std::max(cloud.width(), 1);
    std::int32_t* const subset = ws.subset_.data();
    int taken = 0, k = 0;
    long next = 0;  // the index of pick k
    std::int32_t row_end = -1;
    for (int i = 0; i < n; ++i) {
      const std::int32_t px = input.indices[i];
      const bool pick = i == next && k < m;
      if (pick) next = static_cast<long>(++k) * n / m;
      const bool first = px >= row_end;
      if (first) row_end = (px / W + 1) * W;
      const bool last = i + 1 == n || input.indices[i + 1] >= row_end;
      if (pick || ((first || last) && taken + (m - k) < limit)) {
        ws.subset_pick_[static_cast<std::size_t>(taken)] = pick ? 1 : 0;
        subset[taken++] = px;
      }
    }
    m = taken;
  }
  result->considered = m;
  auto point = [&](int k) -> const Point3f& {
    return cloud[static_cast<std::size_t>(whole ? input.indices[k] : ws.subset_[k])];
  };
  // Point k of the subset kept: into the cloud, or (a silhouette pixel only) aside.
  int kept = 0, aside = 0;
  auto keep = [&](int k) {
    if (whole || ws.subset_pick_[static_cast<std::size_t>(k)]) {
      object->points[kept++] = point(k);
    } else {
      ws.silhouette_[static_cast<std::size_t>(aside++)] = point(k);
    }
  };
  auto finish = [&]() {
    object->visible = object->total = result->kept = kept;
    result->silhouette = ws.silhouette_.data();
    result->silhouette_count = aside;
  };
  auto copy_all = [&]() {
    kept = aside = 0;
    for (int k = 0; k < m; ++k) {
      if (IsFinite(point(k))) keep(k);
    }
    finish();
  };
  if (!options.enabled || m == 0) {
    copy_all();
    result->status = Status::Ok();
    return result->status;
  }

  const float inv = static_cast<float>(1.0 / options.voxel_size);
  const int max_used = static_cast<int>(ws.used_slots_.size());
  int used = 0;
  bool overflow = false;
  // The part of the table this call uses: at least twice the voxels it can make (one per
  // point at most), so a small object's voxels lie in a few cache lines (the slots a voxel
  // takes change no result). Every slot is empty between calls.
  int slots = 64;
  while (slots < 2 * std::min(m, max_used)) slots *= 2;
  const int mask = std::min(slots - 1, ws.mask_);
  // The slot of `key` whose probing starts at `start` (ColumnSlot, before the mask).
  auto lookup = [&](std::uint64_t key, std::uint64_t start, bool insert) -> int {
    int s = static_cast<int>(start & static_cast<std::uint64_t>(mask));
    while (ws.keys_[s] != kEmpty) {
      if (ws.keys_[s] == key) return s;
      s = (s + 1) & mask;
    }
    if (!insert) return -1;
    if (used == max_used) {
      overflow = true;
      return -1;
    }
    ws.keys_[s] = key;
    ws.counts_[s] = 0;
    ws.parent_[s] = s;
    ws.component_points_[s] = 0;
    ws.used_slots_[used++] = s;
    return s;
  };

  // Pass 1: voxel counts. Consecutive points (neighbouring pixels) often share a voxel:
  // the last key's slot is reused without a hash lookup.
  std::uint64_t last_key = kEmpty;
  int last_slot = -1;
  for (int k = 0; k < m && !overflow; ++k) {
    const Point3f& p = point(k);
    if (!IsFinite(p)) {
      ws.point_slot_[k] = -1;
      continue;
    }
    const std::uint64_t key =
        Pack(FloorToInt(p.x() * inv), FloorToInt(p.y() * inv), FloorToInt(p.z() * inv));
    const int s = key == last_key ? last_slot : lookup(key, ColumnSlot(key), true);
    last_key = key;
    last_slot = s;
    ws.point_slot_[k] = s;
    // A silhouette pixel beside the picks has its voxel (it is judged by it) but adds no
    // count: the row ends are taken at full resolution, the picks evenly, so counting both
    // would weigh the edges (where the mixed pixels are) above their share.
    if (s >= 0 && (whole || ws.subset_pick_[static_cast<std::size_t>(k)])) ++ws.counts_[s];
  }
  Status status = Status::Ok();
  if (overflow) {
    status = Status::Error(StatusCode::kCapacityExceeded,
                           "outliers: object spans more than %d voxels of %.3f m; kept unfiltered",
                           max_used, options.voxel_size);
    copy_all();
  } else {
    // Pass 2: neighbourhood counts per voxel (keeping each one's occupied neighbours), then
    // join dense voxels 26-connected.
    for (int u = 0; u < used; ++u) {
      const int s = ws.used_slots_[u];
      int x, y, z;
      Unpack(ws.keys_[s], &x, &y, &z);
      std::int32_t* const list = &ws.neighbour_slots_[static_cast<std::size_t>(u) * kNeighbourhood];
      int listed = 0;
      int sum = 0;
      for (int dx = -1; dx <= 1; ++dx)
        for (int dy = -1; dy <= 1; ++dy) {
          const std::uint64_t column = Pack(x + dx, y + dy, z);
          const std::uint64_t column_hash = Mix(column >> 21);
          for (int dz = -1; dz <= 1; ++dz) {
            const std::uint64_t key = Pack(x + dx, y + dy, z + dz);
            // (A z at the end of its field would reach into the y field.)
            const std::uint64_t start =
                (key >> 21) == (column >> 21) ? column_hash + key : ColumnSlot(key);
            const int t = lookup(key, start, false);
            if (t < 0) continue;
            sum += ws.counts_[t];
            list[listed++] = t;
          }
        }
      ws.neighbours_[s] = sum;
      ws.neighbour_count_[u] = static_cast<std::int8_t>(listed);
    }
    // Dense: at least min_neighbors x picked / n of the even picks in the neighbourhood (the
    // whole object's density on its even subset; min_neighbors itself when whole).
    const std::int64_t need = static_cast<std::int64_t>(options.min_neighbors) * picked;
    const auto sparse = [&](int s) {
      return static_cast<std::int64_t>(ws.neighbours_[s]) * n < need;
    };
    for (int u = 0; u < used; ++u) {
      const int s = ws.used_slots_[u];
      if (sparse(s)) continue;
      const std::int32_t* const list =
          &ws.neighbour_slots_[static_cast<std::size_t>(u) * kNeighbourhood];
      for (int l = 0; l < ws.neighbour_count_[u]; ++l) {
        const int t = list[l];
        if (sparse(t)) continue;
        const int a = ws.Find(s), b = ws.Find(t);
        if (a != b) ws.parent_[std::max(a, b)] = std::min(a, b);
      }
    }
    // Points per component, summed per dense voxel (each point of the subset has its voxel).
    for (int u = 0; u < used; ++u) {
      const int s = ws.used_slots_[u];
      if (sparse(s)) continue;
      ws.component_points_[ws.Find(s)] += ws.counts_[s];
    }
    int largest = 0;
    for (int u = 0; u < used; ++u) {
      largest = std::max(largest, ws.component_points_[ws.used_slots_[u]]);
    }
    const double min_component = options.keep_fraction * largest;
    // What becomes of a voxel's points, once per voxel; then per point.
    constexpr std::uint8_t kSparse = 0, kDetached = 1, kKept = 2;
    for (int u = 0; u < used; ++u) {
      const int s = ws.used_slots_[u];
      ws.verdict_[s] = sparse(s)                                          ? kSparse
                       : ws.component_points_[ws.Find(s)] < min_component ? kDetached
                                                                          : kKept;
    }
    for (int k = 0; k < m; ++k) {
      const int s = ws.point_slot_[k];
      if (s < 0) continue;
      const std::uint8_t verdict = ws.verdict_[s];
      if (verdict == kSparse) {
        ++result->removed_sparse;
      } else if (verdict == kDetached) {
        ++result->removed_detached;
      } else {
        keep(k);
      }
    }
    finish();
  }
  for (int u = 0; u < used; ++u) ws.keys_[ws.used_slots_[u]] = kEmpty;
  result->status = status;
  return result->status;
}

}  // namespace sqgrasp
