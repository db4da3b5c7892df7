#include "toolpose/can/socketcan.hpp"

#include <linux/can.h>
#include <linux/can/raw.h>
#include <net/if.h>
#include <poll.h>
#include <sys/ioctl.h>
#include <sys/socket.h>

#include <cerrno>
#include <cstring>

#include <unistd.h>

namespace toolpose::can {

bool frame_from_kernel(std::span<const std::uint8_t> bytes, CanFrame& out) {
  if (bytes.size() != CAN_MTU && bytes.size() != CANFD_MTU) return false;
  canfd_frame k{};
  std::memcpy(&k, bytes.data(), bytes.size());
  out.fd = bytes.size() == CANFD_MTU;
  out.error = (k.can_id & CAN_ERR_FLAG) != 0;
  out.extended = !out.error && (k.can_id & CAN_EFF_FLAG) != 0;
  out.remote = !out.fd && (k.can_id & CAN_RTR_FLAG) != 0;
  out.id = out.error      ? (k.can_id & CAN_ERR_MASK)
           : out.extended ? (k.can_id & CAN_EFF_MASK)
                          : (k.can_id & CAN_SFF_MASK);
  const std::size_t max = out.fd ? CANFD_MAX_DLEN : CAN_MAX_DLEN;
  out.length = static_cast<std::uint8_t>(k.len > max ? max : k.len);
  out.raw_dlc = 0;
  if (!out.fd) {
    const auto& c = reinterpret_cast<const can_frame&>(k);
    if (c.len == CAN_MAX_DLEN && c.len8_dlc > CAN_MAX_DLEN && c.len8_dlc <= CAN_MAX_RAW_DLC)
      out.raw_dlc = c.len8_dlc;
  }
  out.brs = out.fd && (k.flags & CANFD_BRS);
  out.esi = out.fd && (k.flags & CANFD_ESI);
  std::memcpy(out.data.data(), k.data, out.length);
  return true;
}

std::size_t frame_to_kernel(const CanFrame& f, std::span<std::uint8_t, kFdFrameSize> out) {
  canfd_frame k{};
  if (f.error) {
    k.can_id = (f.id & CAN_ERR_MASK) | CAN_ERR_FLAG;
  } else if (f.extended) {
    k.can_id = (f.id & CAN_EFF_MASK) | CAN_EFF_FLAG;
  } else {
    k.can_id = f.id & CAN_SFF_MASK;
  }
  if (f.remote && !f.fd) k.can_id |= CAN_RTR_FLAG;
  k.len = f.length;
  if (f.fd) {
    k.flags = static_cast<std::uint8_t>((f.brs ? CANFD_BRS : 0) | (f.esi ? CANFD_ESI : 0));
  } else if (f.raw_dlc > CAN_MAX_DLEN) {
    reinterpret_cast<can_frame&>(k).len8_dlc = f.raw_dlc;
  }
  if (!f.remote) std::memcpy(k.data, f.data.data(), f.length);
  const std::size_t size = f.fd ? CANFD_MTU : CAN_MTU;
  std::memcpy(out.data(), &k, size);
  return size;
}

int open_can_socket(const std::string& interface) {
  const int fd = ::socket(PF_CAN, SOCK_RAW | SOCK_CLOEXEC | SOCK_NONBLOCK, CAN_RAW);
  if (fd < 0) {
    const int e = errno;
    const std::string why =
        e == EAFNOSUPPORT
            ? "this kernel has no CAN support (AF_CAN: " + std::string(std::strerror(e)) + ")"
            : std::strerror(e);
    throw SocketCanError(interface + ": cannot open CAN socket: " + why, e);
  }
  const unsigned index = if_nametoindex(interface.c_str());
  if (index == 0) {
    const int e = errno;
    ::close(fd);
    throw SocketCanError(interface + ": no such CAN interface (" + std::strerror(e) + ")", ENODEV);
  }
  const int on = 1;
  // FD frames are welcome; on a classic-only kernel the option fails and classic frames still come.
  (void)setsockopt(fd, SOL_CAN_RAW, CAN_RAW_FD_FRAMES, &on, sizeof on);
  sockaddr_can addr{};
  addr.can_family = AF_CAN;
  addr.can_ifindex = static_cast<int>(index);
  if (::bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr) < 0) {
    const int e = errno;
    ::close(fd);
    throw SocketCanError(interface + ": cannot bind CAN socket: " + std::strerror(e), e);
  }
  return fd;
}

std::optional<bool> interface_is_up(int fd, const std::string& interface) {
  ifreq req{};
  if (interface.size() >= sizeof req.ifr_name) return std::nullopt;
  std::memcpy(req.ifr_name, interface.c_str(), interface.size() + 1);
  if (::ioctl(fd, SIOCGIFFLAGS, &req) < 0) return std::nullopt;
  return (req.ifr_flags & IFF_UP) != 0;
}

SocketCanWriter::SocketCanWriter(const std::string& interface)
    : interface_(interface), fd_(open_can_socket(interface)) {}

SocketCanWriter::~SocketCanWriter() {
  if (fd_ >= 0) ::close(fd_);
}

void SocketCanWriter::send(const CanFrame& f) {
  std::array<std::uint8_t, kFdFrameSize> buf;
  const std::size_t size = frame_to_kernel(f, buf);
  for (;;) {
    const ssize_t n = ::write(fd_, buf.data(), size);
    if (n == static_cast<ssize_t>(size)) return;
    if (n < 0 && (errno == EAGAIN || errno == ENOBUFS)) {
      pollfd p{fd_, POLLOUT, 0};
      ::poll(&p, 1, 10);  // the TX queue is full: wait for room
      continue;
    }
    if (n < 0 && errno == EINTR) continue;
    const int e = n < 0 ? errno : EIO;
    throw SocketCanError(interface_ + ": cannot send frame: " + std::strerror(e), e);
  }
}

}  // namespace toolpose::can
