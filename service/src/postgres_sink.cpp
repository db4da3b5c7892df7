// The PostgreSQL historian sink (docs/interface.md, "PostgreSQL"): toolposed's poses as one run,
// in COPY batches of at most a second or 10000 rows, on a thread of its own; never a wait in the
// data path. While the database is unreachable poses are dropped and counted (the spool is not in
// this version).

#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <chrono>
#include <condition_variable>
#include <cstring>
#include <mutex>
#include <optional>
#include <thread>

#include <libpq-fe.h>
#include <spdlog/spdlog.h>
#include <CLI/CLI.hpp>

#include "pose_wakeup.hpp"
#include "toolpose/machine/machine_file.hpp"
#include "toolpose/service/cli.hpp"
#include "toolpose/service/documents.hpp"
#include "toolpose/service/historian.hpp"
#include "toolpose/service/metrics.hpp"
#include "toolpose/service/postgres.hpp"

namespace toolpose::service {

namespace {

using Clock = std::chrono::steady_clock;
constexpr std::size_t kBatchRows = 10000;
constexpr auto kBatchAge = std::chrono::seconds(1);
constexpr auto kMinBackoff = std::chrono::seconds(1);
constexpr auto kMaxBackoff = std::chrono::seconds(30);

enum Dropped : std::size_t { unreachable, refused, no_time, history, kReasons };
constexpr const char* kReasonNames[kReasons] = {"unreachable", "refused", "no_time", "history"};

}  // namespace

class PostgresSink : public Sink {
 public:
  PostgresSink(PostgresTarget target, const PostgresArgs& args, SinkContext& context)
      : target_(std::move(target)),
        args_(args),
        telemetry_(context.telemetry),
        view_(context.setup, context.telemetry, context.api_config.stale_ms,
              context.api_config.euler_order),
        version_(context.version),
        machine_document_(machine::machine_to_json(*context.setup.machine).dump()),
        wakeup_(context.telemetry) {}
  ~PostgresSink() override { join(); }

  std::string_view name() const override { return "postgres"; }
  void start() override {
    thread_ = std::thread([this] { run(); });
  }
  void stop() override {
    if (!thread_.joinable()) return;
    stopping_ = true;
    wakeup_.wake();
  }
  // The last batch gets 4 s; a database that does not answer by then has its socket shut, so
  // that the service's stop stays within 5 s (docs/interface.md, "Limits").
  void join() override {
    stop();
    if (!thread_.joinable()) return;
    std::unique_lock lock(mu_);
    if (!done_cv_.wait_for(lock, std::chrono::seconds(4), [this] { return done_; })) {
      if (socket_ >= 0) ::shutdown(socket_, SHUT_RDWR);
    }
    lock.unlock();
    thread_.join();
  }

  bool append_health(std::string& out) const override {
    const int s = state_.load();
    out += ",\"postgres\":{\"state\":\"";
    out += s == 2 ? "connected" : s == 1 ? "connecting" : "disconnected";
    out += "\",\"database\":";
    machine::append_string(out, target_.shown);
    out += ",\"run\":";
    {
      std::lock_guard lock(mu_);
      if (run_.empty()) {
        out += "null";
      } else {
        machine::append_string(out, run_);
      }
    }
    out += ",\"lag_s\":";
    machine::append_number(out, lag_s_.load());
    out += ",\"spooled_bytes\":0}";
    return s == 2;
  }

  void append_metrics(std::string& out) const override {
    prometheus::counter(out, "toolpose_postgres_rows_written_total",
                        "Poses written to PostgreSQL (committed).", written_.load());
    prometheus::counters(out, "toolpose_postgres_rows_dropped_total",
                         "Poses not written to PostgreSQL, by reason.", "reason",
                         {{kReasonNames[unreachable], dropped_[unreachable].load()},
                          {kReasonNames[refused], dropped_[refused].load()},
                          {kReasonNames[no_time], dropped_[no_time].load()},
                          {kReasonNames[history], dropped_[history].load()}});
    prometheus::gauge(out, "toolpose_postgres_spool_bytes",
                      "Bytes in the spool (none in this version).", 0);
  }

 private:
  void drop(Dropped reason, std::uint64_t n) {
    dropped_[reason].fetch_add(n, std::memory_order_relaxed);
  }

  void log_once(const std::string& line) {
    if (line == logged_) return;
    logged_ = line;
    spdlog::warn("PostgreSQL: {} (retrying with backoff up to 30 s)", line);
  }

  void connect() {
    state_ = 1;
    try {
      writer_.emplace(target_, &stopping_);
      socket_ = writer_->socket();
      std::string run_id;
      {
        std::lock_guard lock(mu_);
        run_id = run_;
      }
      if (run_id.empty()) {
        run_id = writer_->start_run(view_.machine().name, version_, "toolposed", machine_document_);
        std::lock_guard lock(mu_);
        run_ = run_id;
      }
      run_id_ = run_id;
      state_ = 2;
      backoff_ = kMinBackoff;
      logged_.clear();
      spdlog::info("PostgreSQL: writing to {} as run {}", target_.shown, run_id);
    } catch (const PostgresError& e) {
      writer_.reset();
      socket_ = -1;
      state_ = 0;
      log_once(e.what());
      retry_at_ = Clock::now() + backoff_;
      backoff_ = std::min<Clock::duration>(backoff_ * 2, kMaxBackoff);
    }
  }

