#pragma once
// The event stream of one client (docs/interface.md, "Event stream"), over plain TCP or TLS
// (private to service/http).

#include <array>
#include <chrono>
#include <memory>
#include <vector>

#include <boost/asio/write.hpp>

#include "server_impl.hpp"

namespace toolpose::service {

// The event stream: `id:`, `event: pose`, `data:` per pose; pulls from the history, so a slow
// client never holds up the data path. It holds only the events being written, which it shares
// with every other stream.
template <class Stream>
class StreamSession : public EventStream,
                      public std::enable_shared_from_this<StreamSession<Stream>> {
 public:
  /// `reset`: the client's Last-Event-ID is beyond the newest pose (a client of an earlier start
  /// of toolposed): the stream opens with `event: reset` (docs/interface.md, "Event stream").
  StreamSession(Stream stream, std::shared_ptr<HttpServer::Impl> server,
                std::uint64_t next_sequence, bool catching_up, double max_rate_hz, unsigned version,
                machine::FramePair frames, bool reset = false)
      : stream_(std::move(stream)),
        reset_(reset),
        server_(std::move(server)),
        next_(next_sequence),
        catching_up_(catching_up),
        max_rate_hz_(max_rate_hz),
        frames_(frames),
        version_(version),
        keep_alive_timer_(stream_.get_executor()),
        defer_timer_(stream_.get_executor()) {}

  using std::enable_shared_from_this<StreamSession<Stream>>::shared_from_this;

  // The connection's place under --max-connections, taken over from its session.
  void hold(SlotPtr slot) { slot_ = std::move(slot); }

  void start() {
    ++server_->stream_counters.clients;
    counted_ = true;
    auto res = std::make_shared<http::response<http::empty_body>>(http::status::ok, version_);
    res->set(http::field::server, bsv(kServerName));
    res->set(http::field::content_type, "text/event-stream");
    res->set(http::field::cache_control, "no-cache");
    res->set("X-Accel-Buffering", "no");
    res->keep_alive(true);
    auto sr = std::make_shared<http::response_serializer<http::empty_body>>(*res);
    writing_ = true;
    headers_timed_ = true;
    beast::get_lowest_layer(stream_).expires_after(server_->options.write_timeout);
    http::async_write_header(
        stream_, *sr, [self = shared_from_this(), res, sr](beast::error_code ec, std::size_t) {
          self->done_writing();
          if (ec) return self->finish("writing headers: " + ec.message());
          self->watch_for_close();
          self->arm_keep_alive();
          if (self->reset_) return self->send_reset();
          self->pump();
        });
  }

  // New poses may be in the history.
  void notify() override {
    if (!writing_ && !closed_) pump();
  }

  // Shutdown closes the stream now, a write in flight or not: a client that stopped reading
  // must not hold the service's stop (the sweep that times writes out has stopped by then).
  void stop() override {
    stopping_ = true;
    finish("");
  }

 private:
  static constexpr std::size_t kBatch = 200;

  // Reads nothing the client says, but notices when it goes away. Plain: from the socket, outside
  // the stream's timeouts. TLS: through the session (its records must be decrypted), with the
  // timeout off while no write is pending (done()).
  void watch_for_close() {
    auto on_read = [self = shared_from_this()](beast::error_code ec, std::size_t) {
      if (ec) {
        self->client_gone_ = true;
        if (!self->writing_) self->finish("");
        return;
      }
      self->watch_for_close();
    };
    if constexpr (kIsTls<Stream>) {
      stream_.async_read_some(net::buffer(discard_), std::move(on_read));
    } else {
      stream_.socket().async_read_some(net::buffer(discard_), std::move(on_read));
    }
  }
  // A write ended. The headers' write has the stream's own timeout; the events' writes are
  // watched by the server's sweep (check_write), which costs no timer per write.
  void done_writing() {
    writing_ = false;
    if (headers_timed_) {
      headers_timed_ = false;
      beast::get_lowest_layer(stream_).expires_never();  // a TLS read shares this timer
    }
  }

  void check_write(std::chrono::steady_clock::time_point now) override {
    if (!writing_ || closed_ || headers_timed_ ||
        now - write_started_ <= server_->options.write_timeout)
      return;
    write_timed_out_ = true;
    beast::error_code ignored;
    beast::get_lowest_layer(stream_).socket().cancel(ignored);  // the write ends, aborted
  }

  // `event: reset` with the sequence the stream goes on from; its `id:` is the newest pose's, so
  // a reconnect after it resumes from here rather than from the earlier start's id.
  void send_reset() {
    const Telemetry::Snapshot b = server_->telemetry.history_bounds();
    const std::uint64_t last = b.empty ? 0 : b.last_sequence;
    next_ = last + 1;
    catching_up_ = false;
    write(fmt::format("id: {}\nevent: reset\ndata: {{\"next_sequence\": {}}}\n\n", last, last + 1));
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
        ++server_->stream_counters.dropped;
        return finish("fell behind the history; disconnected");
      }
    }
    const auto now = std::chrono::steady_clock::now();
    if (!catching_up_ && max_rate_hz_ > 0) {
      // Decimated: at most max_rate_hz events per second, always the newest pose.
      const auto interval = period_of(max_rate_hz_);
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
      server_->stream_counters.decimated += b.last_sequence - next_;
      next_ = b.last_sequence;
    }
    // The events due, rendered once for every stream (HttpServer::Impl::event_bytes), in one
    // gathered write.
    held_.clear();
    buffers_.clear();
    while (next_ <= b.last_sequence && held_.size() < kBatch) {
      auto event = server_->event_bytes(next_, frames_);
      if (!event) break;
      buffers_.push_back(net::buffer(*event));
      held_.push_back(std::move(event));
      ++next_;
    }
    if (next_ > b.last_sequence) catching_up_ = false;
    if (held_.empty()) return;
    last_sent_ = now;
    sent_any_ = true;
    writing_ = true;
    write_started_ = now;
    net::async_write(stream_, buffers_,
                     [self = shared_from_this()](beast::error_code ec, std::size_t) {
                       self->held_.clear();  // the last stream to write an event frees it
                       self->written(ec);
                     });
  }

  void written(beast::error_code ec) {
    done_writing();
    if (ec == beast::error::timeout || (ec && write_timed_out_)) {
      ++server_->stream_counters.dropped;
      return finish("a write took too long; disconnected");
    }
    if (ec) return finish("");
    pump();
  }

  void write(std::string text) {
    writing_ = true;
    write_started_ = std::chrono::steady_clock::now();
    pending_ = std::move(text);
    net::async_write(
        stream_, net::buffer(pending_),
        [self = shared_from_this()](beast::error_code ec, std::size_t) { self->written(ec); });
  }

  void finish(const std::string& why) {
    if (closed_) return;
    closed_ = true;
    if (!why.empty()) spdlog::info("stream client: {}", why);
    keep_alive_timer_.cancel();
    defer_timer_.cancel();
    beast::error_code ec;
    beast::get_lowest_layer(stream_).socket().shutdown(tcp::socket::shutdown_both, ec);
    beast::get_lowest_layer(stream_).close();
    if (counted_) --server_->stream_counters.clients;
    counted_ = false;
  }

  Stream stream_;
  bool reset_;
  std::shared_ptr<HttpServer::Impl> server_;
  std::uint64_t next_;
  bool catching_up_;
  double max_rate_hz_;
  machine::FramePair frames_;
  unsigned version_;
  net::steady_timer keep_alive_timer_;
  net::steady_timer defer_timer_;  // a decimated stream's next send
  bool deferred_ = false;
  std::vector<std::shared_ptr<const std::string>> held_;  // the events being written
  std::vector<net::const_buffer> buffers_;
  std::string pending_;  // a keep-alive comment being written
  std::array<char, 256> discard_{};
  std::chrono::steady_clock::time_point last_sent_{};
  bool sent_any_ = false;
  bool writing_ = false;
  bool headers_timed_ = false;    // the headers' write, under the stream's own timeout
  bool write_timed_out_ = false;  // the sweep cancelled a write that took too long
  std::chrono::steady_clock::time_point write_started_{};
  bool closed_ = false;
  bool stopping_ = false;
  bool client_gone_ = false;
  bool counted_ = false;
  SlotPtr slot_;
};

}  // namespace toolpose::service
