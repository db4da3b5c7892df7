#include "toolpose/can/decode.hpp"

#include <cmath>
#include <cstring>
#include <random>

#include <gtest/gtest.h>

namespace toolpose::can {
namespace {

Signal sig(std::uint16_t start, std::uint16_t length, ByteOrder order,
           ValueType type = ValueType::unsigned_integer, double factor = 1, double offset = 0) {
  Signal s;
  s.name = "S";
  s.start_bit = start;
  s.length = length;
  s.byte_order = order;
  s.value_type = type;
  s.factor = factor;
  s.offset = offset;
  s.required_bytes = 8;
  return s;
}

using Bytes = std::vector<std::uint8_t>;

TEST(Decode, IntelVectorsWorkedByHand) {
  // Bits 4..11: the high nibble of byte 0 is the low nibble of the value.
  EXPECT_EQ(extract_raw(sig(4, 8, ByteOrder::intel), Bytes{0xA0, 0x0B}), 0xBAu);
  // 16 bits from bit 0: bytes 0, 1 little endian.
  EXPECT_EQ(extract_raw(sig(0, 16, ByteOrder::intel), Bytes{0x34, 0x12}), 0x1234u);
  // One bit: bit 13 is bit 5 of byte 1.
  EXPECT_EQ(extract_raw(sig(13, 1, ByteOrder::intel), Bytes{0x00, 0x20}), 1u);
  EXPECT_EQ(extract_raw(sig(13, 1, ByteOrder::intel), Bytes{0xFF, 0xDF}), 0u);
  // 64 bits, unaligned (bit 4 .. 67): spans nine bytes.
  Bytes nine = {0x10, 0x32, 0x54, 0x76, 0x98, 0xBA, 0xDC, 0xFE, 0x0F};
  EXPECT_EQ(extract_raw(sig(4, 64, ByteOrder::intel), nine), 0xFFEDCBA987654321u);
}

TEST(Decode, MotorolaVectorsWorkedByHand) {
  // Start bit 7 (MSB of byte 0), 16 bits: byte 0 then byte 1, big endian.
  EXPECT_EQ(extract_raw(sig(7, 16, ByteOrder::motorola), Bytes{0x12, 0x34}), 0x1234u);
  // Start bit 3, 4 bits: bits 3..0 of byte 0.
  EXPECT_EQ(extract_raw(sig(3, 4, ByteOrder::motorola), Bytes{0x0A}), 0xAu);
  // Start bit 7, 12 bits: all of byte 0, then bits 7..4 of byte 1.
  EXPECT_EQ(extract_raw(sig(7, 12, ByteOrder::motorola), Bytes{0xAB, 0xCD}), 0xABCu);
  // Start bit 3, 8 bits: bits 3..0 of byte 0 then bits 7..4 of byte 1 (the sawtooth).
  EXPECT_EQ(extract_raw(sig(3, 8, ByteOrder::motorola), Bytes{0x05, 0xC0}), 0x5Cu);
  // The Prius wheel speed: 7|16@0+ (0.0062,-67.67), raw 0x2A30 = 10800 → 0.53 mph.
  const Signal wheel = sig(7, 16, ByteOrder::motorola, ValueType::unsigned_integer, 0.0062, -67.67);
  EXPECT_NEAR(physical_value(wheel, extract_raw(wheel, Bytes{0x2A, 0x30})), 10800 * 0.0062 - 67.67,
              1e-12);
}

TEST(Decode, SignedTwosComplementOfAnyLength) {
  const Signal s12 = sig(0, 12, ByteOrder::intel, ValueType::signed_integer);
  EXPECT_EQ(raw_as_integer(s12, 0xFFF), -1);
  EXPECT_EQ(raw_as_integer(s12, 0x800), -2048);
  EXPECT_EQ(raw_as_integer(s12, 0x7FF), 2047);
  const Signal s1 = sig(0, 1, ByteOrder::intel, ValueType::signed_integer);
  EXPECT_EQ(raw_as_integer(s1, 1), -1);
  const Signal s64 = sig(0, 64, ByteOrder::intel, ValueType::signed_integer);
  EXPECT_EQ(raw_as_integer(s64, 0xFFFFFFFFFFFFFFFFu), -1);
  // The default layout's axis: int32 LE, factor 0.0001. −40 mm is −400000 = 0xFFF9E580.
  const Signal x = sig(0, 32, ByteOrder::intel, ValueType::signed_integer, 0.0001);
  EXPECT_DOUBLE_EQ(physical_value(x, extract_raw(x, Bytes{0x80, 0xE5, 0xF9, 0xFF, 0x27, 0, 0, 0})),
                   -40.0);
  // Motorola signed: 7|8@0- with 0xFE is −2.
  const Signal m = sig(7, 8, ByteOrder::motorola, ValueType::signed_integer, 0.5, 10);
  EXPECT_EQ(physical_value(m, extract_raw(m, Bytes{0xFE})), 9.0);
}

TEST(Decode, IeeeFloatAndDouble) {
  const float f = -12.5f;
  Bytes b(8, 0);
  std::memcpy(b.data(), &f, 4);  // little endian host
  const Signal s = sig(0, 32, ByteOrder::intel, ValueType::float32, 2, 1);
  EXPECT_EQ(physical_value(s, extract_raw(s, b)), -24.0);
  const double d = 3.141592653589793;
  std::memcpy(b.data(), &d, 8);
  const Signal sd = sig(0, 64, ByteOrder::intel, ValueType::float64);
  EXPECT_EQ(physical_value(sd, extract_raw(sd, b)), d);
  // Big-endian float: 7|32@0-, bytes 0x41 0x20 0x00 0x00 = 10.0f.
  const Signal sb = sig(7, 32, ByteOrder::motorola, ValueType::float32);
  EXPECT_EQ(physical_value(sb, extract_raw(sb, Bytes{0x41, 0x20, 0x00, 0x00})), 10.0);
}

Message muxed_message() {
  const Database db = parse_dbc(R"(BO_ 291 M: 8 X
 SG_ Mode M : 0|8@1+ (1,0) [0|0] "" X
 SG_ Torque m1 : 8|16@1- (0.1,0) [-100|100] "Nm" X
 SG_ Pressure m2 : 8|16@1+ (1,0) [0|0] "kPa" X
 SG_ Always : 24|8@1+ (1,0) [0|0] "" X
VAL_ 291 Mode 1 "Torque" 2 "Pressure" ;
)",
                                "m.dbc");
  return db.messages[0];
}

TEST(Decode, MultiplexedSignalsFollowTheMultiplexor) {
  const Message m = muxed_message();
  std::vector<SignalValue> out;
  EXPECT_EQ(decode_message(m, Bytes{1, 0x18, 0xFC, 7}, out),
            DecodeStatus::ok);  // Torque = −1000·0.1
  ASSERT_EQ(out.size(), 3u);
  EXPECT_EQ(out[0].signal->name, "Mode");
  EXPECT_EQ(*out[0].label, "Torque");
  EXPECT_EQ(out[1].signal->name, "Torque");
  EXPECT_DOUBLE_EQ(out[1].value, -100.0);
  EXPECT_FALSE(out[1].out_of_range);
  EXPECT_EQ(out[2].signal->name, "Always");
  EXPECT_EQ(decode_message(m, Bytes{2, 0x10, 0x00, 7}, out), DecodeStatus::ok);
  ASSERT_EQ(out.size(), 3u);
  EXPECT_EQ(out[1].signal->name, "Pressure");
  EXPECT_EQ(out[1].value, 16.0);
  SignalValue v;
  EXPECT_EQ(decode_signal(m, m.signals[1], Bytes{2, 0, 0, 0}, v), DecodeStatus::not_present);
}

TEST(Decode, OutOfRangeIsFlagged) {
  const Message m = muxed_message();
  SignalValue v;
  ASSERT_EQ(decode_signal(m, m.signals[1], Bytes{1, 0xD0, 0x07, 0}, v),
            DecodeStatus::ok);  // 200 Nm
  EXPECT_DOUBLE_EQ(v.value, 200.0);
  EXPECT_TRUE(v.out_of_range);
}

TEST(Decode, ShortFrameIsAnErrorNotACrash) {
  const Message m = muxed_message();
  std::vector<SignalValue> out;
  EXPECT_EQ(decode_message(m, Bytes{1, 0x18}, out), DecodeStatus::too_short);
  ASSERT_EQ(out.size(), 1u);  // the multiplexor still decodes
  EXPECT_EQ(decode_message(m, Bytes{}, out), DecodeStatus::too_short);
  EXPECT_TRUE(out.empty());
}

}  // namespace
}  // namespace toolpose::can

