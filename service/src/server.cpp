#include "toolpose/service/server.hpp"

#include <list>

#include <spdlog/spdlog.h>
#include <boost/asio/dispatch.hpp>
#include <boost/asio/steady_timer.hpp>
#include <boost/asio/strand.hpp>
#include <boost/asio/write.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>

namespace toolpose::service {

namespace beast = boost::beast;
namespace http = beast::http;
namespace net = boost::asio;
using tcp = net::ip::tcp;

namespace {

constexpr std::string_view kServerName = "toolposed";

// Boost 1.74's string_view is not std::string_view.
std::string_view sv(beast::string_view s) {
  return {s.data(), s.size()};
}
beast::string_view bsv(std::string_view s) {
  return {s.data(), s.size()};
}

http::response<http::string_body> to_http(const ApiResponse& r, unsigned version, bool keep_alive,
                                          bool head) {
  http::response<http::string_body> res{static_cast<http::status>(r.status), version};
  res.set(http::field::server, bsv(kServerName));
  res.set(http::field::content_type, r.content_type);
  res.set(http::field::cache_control, r.cache_control);
  if (!r.allow.empty()) res.set(http::field::allow, r.allow);
  if (r.www_authenticate) res.set(http::field::www_authenticate, "Bearer realm=\"toolposed\"");
  res.keep_alive(keep_alive);
  if (head) {
    res.content_length(r.body.size());  // the length the GET would have, no body
  } else {
    res.body() = r.body;
    res.prepare_payload();
  }
  return res;
}

}  // namespace

class StreamSession;

struct HttpServer::Impl : std::enable_shared_from_this<HttpServer::Impl> {
  Impl(net::io_context& io_, Api& api_, Telemetry& t, ServerOptions o)
      : io(io_), api(api_), telemetry(t), options(o), acceptor(io_) {}

  net::io_context& io;
  Api& api;
  Telemetry& telemetry;
  ServerOptions options;
  tcp::acceptor acceptor;
  bool stopping = false;
  std::size_t listener = 0;  // our id among the telemetry's pose listeners
  std::list<std::weak_ptr<class Session>> sessions;
  std::list<std::weak_ptr<StreamSession>> streams;
  std::uint64_t seen_sequence = 0;
  std::size_t open_connections = 0;  // on the io_context's one thread

  // A connection counted while it lives: the session holds it, and hands it to the event stream
  // it becomes.
  struct Slot {
    explicit Slot(Impl& s) : server(s) { ++server.open_connections; }
    ~Slot() { --server.open_connections; }
    Slot(const Slot&) = delete;
    Slot& operator=(const Slot&) = delete;
    Impl& server;
  };
  // Answers 503 `busy` on a connection beyond the cap and closes it.
  void refuse(tcp::socket& socket);

  void accept();
  // The data path announced new poses (posted here, coalesced): wake the streams.
  void new_poses();
};

// One HTTP connection: read a request, answer it, repeat (keep-alive) — Beast's server shape.
class Session : public std::enable_shared_from_this<Session> {
 public:
  Session(tcp::socket socket, std::shared_ptr<HttpServer::Impl> server)
      : stream_(std::move(socket)),
        server_(std::move(server)),
        slot_(std::make_shared<HttpServer::Impl::Slot>(*server_)) {}

  void start() { do_read(); }

  // Shutdown: an idle connection closes now; a busy one after its response.
  void stop() {
    stopping_ = true;
    if (!busy_) {
      beast::error_code ec;
      stream_.socket().shutdown(tcp::socket::shutdown_both, ec);
      stream_.close();
    }
  }

 private:
  void do_read();
  void on_read(beast::error_code ec);
  // CORS (docs/interface.md, "CORS"): the Access-Control-Allow-Origin this request gets ("" none).
  std::string cors_origin_;
  void preflight(std::string_view target);
  void send(bool keep_alive);  // writes response_, then reads the next request or closes
  // A write's body, then the write itself (docs/interface.md, "Writes").
  void read_body(const Routed& routed, std::string who);
  std::optional<http::request_parser<http::string_body>> body_parser_;
  void respond(const ApiResponse& r, bool keep_alive);
  void close() {
    beast::error_code ec;
    stream_.socket().shutdown(tcp::socket::shutdown_send, ec);
  }

