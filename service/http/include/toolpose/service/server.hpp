#pragma once
/// The HTTP server on Boost.Beast, plain or over TLS: a session per connection with a timeout on
/// every read, an 8 KiB header limit (431 beyond it), bodies for the writes only (64 KiB at most),
/// keep-alive and pipelining; event-stream
/// sessions that pull poses from the history at their own pace; a clean shutdown that finishes
/// in-flight responses and closes the streams.

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include <boost/asio/io_context.hpp>
#include <boost/asio/ip/tcp.hpp>

#include "toolpose/service/api.hpp"
#include "toolpose/service/auth.hpp"
#include "toolpose/service/sink.hpp"
#include "toolpose/service/tls.hpp"

namespace toolpose::service {

struct ServerOptions {
  std::chrono::seconds read_timeout{15};   ///< a request's headers must arrive within this
  std::chrono::seconds idle_timeout{60};   ///< keep-alive connections idle longer are closed
  std::chrono::seconds write_timeout{10};  ///< a stream client that takes longer is dropped
  std::chrono::seconds keep_alive_comment{10};
  std::size_t header_limit = 8 * 1024;
  /// Open HTTP connections, event streams included; one more is answered 503 `busy` and closed
  /// (docs/interface.md, "Limits").
  std::size_t max_connections = 512;
  /// Event streams are written at most once per this window (docs/interface.md, "Event
  /// stream"): poses that come within it go out together, one write per client. 0: each pose
  /// as it comes.
  std::chrono::microseconds stream_coalesce{5000};
  /// Tokens and roles (docs/interface.md, "Tokens"); empty: reads open, writes forbidden.
  Authorizer auth;
  std::size_t max_body = 64 * 1024;  ///< a write's JSON body at most (413 beyond)
  /// --cors-origin (docs/interface.md, "CORS"): origins whose pages may call the API ("*": any);
  /// empty: CORS off, OPTIONS 405.
  std::vector<std::string> cors_origins;
  /// HTTPS (docs/interface.md, "HTTPS"): the certificate and key new connections get; null: plain
  /// HTTP.
  std::shared_ptr<TlsContexts> tls;
};

/// A sink too: its event streams are readers of poses, and /metrics shows their families.
class HttpServer : public Sink {
 public:
  HttpServer(boost::asio::io_context& io, Api& api, Telemetry& telemetry, ServerOptions options);
  ~HttpServer() override;

  /// Binds and listens; throws boost::system::system_error naming the address.
  void listen(const boost::asio::ip::tcp::endpoint& endpoint);
  boost::asio::ip::tcp::endpoint local_endpoint() const;

  /// New tokens for the requests from now on (SIGHUP); on the I/O thread.
  void set_authorizer(Authorizer auth);

  /// Stops accepting, lets in-flight responses finish and closes streams and idle connections.
  void shutdown();

  std::string_view name() const override { return "http"; }
  void stop() override { shutdown(); }
  /// The event streams' families: clients, dropped, decimated.
  void append_metrics(std::string& out) const override;

  struct Impl;

 private:
  std::shared_ptr<Impl> impl_;
};

}  // namespace toolpose::service
