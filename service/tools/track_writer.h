// rimodo's published track as a file other tools read: `rimodo replay --track FILE`. The map pose
// (RIMODO_POSE, in RIMODO_ORIGIN's frame) or the odom pose (RIMODO_ODOM with RIMODO_ODOM_YAW, the
// start frame), valid frames only, as decoded from the output frames.
//   .tum: TUM RGB-D format, "t x y z qx qy qz qw" a line (evo_traj tum, evo_ape tum ...), z 0 and
//         the yaw as a rotation about z;
//   else: CSV "t_s,x_m,y_m,yaw_rad" with a header.
#pragma once

#include <cstdio>
#include <filesystem>
#include <optional>
#include <string>

#include "can/frame.h"
#include "can/message_codec.h"
#include "common/expected.h"
#include "service/node/pipeline.h"

namespace rimodo::service {

enum class TrackFrame { kMap, kOdom };
Expected<TrackFrame> ParseTrackFrame(const std::string& text);  // "map" or "odom"

class TrackWriter {
 public:
  static Expected<std::unique_ptr<TrackWriter>> Create(const std::filesystem::path& path, TrackFrame frame,
                                                       const Pipeline& pipeline);
  ~TrackWriter();
  TrackWriter(const TrackWriter&) = delete;
  TrackWriter& operator=(const TrackWriter&) = delete;

  void Observe(const can::TimedFrame& out);
  Status Close();  // flushes; a write error (disk full) is reported
  uint64_t rows() const { return rows_; }

 private:
  TrackWriter(std::FILE* file, bool tum, TrackFrame frame, const Pipeline& pipeline, std::filesystem::path path);
  void Row(can::TimeNs t_ns, double x_m, double y_m, double yaw_rad);

  std::FILE* file_;
  bool tum_;
  TrackFrame frame_;
  const messages::Catalog& catalog_;
  can::MessageCodec codec_;
  std::filesystem::path path_;
  const dbc::Message* pose_ = nullptr;
  const dbc::Message* odom_ = nullptr;
  const dbc::Message* odom_yaw_ = nullptr;
  // RIMODO_ODOM's x, y wait for the RIMODO_ODOM_YAW of the same instant.
  std::optional<std::pair<can::TimeNs, messages::RimodoOdom>> odom_waiting_;
  uint64_t rows_ = 0;
};

}  // namespace rimodo::service
