#pragma once
// Host names for the listening ports (core: the HTTP port and the sinks that listen).

#include <optional>
#include <string>

#include <boost/asio/io_context.hpp>
#include <boost/asio/ip/address.hpp>
#include <boost/asio/ip/tcp.hpp>

namespace toolpose::service {

/// Splits HOST:PORT (IPv6 hosts in brackets: [::1]:8080); false when it is not one.
bool split_host_port(const std::string& listen, std::string& host, unsigned short& port);

// An address (127.0.0.1, ::1 in brackets) or a host name, resolved (localhost: its first
// address); nothing when the name does not resolve.
inline std::optional<boost::asio::ip::tcp::endpoint> resolve(boost::asio::io_context& io,
                                                             const std::string& host,
                                                             unsigned short port) {
  boost::system::error_code ec;
  const auto address = boost::asio::ip::make_address(host, ec);
  if (!ec) return boost::asio::ip::tcp::endpoint(address, port);
  boost::asio::ip::tcp::resolver resolver(io);
  const auto found = resolver.resolve(host, std::to_string(port), ec);
  if (ec || found.empty()) return std::nullopt;
  return found.begin()->endpoint();
}

}  // namespace toolpose::service
