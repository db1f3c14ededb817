// PLY (Stanford polygon format) writer for coloured points and triangle meshes, so that
// results open in MeshLab, Open3D or CloudCompare; and a reader of exactly what the writer
// writes, for round-trip tests and tools that reload their own output.
//
// Layout written: `element vertex N` with float x y z and, when colours are given, uchar
// red green blue; then, when there are triangles, `element face M` with
// `property list uchar int vertex_indices`. Encodings: ascii and binary_little_endian.
// Coordinates are written as they are: drop NaN "no reading" points first, since viewers
// do not expect them (an OrganizedCloud keeps them to hold its grid).
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "sqgrasp/core/cloud.hpp"
#include "sqgrasp/io/format_error.hpp"

namespace sqgrasp::io {

enum class PlyEncoding { kAscii, kBinary };  // kBinary = binary_little_endian 1.0

struct PlyData {
  std::vector<Eigen::Vector3f> vertices;
  std::vector<Rgb> colors;                              // empty, or one per vertex
  std::vector<std::array<std::uint32_t, 3>> triangles;  // indices into vertices
};

// Throws FormatError "PATH: ..." when the data are inconsistent (colours not one per vertex,
// an index past the last vertex) or the file cannot be written.
void WritePlyFile(const std::string& path, const PlyData& data, PlyEncoding encoding);
// The same bytes as WritePlyFile; errors are named "PLY".
std::string WritePlyBuffer(const PlyData& data, PlyEncoding encoding);

// Reads what the writer writes (also `float32`/`uint8`/`uint` spellings of the same types);
// anything else, or malformed or truncated data, is a FormatError "NAME: problem".
PlyData ReadPlyBuffer(std::string_view bytes, const std::string& name);

}  // namespace sqgrasp::io
