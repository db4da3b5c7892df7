#include "toolpose/service/resolve.hpp"

#include <charconv>

namespace toolpose::service {

bool split_host_port(const std::string& listen, std::string& host, unsigned short& port) {
  std::size_t colon;
  if (!listen.empty() && listen.front() == '[') {
    const std::size_t close = listen.find(']');
    if (close == std::string::npos || close + 1 >= listen.size() || listen[close + 1] != ':')
      return false;
    host = listen.substr(1, close - 1);
    colon = close + 1;
  } else {
    colon = listen.rfind(':');
    if (colon == std::string::npos) return false;
    host = listen.substr(0, colon);
  }
  const std::string p = listen.substr(colon + 1);
  unsigned value = 0;
  const auto [end, ec] = std::from_chars(p.data(), p.data() + p.size(), value);
  if (p.empty() || ec != std::errc() || end != p.data() + p.size() || value > 65535 || host.empty())
    return false;
  port = static_cast<unsigned short>(value);
  return true;
}

}  // namespace toolpose::service
