// Args parsing and the small file helpers shared by the subcommands.
#include "cli.hpp"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <fstream>
#include <sstream>

#include "sqgrasp/io/config_file.hpp"

namespace sqgrasp::cli {
namespace {

bool Contains(std::initializer_list<const char*> list, const std::string& name) {
  return std::any_of(list.begin(), list.end(), [&](const char* f) { return name == f; });
}

}  // namespace

bool Args::Parse(std::initializer_list<const char*> value_flags,
                 std::initializer_list<const char*> bool_flags, int max_positional) {
  for (std::size_t i = 0; i < argv_.size(); ++i) {
    const std::string& a = argv_[i];
    if (a == "--help" || a == "-h") return false;
    if (a.rfind("--", 0) != 0 || a.size() == 2) {
      if (static_cast<int>(positional_.size()) >= max_positional) {
        throw UsageError("unexpected argument '" + a + "' (see sqgrasp " + command_ + " --help)");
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
      throw UsageError("unknown flag '" + name + "' (see sqgrasp " + command_ + " --help)");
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
    throw UsageError(flag + ": expected a number, got '" + *v + "'");
  }
  if (d < lo || d > hi) {
    std::ostringstream s;
    s << flag << ": must be in [" << lo << ", " << hi << "], got " << *v;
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
    throw UsageError(flag + ": expected a whole number, got '" + *v + "'");
  }
  if (n < lo || n > hi) {
    throw UsageError(flag + ": must be in [" + std::to_string(lo) + ", " + std::to_string(hi) +
                     "], got " + *v);
  }
  return n;
}

bool Args::GetOnOff(const std::string& flag, bool fallback) const {
  const auto v = Get(flag);
  if (!v) return fallback;
  if (*v == "on" || *v == "true" || *v == "1") return true;
  if (*v == "off" || *v == "false" || *v == "0") return false;
  throw UsageError(flag + ": expected on or off, got '" + *v + "'");
}

std::vector<double> Args::GetList(const std::string& flag, int count) const {
  const std::string v = Require(flag);
  std::vector<double> out;
  std::stringstream ss(v);
  std::string item;
  while (std::getline(ss, item, ',')) {
    char* end = nullptr;
    const double d = std::strtod(item.c_str(), &end);
    if (item.empty() || *end != '\0' || !std::isfinite(d)) {
      throw UsageError(flag + ": expected " + std::to_string(count) +
                       " comma-separated numbers, got '" + v + "'");
    }
    out.push_back(d);
  }
  if (static_cast<int>(out.size()) != count) {
    throw UsageError(flag + ": expected " + std::to_string(count) +
                     " comma-separated numbers, got '" + v + "'");
  }
  return out;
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

io::PcdData ReadPcd(const std::string& path) {
  try {
    return io::ReadPcdFile(path);
  } catch (const io::FormatError& e) {
    throw InputError(e.what());
  }
}

void WritePly(const std::string& path, const io::PlyData& ply) {
  try {
    io::WritePlyFile(path, ply, io::PlyEncoding::kBinary);
  } catch (const io::FormatError& e) {
    throw InputError(e.what());
  }
}

std::string ReadFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path + ": cannot open (" + std::strerror(errno) + ")");
  std::ostringstream s;
  s << in.rdbuf();
  if (in.bad()) throw InputError(path + ": read error");
  return s.str();
}

void WriteFile(const std::string& path, const std::string& bytes) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  if (!out) throw InputError(path + ": cannot open for writing (" + std::strerror(errno) + ")");
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  if (!out) throw InputError(path + ": write error");
}

}  // namespace sqgrasp::cli
