// `sqgrasp info FILE.pcd`: reads a point cloud and prints one JSON line describing it
// (shape, encoding, fields, finite points and their bounding box), so a recording can be
// checked before it is fed to the pipeline. Fields are documented in docs/output.md.
#include <cstdio>
#include <limits>

#include "commands.hpp"
#include "sqgrasp/io/json.hpp"
#include "sqgrasp/io/pcd.hpp"

namespace sqgrasp::cli {
namespace {

constexpr const char* kUsage =
    "usage: sqgrasp info FILE.pcd\n"
    "\n"
    "Reads a PCD file (DATA ascii, binary or binary_compressed) and prints one JSON object:\n"
    "width, height, organized, encoding, fields, points (WIDTH*HEIGHT), finite (points whose\n"
    "x, y and z are all finite) and bbox_min/bbox_max over the finite points (null when\n"
    "none), in metres in the file's own frame. A malformed file is one error line, exit 2.\n";

}  // namespace

int RunInfo(Args& args) {
  if (!args.Parse({}, {}, 1)) {
    std::fputs(kUsage, stdout);
    return kExitOk;
  }
  if (args.positional().size() != 1) {
    throw UsageError("needs one FILE.pcd (see sqgrasp info --help)");
  }
  const std::string& path = args.positional()[0];
  const io::PcdData pcd = ReadPcd(path);
  const OrganizedCloud& cloud = pcd.cloud;
  constexpr float kInf = std::numeric_limits<float>::infinity();
  Point3f lo{kInf, kInf, kInf};
  Point3f hi = -lo;
  std::size_t finite = 0;
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    if (!IsFinite(cloud[i])) continue;
    ++finite;
    lo = lo.cwiseMin(cloud[i]);
    hi = hi.cwiseMax(cloud[i]);
  }

  io::JsonWriter w;
  w.BeginObject()
      .Field("schema", io::kSchema)
      .Field("file", path)
      .Field("width", pcd.header.width)
      .Field("height", pcd.header.height)
      .Field("organized", pcd.header.height > 1)
      .Field("encoding", io::ToString(pcd.header.encoding));
  w.Key("fields").BeginArray();
  for (const std::string& f : pcd.header.fields) w.Value(f);
  w.EndArray();
  w.Field("points", pcd.header.points).Field("finite", finite);
  if (finite > 0) {
    w.Field("bbox_min", lo).Field("bbox_max", hi);
  } else {
    w.NullField("bbox_min").NullField("bbox_max");
  }
  w.EndObject();
  std::puts(w.str().c_str());
  return kExitOk;
}

}  // namespace sqgrasp::cli
