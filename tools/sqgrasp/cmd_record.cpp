// `sqgrasp record`: writes a fakenect recording (capture/fakenect_recording.hpp) from
// synthetic scenes or from PCD files, with the ground truth beside it, so that the
// libfreenect capture path runs without a device. Files: docs/output.md.
#include <cstdio>
#include <filesystem>
#include <sstream>
#include <string>
#include <vector>

#include "commands.hpp"
#include "sqgrasp/capture/fakenect_recording.hpp"
#include "sqgrasp/io/json.hpp"
#include "sqgrasp/io/pcd.hpp"
#include "sqgrasp/sim/ground_truth.hpp"
#include "sqgrasp/sim/synthetic_source.hpp"

namespace sqgrasp::cli {
namespace {

constexpr const char* kUsage =
    "usage: sqgrasp record --out DIR [--frames N] [--seed S] [--objects K] [--kinds LIST]\n"
    "                      [--noise on|off] [--rgb on|off] [--from FILE.pcd[,FILE.pcd...]]\n"
    "                      [--config FILE]\n"
    "\n"
    "Writes a folder that Debian's fakenect (libfreenect0.5) replays in place of a Kinect v1:\n"
    "INDEX.txt, d-<time>-<timestamp>.pgm (raw 11-bit disparity, little-endian uint16) and,\n"
    "with colour, r-<time>-<timestamp>.ppm, frames 1/30 s apart; and ground_truth/NNNN.json\n"
    "per frame (fakenect ignores what INDEX.txt does not list). Replay it with\n"
    "  LD_LIBRARY_PATH=<fakenect dir of dpkg -L libfreenect0.5> FAKENECT_PATH=DIR \\\n"
    "    sqgrasp capture --config FILE   (capture.source: kinect)\n"
    "\n"
    "  --frames N        synthetic scenes to record (default 30)\n"
    "  --seed S          scene k has seed S + k (default: capture.synthetic.seed)\n"
    "  --objects K       objects per scene (default: capture.synthetic.objects)\n"
    "  --kinds LIST      as `sqgrasp scene --kinds` (default: capture.synthetic.kinds)\n"
    "  --noise on|off    the synthetic Kinect's defects (default: capture.synthetic.noise)\n"
    "  --rgb on|off      write the RGB images (default on)\n"
    "  --from FILES      record these 640x480 organized PCD files instead (comma-separated);\n"
    "                    depth z becomes the nearest whole raw disparity (half to even)\n"
    "  --config FILE     the capture.synthetic, scene and sensor sections\n"
    "Prints one JSON line (schema sqgrasp/1): out, frames, source, rgb.\n";

std::vector<std::string> SplitList(const std::string& list) {
  std::vector<std::string> items;
  std::stringstream ss(list);
  std::string item;
  while (std::getline(ss, item, ',')) {
    if (!item.empty()) items.push_back(item);
  }
  return items;
}

std::string GroundTruthName(const std::string& out, int k) {
  char name[32];
  std::snprintf(name, sizeof(name), "/ground_truth/%04d.json", k);
  return out + name;
}

}  // namespace

int RunRecord(Args& args) {
  if (!args.Parse({"--out", "--frames", "--seed", "--objects", "--kinds", "--noise", "--rgb",
                   "--from", "--config"},
                  {})) {
    std::fputs(kUsage, stdout);
    return kExitOk;
  }
  const std::string out = args.Require("--out");
  const Config config = LoadConfigOrDefault(args);
  const bool with_rgb = args.GetOnOff("--rgb", true);
  capture::SyntheticSourceOptions options = config.capture.synthetic;
  options.frames = static_cast<int>(args.GetInt("--frames", 30, 1, 100000));
  options.seed = static_cast<std::uint64_t>(
      args.GetInt("--seed", static_cast<long>(options.seed), 0, 0x7fffffffffffffffL));
  options.objects = static_cast<int>(args.GetInt("--objects", options.objects, 0, 30));
  options.noise = args.GetOnOff("--noise", options.noise);
  if (const auto kinds = args.Get("--kinds")) {
    if (*kinds == "all") {
      options.kinds = kAllObjectKinds;
    } else {
      options.kinds = 0;
      for (const std::string& item : SplitList(*kinds)) {
        ObjectKind kind{};
        if (!ParseObjectKind(item, &kind)) throw UsageError("--kinds: unknown kind '" + item + "'");
        options.kinds |= KindBit(kind);
      }
    }
  }
  if (const Status s = options.Validate(); !s.ok()) throw UsageError(s.reason());
  const Intrinsics& intrinsics = config.pipeline.camera.intrinsics;
  if (intrinsics.width != capture::kRecordingWidth ||
      intrinsics.height != capture::kRecordingHeight)
    throw UsageError("camera: a Kinect recording is 640x480");

  std::vector<std::uint16_t> raw(static_cast<std::size_t>(capture::kRecordingWidth) *
                                 capture::kRecordingHeight);
  const char* source = "synthetic";
  try {
    capture::FakenectRecordingWriter writer(out);
    std::error_code ec;
    std::filesystem::create_directories(out + "/ground_truth", ec);
    if (const auto from = args.Get("--from")) {
      source = "pcd";
      const std::vector<std::string> files = SplitList(*from);
      if (files.empty()) throw UsageError("--from: no file given");
      for (const std::string& file : files) {
        io::PcdData pcd = io::ReadPcdFile(file);
        if (pcd.cloud.width() != capture::kRecordingWidth ||
            pcd.cloud.height() != capture::kRecordingHeight)
          throw InputError(file + ": " + std::to_string(pcd.cloud.width()) + "x" +
                           std::to_string(pcd.cloud.height()) +
                           " points; a Kinect recording needs an organized 640x480 cloud");
        capture::RawFromCloud(pcd.cloud, raw.data());
        std::vector<Rgb> rgb;
        if (with_rgb && pcd.cloud.has_rgb()) {
          rgb.resize(pcd.cloud.size());
          for (std::size_t i = 0; i < rgb.size(); ++i) rgb[i] = pcd.cloud.rgb(i);
        }
        const int k = writer.frames();
        writer.Add(raw.data(), rgb.empty() ? nullptr : rgb.data());
        io::JsonWriter j;
        j.BeginObject().Field("schema", io::kSchema).Field("source", "pcd").Field("file", file);
        j.Field("raw_rounding", "nearest whole raw disparity of z, half to even");
        j.EndObject();
        WriteFile(GroundTruthName(out, k), j.str() + "\n");
      }
    } else {
      SyntheticFrame frame;
      for (int k = 0; k < options.frames; ++k) {
        if (const Status s =
                RenderSyntheticFrame(options, config.scene, config.sensor, intrinsics, k, &frame);
            !s.ok()) {
          throw UsageError("scene " + std::to_string(k) + ": " + s.reason());
        }
        writer.Add(frame.frame.raw_disparity.data(), with_rgb ? frame.frame.rgb.data() : nullptr);
        io::WriteGroundTruthFile(GroundTruthName(out, k), frame.scene, frame.frame, frame.sensor,
                                 frame.provenance);
      }
    }
    writer.Finish();
    io::JsonWriter j;
    j.BeginObject().Field("schema", io::kSchema).Field("out", out);
    j.Field("frames", writer.frames()).Field("source", source).Field("rgb", with_rgb);
    j.EndObject();
    std::puts(j.str().c_str());
  } catch (const io::FormatError& e) {
    throw InputError(e.what());
  }
  return kExitOk;
}

}  // namespace sqgrasp::cli
