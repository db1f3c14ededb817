// Loading the YAML configuration file into a validated Config.
#pragma once

#include <string>

#include "sqgrasp/io/config.hpp"
#include "sqgrasp/io/config_reader.hpp"

namespace sqgrasp::io {

// Reads and validates `path`. Keys absent from the file keep their defaults. Throws
// ConfigError with one line "FILE:LINE: key.path: problem" for a missing or unreadable
// file, YAML syntax errors, unknown keys, wrong types, NaN and out-of-range values.
Config LoadConfigFile(const std::string& path);

// The same from YAML text (`name` is used in messages), for tests.
Config LoadConfigText(const std::string& text, const std::string& name);

}  // namespace sqgrasp::io
