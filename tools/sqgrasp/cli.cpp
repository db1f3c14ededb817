// Args parsing and the small file helpers shared by the subcommands.
#include "cli.hpp"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <sstream>

#include "sqgrasp/hal/canopen_objects.hpp"
#include "sqgrasp/hal/cia402.hpp"
#include "sqgrasp/io/config_file.hpp"
#include "sqgrasp/io/file_bytes.hpp"

namespace sqgrasp::cli {
namespace {

bool Contains(std::initializer_list<const char*> list, const std::string& name) {
  return std::any_of(list.begin(), list.end(), [&](const char* f) { return name == f; });
}

}  // namespace

std::string Quoted(std::string_view text) {
  const std::string shown = io::ShownPath(text);
  return shown.front() == '\'' ? shown : "'" + shown + "'";
}

bool Args::Parse(std::initializer_list<const char*> value_flags,
                 std::initializer_list<const char*> bool_flags, int max_positional) {
  for (std::size_t i = 0; i < argv_.size(); ++i) {
    const std::string& a = argv_[i];
    if (a == "--help" || a == "-h") return false;
    if (a.rfind("--", 0) != 0 || a.size() == 2) {
      if (static_cast<int>(positional_.size()) >= max_positional) {
        throw UsageError("unexpected argument " + Quoted(a) + " (see sqgrasp " + command_ +
                         " --help)");
      }
      positional_.push_back(a);
      continue;
    }
    std::string name = a;
    std::optional<std::string> value;
    if (const auto eq = a.find('='); eq != std::string::npos) {
      name = a.substr(0, eq);
      value = a.substr(eq + 1);
    }
    if (Contains(value_flags, name)) {
      if (!value) {
        if (i + 1 >= argv_.size()) throw UsageError(name + " needs a value");
        value = argv_[++i];
      }
      values_.emplace_back(name, *value);
    } else if (Contains(bool_flags, name)) {
      if (value) throw UsageError(name + " takes no value");
      values_.emplace_back(name, "");
    } else {
      throw UsageError("unknown flag " + Quoted(name) + " (see sqgrasp " + command_ + " --help)");
    }
  }
  return true;
}

bool Args::Has(const std::string& flag) const {
  return std::any_of(values_.begin(), values_.end(),
                     [&](const auto& kv) { return kv.first == flag; });
}

std::optional<std::string> Args::Get(const std::string& flag) const {
  std::optional<std::string> last;
  for (const auto& [k, v] : values_) {
    if (k == flag) last = v;
  }
  return last;
}

std::string Args::Require(const std::string& flag) const {
  auto v = Get(flag);
  if (!v) throw UsageError(flag + " is required (see sqgrasp " + command_ + " --help)");
  return *v;
}

double Args::GetDouble(const std::string& flag, double fallback, double lo, double hi) const {
  const auto v = Get(flag);
  if (!v) return fallback;
  char* end = nullptr;
  errno = 0;
  const double d = std::strtod(v->c_str(), &end);
  if (v->empty() || *end != '\0' || errno != 0 || !std::isfinite(d)) {
    throw UsageError(flag + ": expected a number, got " + Quoted(*v));
  }
  if (d < lo || d > hi) {
    std::ostringstream s;
    s << flag << ": must be in [" << lo << ", " << hi << "], got " << Quoted(*v);
    throw UsageError(s.str());
  }
  return d;
}

long Args::GetInt(const std::string& flag, long fallback, long lo, long hi) const {
  const auto v = Get(flag);
  if (!v) return fallback;
  char* end = nullptr;
  errno = 0;
  const long n = std::strtol(v->c_str(), &end, 10);
  if (v->empty() || *end != '\0' || errno != 0) {
    throw UsageError(flag + ": expected a whole number, got " + Quoted(*v));
  }
  if (n < lo || n > hi) {
    throw UsageError(flag + ": must be in [" + std::to_string(lo) + ", " + std::to_string(hi) +
                     "], got " + Quoted(*v));
  }
  return n;
}

bool Args::GetOnOff(const std::string& flag, bool fallback) const {
  const auto v = Get(flag);
  if (!v) return fallback;
  if (*v == "on" || *v == "true" || *v == "1") return true;
  if (*v == "off" || *v == "false" || *v == "0") return false;
  throw UsageError(flag + ": expected on or off, got " + Quoted(*v));
}

std::vector<double> Args::GetList(const std::string& flag, int count, double lo, double hi) const {
  const std::string v = Require(flag);
  auto bad = [&] {
    return UsageError(flag + ": expected " + std::to_string(count) +
                      " comma-separated numbers, got " + Quoted(v));
  };
  std::vector<double> out;
  std::stringstream ss(v);
  std::string item;
  while (std::getline(ss, item, ',')) {
    char* end = nullptr;
    errno = 0;
    const double d = std::strtod(item.c_str(), &end);
    if (item.empty() || *end != '\0' || errno == ERANGE || !std::isfinite(d)) throw bad();
    if (d < lo || d > hi) {
      std::ostringstream s;
      s << flag << ": each number must be in [" << lo << ", " << hi << "], got " << Quoted(v);
      throw UsageError(s.str());
    }
    out.push_back(d);
  }
  if (!v.empty() && v.back() == ',') throw bad();
  if (static_cast<int>(out.size()) != count) throw bad();
  return out;
}

void CheckSimFaultSpec(const std::string& spec) {
  const auto bad = [&](const std::string& why) {
    return UsageError("--sim-fault " + Quoted(spec) + ": " + why +
                      " (overcurrent:NODE[:STATE], silent-heartbeat:NODE[:MS], no-sdo:NODE, "
                      "gripper-empty)");
  };
  auto whole = [](const std::string& text, long lo, long hi) {
    if (text.empty() || text.size() > 9 ||
        text.find_first_not_of("0123456789") != std::string::npos) {
      return false;
    }
    const long n = std::stol(text);
    return n >= lo && n <= hi;
  };
  std::vector<std::string> parts;
  std::stringstream ss(spec);
  std::string part;
  while (std::getline(ss, part, ':')) parts.push_back(part);
  if (!spec.empty() && spec.back() == ':') parts.emplace_back();
  if (parts.empty()) throw bad("empty");
  const std::string& kind = parts[0];
  if (kind == "gripper-empty") {
    if (parts.size() != 1) throw bad("gripper-empty takes no node");
    return;
  }
  if (kind != "overcurrent" && kind != "silent-heartbeat" && kind != "no-sdo") {
    throw bad("unknown fault " + Quoted(kind));
  }
  if (parts.size() < 2 || !whole(parts[1], 1, hal::canopen::kMaxNodeId)) {
    throw bad("the node must be a whole number 1 to " + std::to_string(hal::canopen::kMaxNodeId));
  }
  const std::size_t max_parts = kind == "no-sdo" ? 2 : 3;
  if (parts.size() > max_parts) throw bad("too many fields");
  if (parts.size() == 3) {
    if (kind == "silent-heartbeat" && !whole(parts[2], 0, 3600000)) {
      throw bad("MS must be a whole number of milliseconds, 0 to 3600000");
    }
    if (kind == "overcurrent") {
      using hal::cia402::State;
      bool known = false;
      for (State st : {State::kSwitchOnDisabled, State::kReadyToSwitchOn, State::kSwitchedOn,
                       State::kOperationEnabled, State::kQuickStopActive}) {
        known = known || parts[2] == hal::cia402::ToString(st);
      }
      if (!known) throw bad("unknown state " + Quoted(parts[2]));
    }
  }
}

Config LoadConfigOrDefault(const Args& args) {
  const auto path = args.Get("--config");
  if (!path) return Config{};
  try {
    return io::LoadConfigFile(*path);
  } catch (const io::ConfigError& e) {
    throw UsageError(e.what());
  }
}

std::unique_ptr<Pipeline> MakePipeline(const PipelineOptions& options) {
  try {
    return std::make_unique<Pipeline>(options);
  } catch (const std::invalid_argument& e) {
    throw UsageError(std::string("configuration: ") + e.what());
  }
}

io::PcdData ReadPcd(const std::string& path, std::size_t max_points, const char* capacity) {
  try {
    if (capacity != nullptr) {
      const io::PcdHeader h = io::ReadPcdHeaderFile(path);
      if (h.points > max_points) {
        throw InputError(io::ShownPath(path) + ": " + std::to_string(h.points) + " points (" +
                         std::to_string(h.width) + "x" + std::to_string(h.height) +
                         ") exceed the capacity of " + std::to_string(max_points) + " (" +
                         capacity + ")");
      }
    }
    return io::ReadPcdFile(path, max_points);
  } catch (const io::FormatError& e) {
    throw InputError(e.what());
  }
}

std::size_t FramePoints(const Capacities& capacities) {
  return static_cast<std::size_t>(capacities.frame_width) *
         static_cast<std::size_t>(capacities.frame_height);
}

void WritePly(const std::string& path, const io::PlyData& ply) {
  try {
    io::WritePlyFile(path, ply, io::PlyEncoding::kBinary);
  } catch (const io::FormatError& e) {
    throw InputError(e.what());
  }
}

std::string ReadFile(const std::string& path) {
  try {
    return io::internal::ReadFileBytes(path);
  } catch (const io::FormatError& e) {
    throw InputError(e.what());
  }
}

void WriteFile(const std::string& path, const std::string& bytes) {
  try {
    io::internal::WriteFileBytes(path, bytes);
  } catch (const io::FormatError& e) {
    throw InputError(e.what());
  }
}

}  // namespace sqgrasp::cli