  beast::tcp_stream stream_;
  beast::flat_buffer buffer_{8 * 1024};
  std::optional<http::request_parser<http::empty_body>> parser_;
  std::shared_ptr<HttpServer::Impl> server_;
  std::shared_ptr<HttpServer::Impl::Slot> slot_;
  http::response<http::string_body> response_;
  bool busy_ = false;
  bool stopping_ = false;
  bool first_ = true;
};

// The event stream: `id:`, `event: pose`, `data:` per pose; pulls from the history, so a slow
// client never holds up the data path. Its only buffer is the batch being written.
class StreamSession : public std::enable_shared_from_this<StreamSession> {
 public:
  StreamSession(beast::tcp_stream stream, std::shared_ptr<HttpServer::Impl> server,
                std::uint64_t next_sequence, bool catching_up, double max_rate_hz, unsigned version,
                machine::FramePair frames)
      : stream_(std::move(stream)),
        server_(std::move(server)),
        next_(next_sequence),
        catching_up_(catching_up),
        max_rate_hz_(max_rate_hz),
        frames_(frames),
        version_(version),
        keep_alive_timer_(stream_.get_executor()),
        defer_timer_(stream_.get_executor()) {}

  // The connection's place under --max-connections, taken over from its session.
  void hold(std::shared_ptr<HttpServer::Impl::Slot> slot) { slot_ = std::move(slot); }

  void start() {
    ++server_->telemetry.counters.stream_clients;
    counted_ = true;
    auto res = std::make_shared<http::response<http::empty_body>>(http::status::ok, version_);
    res->set(http::field::server, bsv(kServerName));
    res->set(http::field::content_type, "text/event-stream");
    res->set(http::field::cache_control, "no-cache");
    res->set("X-Accel-Buffering", "no");
    res->keep_alive(true);
    auto sr = std::make_shared<http::response_serializer<http::empty_body>>(*res);
    writing_ = true;
    stream_.expires_after(server_->options.write_timeout);
    http::async_write_header(
        stream_, *sr, [self = shared_from_this(), res, sr](beast::error_code ec, std::size_t) {
          self->writing_ = false;
          if (ec) return self->finish("writing headers: " + ec.message());
          self->watch_for_close();
          self->arm_keep_alive();
          self->pump();
        });
  }

  // New poses may be in the history.
  void notify() {
    if (!writing_ && !closed_) pump();
  }

  void stop() {
    stopping_ = true;
    if (!writing_) finish("");
  }

 private:
  static constexpr std::size_t kBatch = 200;

  // Reads nothing the client says, but notices when it goes away.
  void watch_for_close() {
    stream_.socket().async_read_some(
        net::buffer(discard_), [self = shared_from_this()](beast::error_code ec, std::size_t) {
          if (ec) {
            self->client_gone_ = true;
            if (!self->writing_) self->finish("");
            return;
          }
          self->watch_for_close();
        });
  }

  void arm_keep_alive() {
    keep_alive_timer_.expires_after(server_->options.keep_alive_comment);
    keep_alive_timer_.async_wait([self = shared_from_this()](beast::error_code ec) {
      if (ec || self->closed_) return;
      if (!self->writing_) self->write(": keep-alive\n\n");
      self->arm_keep_alive();
    });
  }

  void pump() {
    if (closed_ || writing_) return;
    if (stopping_ || client_gone_) return finish("");
    const Telemetry::Snapshot b = server_->telemetry.history_bounds();
    if (b.empty || next_ > b.last_sequence) return;
    if (next_ < b.first_sequence) {
      if (catching_up_) {
        next_ = b.first_sequence;  // what history still holds
      } else {
        ++server_->telemetry.counters.stream_clients_dropped;
        return finish("fell behind the history; disconnected");
      }
    }
    out_.clear();
    const auto now = std::chrono::steady_clock::now();
    if (!catching_up_ && max_rate_hz_ > 0) {
      // Decimated: at most max_rate_hz events per second, always the newest pose.
      const auto interval = std::chrono::duration_cast<std::chrono::steady_clock::duration>(
          std::chrono::duration<double>(1.0 / max_rate_hz_));
      if (sent_any_ && now - last_sent_ < interval) {
        // Too soon: come back when the interval is over, for the newest pose by then.
        if (!deferred_) {
          deferred_ = true;
          defer_timer_.expires_at(last_sent_ + interval);
          defer_timer_.async_wait([self = shared_from_this()](beast::error_code ec) {
            self->deferred_ = false;
            if (!ec) self->pump();
          });
        }
        return;
      }
      server_->telemetry.counters.stream_events_decimated += b.last_sequence - next_;
      next_ = b.last_sequence;
    }
    std::size_t n = 0;
    while (next_ <= b.last_sequence && n < kBatch) {
      const std::size_t mark = out_.size();
      out_ += "id: " + std::to_string(next_) + "\nevent: pose\ndata: ";
      if (!server_->api.render_pose(next_, out_, frames_)) {
        out_.resize(mark);
        break;
      }
      out_ += "\n\n";
      ++next_;
      ++n;
    }
    if (next_ > b.last_sequence) catching_up_ = false;
    if (out_.empty()) return;
    last_sent_ = now;
    sent_any_ = true;
    write(std::move(out_));
  }

