// libFuzzer target: the YAML configuration loader with its whole validation
// (io/config_file.hpp). Every input must load into a Config or throw one ConfigError
// line; any other exception (yaml-cpp's own included), a crash, leak, hang or an
// allocation above the limit is a finding. An accepted configuration must also be one
// the pipeline accepts, within the memory budget and the fit's work bound.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string>
#include <string_view>

#include "sqgrasp/io/config_file.hpp"

namespace {

void Check(bool ok) {
  if (!ok) std::abort();
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace sqgrasp;
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    const Config c = io::LoadConfigText(text, "fuzz.yaml");
    Check(c.pipeline.Validate().ok());
    Check(io::EstimateMemoryBytes(c.pipeline) <=
          (static_cast<std::uint64_t>(c.pipeline.capacities.memory_budget_mb) << 20));
    Check(io::FitWorkPerFrame(c.pipeline) <= io::kMaxFitWorkPerFrame);
  } catch (const io::ConfigError& e) {
    const std::string_view msg = e.what();
    Check(msg.rfind("fuzz.yaml", 0) == 0);
    Check(msg.find('\n') == std::string_view::npos);
  }
  return 0;
}
