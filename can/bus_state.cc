#include "can/bus_state.h"

#include <linux/can.h>
#include <linux/can/error.h>

#include <algorithm>

namespace rimodo::can {

const char* ToString(BusState state) {
  switch (state) {
    case BusState::kErrorActive: return "error-active";
    case BusState::kErrorWarning: return "error-warning";
    case BusState::kErrorPassive: return "error-passive";
    case BusState::kBusOff: return "bus-off";
  }
  return "?";
}

ErrorFrameInfo DecodeErrorFrame(const Frame& frame) {
  ErrorFrameInfo info;
  if (!frame.error) return info;
  info.classes = frame.id & CAN_ERR_MASK;
  const uint8_t ctrl = frame.len > 1 ? frame.data[1] : 0;
  info.bus_off = info.classes & CAN_ERR_BUSOFF;
  info.restarted = info.classes & CAN_ERR_RESTARTED;
  if (info.classes & CAN_ERR_CRTL) {
    info.passive = ctrl & (CAN_ERR_CRTL_RX_PASSIVE | CAN_ERR_CRTL_TX_PASSIVE);
    info.warning = ctrl & (CAN_ERR_CRTL_RX_WARNING | CAN_ERR_CRTL_TX_WARNING);
    info.overflow = ctrl & (CAN_ERR_CRTL_RX_OVERFLOW | CAN_ERR_CRTL_TX_OVERFLOW);
    info.back_to_active = ctrl & CAN_ERR_CRTL_ACTIVE;
  }
#ifdef CAN_ERR_CNT
  if ((info.classes & CAN_ERR_CNT) && frame.len >= 8) {
    info.tx_error_count = frame.data[6];
    info.rx_error_count = frame.data[7];
  }
#endif
  return info;
}

bool BusStateTracker::OnFrame(const Frame& frame) {
  if (!frame.error) return false;
  const ErrorFrameInfo e = DecodeErrorFrame(frame);
  BusErrorCounters& c = counters_;
  ++c.error_frames;
  if (e.bus_off) ++c.bus_off;
  if (e.restarted) ++c.restarted;
  if (e.passive) ++c.error_passive;
  if (e.warning) ++c.error_warning;
  if (e.overflow) ++c.controller_overflow;
  if (e.classes & CAN_ERR_LOSTARB) ++c.lost_arbitration;
  if (e.classes & CAN_ERR_PROT) ++c.protocol_violation;
  if (e.classes & CAN_ERR_ACK) ++c.no_ack;
  if (e.classes & CAN_ERR_TX_TIMEOUT) ++c.tx_timeout;
  if (e.classes & CAN_ERR_TRX) ++c.transceiver;
  if (e.classes & CAN_ERR_BUSERROR) ++c.bus_error;

  // The state follows the controller's own reports: bus-off until restarted; passive and warning as
  // the controller enters them; active when it says so (CAN_ERR_CRTL_ACTIVE) or after a restart.
  // Error counters, when the driver sends them, place the state by the ISO 11898-1 limits.
  const BusState before = state_;
  if (e.bus_off) {
    state_ = BusState::kBusOff;
  } else if (e.restarted || e.back_to_active) {
    state_ = BusState::kErrorActive;
  }
  if (state_ != BusState::kBusOff) {
    if (e.passive) state_ = std::max(state_, BusState::kErrorPassive);
    else if (e.warning) state_ = std::max(state_, BusState::kErrorWarning);
    if (e.tx_error_count >= 0 && !e.passive && !e.warning && !e.bus_off) {
      const int worst = std::max(e.tx_error_count, e.rx_error_count);
      state_ = worst >= 128 ? BusState::kErrorPassive : worst >= 96 ? BusState::kErrorWarning : BusState::kErrorActive;
    }
  }
  return state_ != before;
}

}  // namespace rimodo::can
