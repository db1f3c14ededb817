// The Burrus raw disparity <-> depth formula and the noise conversion.
#include "sqgrasp/capture/kinect_depth.hpp"

#include <gtest/gtest.h>

#include <cmath>

namespace sqgrasp::kinect {
namespace {

TEST(Kinect, BurrusFormulaValues) {
  // z = 1 / (raw * -0.0030711016 + 3.3309495161)
  EXPECT_NEAR(DepthFromRaw(0), 1.0 / 3.3309495161, 1e-12);
  EXPECT_NEAR(DepthFromRaw(600), 1.0 / (600 * -0.0030711016 + 3.3309495161), 1e-12);
  EXPECT_NEAR(DepthFromRaw(600), 0.671913, 1e-6);
  EXPECT_NEAR(DepthFromRaw(1000), 3.848405, 1e-6);
  EXPECT_EQ(DepthFromRaw(kNoReading), 0.0);
  // Beyond the pole (raw >= 1085) the formula has no positive depth.
  EXPECT_EQ(DepthFromRaw(1085), 0.0);
  EXPECT_EQ(DepthFromRaw(2000), 0.0);
  EXPECT_GT(DepthFromRaw(1084), 30.0);
}

TEST(Kinect, RawRoundTrips) {
  for (int raw = 0; raw <= 1084; ++raw) {
    const double z = DepthFromRaw(static_cast<std::uint16_t>(raw));
    ASSERT_GT(z, 0.0) << raw;
    EXPECT_EQ(RawFromDepth(z), raw);
    EXPECT_NEAR(RawFromDepthContinuous(z), raw, 1e-6);
    // Half a step either way still rounds to the same value.
    const double step = RawStepAtDepth(z);
    if (raw < 1000) {
      EXPECT_EQ(RawFromDepth(z + 0.4 * step), raw) << raw;
    }
  }
  EXPECT_EQ(RawFromDepth(0.0), kNoReading);
  EXPECT_EQ(RawFromDepth(-1.0), kNoReading);
  EXPECT_EQ(RawFromDepth(NAN), kNoReading);
  EXPECT_EQ(RawFromDepth(0.2), kNoReading);  // nearer than raw 0 (0.30 m)
}

TEST(Kinect, RawStepIsTheLocalSlope) {
  for (double z : {0.6, 1.0, 2.0, 3.5}) {
    const double raw = RawFromDepthContinuous(z);
    const double slope = DepthFromRawContinuous(raw + 0.5) - DepthFromRawContinuous(raw - 0.5);
    EXPECT_NEAR(RawStepAtDepth(z), slope, 1e-3 * slope) << z;
  }
  EXPECT_NEAR(RawStepAtDepth(1.0), 3.07e-3, 1e-5);
}

TEST(Kinect, NoiseSigmaGivesTheRequestedSpread) {
  // sigma_raw |A| = 1.425e-3 without rounding.
  EXPECT_NEAR(RawNoiseSigma(kDepthSigmaCoefficient, false) * -kBurrusA, kDepthSigmaCoefficient,
              1e-12);
  // With rounding, noise and rounding variance add up to the requested total.
  const double s = RawNoiseSigma(kDepthSigmaCoefficient, true);
  EXPECT_NEAR(std::sqrt(s * s + 1.0 / 12.0) * -kBurrusA, kDepthSigmaCoefficient, 1e-12);
  EXPECT_LT(s, RawNoiseSigma(kDepthSigmaCoefficient, false));
  EXPECT_EQ(RawNoiseSigma(1e-4, true), 0.0);  // rounding alone is already larger
}

}  // namespace
}  // namespace sqgrasp::kinect
