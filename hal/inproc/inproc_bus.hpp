// An in-process CAN bus for unit tests: every endpoint sees every frame the others send
// (as on a real bus, a sender does not receive its own frames). Single-threaded; the
// test steps the master and the simulated nodes in turn.
//
// Faults can be injected, in the manner of lely-core's virtual bus: drop frames whose id
// matches a mask (for a count or forever), fail the next N sends of one endpoint, or take
// an endpoint off the bus. Queues are fixed at construction; a full queue drops the frame
// and counts it, like a controller overrun.
#pragma once

#include <cstdint>
#include <memory>
#include <vector>

#include "sqgrasp/hal/can.hpp"

namespace sqgrasp::hal {

class InprocBus {
 public:
  class Endpoint final : public CanTransport {
   public:
    CanResult Send(const CanFrame& frame) override;
    CanResult Receive(CanFrame* frame) override;
    const char* last_error() const override { return error_; }
    const char* name() const override { return "inproc"; }
    std::uint64_t overruns() const { return overruns_; }

   private:
    friend class InprocBus;
    Endpoint(InprocBus* bus, std::size_t queue_capacity) : bus_(bus), rx_(queue_capacity) {}
    InprocBus* bus_;
    Ring<CanFrame> rx_;
    int fail_sends_{0};
    bool detached_{false};
    std::uint64_t overruns_{0};
    char error_[96]{};
  };

  // Up to `max_endpoints` endpoints, each with a receive queue of `queue_capacity` frames.
  explicit InprocBus(int max_endpoints = 8, std::size_t queue_capacity = 1024);

  // Owned by the bus; nullptr when all endpoints are taken.
  Endpoint* Attach();

  // Frames with (id & mask) == (match & mask) are lost: the next `count` of them, or all
  // when count < 0. Several rules may be active (up to 8).
  void DropFrames(std::uint32_t match, std::uint32_t mask, int count);
  void ClearDrops() { drop_count_ = 0; }
  // The next `count` sends from `ep` fail with kError.
  static void FailSends(Endpoint* ep, int count) { ep->fail_sends_ = count; }
  // An endpoint off the bus neither sends nor receives (a node whose cable was pulled).
  static void Detach(Endpoint* ep, bool detached) { ep->detached_ = detached; }

  std::uint64_t frames_sent() const { return frames_sent_; }
  std::uint64_t frames_dropped() const { return frames_dropped_; }

 private:
  struct DropRule {
    std::uint32_t match{0};
    std::uint32_t mask{0};
    int count{0};
  };
  bool ShouldDrop(std::uint32_t id);
  void Deliver(const Endpoint* from, const CanFrame& frame);

  std::vector<std::unique_ptr<Endpoint>> endpoints_;  // reserved at construction
  int max_endpoints_;
  std::size_t queue_capacity_;
  DropRule drops_[8]{};
  int drop_count_{0};
  std::uint64_t frames_sent_{0};
  std::uint64_t frames_dropped_{0};
};

}  // namespace sqgrasp::hal
