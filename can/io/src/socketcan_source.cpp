#include "toolpose/can/socketcan_source.hpp"

#include <linux/can.h>
#include <linux/can/raw.h>
#include <linux/errqueue.h>
#include <linux/net_tstamp.h>
#include <sys/socket.h>

#include <cerrno>
#include <cstring>

#include <unistd.h>

#include <boost/asio/post.hpp>

namespace toolpose::can {
namespace {

std::int64_t to_ns(const timespec& t) {
  return static_cast<std::int64_t>(t.tv_sec) * 1'000'000'000 + t.tv_nsec;
}

std::string errno_text(int e) {
  return std::strerror(e);
}

}  // namespace

bool decode_received(const ReceivedMessage& m, CanFrame& frame, ReceivedStamps& stamps,
                     bool& has_drop_counter, std::uint32_t& drop_counter) {
  if (!frame_from_kernel(m.bytes, frame)) return false;
  std::int64_t software = 0, hardware = 0;
  has_drop_counter = false;
  for (cmsghdr* c = CMSG_FIRSTHDR(m.header); c; c = CMSG_NXTHDR(const_cast<msghdr*>(m.header), c)) {
    if (c->cmsg_level != SOL_SOCKET) continue;
    if (c->cmsg_type == SO_TIMESTAMPNS && c->cmsg_len >= CMSG_LEN(sizeof(timespec))) {
      timespec t;
      std::memcpy(&t, CMSG_DATA(c), sizeof t);
      software = to_ns(t);
    } else if (c->cmsg_type == SO_TIMESTAMPING &&
               c->cmsg_len >= CMSG_LEN(sizeof(scm_timestamping))) {
      scm_timestamping ts;
      std::memcpy(&ts, CMSG_DATA(c), sizeof ts);
      if (to_ns(ts.ts[2]) != 0) hardware = to_ns(ts.ts[2]);  // raw hardware stamp
      if (to_ns(ts.ts[0]) != 0 && software == 0) software = to_ns(ts.ts[0]);
    } else if (c->cmsg_type == SO_RXQ_OVFL && c->cmsg_len >= CMSG_LEN(sizeof(std::uint32_t))) {
      std::memcpy(&drop_counter, CMSG_DATA(c), sizeof drop_counter);
      has_drop_counter = true;
    }
  }
  stamps = {software, hardware};
  return true;
}

SocketCanSource::SocketCanSource(boost::asio::io_context& io, SocketCanOptions options,
                                 FrameSink& sink)
    : options_(std::move(options)),
      sink_(sink),
      socket_(io),
      timer_(io),
      link_timer_(io),
      backoff_(options_.min_backoff) {
  headers_.resize(kBatch);
  iovecs_.resize(kBatch);
  buffers_.resize(kBatch);
  controls_.resize(kBatch);
  batch_.reserve(kBatch);
}

SocketCanSource::SocketCanSource(boost::asio::io_context& io, int fd, std::string name,
                                 FrameSink& sink, ReceiveFn receive)
    : SocketCanSource(io, SocketCanOptions{std::move(name), {}, 0, {}, {}}, sink) {
  adopted_ = true;
  receive_ = std::move(receive);
  socket_.assign(fd);
}

SocketCanSource::~SocketCanSource() {
  boost::system::error_code ignored;
  socket_.close(ignored);
}

void SocketCanSource::set_state(SourceState s, const std::string& detail) {
  if (reported_ && s == state_) return;
  reported_ = true;
  state_ = s;
  sink_.on_state(s, detail);
}

void SocketCanSource::start() {
  stopped_ = false;
  if (adopted_) {
    set_state(SourceState::up, options_.interface);
    wait_readable();
    return;
  }
  open_socket();
}

void SocketCanSource::stop() {
  stopped_ = true;
  timer_.cancel();
  link_timer_.cancel();
  boost::system::error_code ignored;
  socket_.cancel(ignored);
}

std::vector<std::string> configure_can_socket(int fd, const SocketCanOptions& options) {
  std::vector<std::string> failed;
  auto set = [&](int level, int name, const void* value, socklen_t size, const char* what) {
    if (setsockopt(fd, level, name, value, size) < 0)
      failed.push_back(std::string(what) + ": " + std::strerror(errno));
  };
  const int on = 1;
  if (!options.filters.empty()) {
    std::vector<can_filter> filters;
    for (const CanFilter& f : options.filters) {
      // Exact match on the id and the EFF flag; the RTR bit in the mask keeps remote frames out.
      can_filter k{};
      k.can_id = f.extended ? (f.id | CAN_EFF_FLAG) : f.id;
      k.can_mask = (f.extended ? CAN_EFF_MASK : CAN_SFF_MASK) | CAN_EFF_FLAG | CAN_RTR_FLAG;
      filters.push_back(k);
    }
    set(SOL_CAN_RAW, CAN_RAW_FILTER, filters.data(),
        static_cast<socklen_t>(filters.size() * sizeof(can_filter)),
        "CAN_RAW_FILTER (kernel filters: every frame reaches toolposed)");
  }
  const can_err_mask_t errors = CAN_ERR_MASK;  // every class of error frame
  set(SOL_CAN_RAW, CAN_RAW_ERR_FILTER, &errors, sizeof errors,
      "CAN_RAW_ERR_FILTER (no error frames)");
  set(SOL_SOCKET, SO_TIMESTAMPNS, &on, sizeof on, "SO_TIMESTAMPNS");
  const int stamping = SOF_TIMESTAMPING_RX_HARDWARE | SOF_TIMESTAMPING_RAW_HARDWARE |
                       SOF_TIMESTAMPING_RX_SOFTWARE | SOF_TIMESTAMPING_SOFTWARE;
  set(SOL_SOCKET, SO_TIMESTAMPING, &stamping, sizeof stamping,
      "SO_TIMESTAMPING (no hardware timestamps)");
  set(SOL_SOCKET, SO_RXQ_OVFL, &on, sizeof on, "SO_RXQ_OVFL (kernel drops are not counted)");
  if (options.receive_buffer_bytes > 0) {
    // SO_RCVBUF is capped at net.core.rmem_max; SO_RCVBUFFORCE passes the cap with CAP_NET_ADMIN.
    if (setsockopt(fd, SOL_SOCKET, SO_RCVBUFFORCE, &options.receive_buffer_bytes, sizeof(int)) <
        0) {
      set(SOL_SOCKET, SO_RCVBUF, &options.receive_buffer_bytes, sizeof(int), "SO_RCVBUF");
    }
  }
  return failed;
}

void SocketCanSource::recover(std::string_view why) {
  boost::system::error_code ignored;
  socket_.close(ignored);
  set_state(SourceState::down, std::string(why) + " (retrying)");
  schedule_reopen();
}

void SocketCanSource::open_socket() {
  if (stopped_) return;
  int fd = -1;
  try {
    fd = open_can_socket(options_.interface);
    const std::vector<std::string> failed = configure_can_socket(fd, options_);
    boost::system::error_code assigned;
    socket_.assign(fd, assigned);
    if (assigned) {
      ::close(fd);  // not the socket's yet: closed here, never leaked
      set_state(SourceState::down, options_.interface + ": cannot watch the socket: " +
                                       assigned.message() + " (retrying)");
      schedule_reopen();
      return;
    }
    fd = -1;  // the socket's now
    has_drop_base_ = false;
    backoff_ = options_.min_backoff;
    int rcvbuf = 0;
    socklen_t len = sizeof rcvbuf;
    // The socket's descriptor: `fd` is the socket's now, and reset above.
    getsockopt(socket_.native_handle(), SOL_SOCKET, SO_RCVBUF, &rcvbuf, &len);
    receive_buffer_ = rcvbuf;
    std::string detail =
        options_.interface + " (receive buffer " + std::to_string(rcvbuf) + " bytes";
    for (const std::string& f : failed)
      detail += "; failed: " + f;  // shown in /healthz and the log
    set_state(SourceState::up, detail + ")");
    wait_readable();
  } catch (const SocketCanError& e) {
    if (fd >= 0) ::close(fd);
    set_state(SourceState::missing, std::string(e.what()) + "; waiting for it (retrying)");
    schedule_reopen();
  }
}

void SocketCanSource::schedule_reopen() {
  if (stopped_ || adopted_) return;
  timer_.expires_after(backoff_);
  backoff_ = std::min(backoff_ * 2, options_.max_backoff);
  timer_.async_wait([this](const boost::system::error_code& ec) {
    if (!ec) open_socket();
  });
}

void SocketCanSource::watch_link() {
  if (stopped_ || adopted_) return;
  link_timer_.expires_after(std::chrono::milliseconds(200));
  link_timer_.async_wait([this](const boost::system::error_code& ec) {
    if (ec || state_ != SourceState::down || !socket_.is_open()) return;
    if (interface_is_up(socket_.native_handle(), options_.interface).value_or(false)) {
      set_state(SourceState::up, options_.interface);
    } else {
      watch_link();
    }
  });
}

void SocketCanSource::wait_readable() {
  if (stopped_) return;
  socket_.async_wait(boost::asio::posix::stream_descriptor::wait_read,
                     [this](const boost::system::error_code& ec) {
                       if (ec) return;  // cancelled: stopping
                       on_readable();
                     });
}

void SocketCanSource::on_readable() {
  // Drain what the kernel holds (up to kMaxRounds batches) before going back to the reactor: under
  // a saturated bus that saves one poll per batch.
  for (int round = 0; round < kMaxRounds; ++round) {
    const ReadResult r = read_batch();
    if (r == ReadResult::stop) return;
    if (r == ReadResult::drained) break;
  }
  wait_readable();
}

void SocketCanSource::prepare_headers() {
  for (unsigned i = 0; i < kBatch; ++i) {
    iovecs_[i] = {buffers_[i].data(), buffers_[i].size()};
    msghdr& h = headers_[i].msg_hdr;
    h = {};
    h.msg_iov = &iovecs_[i];
    h.msg_iovlen = 1;
    h.msg_control = controls_[i].data();
    h.msg_controllen = controls_[i].size();
    headers_[i].msg_len = 0;
  }
}

SocketCanSource::ReadResult SocketCanSource::receive_failed(int e) {
  if (e == EAGAIN || e == EWOULDBLOCK || e == EINTR) return ReadResult::drained;
  if (e == ENETDOWN) {
    // The interface is down; the socket stays bound and frames come back when it is up. The
    // link is watched too, so a quiet bus shows `up` again as soon as the interface is.
    set_state(SourceState::down, options_.interface + ": interface is down");
    watch_link();
    return ReadResult::drained;
  }
  if (e == ENODEV && !adopted_) {
    set_state(SourceState::missing, options_.interface + ": interface disappeared");
    boost::system::error_code ignored;
    socket_.close(ignored);
    schedule_reopen();
    return ReadResult::stop;
  }
  set_state(SourceState::down, options_.interface + ": receive error: " + errno_text(e));
  if (adopted_ && (e == EBADF || e == ENOTSOCK)) return ReadResult::stop;
  return ReadResult::drained;
}

void SocketCanSource::note_drops(std::uint32_t counter) {
  // SO_RXQ_OVFL is cumulative since the socket opened and wraps at 2^32: report only what is
  // new, the unsigned difference (as candump does).
  const std::uint32_t base = has_drop_base_ ? last_drop_counter_ : 0;
  const std::uint32_t fresh = counter - base;
  if (fresh != 0) {
    dropped_ += fresh;
    sink_.on_dropped(fresh);
  }
  has_drop_base_ = true;
  last_drop_counter_ = counter;
}

void SocketCanSource::report_clock() {
  if (!reported_clock_ || clock_.restamped() != reported_restamped_ ||
      clock_.held_back() != reported_held_back_) {
    if (clock_.kind() != FrameClock::Kind::unknown) {
      sink_.on_clock(clock_.name(), clock_.restamped() - reported_restamped_,
                     clock_.held_back() - reported_held_back_);
      reported_clock_ = true;
      reported_restamped_ = clock_.restamped();
      reported_held_back_ = clock_.held_back();
    }
  }
  if (clock_.steps() != reported_steps_) {
    reported_steps_ = clock_.steps();
    sink_.on_clock_step(clock_.last_step_ns(), clock_.shift_ns());
  }
}

SocketCanSource::ReadResult SocketCanSource::read_batch() {
  const int fd = socket_.native_handle();
  prepare_headers();
  const int n = receive_ ? receive_(fd, headers_.data(), kBatch)
                         : ::recvmmsg(fd, headers_.data(), kBatch, MSG_DONTWAIT, nullptr);
  if (n < 0) return receive_failed(errno);
  if (n == 0) {  // the peer of a socketpair closed: nothing more will come
    set_state(SourceState::finished, options_.interface + ": socket closed");
    return ReadResult::stop;
  }
  std::int64_t now = 0;  // the wall clock, read only if a frame has no kernel timestamp
  batch_.clear();
  for (int i = 0; i < n; ++i) {
    CanFrame f;
    bool has_drops = false;
    std::uint32_t counter = 0;
    const ReceivedMessage m{{buffers_[i].data(), headers_[i].msg_len}, &headers_[i].msg_hdr};
    ReceivedStamps stamps;
    if (!decode_received(m, f, stamps, has_drops, counter)) {
      ++undecodable_;  // not a CAN frame struct: counted and said, not used
      sink_.on_malformed(0, "received message is not a CAN frame");
      continue;
    }
    f.timestamp_ns =
        clock_.stamp(stamps, [&] { return now != 0 ? now : (now = realtime_now_ns()); });
    f.set_interface(options_.interface);
    if (has_drops) note_drops(counter);
    if (f.error) ++error_frames_;
    ++frames_;
    batch_.push_back(f);
  }
  set_state(SourceState::up, options_.interface);
  report_clock();
  if (!batch_.empty()) sink_.on_frames(batch_);
  return static_cast<unsigned>(n) < kBatch ? ReadResult::drained : ReadResult::more;
}

}  // namespace toolpose::can