  // New poses since the last one taken: every one (rate 0), or the newest once a period.
  void take_poses() {
    const auto bounds = telemetry_.history_bounds();
    if (bounds.empty) return;
    if (next_ == 0) next_ = bounds.first_sequence;
    if (next_ < bounds.first_sequence) {  // fell out of the history: counted, not hidden
      drop(history, bounds.first_sequence - next_);
      next_ = bounds.first_sequence;
    }
    if (next_ > bounds.last_sequence) return;
    const auto now = Clock::now();
    if (args_.rate_hz == 0) {
      for (std::uint64_t s = next_; s <= bounds.last_sequence; ++s) store(s, now);
    } else {
      if (now < due_) return;  // the newest pose when it is due; those between are left out
      store(bounds.last_sequence, now);
      due_ = now + period_of(args_.rate_hz);
    }
    next_ = bounds.last_sequence + 1;
    if (last_written_ns_ != 0 && last_time_ns_ != 0) {
      const double lag = static_cast<double>(last_time_ns_ - last_written_ns_) / 1e9;
      lag_s_ = lag > 0 ? lag : 0.0;
    }
  }

  void store(std::uint64_t sequence, Clock::time_point now) {
    if (!view_.load(sequence)) return drop(history, 1);
    if (state_ != 2) return drop(unreachable, 1);
    if (!append_copy_row(rows_, run_id_, view_.machine(), view_.pose(), view_.info())) {
      return drop(no_time, 1);
    }
    if (rows_count_ == 0) first_row_at_ = now;
    ++rows_count_;
    last_time_ns_ = view_.info().time_ns;
    constexpr std::int64_t kDay = 86'400'000'000'000;
    if (days_.empty() || days_.back() / kDay != last_time_ns_ / kDay)
      days_.push_back(last_time_ns_);
  }

  void write_batch() {
    if (rows_count_ == 0 || !writer_) return;
    try {
      writer_->write(rows_, days_);
      written_.fetch_add(rows_count_, std::memory_order_relaxed);
      last_written_ns_ = last_time_ns_;
    } catch (const PostgresError& e) {
      log_once(e.what());
      drop(writer_->connected() ? refused : unreachable, rows_count_);
      if (!writer_->connected()) {
        writer_.reset();
        socket_ = -1;
        state_ = 0;
        retry_at_ = Clock::now() + backoff_;
        backoff_ = std::min<Clock::duration>(backoff_ * 2, kMaxBackoff);
      }
    }
    rows_.clear();
    days_.clear();
    rows_count_ = 0;
  }

  void run() {
    while (!stopping_) {
      const auto now = Clock::now();
      if (!writer_ && now >= retry_at_) connect();
      const bool waiting = rows_count_ == 0;
      wakeup_.want(true);  // before the look: a pose after it still wakes us
      take_poses();
      if (rows_count_ >= kBatchRows || (rows_count_ > 0 && now - first_row_at_ >= kBatchAge)) {
        write_batch();
      }
      auto until = now + (waiting ? std::chrono::seconds(1) : kBatchAge);
      if (rows_count_ > 0) until = std::min(until, first_row_at_ + kBatchAge);
      if (!writer_) until = std::min(until, retry_at_);
      const auto ms = std::chrono::duration_cast<std::chrono::milliseconds>(until - Clock::now());
      pollfd fd{wakeup_.fd(), POLLIN, 0};
      poll(&fd, 1, static_cast<int>(std::clamp<long>(ms.count(), 0, 1000)));
      if (fd.revents & POLLIN) wakeup_.drain();
    }
    // A clean stop writes what it holds.
    take_poses();
    write_batch();
    writer_.reset();
    socket_ = -1;
    state_ = 0;
    std::lock_guard lock(mu_);
    done_ = true;
    done_cv_.notify_all();
  }

  PostgresTarget target_;
  PostgresArgs args_;
  Telemetry& telemetry_;
  PoseView view_;
  std::string version_;
  std::string machine_document_;
  std::optional<PostgresWriter> writer_;
  std::atomic<int> socket_{-1};
  mutable std::mutex mu_;
  std::condition_variable done_cv_;
  bool done_ = false;
  std::string run_;     // under mu_, for /healthz
  std::string run_id_;  // the thread's copy
  std::string rows_;
  std::vector<std::int64_t> days_;
  std::size_t rows_count_ = 0;
  Clock::time_point first_row_at_{};
  Clock::time_point due_{};
  Clock::time_point retry_at_{};
  Clock::duration backoff_ = kMinBackoff;
  std::uint64_t next_ = 0;
  std::int64_t last_time_ns_ = 0;
  std::int64_t last_written_ns_ = 0;
  std::string logged_;
  PoseWakeup wakeup_;
  std::thread thread_;
  std::atomic<bool> stopping_{false};
  std::atomic<int> state_{0};  // 0 disconnected, 1 connecting, 2 connected
  std::atomic<double> lag_s_{0};
  std::atomic<std::uint64_t> written_{0};
  std::atomic<std::uint64_t> dropped_[kReasons] = {};
};

void add_postgres_options(CLI::App& app, PostgresArgs& args) {
  auto* postgres = app.add_option(
      "--postgres", args.conninfo,
      "Write the poses to PostgreSQL: a libpq connection string (no password in it: a passfile)");
  cli::add_sink_rate(app, "--postgres-rate-hz", args.rate_hz, "Poses written", postgres);
}

std::unique_ptr<Sink> make_postgres_sink(const PostgresArgs& args, SinkContext& context) {
  if (args.conninfo.empty()) return nullptr;
  PostgresTarget target;
  try {
    target = check_conninfo(args.conninfo);
  } catch (const std::invalid_argument& e) {
    throw SinkError(e.what(), 2);
  }
  return std::make_unique<PostgresSink>(std::move(target), args, context);
}

}  // namespace toolpose::service
