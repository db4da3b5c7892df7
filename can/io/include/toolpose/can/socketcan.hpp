#pragma once
/// Linux SocketCAN: the raw socket, frame conversion, and a writer for sending. The receiving
/// source (Boost.Asio) is in socketcan_source.hpp. Only the .cpp files include <linux/can.h>.

#include <cstdint>
#include <optional>
#include <span>
#include <stdexcept>
#include <string>

#include "toolpose/can/frame.hpp"

namespace toolpose::can {

/// A SocketCAN failure that names the interface and the reason, e.g.
/// `can0: cannot open CAN socket: this kernel has no CAN support (AF_CAN: Address family not
/// supported by protocol)`.
class SocketCanError : public std::runtime_error {
 public:
  SocketCanError(const std::string& message, int error_code)
      : std::runtime_error(message), code_(error_code) {}
  int code() const { return code_; }  ///< errno

 private:
  int code_;
};

/// Size of the kernel's frame structs: struct can_frame (16) and struct canfd_frame (72).
inline constexpr std::size_t kClassicFrameSize = 16;
inline constexpr std::size_t kFdFrameSize = 72;

/// Decodes a kernel frame struct (16 or 72 bytes) into `out`; false for any other size.
bool frame_from_kernel(std::span<const std::uint8_t> bytes, CanFrame& out);

/// Encodes a frame as the kernel struct; returns its size (16 or 72).
std::size_t frame_to_kernel(const CanFrame& f, std::span<std::uint8_t, kFdFrameSize> out);

/// Opens a CAN_RAW socket bound to `interface` with FD frames enabled. Throws SocketCanError
/// naming the interface: no AF_CAN in the kernel, no such interface, permission denied.
int open_can_socket(const std::string& interface);

/// Whether the interface is administratively up (IFF_UP), asked through socket `fd`; nullopt when
/// the interface does not exist.
std::optional<bool> interface_is_up(int fd, const std::string& interface);

/// Sends frames on an interface (blocking writes), for `toolpose sim --can`.
class SocketCanWriter {
 public:
  explicit SocketCanWriter(const std::string& interface);
  ~SocketCanWriter();
  SocketCanWriter(const SocketCanWriter&) = delete;
  SocketCanWriter& operator=(const SocketCanWriter&) = delete;

  /// Sends one frame; waits while the interface's queue is full. Throws SocketCanError.
  void send(const CanFrame& f);

 private:
  std::string interface_;
  int fd_ = -1;
};

}  // namespace toolpose::can
