#include "toolpose/service/server.hpp"

#include <openssl/err.h>
#include <openssl/ssl.h>
#include <boost/asio/dispatch.hpp>
#include <boost/asio/write.hpp>
#include <charconv>

#include "server_impl.hpp"
#include "toolpose/service/log_limit.hpp"
#include "toolpose/service/prometheus.hpp"

namespace toolpose::service {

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

ApiResponse busy_response(std::size_t max_connections) {
  return error_response(503, "busy",
                        "too many connections: " + std::to_string(max_connections) + " are open");
}

void HttpServer::Impl::accept() {
  // The io_context's own executor, no strand: one thread runs it, and a strand's bookkeeping
  // on every handler of every stream write was a third of the fan-out's CPU.
  acceptor.async_accept(io, [self = shared_from_this()](beast::error_code ec, tcp::socket socket) {
    if (self->stopping) return;
    const bool full = self->open_connections >= self->options.max_connections;
    const bool tls_busy_full = self->busy_handshakes >= Impl::kBusyHandshakes;
    if (!ec && full && (!self->options.tls || tls_busy_full)) {
      self->refuse(socket, self->options.tls != nullptr);
    } else if (!ec) {
      // Beyond the cap a TLS connection holds one of the few busy places: its 503 comes after
      // the handshake.
      SlotPtr slot = full ? std::make_shared<Impl::Slot>(self->busy_handshakes)
                          : std::make_shared<Impl::Slot>(*self);
      std::shared_ptr<Connection> s =
          self->options.tls ? start_tls_session(std::move(socket), self, std::move(slot),
                                                self->options.tls->current(), full)
                            : start_plain_session(std::move(socket), self, std::move(slot));
      self->sessions.push_back(s);
      if (self->sessions.size() > 4096)
        self->sessions.remove_if([](const auto& w) { return w.expired(); });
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

namespace {

// One answer written straight to a fresh socket: its send buffer takes these few hundred bytes at
// once, so this never waits.
void answer(tcp::socket& socket, const ApiResponse& r) {
  const std::string text =
      "HTTP/1.1 " + std::to_string(r.status) + " " +
      std::string(sv(http::obsolete_reason(static_cast<http::status>(r.status)))) +
      "\r\nServer: toolposed\r\nContent-Type: application/json\r\nCache-Control: no-store\r\n"
      "Connection: close\r\nContent-Length: " +
      std::to_string(r.body.size()) + "\r\n\r\n" + r.body;
  beast::error_code ec;
  socket.non_blocking(true, ec);
  net::write(socket, net::buffer(text), ec);
}

}  // namespace

void HttpServer::Impl::refuse(tcp::socket& socket, bool tls) {
  api.counters().connections_refused.fetch_add(1, std::memory_order_relaxed);
  // Plain HTTP hears its 503 at once; TLS cannot without a handshake, and is closed.
  if (!tls) answer(socket, busy_response(options.max_connections));
  beast::error_code ec;
  socket.shutdown(tcp::socket::shutdown_both, ec);
  socket.close(ec);
}

void HttpServer::Impl::handshake_failed(tcp::socket& socket, const beast::error_code& ec) {
  api.counters().tls_handshake_failures.fetch_add(1, std::memory_order_relaxed);
  beast::error_code ignored;
  const auto peer = socket.remote_endpoint(ignored);  // before a close below
  if (ec.category() == net::error::get_ssl_category() &&
      ERR_GET_REASON(static_cast<unsigned long>(ec.value())) == SSL_R_HTTP_REQUEST) {
    // Plain HTTP on the HTTPS port (OpenSSL saw "GET " where a ClientHello belongs): say so in
    // plain HTTP, as nginx does, rather than a bare close the client cannot explain.
    answer(socket, error_response(400, "bad_request",
                                  "this port speaks HTTPS: use https:// instead of http://"));
  }
  warn_limited("tls-handshake", "https: TLS handshake with {}:{} failed: {}",
               peer.address().to_string(), peer.port(), ec.message());
}

std::shared_ptr<const std::string> HttpServer::Impl::event_bytes(std::uint64_t sequence,
                                                                 machine::FramePair frames) {
  ++events_sent;
  RenderedEvent& slot = rendered[sequence % rendered.size()];
  if (slot.bytes && slot.sequence == sequence && slot.frames.reference == frames.reference &&
      slot.frames.tool == frames.tool) {
    return slot.bytes;
  }
  auto text = std::make_shared<std::string>();
  text->reserve(slot.bytes ? slot.bytes->size() + 64 : 1536);
  *text += "id: ";
  char id[24];
  text->append(id, std::to_chars(id, id + sizeof id, sequence).ptr);
  *text += "\nevent: pose\ndata: ";
  if (!api.view().render(sequence, *text, frames)) {
    --events_sent;
    return nullptr;
  }
  *text += "\n\n";
  ++events_rendered;
  slot = RenderedEvent{sequence, frames, text};
  return text;
}

void HttpServer::Impl::new_poses() {
  telemetry.poses_taken(listener);  // first: a pose published from now on announces again
  if (stopping || fan_out_armed) return;
  const auto now = std::chrono::steady_clock::now();
  const auto window = options.stream_coalesce;
  if (window.count() > 0 && now - last_fan_out < window) {
    // The streams were written to less than a window ago: the poses of the rest of it go out
    // together.
    fan_out_armed = true;
    fan_out_timer.expires_at(last_fan_out + window);
    fan_out_timer.async_wait([self = shared_from_this()](beast::error_code ec) {
      self->fan_out_armed = false;
      if (!ec && !self->stopping) self->fan_out();
    });
    return;
  }
  fan_out();
}

void HttpServer::Impl::sweep_streams() {
  sweep_timer.expires_after(std::chrono::seconds(1));
  sweep_timer.async_wait([self = shared_from_this()](beast::error_code ec) {
    if (ec || self->stopping) return;
    const auto now = std::chrono::steady_clock::now();
    for (auto& w : self->streams) {
      if (auto s = w.lock()) s->check_write(now);
    }
    self->sweep_streams();
  });
}

void HttpServer::Impl::fan_out() {
  last_fan_out = std::chrono::steady_clock::now();
  streams.remove_if([](const auto& w) { return w.expired(); });
  for (auto& w : streams) {
    if (auto s = w.lock()) s->notify();
  }
}

HttpServer::HttpServer(net::io_context& io, Api& api, Telemetry& telemetry, ServerOptions options)
    : impl_(std::make_shared<Impl>(io, api, telemetry, options)) {
  api.set_offload([files = &impl_->files, &io](std::function<std::string()> job,
                                               std::function<void(std::string)> then) {
    net::post(*files, [job = std::move(job), then = std::move(then), &io]() mutable {
      std::string why = job();
      net::post(io, [then = std::move(then), why = std::move(why)] { then(why); });
    });
  });
  // Called on the data path's thread: hand the news to the io_context, only while someone
  // streams (no stream, no work).
  std::weak_ptr<Impl> weak = impl_;
  auto id = std::make_shared<std::size_t>(0);  // known once added; added before poses flow
  auto streams = impl_->stream_counters_ptr;
  *id = telemetry.add_pose_listener([weak, id, &io, &telemetry, streams] {
    if (streams->clients.load(std::memory_order_relaxed) == 0) {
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

void HttpServer::append_metrics(std::string& out) const {
  const Impl::StreamCounters& c = impl_->stream_counters;
  prometheus::gauge(out, "toolpose_stream_clients", "Connected event-stream clients.",
                    static_cast<double>(c.clients.load()));
  prometheus::counter(out, "toolpose_stream_clients_dropped_total",
                      "Stream clients disconnected for falling behind.", c.dropped.load());
  prometheus::counter(out, "toolpose_stream_events_decimated_total",
                      "Poses not sent to rate-limited stream clients.", c.decimated.load());
  prometheus::counter(out, "toolpose_stream_events_sent_total", "Events written to stream clients.",
                      impl_->events_sent.load());
  prometheus::counter(out, "toolpose_stream_events_rendered_total",
                      "Events rendered (once per pose and frame pair, shared by every client).",
                      impl_->events_rendered.load());
}

void HttpServer::listen(const tcp::endpoint& endpoint) {
  impl_->acceptor.open(endpoint.protocol());
  impl_->acceptor.set_option(net::socket_base::reuse_address(true));
  impl_->acceptor.bind(endpoint);
  impl_->acceptor.listen(net::socket_base::max_listen_connections);
  impl_->accept();
  impl_->sweep_streams();
}

tcp::endpoint HttpServer::local_endpoint() const {
  return impl_->acceptor.local_endpoint();
}

void HttpServer::set_authorizer(Authorizer auth) {
  impl_->options.auth = std::move(auth);
}

void HttpServer::shutdown() {
  net::dispatch(impl_->io, [impl = impl_] {
    impl->stopping = true;
    beast::error_code ec;
    impl->acceptor.close(ec);
    impl->fan_out_timer.cancel();
    impl->sweep_timer.cancel();
    for (auto& w : impl->streams) {
      if (auto s = w.lock()) s->stop();
    }
    for (auto& w : impl->sessions) {
      if (auto s = w.lock()) s->stop();
    }
  });
}

}  // namespace toolpose::service