  void write(std::string text) {
    writing_ = true;
    pending_ = std::move(text);
    stream_.expires_after(server_->options.write_timeout);
    net::async_write(stream_, net::buffer(pending_),
                     [self = shared_from_this()](beast::error_code ec, std::size_t) {
                       self->writing_ = false;
                       if (ec == beast::error::timeout) {
                         ++self->server_->telemetry.counters.stream_clients_dropped;
                         return self->finish("a write took too long; disconnected");
                       }
                       if (ec) return self->finish("");
                       self->pump();
                     });
  }

  void finish(const std::string& why) {
    if (closed_) return;
    closed_ = true;
    if (!why.empty()) spdlog::info("stream client: {}", why);
    keep_alive_timer_.cancel();
    defer_timer_.cancel();
    beast::error_code ec;
    stream_.socket().shutdown(tcp::socket::shutdown_both, ec);
    stream_.close();
    if (counted_) --server_->telemetry.counters.stream_clients;
    counted_ = false;
  }

  beast::tcp_stream stream_;
  std::shared_ptr<HttpServer::Impl> server_;
  std::uint64_t next_;
  bool catching_up_;
  double max_rate_hz_;
  machine::FramePair frames_;
  unsigned version_;
  net::steady_timer keep_alive_timer_;
  net::steady_timer defer_timer_;  // a decimated stream's next send
  bool deferred_ = false;
  std::string out_;
  std::string pending_;
  std::array<char, 256> discard_{};
  std::chrono::steady_clock::time_point last_sent_{};
  bool sent_any_ = false;
  bool writing_ = false;
  bool closed_ = false;
  bool stopping_ = false;
  bool client_gone_ = false;
  bool counted_ = false;
  std::shared_ptr<HttpServer::Impl::Slot> slot_;
};

void Session::do_read() {
  if (stopping_) return close();
  parser_.emplace();
  parser_->header_limit(static_cast<std::uint32_t>(server_->options.header_limit));
  // A write's Content-Length may be up to max_body; every other request with a body is refused
  // before any of it is read (on_read), so a GET reads none.
  parser_->body_limit(server_->options.max_body);
  // The first request of a connection must come quickly; a kept-alive one may idle longer.
  stream_.expires_after(first_ ? server_->options.read_timeout : server_->options.idle_timeout);
  http::async_read_header(
      stream_, buffer_, *parser_,
      [self = shared_from_this()](beast::error_code ec, std::size_t) { self->on_read(ec); });
}

void Session::on_read(beast::error_code ec) {
  if (ec == http::error::end_of_stream || ec == net::error::eof || ec == beast::error::timeout ||
      ec == net::error::operation_aborted || ec == net::error::connection_reset) {
    return close();
  }
  if (ec == http::error::header_limit) {
    return respond(error_response(431, "header_too_large", "request headers exceed 8 KiB"), false);
  }
  if (ec == http::error::body_limit) {
    return respond(error_response(413, "payload_too_large",
                                  "the body is larger than " +
                                      std::to_string(server_->options.max_body) + " bytes"),
                   false);
  }
  if (ec) {
    spdlog::debug("http: bad request: {}", ec.message());
    return respond(error_response(400, "bad_request", "malformed request: " + ec.message()), false);
  }
  first_ = false;
  auto& req = parser_->get();
  const bool has_body =
      (req.has_content_length() && sv(req[http::field::content_length]) != "0") || req.chunked();
  const std::string_view method = sv(req.method_string());
  const std::string_view target = sv(req.target());
  cors_origin_.clear();
  if (!server_->options.cors_origins.empty() && req.count(http::field::origin)) {
    const std::string origin(sv(req[http::field::origin]));
    for (const std::string& o : server_->options.cors_origins) {
      if (o == "*" || o == origin) cors_origin_ = o == "*" ? "*" : origin;
    }
  }
  if (method == "OPTIONS" && !server_->options.cors_origins.empty()) return preflight(target);
  const Routed routed = route_request({method, target});
  const bool write = !routed.error && (method == "PUT" || method == "DELETE");
  if (has_body && !write) {  // the body is never read: the connection closes after the answer
    if (routed.error) return respond(*routed.error, false);
    return respond(error_response(400, "bad_request", "requests must not have a body"), false);
  }
  std::string who = "anonymous";
  if (!routed.error) {
    // Who asks (docs/interface.md, "Tokens"): the bearer token, or on the stream ?access_token=
    // (EventSource sets no headers). The token is never logged; its NAME is.
    std::optional<std::string_view> presented = bearer_token(sv(req[http::field::authorization]));
    if (!presented && routed.route->resource == Resource::stream) {
      if (const std::string* t = routed.string("access_token")) presented = *t;
    }
    // Open even with --read-needs-token: /healthz, and the dashboard page, which holds no data
    // (it asks for a token when the API answers 401).
    const bool open = routed.route->resource == Resource::healthz ||
                      routed.route->resource == Resource::dashboard;
    const auto d = server_->options.auth.decide(write, open, presented);
    if (d.token) who = d.token->name;
    if (d.verdict != Authorizer::Verdict::allowed) {
      ApiResponse r;
      const char* reason = "";
      switch (d.verdict) {
        case Authorizer::Verdict::missing:
          r = error_response(401, "unauthorized",
                             "this needs a token: Authorization: Bearer TOKEN");
          r.www_authenticate = true;
          reason = "missing";
          break;
        case Authorizer::Verdict::unknown:
          r = error_response(401, "unauthorized", "the token is not known");
          r.www_authenticate = true;
          reason = "unknown";
          break;
        case Authorizer::Verdict::forbidden:
          r = error_response(403, "forbidden", "token '" + who + "' may read, not write");
          reason = "read_only_token";
          break;
        case Authorizer::Verdict::read_only:
          r = error_response(403, "forbidden", "read-only: writes need --api-tokens");
          reason = "no_tokens";
          break;
        case Authorizer::Verdict::allowed:
          break;
      }
      server_->telemetry.count_auth_failure(reason);
      // The path only: a query may hold ?access_token=.
      spdlog::warn("http: {} {} {} ({}, token {})", r.status, method,
                   target.substr(0, target.find('?')), reason, d.token ? who : std::string("none"));
      return respond(r, req.keep_alive() && !has_body && !stopping_);
    }
  }
  if (write) return read_body(routed, std::move(who));
  if (!routed.error && routed.route->resource == Resource::stream && method == "HEAD") {
    // The stream's headers, no events: a HEAD has no body, and this one has no length either.
    server_->api.count_response(200);
    auto res = std::make_shared<http::response<http::empty_body>>(http::status::ok, req.version());
    res->set(http::field::server, bsv(kServerName));
    res->set(http::field::content_type, "text/event-stream");
    res->set(http::field::cache_control, "no-cache");
    res->keep_alive(false);
    auto sr = std::make_shared<http::response_serializer<http::empty_body>>(*res);
    busy_ = true;
    stream_.expires_after(server_->options.write_timeout);
    http::async_write_header(stream_, *sr,
                             [self = shared_from_this(), res, sr](beast::error_code, std::size_t) {
                               self->busy_ = false;
                               self->close();
                             });
    return;
  }
  if (!routed.error && routed.route->resource == Resource::stream) {
    // Where the stream starts: after Last-Event-ID / ?from= while history holds it, else live.
    const Telemetry::Snapshot b = server_->telemetry.history_bounds();
    std::uint64_t next = b.last_sequence + 1;
    bool catching_up = false;
    std::optional<std::uint64_t> resume;
    if (auto it = req.find("Last-Event-ID"); it != req.end()) resume = parse_count(sv(it->value()));
    if (auto f = routed.integer("from")) {
      // Past the next sequence is a pose that is not coming: out_of_range, as on /poses.
      if (*f > b.last_sequence + 1) {
        respond(error_response(400, "out_of_range",
                               "from=" + std::to_string(*f) + " is after the next sequence " +
                                   std::to_string(b.last_sequence + 1)),
                req.keep_alive() && !stopping_);
        return;
      }
      resume = *f - (*f > 0 ? 1 : 0);  // ?from= is the first to send; Last-Event-ID the last seen
    }
    if (resume) {
      next = std::max<std::uint64_t>(*resume + 1, b.first_sequence);
      catching_up = next <= b.last_sequence;
    }
    const double rate = routed.number("max_rate_hz").value_or(50);
    machine::FramePair frames;
    if (auto error = server_->api.frame_pair(routed, frames)) {
      respond(*error, req.keep_alive() && !stopping_);
      return;
    }
    server_->api.count_response(200);
    auto s = std::make_shared<StreamSession>(std::move(stream_), server_, next, catching_up, rate,
                                             req.version(), frames);
    s->hold(std::move(slot_));
    server_->streams.push_back(s);
    s->start();
    return;
  }
  const ApiResponse r = server_->api.handle(routed);
  respond(r, req.keep_alive() && !stopping_);
}

void Session::preflight(std::string_view target) {
  // The route's methods: a HEAD probe routes a read, and a write route's 405 lists its own.
  const Routed probe = route_request({"HEAD", target});
  if (probe.error && probe.error->status != 405) return respond(*probe.error, false);
  const std::string methods = probe.error ? probe.error->allow : std::string(probe.route->methods);
  ApiResponse r;
  r.status = 204;
  r.content_type.clear();
  auto res = to_http(r, parser_->get().version(), parser_->get().keep_alive() && !stopping_, false);
  if (!cors_origin_.empty()) {
    res.set(http::field::access_control_allow_origin, cors_origin_);
    res.set(http::field::access_control_allow_methods, methods);
    res.set(http::field::access_control_allow_headers, "Authorization, Content-Type");
    res.set(http::field::access_control_max_age, "600");
  }
  res.set(http::field::vary, "Origin");
  res.erase(http::field::content_type);
  res.body().clear();
  res.content_length(0);
  server_->api.count_response(204);
  response_ = std::move(res);
  send(response_.keep_alive());
}

void Session::read_body(const Routed& routed, std::string who) {
  auto& req = parser_->get();
  const std::string method(sv(req.method_string()));
  const bool keep_alive = req.keep_alive() && !stopping_;
  if (method == "PUT") {
    std::string type(sv(req[http::field::content_type]));
    type = type.substr(0, type.find(';'));
    while (!type.empty() && type.back() == ' ') type.pop_back();
    if (type != "application/json") {
      return respond(error_response(415, "unsupported_media_type",
                                    "the body must be application/json, not '" + type + "'"),
                     false);
    }
    if (req.has_content_length() && std::stoull(std::string(sv(req[http::field::content_length]))) >
                                        server_->options.max_body) {
      return respond(error_response(413, "payload_too_large",
                                    "the body is larger than " +
                                        std::to_string(server_->options.max_body) + " bytes"),
                     false);
    }
  }
  // curl and others wait for `100 Continue` before a larger body: say it, then read.
  if (beast::iequals(req[http::field::expect], "100-continue")) {
    static constexpr std::string_view kContinue = "HTTP/1.1 100 Continue\r\n\r\n";
    beast::error_code ignored;
    net::write(stream_.socket(), net::buffer(kContinue.data(), kContinue.size()), ignored);
  }
  const Routed kept = routed;  // the route table and parameters outlive the read
  body_parser_.emplace(std::move(*parser_));
  parser_.reset();  // moved from (the answer is HTTP/1.1, never HEAD)
  body_parser_->body_limit(server_->options.max_body);
  stream_.expires_after(server_->options.read_timeout);
  http::async_read(
      stream_, buffer_, *body_parser_,
      [self = shared_from_this(), kept, who = std::move(who), method, keep_alive](
          beast::error_code ec, std::size_t) {
        if (ec == http::error::body_limit) {
          return self->respond(
              error_response(413, "payload_too_large",
                             "the body is larger than " +
                                 std::to_string(self->server_->options.max_body) + " bytes"),
              false);
        }
        if (ec) return self->close();
        const std::string body = std::move(self->body_parser_->get().body());
        self->body_parser_.reset();
        self->respond(self->server_->api.write(kept, method, body, who), keep_alive);
      });
}

void Session::respond(const ApiResponse& r, bool keep_alive) {
  server_->api.count_response(r.status);
  const bool head =
      parser_ && parser_->is_header_done() && parser_->get().method() == http::verb::head;
  const unsigned version = parser_ && parser_->is_header_done() ? parser_->get().version() : 11;
  response_ = to_http(r, version, keep_alive, head);
  if (!cors_origin_.empty()) {
    response_.set(http::field::access_control_allow_origin, cors_origin_);
    response_.set(http::field::vary, "Origin");
  }
  send(keep_alive);
}

void Session::send(bool keep_alive) {
  busy_ = true;
  stream_.expires_after(server_->options.write_timeout);
  http::async_write(stream_, response_,
                    [self = shared_from_this(), keep_alive](beast::error_code ec, std::size_t) {
                      self->busy_ = false;
                      if (ec) return;
                      if (!keep_alive || self->stopping_) return self->close();
                      self->do_read();
                    });
}

void HttpServer::Impl::accept() {
  acceptor.async_accept(net::make_strand(io), [self = shared_from_this()](beast::error_code ec,
                                                                          tcp::socket socket) {
    if (self->stopping) return;
    if (!ec && self->open_connections >= self->options.max_connections) {
      self->refuse(socket);
    } else if (!ec) {
      auto s = std::make_shared<Session>(std::move(socket), self);
      self->sessions.push_back(s);
      if (self->sessions.size() > 4096)
        self->sessions.remove_if([](const auto& w) { return w.expired(); });
      s->start();
    } else if (ec != net::error::operation_aborted) {
      // Out of file descriptors, say: wait a moment instead of spinning on the error.
      spdlog::warn("http: accept: {}", ec.message());
      auto retry = std::make_shared<net::steady_timer>(self->io, std::chrono::milliseconds(100));
      retry->async_wait([self, retry](beast::error_code) {
        if (!self->stopping) self->accept();
      });
      return;
    }
    self->accept();
  });
}

void HttpServer::Impl::refuse(tcp::socket& socket) {
  telemetry.counters.http_connections_refused.fetch_add(1, std::memory_order_relaxed);
  const ApiResponse r = error_response(
      503, "busy",
      "too many connections: " + std::to_string(options.max_connections) + " are open");
  const std::string text =
      "HTTP/1.1 503 Service Unavailable\r\nServer: toolposed\r\n"
      "Content-Type: application/json\r\nCache-Control: no-store\r\n"
      "Connection: close\r\nContent-Length: " +
      std::to_string(r.body.size()) + "\r\n\r\n" + r.body;
  // A fresh socket's send buffer takes these few hundred bytes at once: never a wait here.
  beast::error_code ec;
  socket.non_blocking(true, ec);
  net::write(socket, net::buffer(text), ec);
  socket.shutdown(tcp::socket::shutdown_both, ec);
  socket.close(ec);
}

void HttpServer::Impl::new_poses() {
  telemetry.poses_taken(listener);  // first: a pose published from now on announces again
  if (stopping) return;
  streams.remove_if([](const auto& w) { return w.expired(); });
  for (auto& w : streams) {
    if (auto s = w.lock()) s->notify();
  }
}

HttpServer::HttpServer(net::io_context& io, Api& api, Telemetry& telemetry, ServerOptions options)
    : impl_(std::make_shared<Impl>(io, api, telemetry, options)) {
  // Called on the data path's thread: hand the news to the io_context, only while someone
  // streams (no stream, no work).
  std::weak_ptr<Impl> weak = impl_;
  auto id = std::make_shared<std::size_t>(0);  // known once added; added before poses flow
  *id = telemetry.add_pose_listener([weak, id, &io, &telemetry] {
    if (telemetry.counters.stream_clients.load(std::memory_order_relaxed) == 0) {
      telemetry.poses_taken(*id);
      return;
    }
    net::post(io, [weak] {
      if (auto impl = weak.lock()) impl->new_poses();
    });
  });
  impl_->listener = *id;
}

HttpServer::~HttpServer() = default;

void HttpServer::listen(const tcp::endpoint& endpoint) {
  impl_->acceptor.open(endpoint.protocol());
  impl_->acceptor.set_option(net::socket_base::reuse_address(true));
  impl_->acceptor.bind(endpoint);
  impl_->acceptor.listen(net::socket_base::max_listen_connections);
  impl_->accept();
}

tcp::endpoint HttpServer::local_endpoint() const {
  return impl_->acceptor.local_endpoint();
}

void HttpServer::shutdown() {
  net::dispatch(impl_->io, [impl = impl_] {
    impl->stopping = true;
    beast::error_code ec;
    impl->acceptor.close(ec);
    for (auto& w : impl->streams) {
      if (auto s = w.lock()) s->stop();
    }
    for (auto& w : impl->sessions) {
      if (auto s = w.lock()) s->stop();
    }
  });
}

}  // namespace toolpose::service
