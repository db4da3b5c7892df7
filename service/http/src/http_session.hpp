#pragma once
// One HTTP connection, plain or TLS (private to service/http): requests, the writes' bodies, CORS
// preflights, and the hand-over to an event stream.

#include <optional>

#include <boost/asio/write.hpp>

#include "event_stream.hpp"
#include "server_impl.hpp"
#include "toolpose/service/log_limit.hpp"

namespace toolpose::service {

ApiResponse busy_response(std::size_t max_connections);

// One HTTP connection: read a request, answer it, repeat (keep-alive) — Beast's server shape.
// Over TLS the handshake comes first (its time limit is the first request's).
template <class Stream>
class Session : public Connection, public std::enable_shared_from_this<Session<Stream>> {
 public:
  /// `slot`: the connection's place under --max-connections, or with `over_cap` one of the few
  /// places of TLS connections beyond the cap, answered 503 `busy` after their handshake.
  /// `context`: TLS only.
  Session(tcp::socket socket, std::shared_ptr<HttpServer::Impl> server, SlotPtr slot,
          std::shared_ptr<net::ssl::context> context = nullptr, bool over_cap = false)
      : stream_(make_stream(std::move(socket), context.get())),
        server_(std::move(server)),
        slot_(std::move(slot)),
        context_(std::move(context)),
        over_cap_(over_cap) {}

  using std::enable_shared_from_this<Session<Stream>>::shared_from_this;

  void start() {
    if constexpr (kIsTls<Stream>) {
      lowest().expires_after(server_->options.read_timeout);
      stream_.async_handshake(net::ssl::stream_base::server,
                              [self = shared_from_this()](beast::error_code ec) {
                                if (ec) {
                                  self->server_->handshake_failed(self->lowest().socket(), ec);
                                  return self->drain();
                                }
                                if (self->over_cap_) return self->busy();
                                self->do_read();
                              });
    } else {
      do_read();
    }
  }

  // Shutdown: an idle connection closes now; a busy one after its response.
  void stop() override {
    stopping_ = true;
    if (!busy_) {
      beast::error_code ec;
      lowest().socket().shutdown(tcp::socket::shutdown_both, ec);
      lowest().close();
    }
  }

 private:
  static Stream make_stream(tcp::socket socket, net::ssl::context* context) {
    if constexpr (kIsTls<Stream>) {
      return Stream(std::move(socket), *context);
    } else {
      return Stream(std::move(socket));
    }
  }
  beast::tcp_stream& lowest() { return beast::get_lowest_layer(stream_); }

  void do_read();
  void on_read(beast::error_code ec);
  // A read that failed: closed (the peer went, a timeout) or answered 431, 413 or 400; false
  // when `ec` is no error.
  bool answer_read_error(beast::error_code ec);
  void note_cors_origin();
  // The token check (docs/interface.md, "Tokens"): true when the request may go on (`who` is the
  // token's NAME), else it has been answered 401 or 403, counted and logged.
  bool authorize(const Routed& routed, bool write, bool has_body, std::string& who);
  void stream_headers_only();               // HEAD on the stream
  void start_stream(const Routed& routed);  // from Last-Event-ID or ?from=, else live
  // CORS (docs/interface.md, "CORS"): the Access-Control-Allow-Origin this request gets ("" none).
  std::string cors_origin_;
  void preflight(std::string_view target);
  void send(bool keep_alive);  // writes response_, then reads the next request or closes
  // A write's body, then the write itself (docs/interface.md, "Writes").
  void read_body(const Routed& routed, std::string who);
  std::optional<http::request_parser<http::string_body>> body_parser_;
  void respond(const ApiResponse& r, bool keep_alive);
  void busy() {
    server_->api.counters().connections_refused.fetch_add(1, std::memory_order_relaxed);
    respond(busy_response(server_->options.max_connections), false);
  }
  // The answer is complete: plain, half-close and let the client close; TLS, close_notify first
  // (a client that never answers it is cut off after a second). After an error answer whose
  // request was not read to its end, the rest is read and thrown away first (linger).
  void close() {
    if (linger_) {
      linger_ = false;
      return linger();
    }
    if constexpr (kIsTls<Stream>) {
      lowest().expires_after(std::chrono::seconds(1));
      stream_.async_shutdown(
          [self = shared_from_this()](beast::error_code) { self->lowest().close(); });
    } else {
      beast::error_code ec;
      lowest().socket().shutdown(tcp::socket::shutdown_send, ec);
    }
  }

