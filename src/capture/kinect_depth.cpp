// Burrus' raw disparity <-> depth formula and the noise conversion of capture/kinect_depth.hpp.
#include "sqgrasp/capture/kinect_depth.hpp"

#include <cmath>

namespace sqgrasp::kinect {

double DepthFromRawContinuous(double raw) {
  const double inv = raw * kBurrusA + kBurrusB;
  if (!(inv > 0.0)) return 0.0;
  return 1.0 / inv;
}

double DepthFromRaw(std::uint16_t raw) {
  if (raw >= kNoReading) return 0.0;
  return DepthFromRawContinuous(static_cast<double>(raw));
}

double RawFromDepthContinuous(double z) { return (1.0 / z - kBurrusB) / kBurrusA; }

std::uint16_t RawFromDepth(double z) {
  if (!(z > 0.0) || !std::isfinite(z)) return kNoReading;
  const double raw = std::nearbyint(RawFromDepthContinuous(z));
  if (!(raw >= 0.0) || raw > kMaxValidRaw) return kNoReading;
  const auto r = static_cast<std::uint16_t>(raw);
  return DepthFromRaw(r) > 0.0 ? r : kNoReading;
}

double RawStepAtDepth(double z) { return -kBurrusA * z * z; }

double RawNoiseSigma(double depth_sigma_coefficient, bool quantized) {
  // sigma_z = |A| z^2 sigma_raw to first order, so the wanted raw-unit spread is
  // coefficient / |A|; rounding contributes variance 1/12 (raw units squared).
  const double total = depth_sigma_coefficient / -kBurrusA;
  const double variance = total * total - (quantized ? 1.0 / 12.0 : 0.0);
  return variance > 0.0 ? std::sqrt(variance) : 0.0;
}

}  // namespace sqgrasp::kinect
