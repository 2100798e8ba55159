#include "sim/frame_log.h"

#include <algorithm>

#include "can/candump_log.h"
#include "can/secoc_gate.h"

namespace rimodo::sim {

Status FrameLog::Push(double t_s, const Expected<can::Frame>& frame) {
  if (!frame) return MakeError(frame.error());
  events_.push_back({Stamp(t_s), static_cast<int>(events_.size()), *frame});
  return Status::Ok();
}

Status FrameLog::SignWith(const dbc::Database& rimodo_dbc, const dbc::SecOcKey& key) {
  auto directory = dbc::SecOcDirectory::Build(rimodo_dbc);
  if (!directory) return MakeError(directory.error());
  secoc_ = std::make_unique<dbc::SecOcDirectory>(std::move(*directory));
  key_ = key;
  return Status::Ok();
}

Status FrameLog::Write(const std::filesystem::path& path, const std::string& iface) {
  std::sort(events_.begin(), events_.end(),
            [](const Event& a, const Event& b) { return a.t_ns != b.t_ns ? a.t_ns < b.t_ns : a.order < b.order; });
  std::optional<can::SecOcFrameSigner> signer;
  if (secoc_ && key_) {
    auto cmac = dbc::Cmac::Create(*key_);
    if (!cmac) return MakeError(cmac.error());
    signer.emplace(*secoc_, std::move(*cmac));
  }
  auto writer = can::CandumpWriter::Create(path);
  if (!writer) return MakeError(writer.error());
  for (const Event& e : events_) {
    writer->Write(can::TimedFrame{e.t_ns, iface, e.frame});
    if (!signer) continue;
    auto auth = signer->AuthFor(e.frame);
    if (!auth) return MakeError(auth.error());
    if (auth->has_value()) writer->Write(can::TimedFrame{e.t_ns, iface, **auth});
  }
  return writer->Close();
}

}  // namespace rimodo::sim
