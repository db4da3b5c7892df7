#pragma once
/// The project's CAN frame: classic and FD, standard and extended ids, remote and error frames,
/// with a nanosecond timestamp and the interface it came from. Independent of <linux/can.h>.

#include <array>
#include <cstdint>
#include <limits>
#include <span>
#include <string_view>

namespace toolpose::can {

inline constexpr std::size_t kMaxClassicLength = 8;
inline constexpr std::size_t kMaxFdLength = 64;
inline constexpr std::size_t kInterfaceNameSize = 16;  ///< IFNAMSIZ, including the NUL
inline constexpr std::uint32_t kMaxStandardId = 0x7FF;
inline constexpr std::uint32_t kMaxExtendedId = 0x1FFFFFFF;
/// The timestamp of a frame that has no time: a line of `candump vcan0`, which prints none.
/// Poses made of such frames have no time either (docs/interface.md, "candump lines").
inline constexpr std::int64_t kNoTimestamp = std::numeric_limits<std::int64_t>::min();

struct CanFrame {
  /// 11-bit (standard) or 29-bit (extended) identifier; for error frames the error class bits.
  std::uint32_t id = 0;
  /// Payload length in bytes: 0–8 classic, 0–64 FD (one of the FD lengths); for a remote frame
  /// the requested length.
  std::uint8_t length = 0;
  /// Classic frames with 8 bytes may carry a raw DLC of 9–15 on the bus; 0 when not given.
  std::uint8_t raw_dlc = 0;
  bool extended = false;
  bool remote = false;
  bool error = false;  ///< an error frame (CAN_ERR_FLAG)
  bool fd = false;
  bool brs = false;  ///< FD bit-rate switch
  bool esi = false;  ///< FD error state indicator
  /// Since the Unix epoch (or since the recording's zero); kNoTimestamp when the frame has none.
  std::int64_t timestamp_ns = 0;
  std::array<char, kInterfaceNameSize> interface {};  ///< NUL-terminated
  std::array<std::uint8_t, kMaxFdLength> data{};

  std::string_view interface_name() const { return {interface.data(), name_length()}; }
  /// Sets the interface name; returns false (and leaves it unchanged) when it is longer than 15.
  bool set_interface(std::string_view name);
  std::span<const std::uint8_t> payload() const { return {data.data(), remote ? 0u : length}; }

 private:
  std::size_t name_length() const;
};

/// True for the payload lengths an FD frame can have: 0–8, 12, 16, 20, 24, 32, 48, 64.
bool is_fd_length(std::size_t length);

/// The DLC (0–15) of an FD payload length (which must be valid).
std::uint8_t fd_dlc(std::size_t length);

}  // namespace toolpose::can