  // nginx's lingering close: what the client still sends of a request we answered without
  // reading it (a body too large, say) is read and thrown away, at most kLingerBytes for at most
  // kLingerTime, so that our close is no reset that destroys the answer before the client reads
  // it (docs/interface.md, "Limits").
  static constexpr std::size_t kLingerBytes = 4 << 20;
  static constexpr std::chrono::seconds kLingerTime{2};
  void linger() {
    if constexpr (!kIsTls<Stream>) {
      beast::error_code ec;
      lowest().socket().shutdown(tcp::socket::shutdown_send, ec);  // the answer, then FIN
    }
    lowest().expires_after(kLingerTime);
    if (!discard_) discard_ = std::make_unique<std::array<char, 16384>>();
    discard_more();
  }
  void discard_more() {
    auto on_read = [self = shared_from_this()](beast::error_code ec, std::size_t n) {
      self->lingered_ += n;
      if (ec || self->lingered_ >= kLingerBytes) return self->close();
      self->discard_more();
    };
    if constexpr (kIsTls<Stream>) {
      stream_.async_read_some(net::buffer(*discard_), std::move(on_read));
    } else {
      lowest().async_read_some(net::buffer(*discard_), std::move(on_read));
    }
  }
  std::unique_ptr<std::array<char, 16384>> discard_;
  std::size_t lingered_ = 0;
  bool linger_ = false;

  // After a failed handshake (and its plain answer, if any): half-close, then read what the
  // client still sends for a second before closing, so that the close is no reset that could
  // destroy the answer on its way.
  void drain() {
    beast::error_code ec;
    lowest().socket().shutdown(tcp::socket::shutdown_send, ec);
    lowest().expires_after(std::chrono::seconds(1));
    lowest().async_read_some(buffer_.prepare(4096),
                             [self = shared_from_this()](beast::error_code e, std::size_t) {
                               if (e) return self->lowest().close();
                               self->drain();
                             });
  }

