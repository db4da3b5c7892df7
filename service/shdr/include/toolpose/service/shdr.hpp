#pragma once
/// The MTConnect SHDR adapter (docs/interface.md, "MTConnect"): a TCP server agents connect to.
/// Each agent gets every key on connect, then only the keys whose value changed, as
/// `TIME|key|value|...` lines (TIME the pose's, or the source's clock when time alone made a value
/// UNAVAILABLE); `* PING` is answered `* PONG 10000`; an agent that neither reads nor pings for
/// 20 s, or whose unsent output passes 1 MiB, or that sends a line longer than 4096 bytes, is
/// dropped; at most 16 agents are served (one more is closed at once), and an accept that fails
/// (out of descriptors) is retried after a back-off, never in a spin. It reads poses from the
/// history like any other client, on the HTTP server's io_context, and never slows the data path.

#include <chrono>
#include <memory>
#include <string>

#include <boost/asio/io_context.hpp>
#include <boost/asio/ip/tcp.hpp>

#include "toolpose/service/documents.hpp"
#include "toolpose/service/sink.hpp"

namespace CLI {
class App;
}  // namespace CLI

namespace toolpose::service {

/// The SHDR options as given (docs/interface.md, "MTConnect").
struct ShdrArgs {
  std::string address;  ///< --shdr [HOST:]PORT; empty: no adapter
  double rate_hz = 10;
};
void add_shdr_options(CLI::App& app, ShdrArgs& args);

struct ShdrOptions {
  double rate_hz = 10;  ///< value updates per second at most (the newest pose wins); 0: every pose
  std::chrono::seconds silence_limit{20};  ///< an agent that neither reads nor pings is dropped
  std::size_t max_pending_bytes = 1 << 20;
  std::size_t max_line_bytes = 4096;  ///< longer snapshots are split into several lines
  std::size_t max_agents = 16;        ///< one more is closed at once (docs/interface.md)
  std::size_t max_input_line = 4096;  ///< an agent that sends a longer line is dropped
};

class ShdrServer : public Sink {
 public:
  /// Registers a pose listener with `telemetry`: construct before the data path starts.
  ShdrServer(boost::asio::io_context& io, const machine::MachineSetup& setup, Telemetry& telemetry,
             ApiConfig api_config, ShdrOptions options);
  ~ShdrServer() override;

  /// Binds and listens; throws boost::system::system_error.
  void listen(const boost::asio::ip::tcp::endpoint& endpoint);
  boost::asio::ip::tcp::endpoint local_endpoint() const;
  /// Stops accepting and closes every agent's connection.
  void shutdown();

  std::string_view name() const override { return "shdr"; }
  void stop() override { shutdown(); }
  /// `"shdr": {"listen": "HOST:PORT", "agents": N}`.
  bool append_health(std::string& out) const override;
  void append_metrics(std::string& out) const override;

  struct Impl;

 private:
  std::shared_ptr<Impl> impl_;
};

/// The adapter the options ask for, listening; null without --shdr. Throws SinkError: an
/// address that is not one (exit 2), a port it cannot listen on (exit 1).
std::unique_ptr<Sink> make_shdr_sink(const ShdrArgs& args, SinkContext& context);

}  // namespace toolpose::service
