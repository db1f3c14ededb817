// bench_scene: how long the synthetic Kinect takes per frame, so benchmarks that render
// hundreds of scenes know their cost. Renders --scenes N random scenes (seeds 1..N, the
// command's defaults: 5 objects of all kinds, 0.9 m, 50 degrees) once each with the full
// sensor model and once without noise, and prints the medians (and 90th percentiles) of
// the placement and per-frame render times (wall and this thread's CPU time), and the
// per-pixel noise spread on a flat table at 0.8, 1.2 and 1.6 m against 1.425e-3 z^2.
//
//   bench_scene [--scenes N]     (default 50)
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <string>
#include <vector>

#include "sqgrasp/sim/scene.hpp"

namespace {

using Clock = std::chrono::steady_clock;

double Ms(Clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}

// CPU time of this thread: on a shared machine wall time also counts the other users.
double CpuMs() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return 1e3 * static_cast<double>(ts.tv_sec) + 1e-6 * static_cast<double>(ts.tv_nsec);
}

double Percentile(std::vector<double> v, double q) {
  std::sort(v.begin(), v.end());
  return v[static_cast<std::size_t>(q * (v.size() - 1) + 0.5)];
}

}  // namespace

int main(int argc, char** argv) {
  using namespace sqgrasp;
  int scenes = 50;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--scenes" && i + 1 < argc) {
      scenes = std::max(1, std::atoi(argv[++i]));
    } else {
      std::fprintf(stderr, "usage: bench_scene [--scenes N]\n");
      return 2;
    }
  }
  SensorFrame frame(Intrinsics::KinectV1Depth(), 32);
  SceneRenderer renderer(32);
  std::vector<double> place_ms, noisy_ms, ideal_ms, noisy_cpu_ms, ideal_cpu_ms;
  for (int seed = 1; seed <= scenes; ++seed) {
    Scene scene;
    const auto t0 = Clock::now();
    const Status s = MakeScene(SceneOptions{}, CameraPose{}, seed, &scene);
    place_ms.push_back(Ms(t0));
    if (!s.ok()) {
      std::fprintf(stderr, "seed %d: %s\n", seed, s.reason());
      return 1;
    }
    auto t1 = Clock::now();
    double c1 = CpuMs();
    if (!renderer.Render(scene, SensorOptions{}, seed, &frame).ok()) return 1;
    noisy_ms.push_back(Ms(t1));
    noisy_cpu_ms.push_back(CpuMs() - c1);
    t1 = Clock::now();
    c1 = CpuMs();
    if (!renderer.Render(scene, SensorOptions::Ideal(), seed, &frame).ok()) return 1;
    ideal_ms.push_back(Ms(t1));
    ideal_cpu_ms.push_back(CpuMs() - c1);
  }
  std::printf("bench_scene: %d scenes, 640x480, 5 objects, 0.9 m, 50 deg\n", scenes);
  std::printf("  placement          median %7.2f ms   p90 %7.2f ms\n", Percentile(place_ms, 0.5),
              Percentile(place_ms, 0.9));
  std::printf("  render, Kinect     median %7.2f ms   p90 %7.2f ms   (CPU median %7.2f ms)\n",
              Percentile(noisy_ms, 0.5), Percentile(noisy_ms, 0.9), Percentile(noisy_cpu_ms, 0.5));
  std::printf("  render, no noise   median %7.2f ms   p90 %7.2f ms   (CPU median %7.2f ms)\n",
              Percentile(ideal_ms, 0.5), Percentile(ideal_ms, 0.9), Percentile(ideal_cpu_ms, 0.5));

  std::printf("  depth noise on a flat table seen straight down (all defects on):\n");
  for (double z : {0.8, 1.2, 1.6}) {
    Scene scene;
    SceneOptions options;
    options.objects = 0;
    if (!MakeScene(options, {z, 90.0, 0.0}, 1, &scene).ok()) return 1;
    if (!renderer.Render(scene, SensorOptions{}, 1, &frame).ok()) return 1;
    double sum = 0.0, sum2 = 0.0;
    long n = 0;
    for (std::size_t i = 0; i < frame.cloud.size(); ++i) {
      if (std::abs(frame.true_depth[i] - z) > 1e-4 || !IsFinite(frame.cloud[i])) continue;
      const double e = frame.cloud[i].z() - z;
      sum += e;
      sum2 += e * e;
      ++n;
    }
    const double mean = sum / n;
    const double sigma = std::sqrt(sum2 / n - mean * mean);
    const double model = kinect::kDepthSigmaCoefficient * z * z;
    std::printf("    z %.1f m: sigma %.2f mm, model %.2f mm (ratio %.3f), mean %+.3f mm, %ld px\n",
                z, 1e3 * sigma, 1e3 * model, sigma / model, 1e3 * mean, n);
  }
  return 0;
}
