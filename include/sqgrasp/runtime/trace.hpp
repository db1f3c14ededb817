// Per-frame latency records of the loop: a preallocated ring of per-stage spans (monotonic
// clock) and the latency statistics over a series of durations.
//
// The ring holds a fixed number of records, sized at start; Push never allocates and, when
// the ring is full, overwrites the oldest record (counted in overwritten()). A reader keeps
// a cursor (the sequence number of the next record it wants) and drains with Read.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

namespace sqgrasp::runtime {

// The stages of one frame of the loop: capture, the pipeline's stages, the decision (best
// grasp, the hand-over to the arm), the whole frame, and a snapshot taken after it.
enum class TraceStage : std::uint8_t {
  kCapture,  // waiting for and copying the frame (FrameSource::Next)
  kPlane,
  kNormals,
  kSegment,
  kOutliers,
  kPose,
  kMirror,
  kFit,
  kGrasp,
  kDecision,  // choosing and handing the best grasp to the arm, stepping the arm
  kFrame,     // end of capture to end of decision: what the deadline bounds
  kSnapshot,  // a picture of the frame written by the service edge, after kFrame (outside it)
};
inline constexpr int kTraceStageCount = 12;
// The stages of the frame itself (kCapture .. kFrame): what the per-frame report and the
// latency statistics hold.
inline constexpr int kFrameStageCount = 11;
const char* ToString(TraceStage stage);
// The stage of a name written by ToString; false when there is none.
bool ParseTraceStage(const char* name, TraceStage* stage);

struct TraceRecord {
  std::uint64_t frame{0};  // FrameInfo::frame_index
  TraceStage stage{TraceStage::kFrame};
  std::int16_t object{-1};   // the object of a per-object span, else -1
  std::int64_t start_ns{0};  // steady_clock, nanoseconds since its epoch
  std::int64_t end_ns{0};
  double capture_timestamp_s{0.0};  // FrameInfo::timestamp_s (steady_clock seconds)
};

class TraceRing {
 public:
  explicit TraceRing(std::size_t capacity);

  void Push(const TraceRecord& record);
  // Records [*cursor, written()) still in the ring, oldest first, at most max of them, into
  // out; advances *cursor past them (past overwritten ones too). Returns how many.
  std::size_t Read(std::uint64_t* cursor, TraceRecord* out, std::size_t max) const;

  std::size_t capacity() const { return records_.size(); }
  std::uint64_t written() const { return written_; }
  std::uint64_t overwritten() const {
    return written_ > records_.size() ? written_ - records_.size() : 0;
  }

 private:
  std::vector<TraceRecord> records_;
  std::uint64_t written_{0};
};

// min, median, p90, p99, max by nearest rank (the value of rank ceil(p / 100 * n) of the
// sorted series, 1-based); all 0 for an empty series.
struct LatencyStats {
  double min{0.0};
  double median{0.0};
  double p90{0.0};
  double p99{0.0};
  double max{0.0};
  std::size_t count{0};
};

// Statistics of values[0, n); sorts them in place. No allocation.
LatencyStats Summarize(double* values, std::size_t n);
// The nearest-rank percentile p (0 < p <= 100) of an ascending series of n > 0 values.
double NearestRank(const double* sorted, std::size_t n, double p);

// One line of a trace file: "frame,stage,object,start_us,end_us,capture_us\n" (the header)
// and then one record per line, microseconds of steady_clock. Writes at most `capacity`
// bytes with a terminating NUL into `out`; returns the length. No allocation.
std::size_t FormatTraceLine(const TraceRecord& record, char* out, std::size_t capacity);
inline constexpr const char* kTraceHeader = "frame,stage,object,start_us,end_us,capture_us\n";
// Parses one record line (not the header); false when it is malformed.
bool ParseTraceLine(const char* line, TraceRecord* record);

}  // namespace sqgrasp::runtime
