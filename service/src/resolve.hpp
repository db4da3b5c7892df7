#pragma once
// Host names for the listening ports (private to service/src).

#include <optional>
#include <string>

#include <boost/asio/io_context.hpp>
#include <boost/asio/ip/address.hpp>
#include <boost/asio/ip/tcp.hpp>

namespace toolpose::service {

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
