#pragma once
// The HTTP server's insides, shared by server.cpp and the session templates (private to
// service/http): the state every connection sees, the stream types (plain TCP or TLS) and the
// small conversions between Beast and the API.

#include <atomic>
#include <chrono>
#include <list>
#include <memory>
#include <string>
#include <string_view>
#include <type_traits>

#include <spdlog/spdlog.h>
#include <boost/asio/ssl/context.hpp>
#include <boost/asio/steady_timer.hpp>
#include <boost/asio/thread_pool.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/ssl/ssl_stream.hpp>

#include "toolpose/service/server.hpp"
#include "toolpose/service/telemetry.hpp"
#include "toolpose/service/tls.hpp"

namespace toolpose::service {

namespace beast = boost::beast;
namespace http = beast::http;
namespace net = boost::asio;
using tcp = net::ip::tcp;

using PlainStream = beast::tcp_stream;
using TlsStream = beast::ssl_stream<beast::tcp_stream>;
template <class Stream>
inline constexpr bool kIsTls = std::is_same_v<Stream, TlsStream>;

inline constexpr std::string_view kServerName = "toolposed";

// Boost 1.74's string_view is not std::string_view.
inline std::string_view sv(beast::string_view s) {
  return {s.data(), s.size()};
}
inline beast::string_view bsv(std::string_view s) {
  return {s.data(), s.size()};
}

http::response<http::string_body> to_http(const ApiResponse& r, unsigned version, bool keep_alive,
                                          bool head);

// What the server's list of connections can ask of one: to stop (shutdown).
struct Connection {
  virtual ~Connection() = default;
  virtual void stop() = 0;
};
// An event stream: new poses may be in the history; shutdown.
struct EventStream {
  virtual ~EventStream() = default;
  virtual void notify() = 0;
  virtual void stop() = 0;
  // A write pending since before `now` − the write timeout ends the stream.
  virtual void check_write(std::chrono::steady_clock::time_point now) = 0;
};

struct HttpServer::Impl : std::enable_shared_from_this<HttpServer::Impl> {
  Impl(net::io_context& io_, Api& api_, Telemetry& t, ServerOptions o)
      : io(io_),
        api(api_),
        telemetry(t),
        options(std::move(o)),
        acceptor(io_),
        sweep_timer(io_),
        fan_out_timer(io_) {}
  ~Impl() { files.join(); }

  net::io_context& io;
  // The tool table's file writes (write, fsync, rename), off the I/O thread: slow storage stalls
  // no client (docs/interface.md, "Writes").
  net::thread_pool files{1};
  Api& api;
  Telemetry& telemetry;
  ServerOptions options;
  tcp::acceptor acceptor;
  bool stopping = false;
  std::size_t listener = 0;  // our id among the telemetry's pose listeners
  std::list<std::weak_ptr<Connection>> sessions;
  std::list<std::weak_ptr<EventStream>> streams;
  std::size_t open_connections = 0;  // on the io_context's one thread
  // The event streams (docs/interface.md, "Event stream"), for /metrics.
  // Shared with the data path's pose listener, which may outlive the server.
  struct StreamCounters {
    std::atomic<std::uint64_t> clients{0};
    std::atomic<std::uint64_t> dropped{0};    ///< fell behind the history, or a write timed out
    std::atomic<std::uint64_t> decimated{0};  ///< poses left out by ?max_rate_hz=
  };
  std::shared_ptr<StreamCounters> stream_counters_ptr = std::make_shared<StreamCounters>();
  StreamCounters& stream_counters = *stream_counters_ptr;

  // Render once (docs/architecture.md, "Event streams"): the bytes of a pose's event (`id:`,
  // `event: pose`, `data:` and the pose object) are made once per pose and frame pair, and every
  // stream that sends them, decimated or not, writes the same refcounted buffer. A ring by
  // sequence, on the io_context's one thread.
  struct RenderedEvent {
    std::uint64_t sequence = 0;
    machine::FramePair frames;
    std::shared_ptr<const std::string> bytes;
  };
  static constexpr std::size_t kRenderedEvents = 256;
  std::vector<RenderedEvent> rendered = std::vector<RenderedEvent>(kRenderedEvents);
  std::atomic<std::uint64_t> events_rendered{0};  // each pose once per frame pair, when shared
  std::atomic<std::uint64_t> events_sent{0};      // events handed to streams
  // New poses reach the streams at most once per options.stream_coalesce: a write costs a
  // system call (and on loopback the receiver's TCP work) whatever it carries, so poses that
  // come within the window share one write per client.
  void fan_out();
  // Once a second: streams whose write has waited longer than options.write_timeout are
  // dropped. One timer for all, not one armed per write (that was a sixth of the fan-out).
  void sweep_streams();
  net::steady_timer sweep_timer;
  net::steady_timer fan_out_timer;
  bool fan_out_armed = false;
  std::chrono::steady_clock::time_point last_fan_out{};
  // The event of pose `sequence` for `frames`; null when the history no longer holds it.
  std::shared_ptr<const std::string> event_bytes(std::uint64_t sequence, machine::FramePair frames);

  // A connection counted while it lives: the session holds it, and hands it to the event stream
  // it becomes.
  struct Slot {
    explicit Slot(Impl& s) : Slot(s.open_connections) {}
    explicit Slot(std::size_t& c) : count(c) { ++count; }
    ~Slot() { --count; }
    Slot(const Slot&) = delete;
    Slot& operator=(const Slot&) = delete;
    std::size_t& count;
  };
  // HTTPS beyond the cap: a few connections are handshaken to hear their 503 `busy`; more are
  // closed at once, so that the cap bounds descriptors and memory over TLS too
  // (docs/interface.md, "Limits").
  static constexpr std::size_t kBusyHandshakes = 8;
  std::size_t busy_handshakes = 0;
  // Closes a connection beyond the cap, counted; a plain one hears 503 `busy` first.
  void refuse(tcp::socket& socket, bool tls = false);
  // A failed TLS handshake: counted, and logged at most once a second (a scanner or a client
  // that speaks plain HTTP to the port must not fill the log).
  void handshake_failed(tcp::socket& socket, const beast::error_code& ec);

  void accept();
  // The data path announced new poses (posted here, coalesced): wake the streams.
  void new_poses();
};

using SlotPtr = std::shared_ptr<HttpServer::Impl::Slot>;

// A new connection's session, started (http_session.hpp): plain TCP, or TLS with the context
// current at the accept. Each is defined in its own translation unit (session_plain.cpp,
// session_tls.cpp), which holds the whole Beast stack of its stream type, so the two compile side
// by side (docs/guides/install.md, "Build times").
std::shared_ptr<Connection> start_plain_session(tcp::socket socket,
                                                std::shared_ptr<HttpServer::Impl> server,
                                                SlotPtr slot);
std::shared_ptr<Connection> start_tls_session(tcp::socket socket,
                                              std::shared_ptr<HttpServer::Impl> server,
                                              SlotPtr slot,
                                              std::shared_ptr<net::ssl::context> context,
                                              bool over_cap);

}  // namespace toolpose::service
