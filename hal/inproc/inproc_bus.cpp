// The in-process bus (see inproc_bus.hpp).
#include "inproc/inproc_bus.hpp"

#include <cstdio>

namespace sqgrasp::hal {

InprocBus::InprocBus(int max_endpoints, std::size_t queue_capacity)
    : max_endpoints_(max_endpoints), queue_capacity_(queue_capacity) {
  endpoints_.reserve(static_cast<std::size_t>(max_endpoints));
}

InprocBus::Endpoint* InprocBus::Attach() {
  if (static_cast<int>(endpoints_.size()) >= max_endpoints_) return nullptr;
  endpoints_.emplace_back(new Endpoint(this, queue_capacity_));
  return endpoints_.back().get();
}

void InprocBus::DropFrames(std::uint32_t match, std::uint32_t mask, int count) {
  if (drop_count_ == 8) return;
  drops_[drop_count_++] = DropRule{match, mask, count};
}

bool InprocBus::ShouldDrop(std::uint32_t id) {
  for (int i = 0; i < drop_count_; ++i) {
    DropRule& r = drops_[i];
    if (r.count == 0 || (id & r.mask) != (r.match & r.mask)) continue;
    if (r.count > 0) --r.count;
    return true;
  }
  return false;
}

void InprocBus::Deliver(const Endpoint* from, const CanFrame& frame) {
  ++frames_sent_;
  if (ShouldDrop(frame.id)) {
    ++frames_dropped_;
    return;
  }
  for (const auto& ep : endpoints_) {
    if (ep.get() == from || ep->detached_) continue;
    if (!ep->rx_.Push(frame)) ++ep->overruns_;
  }
}

CanResult InprocBus::Endpoint::Send(const CanFrame& frame) {
  if (fail_sends_ > 0) {
    --fail_sends_;
    std::snprintf(error_, sizeof(error_), "inproc: injected send failure");
    return CanResult::kError;
  }
  if (detached_) return CanResult::kOk;  // the frame goes nowhere, as on a cut cable
  bus_->Deliver(this, frame);
  return CanResult::kOk;
}

CanResult InprocBus::Endpoint::Receive(CanFrame* frame) {
  return rx_.Pop(frame) ? CanResult::kOk : CanResult::kEmpty;
}

}  // namespace sqgrasp::hal
