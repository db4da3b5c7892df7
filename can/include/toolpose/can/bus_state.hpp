#pragma once
/// The state of a CAN bus from its error frames (docs/interface.md, "Bus state"): the SocketCAN
/// error classes of linux/can/error.h, as a live socket delivers them and as candump logs them
/// (the error flag 0x20000000 in the id). Pure: frames in, a state and counts out.

#include <array>
#include <cstdint>
#include <string_view>

#include "toolpose/can/frame.hpp"

namespace toolpose::can {

enum class BusState : std::uint8_t { unknown, error_active, error_warning, error_passive, bus_off };
std::string_view to_string(BusState state);

/// The error classes, in the order of their bits in an error frame's id (CAN_ERR_TX_TIMEOUT 0x1
/// … CAN_ERR_CNT 0x200).
enum class ErrorClass : std::uint8_t {
  tx_timeout,
  lost_arbitration,
  controller,
  protocol,
  transceiver,
  no_ack,
  bus_off,
  bus_error,
  restarted,
  counters,
};
inline constexpr std::size_t kErrorClasses = 10;
/// The metric's label of each class: `toolpose_can_error_frames_total{class="bus_off"}`.
std::string_view to_string(ErrorClass c);

class BusStateTracker {
 public:
  /// A data or remote frame was received: a controller that receives works, so an unknown state
  /// is error_active; so is one after bus-off (a controller that is off the bus receives nothing).
  void on_frame() {
    if (state_ == BusState::unknown || state_ == BusState::bus_off) state_ = BusState::error_active;
  }
  /// An error frame (`frame.error`): each class it carries is counted, and the state follows:
  /// bus-off; restarted (error_active); the controller's warning, passive and back-to-active
  /// bits (data[1]); else the error counters (data[6] TX, data[7] RX: 96 warning, 128 passive).
  void on_error_frame(const CanFrame& frame);

  BusState state() const { return state_; }
  const std::array<std::uint64_t, kErrorClasses>& counts() const { return counts_; }

 private:
  BusState state_ = BusState::unknown;
  std::array<std::uint64_t, kErrorClasses> counts_{};
};

}  // namespace toolpose::can
