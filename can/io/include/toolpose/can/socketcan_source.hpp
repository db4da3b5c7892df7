#pragma once
/// The SocketCAN frame source on Boost.Asio: a CAN_RAW socket bound by interface name.
///
/// - Kernel filters pass only the mapped ids (exact-match masks; remote frames excluded) and all
///   error frames; CAN FD frames are enabled.
/// - Receive timestamps from the kernel: hardware stamps when the driver gives them
///   (SO_TIMESTAMPING), else the kernel's software stamp (SO_TIMESTAMPNS), else the wall clock.
/// - Drops are counted through SO_RXQ_OVFL, a cumulative counter: deltas go to the sink.
/// - Reads are batched with recvmmsg (up to 32 frames per system call).
/// - ENETDOWN (interface down) keeps the socket and reports `down` until frames flow again or the
///   link is up again (checked every 200 ms);
///   ENODEV (interface gone) closes it and reopens by name with backoff (100 ms doubling to 5 s),
///   reporting `missing`; an interface that does not exist yet at start is waited for likewise.
/// All callbacks run on the io_context's thread.

#include <sys/socket.h>

#include <chrono>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include <boost/asio/io_context.hpp>
#include <boost/asio/posix/stream_descriptor.hpp>
#include <boost/asio/steady_timer.hpp>

#include "toolpose/can/socketcan.hpp"
#include "toolpose/can/source.hpp"

namespace toolpose::can {

struct CanFilter {
  std::uint32_t id;
  bool extended;
};

struct SocketCanOptions {
  std::string interface;
  std::vector<CanFilter> filters;  ///< empty: receive everything
  int receive_buffer_bytes = 0;    ///< SO_RCVBUF; 0 keeps the system default
  std::chrono::milliseconds min_backoff{100};
  std::chrono::milliseconds max_backoff{5000};
};

/// What the source needs from a received message: its bytes and control messages. Split out so
/// tests can feed both (a socketpair cannot carry CAN control messages).
struct ReceivedMessage {
  std::span<const std::uint8_t> bytes;
  const msghdr* header;  ///< for CMSG_FIRSTHDR/NXTHDR
};

/// The kernel's stamps of one received frame (ns since the Unix epoch; 0 when absent).
struct ReceivedStamps {
  std::int64_t software = 0;
  std::int64_t hardware = 0;
};

/// Decodes one received message: the frame from its bytes, its stamps from the control messages
/// and the cumulative drop counter if present. The frame's time is left for the source to choose
/// (one clock per source). False when the bytes are not a frame struct.
bool decode_received(const ReceivedMessage& m, CanFrame& frame, ReceivedStamps& stamps,
                     bool& has_drop_counter, std::uint32_t& drop_counter);

/// One clock per source (docs/interface.md): the first frame's stamps choose the hardware clock
/// when it has a hardware stamp, else the kernel's software clock; every later frame is timed
/// from the chosen clock. A frame without that stamp is restamped — from its other stamp and the
/// offset between the two clocks last seen on a frame that had both, else (software clock) the
/// wall clock, else the last time — and counted; a time before the previous frame's is held
/// back to it and counted. Pure: the source's tests feed it directly.
class FrameClock {
 public:
  enum class Kind { unknown, hardware, software };
  /// The frame's time; `wall_ns()` is called only when the software clock has nothing better.
  template <class WallNs>
  std::int64_t stamp(const ReceivedStamps& s, WallNs&& wall_ns);
  Kind kind() const { return kind_; }
  const char* name() const {
    return kind_ == Kind::hardware ? "hardware" : kind_ == Kind::software ? "software" : "none";
  }
  std::uint64_t restamped() const { return restamped_; }
  std::uint64_t held_back() const { return held_back_; }
  /// A step back of the clock (the software stamps are CLOCK_REALTIME's, which an NTP step or
  /// an operator moves): a time more than kStep_ns before the previous frame's. Times then go on
  /// from the previous frame's at the clock's own rate, shifted by the step, rather than standing
  /// still until the clock has caught up (docs/interface.md, "Running unattended").
  static constexpr std::int64_t kStep_ns = 100'000'000;
  std::uint64_t steps() const { return steps_; }
  /// The size of the last step back, ns; the shift every later time carries in all.
  std::int64_t last_step_ns() const { return last_step_ns_; }
  std::int64_t shift_ns() const { return shift_ns_; }

