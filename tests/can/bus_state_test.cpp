// The bus state from SocketCAN error frames (docs/interface.md, "Bus state"), frames as candump
// logs them.
#include "toolpose/can/bus_state.hpp"

#include <gtest/gtest.h>

#include "toolpose/can/candump.hpp"

namespace toolpose::can {
namespace {

CanFrame parse(std::string_view line) {
  CanFrame f;
  EXPECT_EQ(parse_candump_line(line, f).kind, LineKind::frame) << line;
  return f;
}

std::uint64_t count(const BusStateTracker& t, ErrorClass c) {
  return t.counts()[static_cast<std::size_t>(c)];
}

TEST(BusState, UnknownUntilAFrameThenErrorActive) {
  BusStateTracker t;
  EXPECT_EQ(t.state(), BusState::unknown);
  EXPECT_EQ(to_string(t.state()), "unknown");
  t.on_frame();
  EXPECT_EQ(t.state(), BusState::error_active);
}

TEST(BusState, ControllerWarningPassiveAndBackToActive) {
  BusStateTracker t;
  t.on_frame();
  const CanFrame warning = parse("(1.000000) can0 20000004#0008000000000000");  // TX warning
  ASSERT_TRUE(warning.error);
  t.on_error_frame(warning);
  EXPECT_EQ(t.state(), BusState::error_warning);
  t.on_frame();  // frames still flow: the warning stays
  EXPECT_EQ(t.state(), BusState::error_warning);
  t.on_error_frame(parse("(1.100000) can0 20000004#0010000000000000"));  // RX passive
  EXPECT_EQ(t.state(), BusState::error_passive);
  t.on_error_frame(parse("(1.200000) can0 20000004#0040000000000000"));  // back to error active
  EXPECT_EQ(t.state(), BusState::error_active);
  EXPECT_EQ(count(t, ErrorClass::controller), 3u);
}

TEST(BusState, BusOffUntilRestartedOrAFrameIsReceived) {
  BusStateTracker t;
  t.on_error_frame(parse("(2.000000) can0 20000040#0000000000000000"));
  EXPECT_EQ(t.state(), BusState::bus_off);
  EXPECT_EQ(to_string(t.state()), "bus_off");
  t.on_error_frame(parse("(2.100000) can0 20000100#0000000000000000"));
  EXPECT_EQ(t.state(), BusState::error_active);
  t.on_error_frame(parse("(2.200000) can0 20000040#0000000000000000"));
  t.on_frame();  // a controller off the bus receives nothing: it is back
  EXPECT_EQ(t.state(), BusState::error_active);
  EXPECT_EQ(count(t, ErrorClass::bus_off), 2u);
  EXPECT_EQ(count(t, ErrorClass::restarted), 1u);
}

TEST(BusState, TheErrorCountersSayTheStateWhenNoControllerBitsDo) {
  BusStateTracker t;
  t.on_error_frame(parse("(3.000000) can0 20000200#0000000000006000"));  // TX 96: warning
  EXPECT_EQ(t.state(), BusState::error_warning);
  t.on_error_frame(parse("(3.100000) can0 20000200#0000000000000081"));  // RX 129: passive
  EXPECT_EQ(t.state(), BusState::error_passive);
  t.on_error_frame(parse("(3.200000) can0 20000200#0000000000000010"));
  EXPECT_EQ(t.state(), BusState::error_active);
}

TEST(BusState, EveryClassOfAFrameIsCountedAndProtocolErrorsLeaveTheState) {
  BusStateTracker t;
  t.on_frame();
  // Protocol violation + bus error + no ACK in one frame.
  t.on_error_frame(parse("(4.000000) can0 200000A8#0000080000000000"));
  EXPECT_EQ(t.state(), BusState::error_active);
  EXPECT_EQ(count(t, ErrorClass::protocol), 1u);
  EXPECT_EQ(count(t, ErrorClass::bus_error), 1u);
  EXPECT_EQ(count(t, ErrorClass::no_ack), 1u);
  EXPECT_EQ(count(t, ErrorClass::tx_timeout), 0u);
  EXPECT_EQ(to_string(ErrorClass::lost_arbitration), "lost_arbitration");
}

}  // namespace
}  // namespace toolpose::can