namespace toolpose::can {
namespace {

TEST(Encode, InsertThenExtractRoundTrips) {
  std::mt19937_64 rng(7);
  for (int n = 0; n < 5000; ++n) {
    const auto order = (rng() & 1) ? ByteOrder::intel : ByteOrder::motorola;
    const auto length = static_cast<std::uint16_t>(1 + rng() % 64);
    const auto start = static_cast<std::uint16_t>(rng() % 64);
    const Signal s = sig(start, length, order);
    // Skip layouts that leave the 16-byte buffer.
    int pos = start;
    for (int k = 1; k < length; ++k) pos = (pos % 8 == 0) ? pos + 15 : pos - 1;
    const int last =
        order == ByteOrder::intel ? (start + length - 1) / 8 : std::max(pos / 8, start / 8);
    if (last >= 16) continue;
    Bytes buf(16, 0);
    const std::uint64_t value = length == 64 ? rng() : rng() & ((std::uint64_t{1} << length) - 1);
    for (auto& b : buf) b = static_cast<std::uint8_t>(rng());
    const Bytes before = buf;
    insert_raw(s, value, buf);
    EXPECT_EQ(extract_raw(s, buf), value);
    // Bits outside the signal are untouched: clearing the signal in both gives the same bytes.
    Bytes a = buf, b = before;
    insert_raw(s, 0, a);
    insert_raw(s, 0, b);
    EXPECT_EQ(a, b);
  }
}

TEST(Encode, PhysicalToRawRoundsAndSaturates) {
  const Signal x = sig(0, 32, ByteOrder::intel, ValueType::signed_integer, 0.0001);
  EXPECT_EQ(raw_as_integer(x, raw_from_physical(x, 40.0)), 400000);
  EXPECT_EQ(raw_as_integer(x, raw_from_physical(x, -40.00004)), -400000);
  EXPECT_EQ(raw_as_integer(x, raw_from_physical(x, 1e9)), 2147483647);
  const Signal u8 = sig(0, 8, ByteOrder::intel, ValueType::unsigned_integer, 1, -10);
  EXPECT_EQ(raw_from_physical(u8, -20), 0u);
  EXPECT_EQ(raw_from_physical(u8, 300), 255u);
  const Signal f = sig(0, 32, ByteOrder::intel, ValueType::float32);
  EXPECT_EQ(physical_value(f, raw_from_physical(f, 2.5)), 2.5);
  // 54–63-bit signals saturate to their own largest value, not to 2^n (which wrapped to 0).
  for (int n = 54; n <= 64; ++n) {
    const Signal u =
        sig(0, static_cast<std::uint16_t>(n), ByteOrder::intel, ValueType::unsigned_integer);
    const std::uint64_t max = n == 64 ? UINT64_MAX : (std::uint64_t{1} << n) - 1;
    EXPECT_EQ(raw_from_physical(u, 1e30), max) << n;
    EXPECT_EQ(raw_from_physical(u, std::ldexp(1.0, n)), max) << n;
    EXPECT_EQ(raw_from_physical(u, 12345678901234.0), 12345678901234u) << n;  // exact
    const Signal i =
        sig(0, static_cast<std::uint16_t>(n), ByteOrder::intel, ValueType::signed_integer);
    const std::int64_t hi = n == 64 ? INT64_MAX : (std::int64_t{1} << (n - 1)) - 1;
    EXPECT_EQ(raw_as_integer(i, raw_from_physical(i, 1e30)), hi) << n;
    EXPECT_EQ(raw_as_integer(i, raw_from_physical(i, -1e30)), -hi - 1) << n;
    EXPECT_EQ(raw_as_integer(i, raw_from_physical(i, -12345678901234.0)), -12345678901234) << n;
  }
  EXPECT_THROW(raw_from_physical(x, std::nan("")), std::invalid_argument);
}

}  // namespace
}  // namespace toolpose::can
