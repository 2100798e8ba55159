// What the kernel's CAN error frames say about a bus: error classes counted, and the controller's
// state (error-active, warning, passive, bus-off) followed through the frames that change it.
// Pure: the frames come from a socket live or from a log in replay (linux/can/error.h's layout).
#pragma once

#include <cstdint>

#include "can/frame.h"

namespace rimodo::can {

// Ordered by severity; RIMODO_STATUS page 4 BUS_STATE carries the value.
enum class BusState : uint8_t { kErrorActive = 0, kErrorWarning = 1, kErrorPassive = 2, kBusOff = 3 };
const char* ToString(BusState state);

struct BusErrorCounters {
  uint64_t error_frames = 0;
  uint64_t bus_off = 0;            // CAN_ERR_BUSOFF
  uint64_t error_passive = 0;      // CAN_ERR_CRTL with RX/TX_PASSIVE
  uint64_t error_warning = 0;      // CAN_ERR_CRTL with RX/TX_WARNING
  uint64_t restarted = 0;          // CAN_ERR_RESTARTED: the controller left bus-off
  uint64_t lost_arbitration = 0;   // CAN_ERR_LOSTARB
  uint64_t controller_overflow = 0;  // CAN_ERR_CRTL with RX/TX_OVERFLOW: frames lost in the controller
  uint64_t protocol_violation = 0;   // CAN_ERR_PROT
  uint64_t no_ack = 0;             // CAN_ERR_ACK: nobody acknowledged (alone on the bus, or no termination)
  uint64_t tx_timeout = 0;         // CAN_ERR_TX_TIMEOUT
  uint64_t transceiver = 0;        // CAN_ERR_TRX
  uint64_t bus_error = 0;          // CAN_ERR_BUSERROR
};

// One error frame, decoded.
struct ErrorFrameInfo {
  uint32_t classes = 0;  // CAN_ERR_* class bits (the frame's id)
  bool bus_off = false;
  bool restarted = false;
  bool passive = false;
  bool warning = false;
  bool back_to_active = false;  // CAN_ERR_CRTL_ACTIVE
  bool overflow = false;
  int tx_error_count = -1;      // with CAN_ERR_CNT (Linux >= 5.x), else -1
  int rx_error_count = -1;
};

// Decodes an error frame; a frame that is not one gives classes == 0.
ErrorFrameInfo DecodeErrorFrame(const Frame& frame);

class BusStateTracker {
 public:
  // Takes one frame; frames that are not error frames are ignored. Returns true if the state changed.
  bool OnFrame(const Frame& frame);

  BusState state() const { return state_; }
  const BusErrorCounters& counters() const { return counters_; }

 private:
  BusState state_ = BusState::kErrorActive;
  BusErrorCounters counters_;
};

}  // namespace rimodo::can
