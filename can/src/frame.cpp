#include "toolpose/can/frame.hpp"

#include <algorithm>
#include <cstring>

namespace toolpose::can {

bool CanFrame::set_interface(std::string_view name) {
  if (name.size() >= kInterfaceNameSize) return false;
  interface.fill('\0');
  std::copy(name.begin(), name.end(), interface.begin());
  return true;
}

std::size_t CanFrame::name_length() const {
  return strnlen(interface.data(), interface.size());
}

bool is_fd_length(std::size_t length) {
  switch (length) {
    case 12:
    case 16:
    case 20:
    case 24:
    case 32:
    case 48:
    case 64:
      return true;
    default:
      return length <= 8;
  }
}

std::uint8_t fd_dlc(std::size_t length) {
  if (length <= 8) return static_cast<std::uint8_t>(length);
  switch (length) {
    case 12:
      return 9;
    case 16:
      return 10;
    case 20:
      return 11;
    case 24:
      return 12;
    case 32:
      return 13;
    case 48:
      return 14;
    default:
      return 15;
  }
}

}  // namespace toolpose::can
