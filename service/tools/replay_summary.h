// What a replay did, for `rimodo replay --summary-json` and fleets of logs: the pipeline's counters,
// the calibrations it ended with, and the time share of each state rimodo published (every
// enumerated or one-bit signal of RIMODO_STATUS and RIMODO_SPEED, decoded from the output frames
// as a receiver on the bus would, so the shares are of what went out, frame by frame).
#pragma once

#include <filesystem>
#include <map>
#include <memory>
#include <string>

#include <nlohmann/json.hpp>

#include "can/frame.h"
#include "can/message_codec.h"
#include "service/node/pipeline.h"

namespace rimodo::service {

class ReplaySummary {
 public:
  explicit ReplaySummary(const Pipeline& pipeline);

  // Each output frame, as it is written.
  void Observe(const can::TimedFrame& out);

  // "MSG.SIG" -> value label -> frames. The label is the DBC's choice name (VAL_), else the number.
  const std::map<std::string, std::map<std::string, uint64_t>>& counts() const { return counts_; }

  // The whole summary. input/output/config are the files' names; read the pipeline at its end.
  nlohmann::ordered_json ToJson(const std::filesystem::path& input, const std::filesystem::path& output,
                                const std::filesystem::path& config, int exit_code) const;

 private:
  const Pipeline& pipeline_;
  can::MessageCodec codec_;
  const dbc::Message* status_ = nullptr;
  const dbc::Message* speed_ = nullptr;
  std::map<std::string, std::map<std::string, uint64_t>> counts_;
};

}  // namespace rimodo::service
