// Private to the segmentation (segment.cpp, segment_parts.cpp): the label values and
// grid steps both files use, and step 2c of RunSegment (segment.hpp), the contained-part
// merge over the workspace's part table.
#pragma once

#include <array>
#include <cstdint>

#include "sqgrasp/core/geometry2d.hpp"
#include "sqgrasp/perception/segment.hpp"

namespace sqgrasp {

// Values of SegmentWorkspace::labels_ in steps 2a-2d besides region ids.
inline constexpr std::int32_t kNotCandidate = -2;  // not a candidate, or dropped by 2c4
inline constexpr std::int32_t kUnlabelled = -1;    // a candidate no region has reached yet

// The 4-neighbours of a pixel: steps along u (columns) and v (rows).
inline constexpr std::array<int, 4> kNeighbourDu = {1, -1, 0, 0};
inline constexpr std::array<int, 4> kNeighbourDv = {0, 0, 1, -1};
inline constexpr int kNeighbours = 4;

// Vertices (or points) that make a polygon, a hull or fix a circle.
inline constexpr int kMinPolygonVertices = 3;

inline double DegToRad(double deg) { return deg * kPi / 180.0; }

// Step 2c of RunSegment over one frame: made for one call, it holds the frame's constants
// (the plane's frame, the gaps) and the work done so far; the part table lives in the
// workspace. Expects the regions of steps 2a-2b (remap_ maps every region to its root)
// and input.plane; leaves remap_ mapping every region to its root again, region_size_
// and original_size_ up to date.
class ContainedPartMerge {
 public:
  ContainedPartMerge(const SegmentOptions& options, const SegmentInput& input, int regions,
                     SegmentWorkspace& ws, SegmentResult* result);
  void Run();

 private:
  using Vec2 = Eigen::Vector2d;

  // 2c1: the part table.
  bool TakeParts();  // false: fewer than two parts, nothing to merge
  template <typename Wanted>
  void TakeTier(Wanted wanted);
  void GroupPixels();
  void BuildFootprints();
  void SortSlotsBySize();

  // 2c2: the rules, over slots k (the part) and t (the target, root region l).
  bool MergeRound();  // one round, smallest part first; false: nothing merged
  int BestContainer(int k);
  int BestThinTarget(int k);
  template <typename Rule>
  double Remembered(std::vector<SegmentWorkspace::RuleMemo>& memo, int k, int t, Rule rule);
  bool MayJoin(int k, int t) const;
  double LowPartScore(int k, int t);
  double HighPartScore(int k, int t);
  // segment.stacked_apart: one of k, t rests on the other (Stacked), so no rule joins them.
  bool KeptApart(int k, int t);
  bool Stacked(int lower, int upper);
  // The mean chromaticity of slot k's own pixels (cached per slot for the frame, not
  // refreshed when the slot's group grows); false when too few are bright enough, and then
  // Stacked judges by the heights alone, as for a cloud without colour.
  bool MeanChroma(int k, Eigen::Vector2f* chroma);
  bool FramedInFront(int k, int t);
  bool TouchingHalfInside(int k, int t, double share);
  bool RoundJointFootprint(int k, int t);
  bool MostlyInsideCircle(int k, const Circle2d& circle);
  bool ThinOutside(int k, int t);
  void Merge(int k, int t);
  void KeepFootprintInside(int k, int l);
  void UniteGroupHull(int t, const Vec2* add, int n_add);

  // 2c3, 2c4.
  void DropFragments();
  void FlattenRemap();
  void TrimLowPixels();

  // Footprint geometry on the plane.
  Vec2 Project(const Point3f& p) const { return Vec2(e1_.dot(p), e2_.dot(p)); }
  float Height(const Point3f& p) const { return nf_.dot(p) + d_; }  // above the plane, m
  // Point j of m evenly spaced over slot k's pixels.
  const Point3f& Sample(int k, int j, int m) const;
  Vec2* OwnHull(int k);
  Vec2* GroupHull(int k);
  void SetBounds(int k);
  bool InHull(int k, const Vec2& q, double m);  // slot k's own hull
  const Vec2* SampledFootprint(int k);
  bool InGroup(int root, const Vec2& q, double m, bool high_only);
  double Overlap(int ka, int kb, double m);
  bool ThinFootprint(int n);  // of part_projected_[0..n)

  // The image.
  int GroupOf(int pixel) const;
  int TouchingPixels(int k, int l);
  double FramedShare(int k, int l);
  // What part k's pixels see of every slot's group at once (TouchingPixels, FramedShare
  // for each target l), counted on first use: valid until the next merge changes a group.
  void CountTouching(int k);
  void CountFramed(int k);
  void ListRim(int k);  // part_rim_* of slot k, if not listed yet
  // The distinct slots seen from one pixel.
  struct SlotSet {
    std::array<int, SegmentWorkspace::kMaxParts> slot;
    int n{0};
    void Add(int k);
  };
  bool Alive(int k) const;
  bool NearBoxes(int k, int t) const;

  const SegmentOptions& options_;
  const OrganizedCloud& cloud_;
  const int regions_;
  SegmentWorkspace& ws_;
  SegmentResult* result_;
  const int width_;
  const int height_;
  // The plane's frame: e1_, e2_ span it, the height of p is nf_.p + d_.
  Eigen::Vector3f e1_;
  Eigen::Vector3f e2_;
  Eigen::Vector3f nf_;
  float d_{0.0f};
  float gap2_{0.0f};    // merge_gap squared, m^2
  int slots_{0};        // slots of the part table in use
  long work_{0};        // see kMergeWork (segment_parts.cpp)
  bool cut_{false};     // the work bound was reached: the merges so far stand, no more
  int merges_{0};       // merges of this step so far
  int rim_fill_{0};     // pixels in part_rim_pixels_
  int sampled_of_{-1};  // the slot part_sampled_ holds (-1: none)
  std::array<double, 4> sampled_box_{};  // its points' bounds
  // CountTouching's counts: of slot touching_of_ after touching_at_ merges (-1: none yet),
  // per slot the pixels of that part touching the slot's group.
  int touching_of_{-1};
  int touching_at_{-1};
  std::array<int, SegmentWorkspace::kMaxParts> touching_px_{};
  // CountFramed's: of slot framed_of_ after framed_at_ merges, its outline pixels and per
  // slot those framed by the slot's group.
  int framed_of_{-1};
  int framed_at_{-1};
  int outline_px_{0};
  std::array<int, SegmentWorkspace::kMaxParts> framed_px_{};
  // Stacked's colours: per slot, not yet known (0), none (1: too dark, or no colour), or
  // chroma_ holds its mean chromaticity (2).
  std::array<std::uint8_t, SegmentWorkspace::kMaxParts> chroma_state_{};
  std::array<Eigen::Vector2f, SegmentWorkspace::kMaxParts> chroma_{};
};

}  // namespace sqgrasp
