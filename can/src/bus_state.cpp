#include "toolpose/can/bus_state.hpp"

#include <algorithm>

namespace toolpose::can {

namespace {

// linux/can/error.h, restated so that this pure code needs no kernel header.
constexpr std::uint32_t kErrBusOff = 0x040;
constexpr std::uint32_t kErrRestarted = 0x100;
constexpr std::uint32_t kErrController = 0x004;
constexpr std::uint32_t kErrCounters = 0x200;
// data[1] of a controller error
constexpr std::uint8_t kCtrlRxWarning = 0x04, kCtrlTxWarning = 0x08;
constexpr std::uint8_t kCtrlRxPassive = 0x10, kCtrlTxPassive = 0x20, kCtrlActive = 0x40;

}  // namespace

std::string_view to_string(BusState state) {
  switch (state) {
    case BusState::error_active:
      return "error_active";
    case BusState::error_warning:
      return "error_warning";
    case BusState::error_passive:
      return "error_passive";
    case BusState::bus_off:
      return "bus_off";
    case BusState::unknown:
      break;
  }
  return "unknown";
}

std::string_view to_string(ErrorClass c) {
  static constexpr std::array<std::string_view, kErrorClasses> kNames = {
      "tx_timeout", "lost_arbitration", "controller", "protocol",  "transceiver",
      "no_ack",     "bus_off",          "bus_error",  "restarted", "counters"};
  return kNames[static_cast<std::size_t>(c)];
}

void BusStateTracker::on_error_frame(const CanFrame& frame) {
  for (std::size_t k = 0; k < kErrorClasses; ++k) {
    if (frame.id & (1u << k)) ++counts_[k];
  }
  const auto byte = [&](std::size_t i) -> std::uint8_t {
    return i < frame.length ? frame.data[i] : 0;
  };
  if (frame.id & kErrBusOff) {
    state_ = BusState::bus_off;
    return;
  }
  if (frame.id & kErrRestarted) state_ = BusState::error_active;
  if (frame.id & kErrController) {
    const std::uint8_t c = byte(1);
    if (c & (kCtrlRxPassive | kCtrlTxPassive)) {
      state_ = BusState::error_passive;
      return;
    }
    if (c & (kCtrlRxWarning | kCtrlTxWarning)) {
      state_ = BusState::error_warning;
      return;
    }
    if (c & kCtrlActive) {
      state_ = BusState::error_active;
      return;
    }
  }
  if ((frame.id & kErrCounters) && frame.length >= 8) {
    const int worst = std::max(byte(6), byte(7));
    state_ = worst >= 128  ? BusState::error_passive
             : worst >= 96 ? BusState::error_warning
                           : BusState::error_active;
  }
  // Protocol violations, lost arbitration, a missing ACK and the like leave the state.
}

}  // namespace toolpose::can
