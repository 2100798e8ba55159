#include "can/bus_state.h"

#include <gtest/gtest.h>
#include <linux/can.h>
#include <linux/can/error.h>

namespace rimodo::can {
namespace {

Frame ErrorFrame(uint32_t classes, uint8_t ctrl = 0, int tx = -1, int rx = -1) {
  Frame f;
  f.error = true;
  f.id = classes | (tx >= 0 ? CAN_ERR_CNT : 0u);
  f.len = 8;
  f.data[1] = ctrl;
  if (tx >= 0) {
    f.data[6] = static_cast<uint8_t>(tx);
    f.data[7] = static_cast<uint8_t>(rx);
  }
  return f;
}

TEST(BusStateTracker, StartsErrorActiveAndIgnoresDataFrames) {
  BusStateTracker t;
  Frame data;
  data.id = 0x123;
  data.len = 2;
  EXPECT_FALSE(t.OnFrame(data));
  EXPECT_EQ(t.state(), BusState::kErrorActive);
  EXPECT_EQ(t.counters().error_frames, 0u);
}

TEST(BusStateTracker, FollowsWarningPassiveBusOffAndTheRestart) {
  BusStateTracker t;
  EXPECT_TRUE(t.OnFrame(ErrorFrame(CAN_ERR_CRTL, CAN_ERR_CRTL_TX_WARNING)));
  EXPECT_EQ(t.state(), BusState::kErrorWarning);
  EXPECT_TRUE(t.OnFrame(ErrorFrame(CAN_ERR_CRTL, CAN_ERR_CRTL_RX_PASSIVE)));
  EXPECT_EQ(t.state(), BusState::kErrorPassive);
  EXPECT_TRUE(t.OnFrame(ErrorFrame(CAN_ERR_BUSOFF)));
  EXPECT_EQ(t.state(), BusState::kBusOff);
  // A warning reported while bus-off does not hide the bus-off.
  EXPECT_FALSE(t.OnFrame(ErrorFrame(CAN_ERR_CRTL, CAN_ERR_CRTL_TX_WARNING)));
  EXPECT_EQ(t.state(), BusState::kBusOff);
  EXPECT_TRUE(t.OnFrame(ErrorFrame(CAN_ERR_RESTARTED)));
  EXPECT_EQ(t.state(), BusState::kErrorActive);
  const BusErrorCounters& c = t.counters();
  EXPECT_EQ(c.error_frames, 5u);
  EXPECT_EQ(c.bus_off, 1u);
  EXPECT_EQ(c.restarted, 1u);
  EXPECT_EQ(c.error_passive, 1u);
  EXPECT_EQ(c.error_warning, 2u);
}

TEST(BusStateTracker, ReturnsToActiveWhenTheControllerSaysSo) {
  BusStateTracker t;
  t.OnFrame(ErrorFrame(CAN_ERR_CRTL, CAN_ERR_CRTL_TX_PASSIVE));
  ASSERT_EQ(t.state(), BusState::kErrorPassive);
  EXPECT_TRUE(t.OnFrame(ErrorFrame(CAN_ERR_CRTL, CAN_ERR_CRTL_ACTIVE)));
  EXPECT_EQ(t.state(), BusState::kErrorActive);
}

TEST(BusStateTracker, PlacesTheStateByTheErrorCountersWhenTheDriverSendsThem) {
  BusStateTracker t;
  t.OnFrame(ErrorFrame(CAN_ERR_PROT | CAN_ERR_BUSERROR, 0, 100, 3));
  EXPECT_EQ(t.state(), BusState::kErrorWarning);
  t.OnFrame(ErrorFrame(CAN_ERR_PROT | CAN_ERR_BUSERROR, 0, 20, 130));
  EXPECT_EQ(t.state(), BusState::kErrorPassive);
  t.OnFrame(ErrorFrame(CAN_ERR_PROT, 0, 10, 10));
  EXPECT_EQ(t.state(), BusState::kErrorActive);
  EXPECT_EQ(t.counters().protocol_violation, 3u);
  EXPECT_EQ(t.counters().bus_error, 2u);
}

TEST(BusStateTracker, CountsEachErrorClassOfOneFrame) {
  BusStateTracker t;
  t.OnFrame(ErrorFrame(CAN_ERR_LOSTARB | CAN_ERR_ACK | CAN_ERR_TX_TIMEOUT | CAN_ERR_TRX | CAN_ERR_CRTL,
                       CAN_ERR_CRTL_RX_OVERFLOW));
  const BusErrorCounters& c = t.counters();
  EXPECT_EQ(c.lost_arbitration, 1u);
  EXPECT_EQ(c.no_ack, 1u);
  EXPECT_EQ(c.tx_timeout, 1u);
  EXPECT_EQ(c.transceiver, 1u);
  EXPECT_EQ(c.controller_overflow, 1u);
  EXPECT_EQ(t.state(), BusState::kErrorActive);
}

TEST(DecodeErrorFrame, ReadsTheCountersOnlyWhenTheFrameCarriesThem) {
  EXPECT_EQ(DecodeErrorFrame(ErrorFrame(CAN_ERR_PROT)).tx_error_count, -1);
  const ErrorFrameInfo e = DecodeErrorFrame(ErrorFrame(CAN_ERR_PROT, 0, 77, 5));
  EXPECT_EQ(e.tx_error_count, 77);
  EXPECT_EQ(e.rx_error_count, 5);
  Frame short_frame = ErrorFrame(CAN_ERR_CRTL, CAN_ERR_CRTL_TX_PASSIVE);
  short_frame.len = 0;  // a truncated error frame from a log: no controller byte, no crash
  EXPECT_FALSE(DecodeErrorFrame(short_frame).passive);
}

}  // namespace
}  // namespace rimodo::can
