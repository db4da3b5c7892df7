// CANopen protocol frames decoded from hand-computed bytes, and the PDO layout as a database.
#include "toolpose/can/canopen.hpp"

#include <gtest/gtest.h>

#include "toolpose/can/decode.hpp"

namespace toolpose::can {
namespace {

CanFrame frame(std::uint32_t id, std::vector<std::uint8_t> bytes) {
  CanFrame f;
  f.id = id;
  f.length = static_cast<std::uint8_t>(bytes.size());
  std::copy(bytes.begin(), bytes.end(), f.data.begin());
  return f;
}

TEST(CanopenClassify, ByThePredefinedConnectionSet) {
  EXPECT_EQ(classify_canopen(frame(0x000, {1, 0}), 0x80).kind, CanopenKind::nmt);
  EXPECT_EQ(classify_canopen(frame(0x080, {}), 0x80).kind, CanopenKind::sync);
  EXPECT_EQ(classify_canopen(frame(0x081, {}), 0x80).kind, CanopenKind::emcy);
  EXPECT_EQ(classify_canopen(frame(0x0FF, {}), 0x80).node, 0x7Fu);
  EXPECT_EQ(classify_canopen(frame(0x703, {5}), 0x80).kind, CanopenKind::heartbeat);
  EXPECT_EQ(classify_canopen(frame(0x703, {5}), 0x80).node, 3u);
  EXPECT_EQ(classify_canopen(frame(0x583, {}), 0x80).kind, CanopenKind::sdo);
  EXPECT_EQ(classify_canopen(frame(0x181, {}), 0x80).kind, CanopenKind::other);
  // Another SYNC COB-ID: 0x080 is then EMCY of no node, i.e. other.
  EXPECT_EQ(classify_canopen(frame(0x090, {}), 0x090).kind, CanopenKind::sync);
  CanFrame ext = frame(0x080, {});
  ext.extended = true;
  EXPECT_EQ(classify_canopen(ext, 0x80).kind, CanopenKind::other);
  CanFrame rtr = frame(0x701, {});
  rtr.remote = true;  // a node guarding request
  EXPECT_EQ(classify_canopen(rtr, 0x80).kind, CanopenKind::other);
}

TEST(CanopenDecode, NmtEmcyHeartbeat) {
  const auto nmt = decode_nmt(frame(0, {0x02, 0x03}).payload());
  ASSERT_TRUE(nmt);
  EXPECT_EQ(nmt->name(), "stop");
  EXPECT_EQ(nmt->node, 3u);
  EXPECT_EQ(nmt->resulting_state(), NmtState::stopped);
  EXPECT_EQ((NmtCommand{0x81, 0}.name()), "reset_node");
  EXPECT_FALSE(decode_nmt(frame(0, {0x01}).payload()));

  const auto e = decode_emcy(frame(0x081, {0x05, 0x73, 0x01, 1, 2, 3, 4, 5}).payload());
  ASSERT_TRUE(e);
  EXPECT_EQ(e->code, 0x7305);
  EXPECT_EQ(e->error_register, 0x01);
  EXPECT_EQ(e->vendor[4], 5);
  EXPECT_FALSE(decode_emcy(frame(0x081, {0x05, 0x73}).payload()));

  EXPECT_EQ(nmt_state_of(0x05), NmtState::operational);
  EXPECT_EQ(nmt_state_of(0x85), NmtState::operational);  // toggle bit
  EXPECT_EQ(nmt_state_of(0x7F), NmtState::pre_operational);
  EXPECT_EQ(nmt_state_of(0x00), NmtState::boot_up);
  EXPECT_EQ(nmt_state_of(0x04), NmtState::stopped);
  EXPECT_EQ(nmt_state_of(0x33), NmtState::unknown);
  EXPECT_EQ(nmt_state_name(NmtState::pre_operational), "pre-operational");
}

TEST(Cia402, StatewordTable) {
  EXPECT_EQ(cia402_state(0x0000), Cia402State::not_ready_to_switch_on);
  EXPECT_EQ(cia402_state(0x0250), Cia402State::switch_on_disabled);
  EXPECT_EQ(cia402_state(0x0231), Cia402State::ready_to_switch_on);
  EXPECT_EQ(cia402_state(0x0233), Cia402State::switched_on);
  EXPECT_EQ(cia402_state(0x0637), Cia402State::operation_enabled);  // the example of the docs
  EXPECT_EQ(cia402_state(0x1237), Cia402State::operation_enabled);  // bit 12: set-point ack
  EXPECT_EQ(cia402_state(0x0217), Cia402State::quick_stop_active);
  EXPECT_EQ(cia402_state(0x021F), Cia402State::fault_reaction_active);
  EXPECT_EQ(cia402_state(0x0218), Cia402State::fault);
  EXPECT_EQ(cia402_state(0x0208), Cia402State::fault);
  EXPECT_EQ(cia402_state(0x0061), Cia402State::unknown);
  for (int s = 0; s < 8; ++s) {
    const auto state = static_cast<Cia402State>(s);
    EXPECT_EQ(cia402_state(cia402_statusword(state)), state) << cia402_state_name(state);
  }
  EXPECT_EQ(cia402_state_name(Cia402State::operation_enabled), "operation_enabled");
}

TEST(PdoDatabase, LaysOutTheMappingWithDummiesAndTypes) {
  CanopenBus bus;
  CanopenNode node;
  node.id = 2;
  Tpdo p;
  p.cob_id = 0x182;
  p.mapping = {pdo_entry(0x60410010), pdo_entry(0x00050008), pdo_entry(0x60640020)};
  p.mapping[0].data_type = 0x0006;
  p.mapping[2].data_type = 0x0004;
  node.tpdos.push_back(p);
  Tpdo q;
  q.number = 2;
  q.cob_id = 0x282;
  q.mapping = {pdo_entry(0x20000110), pdo_entry(0x60610008), pdo_entry(0x20020040)};
  q.mapping[0].data_type = 0x0003;
  q.mapping[1].data_type = 0x0002;
  q.mapping[2].data_type = 0x0005;  // nonsense for 64 bits, but a type: still laid out
  q.mapping.pop_back();
  node.tpdos.push_back(q);
  bus.nodes.push_back(node);
  const Database db = pdo_database(bus);
  ASSERT_EQ(db.messages.size(), 2u);
  const Message& m = db.messages[0];
  EXPECT_EQ(m.name, "TPDO1");
  EXPECT_EQ(m.transmitter, "node2");
  EXPECT_EQ(pdo_node(m), 2u);
  EXPECT_EQ(m.size, 7u);
  ASSERT_EQ(m.signals.size(), 2u);
  EXPECT_EQ(m.signals[1].name, "0x6064");
  EXPECT_EQ(m.signals[1].start_bit, 24);
  EXPECT_EQ(m.signals[1].value_type, ValueType::signed_integer);

  // statusword 0x0637, dummy 0xAA, position -123456 (0xFFFE1DC0) little-endian.
  std::vector<SignalValue> values;
  const std::vector<std::uint8_t> bytes = {0x37, 0x06, 0xAA, 0xC0, 0x1D, 0xFE, 0xFF};
  ASSERT_EQ(decode_message(m, bytes, values), DecodeStatus::ok);
  ASSERT_EQ(values.size(), 2u);
  EXPECT_EQ(values[0].value, 0x0637);
  EXPECT_EQ(values[1].value, -123456);

  const Message& m2 = db.messages[1];
  EXPECT_EQ(m2.signals[0].name, "0x2000sub1");
  const std::vector<std::uint8_t> b2 = {0xFE, 0xFF, 0x80};
  ASSERT_EQ(decode_message(m2, b2, values), DecodeStatus::ok);
  EXPECT_EQ(values[0].value, -2);
  EXPECT_EQ(values[1].value, -128);
}

TEST(PdoDatabase, RefusesSharedAndProtocolCobIds) {
  CanopenBus bus;
  CanopenNode a;
  a.id = 1;
  Tpdo p;
  p.cob_id = 0x181;
  p.mapping = {pdo_entry(0x60640020)};
  p.mapping[0].data_type = 0x0004;
  a.tpdos.push_back(p);
  CanopenNode b = a;
  b.id = 2;
  bus.nodes = {a, b};
  try {
    pdo_database(bus);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_STREQ(e.what(), "node 2 TPDO1 (COB-ID 0x181): the COB-ID is also node1 TPDO1");
  }
  bus.nodes[1].tpdos[0].cob_id = 0x702;
  EXPECT_THROW(pdo_database(bus), std::invalid_argument);
}

}  // namespace
}  // namespace toolpose::can