  Stream stream_;
  beast::flat_buffer buffer_{8 * 1024};
  std::optional<http::request_parser<http::empty_body>> parser_;
  std::shared_ptr<HttpServer::Impl> server_;
  SlotPtr slot_;
  std::shared_ptr<net::ssl::context> context_;  // the pair this connection started with
  bool over_cap_ = false;
  http::response<http::string_body> response_;
  bool busy_ = false;
  bool stopping_ = false;
  bool first_ = true;
};

template <class Stream>
void Session<Stream>::do_read() {
  if (stopping_) return close();
  parser_.emplace();
  parser_->header_limit(static_cast<std::uint32_t>(server_->options.header_limit));
  // A write's Content-Length may be up to max_body; every other request with a body is refused
  // before any of it is read (on_read), so a GET reads none.
  parser_->body_limit(server_->options.max_body);
  // The first request of a connection must come quickly; a kept-alive one may idle longer.
  lowest().expires_after(first_ ? server_->options.read_timeout : server_->options.idle_timeout);
  http::async_read_header(
      stream_, buffer_, *parser_,
      [self = shared_from_this()](beast::error_code ec, std::size_t) { self->on_read(ec); });
}

template <class Stream>
bool Session<Stream>::answer_read_error(beast::error_code ec) {
  if (ec == http::error::end_of_stream || ec == net::error::eof || ec == beast::error::timeout ||
      ec == net::error::operation_aborted || ec == net::error::connection_reset) {
    close();
  } else if (ec == http::error::header_limit) {
    respond(error_response(431, "header_too_large", "request headers exceed 8 KiB"), false);
  } else if (ec == http::error::body_limit) {
    respond(error_response(
                413, "payload_too_large",
                "the body is larger than " + std::to_string(server_->options.max_body) + " bytes"),
            false);
  } else if (ec) {
    spdlog::debug("http: bad request: {}", ec.message());
    respond(error_response(400, "bad_request", "malformed request: " + ec.message()), false);
  }
  return bool(ec);
}

template <class Stream>
void Session<Stream>::note_cors_origin() {
  const auto& req = parser_->get();
  cors_origin_.clear();
  if (server_->options.cors_origins.empty() || !req.count(http::field::origin)) return;
  const std::string origin(sv(req[http::field::origin]));
  for (const std::string& o : server_->options.cors_origins) {
    if (o == "*" || o == origin) cors_origin_ = o == "*" ? "*" : origin;
  }
}

template <class Stream>
void Session<Stream>::on_read(beast::error_code ec) {
  if (answer_read_error(ec)) return;
  first_ = false;
  auto& req = parser_->get();
  const bool has_body =
      (req.has_content_length() && sv(req[http::field::content_length]) != "0") || req.chunked();
  const std::string_view method = sv(req.method_string());
  const std::string_view target = sv(req.target());
  note_cors_origin();
  if (method == "OPTIONS" && !server_->options.cors_origins.empty()) return preflight(target);
  const Routed routed = route_request({method, target});
  const bool write = !routed.error && (method == "PUT" || method == "DELETE");
  if (has_body && !write) {  // the body is never read: the connection closes after the answer
    if (routed.error) return respond(*routed.error, false);
    return respond(error_response(400, "bad_request", "requests must not have a body"), false);
  }
  std::string who = "anonymous";
  if (!routed.error && !authorize(routed, write, has_body, who)) return;
  if (write) return read_body(routed, std::move(who));
  if (!routed.error && routed.route->resource == Resource::stream) {
    return method == "HEAD" ? stream_headers_only() : start_stream(routed);
  }
  const ApiResponse r = server_->api.handle(routed);
  respond(r, req.keep_alive() && !stopping_);
}

template <class Stream>
bool Session<Stream>::authorize(const Routed& routed, bool write, bool has_body, std::string& who) {
  const auto& req = parser_->get();
  // Who asks (docs/interface.md, "Tokens"): the bearer token, or on the stream ?access_token=
  // (EventSource sets no headers). The token is never logged; its NAME is.
  std::optional<std::string_view> presented = bearer_token(sv(req[http::field::authorization]));
  if (!presented && routed.route->resource == Resource::stream) {
    if (const std::string* t = routed.string("access_token")) presented = *t;
  }
  // Open even with --read-needs-token: /healthz, and the dashboard page, which holds no data
  // (it asks for a token when the API answers 401).
  const bool open =
      routed.route->resource == Resource::healthz || routed.route->resource == Resource::dashboard;
  const auto d = server_->options.auth.decide(write, open, presented);
  if (d.token) who = d.token->name;
  if (d.verdict == Authorizer::Verdict::allowed) return true;
  ApiResponse r;
  const char* reason = "";
  switch (d.verdict) {
    case Authorizer::Verdict::missing:
      r = error_response(401, "unauthorized", "this needs a token: Authorization: Bearer TOKEN");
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
  server_->api.counters().count_auth_failure(reason);
  // The path only: a query may hold ?access_token=.
  const std::string_view target = sv(req.target());
  warn_limited("http-auth", "http: {} {} {} ({}, token {})", r.status, sv(req.method_string()),
               target.substr(0, target.find('?')), reason, d.token ? who : std::string("none"));
  respond(r, req.keep_alive() && !has_body && !stopping_);
  return false;
}

template <class Stream>
void Session<Stream>::stream_headers_only() {
  // The stream's headers, no events: a HEAD has no body, and this one has no length either.
  server_->api.count_response(200);
  auto res = std::make_shared<http::response<http::empty_body>>(http::status::ok,
                                                                parser_->get().version());
  res->set(http::field::server, bsv(kServerName));
  res->set(http::field::content_type, "text/event-stream");
  res->set(http::field::cache_control, "no-cache");
  res->keep_alive(false);
  auto sr = std::make_shared<http::response_serializer<http::empty_body>>(*res);
  busy_ = true;
  lowest().expires_after(server_->options.write_timeout);
  http::async_write_header(stream_, *sr,
                           [self = shared_from_this(), res, sr](beast::error_code, std::size_t) {
                             self->busy_ = false;
                             self->close();
                           });
}

template <class Stream>
void Session<Stream>::start_stream(const Routed& routed) {
  const auto& req = parser_->get();
  // Where the stream starts: after Last-Event-ID / ?from= while history holds it, else live.
  const Telemetry::Snapshot b = server_->telemetry.history_bounds();
  std::uint64_t next = b.last_sequence + 1;
  bool catching_up = false;
  std::optional<std::uint64_t> resume;
  if (auto it = req.find("Last-Event-ID"); it != req.end()) resume = parse_count(sv(it->value()));
  // A Last-Event-ID beyond the newest pose comes from a client of an earlier start (sequences
  // start at 1 with each): `event: reset`, then live (docs/interface.md, "Event stream").
  bool reset = resume && *resume > b.last_sequence;
  if (auto f = routed.integer("from")) {
    reset = false;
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
  if (resume && !reset) {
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
  auto s = std::make_shared<StreamSession<Stream>>(std::move(stream_), server_, next, catching_up,
                                                   rate, req.version(), frames, reset);
  s->hold(std::move(slot_));
  server_->streams.push_back(s);
  s->start();
}

template <class Stream>
void Session<Stream>::preflight(std::string_view target) {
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

template <class Stream>
void Session<Stream>::read_body(const Routed& routed, std::string who) {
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
  // curl and others wait for `100 Continue` before a larger body: say it (a write under the
  // write timeout, never one that waits on the I/O thread), then read.
  if (beast::iequals(req[http::field::expect], "100-continue")) {
    static constexpr std::string_view kContinue = "HTTP/1.1 100 Continue\r\n\r\n";
    req.erase(http::field::expect);  // said once
    busy_ = true;
    lowest().expires_after(server_->options.write_timeout);
    net::async_write(stream_, net::buffer(kContinue.data(), kContinue.size()),
                     [self = shared_from_this(), routed, who](beast::error_code ec, std::size_t) {
                       self->busy_ = false;
                       if (ec) return self->lowest().close();
                       self->read_body(routed, who);
                     });
    return;
  }
  const Routed kept = routed;  // the route table and parameters outlive the read
  body_parser_.emplace(std::move(*parser_));
  parser_.reset();  // moved from (the answer is HTTP/1.1, never HEAD)
  body_parser_->body_limit(server_->options.max_body);
  lowest().expires_after(server_->options.read_timeout);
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
        self->busy_ = true;  // answered when the tool table's file is written
        self->server_->api.write_async(kept, method, body, who, [self, keep_alive](ApiResponse r) {
          self->busy_ = false;
          self->respond(r, keep_alive && !self->stopping_);
        });
      });
}

template <class Stream>
void Session<Stream>::respond(const ApiResponse& r, bool keep_alive) {
  server_->api.count_response(r.status);
  const bool head =
      parser_ && parser_->is_header_done() && parser_->get().method() == http::verb::head;
  const unsigned version = parser_ && parser_->is_header_done() ? parser_->get().version() : 11;
  response_ = to_http(r, version, keep_alive, head);
  // An error that ends the connection may leave the request unread: linger before the close.
  if (!keep_alive && r.status >= 400) linger_ = true;
  if (!cors_origin_.empty()) {
    response_.set(http::field::access_control_allow_origin, cors_origin_);
    response_.set(http::field::vary, "Origin");
  }
  send(keep_alive);
}

template <class Stream>
void Session<Stream>::send(bool keep_alive) {
  busy_ = true;
  lowest().expires_after(server_->options.write_timeout);
  http::async_write(stream_, response_,
                    [self = shared_from_this(), keep_alive](beast::error_code ec, std::size_t) {
                      self->busy_ = false;
                      if (ec) return;
                      if (!keep_alive || self->stopping_) return self->close();
                      self->do_read();
                    });
}

}  // namespace toolpose::service
