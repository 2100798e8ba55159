// The messages layer's binding to the loaded DBCs: every message of messages.h with its DBC name
// and signal names (held here and in message_catalog.cc only), checked once at start-up, then typed
// decoding and encoding:
//
//   auto catalog = messages::Catalog::Bind(rimodo_db, vehicle_db, {});   // a missing signal: named error
//   can::MessageCodec rx(rimodo_db);
//   auto d = rx.Decode(frame);                                            // E2E, COUNTER, signals
//   Expected<messages::WheelGyro> g = catalog->Decode<messages::WheelGyro>(*d);
//   Expected<can::Frame> f = catalog->Encode(messages::RimodoSpeed{...}, tx);  // COUNTER and CRC
//
// Encoding clamps to the signals' ranges (what rimodo publishes must always go out); decoding
// fails only if the frame is another message or lacks a signal (another multiplexor page).
#pragma once

#include <array>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "can/frame.h"
#include "can/message_codec.h"
#include "can/messages/messages.h"
#include "common/expected.h"
#include "dbc/database.h"

namespace rimodo::messages {

enum class MessageId : uint8_t {
  kWheelGyroL,
  kWheelGyroR,
  kWheelAccelL,
  kWheelAccelR,
  kGnssFix,
  kGnssStatus,
  kGnssVel,
  kInsHeading,
  kRimodoSpeed,
  kRimodoPose,
  kRimodoPoseStd,
  kRimodoWheels,
  kRimodoOrigin,
  kRimodoStatus,
  kRimodoOdom,
  kRimodoOdomYaw,
  kRimodoOdomCov,
  kRimodoMapOdom,
  kRimodoPoseCov,
  kSpeedometer,
  kYawRate,
  kDbwState,
  kDbwLongCmd,
  kDbwSteerCmd,
  kCruiseSetpoint,
  kCount
};
inline constexpr size_t kMessageCount = static_cast<size_t>(MessageId::kCount);

// Which DBC a message is in.
enum class Bus : uint8_t { kRimodo, kVehicle };

struct CatalogOptions {
  // The car's speedometer: message and signal of the vehicle DBC ([vehicle] speedometer_message,
  // speedometer_signal).
  std::string speedometer_message = kDefaultSpeedometerMessage;
  std::string speedometer_signal = kDefaultSpeedometerSignal;
  // The car's yaw-rate sensor ([vehicle] yaw_rate_message, yaw_rate_signal): optional.
  std::string yaw_rate_message = kDefaultYawRateMessage;
  std::string yaw_rate_signal = kDefaultYawRateSignal;
  // The names the errors give the two DBCs (their files, or "builtin rimodo.dbc").
  std::string rimodo_dbc_name = "rimodo DBC";
  std::string vehicle_dbc_name = "vehicle DBC";
  // The controllers' messages (DBW_*, CRUISE_SETPOINT) are needed only where the controllers or
  // the car run; elsewhere a vehicle DBC without them is fine.
  bool require_dbw = false;
  // Every message of the schema but the car's speedometer must carry its E2E CRC and COUNTER
  // (AUTOSAR E2E profile 1, dbc/e2e.h); off only for tools that read foreign logs.
  bool require_e2e = true;
};

class Catalog {
 public:
  Catalog() = default;  // binds nothing: every message() is nullptr until Bind
  // Binds the schema to the DBCs. An error names the DBC, the message and the signal (for the
  // speedometer the config key too): a required message that is missing, or any signal of the
  // schema missing from a present message. Optional messages (the wheel accelerometers, GNSS_VEL,
  // and the DBW messages unless require_dbw) may be absent: message() is then nullptr.
  static Expected<Catalog> Bind(const dbc::Database& rimodo, const dbc::Database& vehicle,
                                const CatalogOptions& options = {});

  // The bound message, or nullptr if it is optional and absent.
  const dbc::Message* message(MessageId id) const { return messages_[static_cast<size_t>(id)]; }
  Bus bus(MessageId id) const;
  // The database a bus's messages come from (bound catalogs only).
  const dbc::Database& database(Bus bus) const { return bus == Bus::kVehicle ? *vehicle_ : *rimodo_; }
  // Which schema message a DBC message is, if any.
  std::optional<MessageId> Identify(const dbc::Message* message) const;
  std::optional<MessageId> Identify(Bus bus, uint32_t can_id, bool extended) const;

  // Typed decode of a frame the bus's can::MessageCodec decoded (its E2E verdict is the caller's).
  template <typename T>
  Expected<T> Decode(const can::DecodedFrame& frame) const;

  // Typed encode through the codec of the message's bus (it adds COUNTER and CRC). Values outside a
  // signal's range are clamped by default: what rimodo publishes must go out.
  template <typename T>
  Expected<can::Frame> Encode(const T& message, can::MessageCodec& codec,
                              const dbc::EncodeOptions& options = {dbc::RangePolicy::kClamp}) const;
  // The DBC name of a schema message (for logs; the speedometer's is the config's).
  const std::string& name(MessageId id) const { return bound_[static_cast<size_t>(id)].name; }

 private:
  struct Bound {
    std::string name;                       // the message's name in the schema
    Bus bus = Bus::kRimodo;                 // the schema's DBC for it
    std::vector<std::string> signal_names;  // by field index
    // For each signal of the DBC message (by index), the schema's field index, or -1.
    std::vector<int> field_of_signal;
    // By field index: the DBC's signal, and whether it is an uncertainty (a name with _STD and a
    // positive factor: rounded up on encoding, see Encode).
    std::vector<const dbc::Signal*> signal_of_field;
    std::vector<uint8_t> round_up_field;
  };
  const dbc::Database* rimodo_ = nullptr;
  const dbc::Database* vehicle_ = nullptr;
  std::array<const dbc::Message*, kMessageCount> messages_{};
  std::array<Bound, kMessageCount> bound_{};
};

}  // namespace rimodo::messages
