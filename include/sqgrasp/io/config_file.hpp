// Loading the YAML configuration file into a validated Config.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>

#include "sqgrasp/io/config.hpp"
#include "sqgrasp/io/config_reader.hpp"

namespace sqgrasp::io {

// A configuration file larger than this is refused before it is parsed (1 MiB; the
// documented config/sqgrasp.yaml is a few kilobytes).
inline constexpr std::size_t kMaxConfigBytes = std::size_t{1} << 20;

// Reads and validates `path`. Keys absent from the file keep their defaults. Throws
// ConfigError with one line "FILE:LINE: key.path: problem" for a missing or unreadable
// file, YAML syntax errors, unknown keys, wrong types, NaN and out-of-range values; also
// for anything but a regular file of at most kMaxConfigBytes (a directory, FIFO or device
// is refused without being read), a NUL byte, an unclosed quote, a key given twice in one
// mapping, a list or mapping used as a key, and nesting deeper than 64 levels. FILE is the
// path as ShownPath() shows it.
Config LoadConfigFile(const std::string& path);

// The fit's work per frame bound: every object fitted with its whole iteration budget
// (point-iterations: points used x LM iterations; one costs about 0.1 us here). A
// configuration above kMaxFitWorkPerFrame is refused at start, so that no setting within
// the keys' ranges can make one frame take minutes.
inline constexpr std::uint64_t kMaxFitWorkPerFrame = 20'000'000;
std::uint64_t FitWorkPerFrame(const PipelineOptions& options);

// An upper estimate of the bytes a Pipeline and its FrameResult allocate at start for these
// options; a configuration needing more than capacities.memory_budget_mb is refused.
std::uint64_t EstimateMemoryBytes(const PipelineOptions& options);

// The same from YAML text (`name` is used in messages), for tests.
Config LoadConfigText(const std::string& text, const std::string& name);

}  // namespace sqgrasp::io
