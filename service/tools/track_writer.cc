#include "service/tools/track_writer.h"

#include <cerrno>
#include <cmath>
#include <cstring>

#include "can/messages/message_catalog.h"

namespace rimodo::service {

Expected<TrackFrame> ParseTrackFrame(const std::string& text) {
  if (text == "map") return TrackFrame::kMap;
  if (text == "odom") return TrackFrame::kOdom;
  return MakeError(ErrorKind::kUsage, "--track-frame '" + text + "' is not map or odom");
}

TrackWriter::TrackWriter(std::FILE* file, bool tum, TrackFrame frame, const Pipeline& pipeline, std::filesystem::path path)
    : file_(file),
      tum_(tum),
      frame_(frame),
      catalog_(pipeline.catalog()),
      codec_(pipeline.rimodo_dbc()),
      path_(std::move(path)),
      pose_(catalog_.message(messages::MessageId::kRimodoPose)),
      odom_(catalog_.message(messages::MessageId::kRimodoOdom)),
      odom_yaw_(catalog_.message(messages::MessageId::kRimodoOdomYaw)) {}

TrackWriter::~TrackWriter() {
  if (file_ != nullptr) std::fclose(file_);
}

Expected<std::unique_ptr<TrackWriter>> TrackWriter::Create(const std::filesystem::path& path, TrackFrame frame,
                                                           const Pipeline& pipeline) {
  std::FILE* f = std::fopen(path.c_str(), "w");
  if (f == nullptr) return MakeError("cannot create track file '" + path.string() + "': " + std::strerror(errno));
  const bool tum = path.extension() == ".tum";
  std::unique_ptr<TrackWriter> w(new TrackWriter(f, tum, frame, pipeline, path));
  if (!tum) std::fprintf(f, "t_s,x_m,y_m,yaw_rad\n");
  return w;
}

void TrackWriter::Row(can::TimeNs t_ns, double x_m, double y_m, double yaw_rad) {
  const long long sec = t_ns / 1'000'000'000LL, ns = t_ns % 1'000'000'000LL;
  if (tum_) {
    // A rotation of yaw about z: q = (0, 0, sin(yaw/2), cos(yaw/2)).
    std::fprintf(file_, "%lld.%09lld %.4f %.4f 0 0 0 %.9f %.9f\n", sec, ns, x_m, y_m, std::sin(0.5 * yaw_rad),
                 std::cos(0.5 * yaw_rad));
  } else {
    std::fprintf(file_, "%lld.%09lld,%.4f,%.4f,%.6f\n", sec, ns, x_m, y_m, yaw_rad);
  }
  ++rows_;
}

void TrackWriter::Observe(const can::TimedFrame& out) {
  const dbc::Message* pose = frame_ == TrackFrame::kMap ? pose_ : nullptr;
  const bool is_pose = pose != nullptr && out.frame.id == pose->id;
  const bool is_odom = frame_ == TrackFrame::kOdom && odom_ != nullptr && out.frame.id == odom_->id;
  const bool is_odom_yaw = frame_ == TrackFrame::kOdom && odom_yaw_ != nullptr && out.frame.id == odom_yaw_->id;
  if (!is_pose && !is_odom && !is_odom_yaw) return;
  auto d = codec_.Decode(out.frame);
  if (!d) return;
  if (is_pose) {
    if (auto p = catalog_.Decode<messages::RimodoPose>(*d); p && p->valid) Row(out.t_ns, p->x_m, p->y_m, p->yaw_rad);
  } else if (is_odom) {
    odom_waiting_.reset();
    if (auto o = catalog_.Decode<messages::RimodoOdom>(*d); o && o->valid) odom_waiting_ = std::pair{out.t_ns, *o};
  } else if (odom_waiting_ && odom_waiting_->first == out.t_ns) {
    if (auto y = catalog_.Decode<messages::RimodoOdomYaw>(*d); y && y->valid) {
      Row(out.t_ns, odom_waiting_->second.x_m, odom_waiting_->second.y_m, y->yaw_rad);
    }
    odom_waiting_.reset();
  }
}

Status TrackWriter::Close() {
  if (file_ == nullptr) return Status::Ok();
  const bool ok = std::fflush(file_) == 0 && std::ferror(file_) == 0;
  std::fclose(file_);
  file_ = nullptr;
  if (!ok) return MakeError("write error on track file '" + path_.string() + "'");
  return Status::Ok();
}

}  // namespace rimodo::service
