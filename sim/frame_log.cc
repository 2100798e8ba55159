#include "sim/frame_log.h"

#include <algorithm>

#include "can/candump_log.h"

namespace rimodo::sim {

Status FrameLog::Push(double t_s, const Expected<can::Frame>& frame) {
  if (!frame) return MakeError(frame.error());
  events_.push_back({Stamp(t_s), static_cast<int>(events_.size()), *frame});
  return Status::Ok();
}

Status FrameLog::Write(const std::filesystem::path& path, const std::string& iface) {
  std::sort(events_.begin(), events_.end(),
            [](const Event& a, const Event& b) { return a.t_ns != b.t_ns ? a.t_ns < b.t_ns : a.order < b.order; });
  auto writer = can::CandumpWriter::Create(path);
  if (!writer) return MakeError(writer.error());
  for (const Event& e : events_) writer->Write(can::TimedFrame{e.t_ns, iface, e.frame});
  return writer->Close();
}

}  // namespace rimodo::sim
