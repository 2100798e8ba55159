// The fault injector's sensor faults (sim/fault_injector.h) applied to frames one at a time, as a
// faulty sensor sends them: for the cars that run in a loop (`rimodo sim --live`, the closed loop on
// simulated time), whose frames depend on the commands and so cannot be mutated as a log first.
//
// The kinds: the wheels' value faults, with the fault injector's syntax and meaning
//   swap-wheels   (wheels)             the left wheel's frames go out as the right's and vice versa
//   axle-sign     (left|right)         gyro and accelerometer y and z negated
//   gyro-zero     (left|right|wheels)  the gyro reads 0 rad/s on all axes
//   gyro-stuck    (left|right|wheels)  the gyro held at its values at onset
// START and DURATION are on the stream's clock (the t_s given to Apply). As in the log injector a
// changed frame is re-encoded with a correct CRC, and from the first one on every frame of its
// (outgoing) message is renumbered so that its COUNTER sequence runs on without a jump, keeping the
// gaps of the frames' own stream (a lost sample stays a one-frame gap): rimodo must catch these by
// redundancy, not by E2E.
#pragma once

#include <cstdint>
#include <map>
#include <optional>
#include <string_view>
#include <utility>
#include <vector>

#include "can/frame.h"
#include "can/message_codec.h"
#include "can/messages/message_catalog.h"
#include "common/expected.h"
#include "dbc/e2e.h"
#include "sim/fault_injector.h"

namespace rimodo::service {

class StreamFaultInjector {
 public:
  // Whether the kind can be applied frame by frame (the list above).
  static bool Supports(sim::FaultKind kind);
  // The catalog (bound, with its databases) must outlive the injector. An error (ErrorKind::kUsage)
  // names a fault whose kind is not in the list above.
  static Expected<StreamFaultInjector> Create(const messages::Catalog& catalog, std::vector<sim::FaultSpec> faults);

  // The frame the car sends at t_s, as the faulty sensors send it.
  can::Frame Apply(double t_s, const can::Frame& frame);
  uint64_t frames_changed() const { return changed_; }
  uint64_t frames_renumbered() const { return renumbered_; }  // not changed, renumbered to keep the sequence

 private:
  StreamFaultInjector(const messages::Catalog& catalog, std::vector<sim::FaultSpec> faults);
  using Key = std::pair<uint32_t, bool>;  // (id, extended)
  std::optional<messages::MessageId> Identify(const can::Frame& f) const;
  const std::optional<dbc::E2eLayout>& Layout(messages::MessageId id);
  std::optional<int> Counter(messages::MessageId id, const can::Frame& f);  // if its CRC checks out
  can::MessageCodec& Codec(messages::MessageId id);
  // Decodes the frame as T, changes it, re-encodes it (the message may change: the wheels' side).
  template <typename T, typename F>
  bool Modify(messages::MessageId id, can::Frame* f, F&& change);

  const messages::Catalog* catalog_;
  std::vector<sim::FaultSpec> faults_;
  std::vector<can::MessageCodec> codecs_;  // by bus: rimodo, vehicle
  std::map<messages::MessageId, std::optional<dbc::E2eLayout>> layouts_;
  std::map<Key, int> source_counter_;  // each incoming message's last COUNTER
  struct Out {
    bool renumber = false;
    int counter = -1;  // the last COUNTER sent
  };
  std::map<Key, Out> out_;
  std::map<std::pair<size_t, messages::MessageId>, messages::WheelGyro> held_;  // gyro-stuck, by fault
  uint64_t changed_ = 0, renumbered_ = 0;
};

}  // namespace rimodo::service
