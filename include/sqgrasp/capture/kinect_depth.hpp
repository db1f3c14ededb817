// The Kinect v1 depth model shared by everything that touches raw sensor values: the
// synthetic Kinect (scene.hpp), the fakenect recorder and the libfreenect capture.
//
// The device reports an 11-bit raw disparity per pixel (0..2047, 2047 = no reading).
// N. Burrus' calibration turns it into depth z (metres, along the optical axis):
//   z = 1 / (raw * kBurrusA + kBurrusB),  kBurrusA = -0.0030711016, kBurrusB = 3.3309495161
// (reference.md section 2). One raw step therefore spans dz = |kBurrusA| z^2, about
// 3.1 mm at 1 m. The random error model is Khoshelham & Elberink 2012 (reference.md
// section 5): disparity noise of about half a pixel, giving sigma_z = 1.425e-3 z^2.
#pragma once

#include <cstdint>

namespace sqgrasp::kinect {

inline constexpr double kBurrusA = -0.0030711016;  // 1/m per raw unit
inline constexpr double kBurrusB = 3.3309495161;   // 1/m
inline constexpr std::uint16_t kNoReading = 2047;
inline constexpr std::uint16_t kMaxValidRaw = 2046;

// Depth (m) of a raw disparity; 0 for kNoReading and for raw values at or beyond the
// formula's pole (raw >= 1085 would give infinite or negative depth).
double DepthFromRaw(std::uint16_t raw);
// The same formula on a real-valued (sub-step) disparity; 0 where it has no positive depth.
double DepthFromRawContinuous(double raw);
// Real-valued raw disparity of a depth z > 0 (the inverse of the formula); no rounding.
double RawFromDepthContinuous(double z);
// Nearest whole raw disparity of depth z, or kNoReading when z <= 0 or the rounded value
// leaves 0..kMaxValidRaw or has no positive depth.
std::uint16_t RawFromDepth(double z);

// Depth span of one raw step at depth z: |kBurrusA| z^2 (to first order), metres.
double RawStepAtDepth(double z);

// Khoshelham & Elberink: the random depth error has sigma_z = coefficient * z^2.
inline constexpr double kDepthSigmaCoefficient = 1.425e-3;  // 1/m

// The raw-disparity noise sigma (raw units) that, together with rounding to whole raw
// steps when `quantized` (which adds a uniform error of variance 1/12 step^2), gives a
// total depth error spread of `depth_sigma_coefficient * z^2`. The Burrus and
// Khoshelham slopes differ slightly (3.07e-3 vs 2.85e-3), so the model is stated as the
// observable depth spread and converted here. Returns 0 when rounding alone already
// exceeds the requested spread.
double RawNoiseSigma(double depth_sigma_coefficient, bool quantized);

}  // namespace sqgrasp::kinect
