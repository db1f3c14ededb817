// The trace ring, the nearest-rank statistics and the trace file's lines.
#include "sqgrasp/runtime/trace.hpp"

#include <gtest/gtest.h>

#include <cstring>

namespace sqgrasp::runtime {
namespace {

TEST(TraceRingTest, KeepsTheNewestAndCountsWhatItOverwrote) {
  TraceRing ring(4);
  for (int i = 0; i < 6; ++i) {
    TraceRecord r;
    r.frame = static_cast<std::uint64_t>(i);
    ring.Push(r);
  }
  EXPECT_EQ(ring.written(), 6u);
  EXPECT_EQ(ring.overwritten(), 2u);
  std::uint64_t cursor = 0;
  TraceRecord out[8];
  ASSERT_EQ(ring.Read(&cursor, out, 8), 4u);
  EXPECT_EQ(out[0].frame, 2u);
  EXPECT_EQ(out[3].frame, 5u);
  EXPECT_EQ(cursor, 6u);
  EXPECT_EQ(ring.Read(&cursor, out, 8), 0u);
  TraceRecord r;
  r.frame = 6;
  ring.Push(r);
  ASSERT_EQ(ring.Read(&cursor, out, 1), 1u);
  EXPECT_EQ(out[0].frame, 6u);
}

TEST(LatencyStatsTest, NearestRank) {
  double v[100];
  for (int i = 0; i < 100; ++i) v[i] = 100 - i;  // 100 .. 1, unsorted
  const LatencyStats s = Summarize(v, 100);
  EXPECT_EQ(s.min, 1.0);
  EXPECT_EQ(s.median, 50.0);  // rank ceil(0.5 * 100) = 50
  EXPECT_EQ(s.p90, 90.0);
  EXPECT_EQ(s.p99, 99.0);
  EXPECT_EQ(s.max, 100.0);
  double three[] = {3.0, 1.0, 2.0};
  const LatencyStats t = Summarize(three, 3);
  EXPECT_EQ(t.median, 2.0);  // rank ceil(1.5) = 2
  EXPECT_EQ(t.p90, 3.0);
  EXPECT_EQ(Summarize(three, 0).max, 0.0);
}

TEST(TraceLineTest, RoundTripsAndRejectsMalformedLines) {
  TraceRecord r;
  r.frame = 42;
  r.stage = TraceStage::kFit;
  r.object = 3;
  r.start_ns = 1234567000;
  r.end_ns = 1234999000;
  r.capture_timestamp_s = 1.5;
  char line[160];
  const std::size_t n = FormatTraceLine(r, line, sizeof(line));
  EXPECT_STREQ(line, "42,fit,3,1234567.000,1234999.000,1500000.000\n");
  EXPECT_EQ(n, std::strlen(line));
  TraceRecord back;
  ASSERT_TRUE(ParseTraceLine(line, &back));
  EXPECT_EQ(back.frame, 42u);
  EXPECT_EQ(back.stage, TraceStage::kFit);
  EXPECT_EQ(back.object, 3);
  EXPECT_EQ(back.start_ns, r.start_ns);
  EXPECT_EQ(back.end_ns, r.end_ns);
  for (const char* bad : {"", "x,fit,3,1,2,3", "1,nostage,3,1,2,3", "1,fit,3,1,2", "1,fit,3,2,1,0",
                          "1,fit,3,1,2,3,4", "1,fit,3,nan,2,3"}) {
    EXPECT_FALSE(ParseTraceLine(bad, &back)) << bad;
  }
}

}  // namespace
}  // namespace sqgrasp::runtime