 private:
  Kind kind_ = Kind::unknown;
  std::int64_t shift_ns_ = 0;
  std::int64_t last_step_ns_ = 0;
  std::uint64_t steps_ = 0;
  std::int64_t last_ns_ = 0;
  std::int64_t hardware_minus_software_ = 0;
  bool have_offset_ = false;
  std::uint64_t restamped_ = 0;
  std::uint64_t held_back_ = 0;
};

template <class WallNs>
std::int64_t FrameClock::stamp(const ReceivedStamps& s, WallNs&& wall_ns) {
  if (kind_ == Kind::unknown) kind_ = s.hardware != 0 ? Kind::hardware : Kind::software;
  if (s.hardware != 0 && s.software != 0) {
    hardware_minus_software_ = s.hardware - s.software;
    have_offset_ = true;
  }
  std::int64_t t = kind_ == Kind::hardware ? s.hardware : s.software;
  if (t == 0) {
    ++restamped_;
    if (kind_ == Kind::hardware && s.software != 0 && have_offset_) {
      t = s.software + hardware_minus_software_;
    } else if (kind_ == Kind::software && s.hardware != 0 && have_offset_) {
      t = s.hardware - hardware_minus_software_;
    } else if (kind_ == Kind::software) {
      t = wall_ns();  // the software stamps are CLOCK_REALTIME's
    } else {
      t = last_ns_;  // a hardware clock of unknown offset: as late as the last frame
    }
  }
  t += shift_ns_;
  if (t < last_ns_ - kStep_ns) {
    // The clock stepped back: shifted forward by the step, the times run on from here. The
    // frame of the step is held back to the previous frame's time, and counted so.
    last_step_ns_ = last_ns_ - t;
    shift_ns_ += last_step_ns_;
    ++steps_;
    ++held_back_;
    t = last_ns_;
  }
  if (t < last_ns_) {
    ++held_back_;
    t = last_ns_;
  }
  last_ns_ = t;
  return t;
}

/// Sets the socket options a source needs — kernel filters for `options.filters` (plus error
/// frames), nanosecond and hardware timestamps, drop counts, the receive buffer — and returns one
/// line per option the kernel refused (`NAME (consequence): strerror`), for the log and /healthz.
std::vector<std::string> configure_can_socket(int fd, const SocketCanOptions& options);

class SocketCanSource {
 public:
  /// The system call that receives a batch: recvmmsg by default; tests substitute their own.
  using ReceiveFn = std::function<int(int fd, mmsghdr* messages, unsigned count)>;

  /// Opens `options.interface` when start() is called.
  SocketCanSource(boost::asio::io_context& io, SocketCanOptions options, FrameSink& sink);
  /// Adopts an open socket (e.g. one end of a socketpair in tests); no reopening.
  SocketCanSource(boost::asio::io_context& io, int fd, std::string name, FrameSink& sink,
                  ReceiveFn receive = {});
  ~SocketCanSource();
  SocketCanSource(const SocketCanSource&) = delete;
  SocketCanSource& operator=(const SocketCanSource&) = delete;

  void start();
  void stop();
  /// After an exception escaped io.run() (from the sink, or the system): closes the socket,
  /// reports the source down with `why` and opens it again after the backoff, as for an
  /// interface that went missing. Call io.restart() first; the handlers still queued stay
  /// valid, since the source lives on.
  void recover(std::string_view why);

  SourceState state() const { return state_; }
  std::uint64_t frames() const { return frames_; }
  std::uint64_t error_frames() const { return error_frames_; }
  std::uint64_t dropped() const { return dropped_; }
  /// The clock its frames are stamped from, and the frames restamped or held back (FrameClock).
  const FrameClock& clock() const { return clock_; }
  /// Received messages that were not CAN frame structs (counted, not used).
  std::uint64_t undecodable() const { return undecodable_; }
  /// The socket's effective SO_RCVBUF (the kernel doubles what was asked), 0 before opening.
  int receive_buffer_bytes() const { return receive_buffer_; }

  static constexpr unsigned kBatch = 32;
  static constexpr int kMaxRounds = 16;

 private:
  void open_socket();
  void schedule_reopen();
  void watch_link();
  void wait_readable();
  void on_readable();
  enum class ReadResult { more, drained, stop };
  ReadResult read_batch();
  void prepare_headers();                  // the recvmmsg headers, each pointing at its buffers
  ReadResult receive_failed(int error);    // what a failed receive means for the source
  void note_drops(std::uint32_t counter);  // SO_RXQ_OVFL's counter, as heard with a frame
  void report_clock();                     // the clock's kind, restamps and steps, when new
  void set_state(SourceState s, const std::string& detail);

  SocketCanOptions options_;
  FrameSink& sink_;
  ReceiveFn receive_;
  bool adopted_ = false;
  boost::asio::posix::stream_descriptor socket_;
  boost::asio::steady_timer timer_;       // reopening
  boost::asio::steady_timer link_timer_;  // watching a down link come up
  std::chrono::milliseconds backoff_;
  SourceState state_ = SourceState::missing;
  bool reported_ = false;  // the first state is always reported
  bool stopped_ = false;
  bool has_drop_base_ = false;
  std::uint32_t last_drop_counter_ = 0;
  std::uint64_t frames_ = 0;
  std::uint64_t error_frames_ = 0;
  std::uint64_t dropped_ = 0;
  std::uint64_t undecodable_ = 0;
  FrameClock clock_;
  std::uint64_t reported_restamped_ = 0, reported_held_back_ = 0, reported_steps_ = 0;
  bool reported_clock_ = false;
  int receive_buffer_ = 0;

  // recvmmsg buffers, allocated once.
  std::vector<mmsghdr> headers_;
  std::vector<iovec> iovecs_;
  std::vector<std::array<std::uint8_t, kFdFrameSize>> buffers_;
  std::vector<std::array<std::uint8_t, 256>> controls_;
  std::vector<CanFrame> batch_;
};

}  // namespace toolpose::can
