#pragma once
// The event stream of one client (docs/interface.md, "Event stream"), over plain TCP or TLS
// (private to service/src).

#include <array>
#include <chrono>

#include <boost/asio/write.hpp>

#include "server_impl.hpp"

namespace toolpose::service {

// The event stream: `id:`, `event: pose`, `data:` per pose; pulls from the history, so a slow
// client never holds up the data path. Its only buffer is the batch being written.
template <class Stream>
class StreamSession : public EventStream,
                      public std::enable_shared_from_this<StreamSession<Stream>> {
 public:
  StreamSession(Stream stream, std::shared_ptr<HttpServer::Impl> server,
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
    beast::get_lowest_layer(stream_).expires_after(server_->options.write_timeout);
    http::async_write_header(
        stream_, *sr, [self = shared_from_this(), res, sr](beast::error_code ec, std::size_t) {
          self->done_writing();
          if (ec) return self->finish("writing headers: " + ec.message());
          self->watch_for_close();
          self->arm_keep_alive();
          self->pump();
        });
  }

  // New poses may be in the history.
  void notify() override {
    if (!writing_ && !closed_) pump();
  }

  void stop() override {
    stopping_ = true;
    if (!writing_) finish("");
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
  // A write ended: no timeout until the next one (a TLS read shares the stream's timer).
  void done_writing() {
    writing_ = false;
    beast::get_lowest_layer(stream_).expires_never();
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
    out_.clear();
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
    std::size_t n = 0;
    while (next_ <= b.last_sequence && n < kBatch) {
      const std::size_t mark = out_.size();
      out_ += "id: " + std::to_string(next_) + "\nevent: pose\ndata: ";
      if (!server_->api.view().render(next_, out_, frames_)) {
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
    beast::get_lowest_layer(stream_).expires_after(server_->options.write_timeout);
    net::async_write(stream_, net::buffer(pending_),
                     [self = shared_from_this()](beast::error_code ec, std::size_t) {
                       self->done_writing();
                       if (ec == beast::error::timeout) {
                         ++self->server_->stream_counters.dropped;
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
    beast::get_lowest_layer(stream_).socket().shutdown(tcp::socket::shutdown_both, ec);
    beast::get_lowest_layer(stream_).close();
    if (counted_) --server_->stream_counters.clients;
    counted_ = false;
  }

  Stream stream_;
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
  SlotPtr slot_;
};

}  // namespace toolpose::service
