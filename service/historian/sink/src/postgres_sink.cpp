// The PostgreSQL historian sink (docs/interface.md, "PostgreSQL"): toolposed's poses as one run,
// in COPY batches of at most a second or 10000 rows, on a thread of its own; never a wait in the
// data path. While the database is unreachable the batches go to the spool (spool.hpp), and are
// written from it before new ones once the database is back; without a spool they are dropped
// and counted.

#include <poll.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <chrono>
#include <condition_variable>
#include <cstring>
#include <filesystem>
#include <mutex>
#include <optional>
#include <thread>

#include <libpq-fe.h>
#include <spdlog/spdlog.h>
#include <CLI/CLI.hpp>

#include "toolpose/can/time_format.hpp"
#include "toolpose/machine/machine_file.hpp"
#include "toolpose/service/cli.hpp"
#include "toolpose/service/documents.hpp"
#include "toolpose/service/historian.hpp"
#include "toolpose/service/pose_wakeup.hpp"
#include "toolpose/service/postgres.hpp"
#include "toolpose/service/prometheus.hpp"
#include "toolpose/service/spool.hpp"

namespace toolpose::service {

namespace {

using Clock = std::chrono::steady_clock;
constexpr std::size_t kBatchRows = 10000;
constexpr auto kBatchAge = std::chrono::seconds(1);
constexpr auto kMinBackoff = std::chrono::seconds(1);
constexpr auto kMaxBackoff = std::chrono::seconds(30);

enum Dropped : std::size_t {
  unreachable,
  refused,
  no_time,
  history,
  spool_full,
  spool_error,
  kReasons
};
constexpr const char* kReasonNames[kReasons] = {"unreachable", "refused",    "no_time",
                                                "history",     "spool_full", "spool_error"};
constexpr auto kMaintenance = std::chrono::hours(1);

std::int64_t wall_now_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

}  // namespace

class PostgresSink : public Sink {
 public:
  PostgresSink(PostgresTarget target, const PostgresArgs& args, SinkContext& context)
      : target_(std::move(target)),
        args_(args),
        telemetry_(context.telemetry),
        view_(context.setup, context.telemetry, context.api_config.stale_ms,
              context.api_config.euler_order),
        wakeup_(context.telemetry) {
    run_.run = new_run_id();
    run_.machine = context.setup.machine->name;
    run_.started = can::iso_time(wall_now_ns());
    run_.version = context.version;
    run_.label = "toolposed";
    run_.machine_document = machine::machine_to_json(*context.setup.machine).dump();
    run_field_ = copy_run_field(run_.run);
    if (!args_.spool.empty()) {
      spool_.emplace(args_.spool, args_.spool_max, run_);
      spooled_bytes_ = spool_->bytes();
      if (spool_->found_segments() > 0) {
        spdlog::info(
            "PostgreSQL spool {}: {} segments with {} poses from an earlier run, {} "
            "bytes, to be written first",
            args_.spool, spool_->found_segments(), spool_->found_poses(), spool_->bytes());
      }
      if (spool_->torn() > 0) {
        spdlog::warn(
            "PostgreSQL spool {}: {} segments end in a torn record (power lost while "
            "writing?); their last record is skipped",
            args_.spool, spool_->torn());
      }
      for (const std::string& name : spool_->ignored()) {
        spdlog::warn("PostgreSQL spool {}: {} is not a spool segment; left alone", args_.spool,
                     name);
      }
      torn_ = spool_->torn();
    }
  }
  ~PostgresSink() override { join(); }

  std::string_view name() const override { return "postgres"; }
  void start() override {
    thread_ = std::thread([this] { run(); });
  }
  void stop() override {
    if (!thread_.joinable()) return;
    stopping_ = true;
    if (state_ == 1) cancel_ = true;  // a connect in progress has nothing to finish
    wakeup_.wake();
  }
  // The last batch gets 4 s; a database that does not answer by then is given up (the batch
  // goes to the spool when there is one), so that the service's stop stays within 5 s
  // (docs/interface.md, "Limits").
  void join() override {
    stop();
    if (!thread_.joinable()) return;
    std::unique_lock lock(mu_);
    if (!done_cv_.wait_for(lock, std::chrono::seconds(4), [this] { return done_; })) {
      cancel_ = true;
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
    machine::append_string(out, run_.run);
    out += ",\"lag_s\":";
    machine::append_number(out, lag_s_.load());
    out += ",\"spooled_bytes\":";
    out += std::to_string(spooled_bytes_.load());
    out += ",\"spooled_poses\":";
    out += std::to_string(spooled_poses_.load());
    out += '}';
    return s == 2;
  }

  void append_metrics(std::string& out) const override {
    prometheus::counter(out, "toolpose_postgres_rows_written_total",
                        "Poses written to PostgreSQL (committed).", written_.load());
    auto n = [this](Dropped r) { return std::pair{kReasonNames[r], dropped_[r].load()}; };
    prometheus::counters(
        out, "toolpose_postgres_rows_dropped_total", "Poses not written to PostgreSQL, by reason.",
        "reason",
        {n(unreachable), n(refused), n(no_time), n(history), n(spool_full), n(spool_error)});
    prometheus::gauge(out, "toolpose_postgres_spool_bytes",
                      "Bytes in the spool (--postgres-spool).",
                      static_cast<double>(spooled_bytes_.load()));
    prometheus::counter(out, "toolpose_postgres_spool_torn_records_total",
                        "Spool records found cut short or failing their checksum (skipped).",
                        torn_.load());
    prometheus::counter(out, "toolpose_postgres_spool_disk_full_total",
                        "Spool segments dropped, oldest first, because the disk was full.",
                        disk_full_.load());
    prometheus::counter(out, "toolpose_postgres_transient_errors_total",
                        "Errors a retry cures (read-only, a lock timeout, a lost connection): "
                        "the batch is kept and written again.",
                        transient_errors_.load());
    prometheus::counter(out, "toolpose_postgres_partitions_dropped_total",
                        "Day partitions dropped by --postgres-retention-days.",
                        partitions_dropped_.load());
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

  void disconnected(const std::string& why) {
    log_once(why);
    if (!spool_ && pending_.poses > 0) {
      drop(unreachable, pending_.poses);
      pending_ = SpoolBatch{};
    }
    writer_.reset();
    state_ = 0;
    retry_at_ = Clock::now() + backoff_;
    backoff_ = std::min<Clock::duration>(backoff_ * 2, kMaxBackoff);
  }

  void connect() {
    state_ = 1;
    try {
      writer_.emplace(target_, &cancel_, [this] { collect(); });
      if (writer_->migrated_from() > 0) {
        spdlog::info("PostgreSQL: the toolpose schema was migrated from version {} to {}",
                     writer_->migrated_from(), kSchemaVersion);
      }
      writer_->add_run(run_);
      state_ = 2;
      backoff_ = kMinBackoff;
      logged_.clear();
      spdlog::info("PostgreSQL: writing to {} as run {}", target_.shown, run_.run);
      maintain();
    } catch (const PostgresError& e) {
      disconnected(e.what());
    }
  }

  // Today's and tomorrow's partitions, the time index of yesterday's and today's summarized,
  // and the retention: at the connect and once an hour.
  void maintain() {
    const std::int64_t now = wall_now_ns();
    const std::int64_t days[] = {now, now + kDayNs};
    writer_->make_partitions(days);
    const std::int64_t written[] = {now - kDayNs, now};
    writer_->summarize(written);
    if (args_.retention_days > 0) {
      for (const std::string& name : writer_->drop_expired(now, args_.retention_days)) {
        spdlog::info("PostgreSQL: dropped partition {} (older than {} days)", name,
                     args_.retention_days);
        partitions_dropped_.fetch_add(1, std::memory_order_relaxed);
      }
    }
    maintain_at_ = Clock::now() + kMaintenance;
  }

  // Whether a due batch goes to the database now. Not while a write is under way: a database
  // that hangs mid-batch must not hold more than a second of poses in memory (the tick spools
  // them meanwhile; written again later, a batch cannot be stored twice).
  bool writing_direct() const {
    return !in_write_ && writer_ && writer_->connected() && (!spool_ || spool_->empty());
  }

  // New poses since the last one taken, into the pending batch: every one (rate 0), or the
  // newest once a period. A due batch that cannot go to the database now goes to the spool.
  // Runs in the loop and, as the writer's tick, while the writer waits for the database.
  void collect() {
    take_poses();
    const auto now = Clock::now();
    if (pending_.poses > 0 && spool_ && !writing_direct() && batch_due(now)) to_spool(pending_);
    spooled_bytes_ = spool_ ? spool_->bytes() : 0;
    spooled_poses_ = spool_ ? spool_->poses() : 0;
  }

  bool batch_due(Clock::time_point now) const {
    return pending_.poses >= kBatchRows || (pending_.poses > 0 && now - first_row_at_ >= kBatchAge);
  }

  void take_poses() {
    if (Clock::now() < paused_until_) return;  // a held batch waits out its backoff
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
    if (pending_.poses == 0 && (!spool_ || spool_->empty()) && last_written_ns_ != 0) {
      const double lag = static_cast<double>(last_time_ns_ - last_written_ns_) / 1e9;
      lag_s_ = lag > 0 ? lag : 0.0;
    }
  }

  void store(std::uint64_t sequence, Clock::time_point now) {
    if (!view_.load(sequence)) return drop(history, 1);
    if (state_ == 0 && !spool_) return drop(unreachable, 1);  // kept while connecting
    if (!append_copy_row(pending_.rows, run_field_, view_.machine(), view_.pose(), view_.info())) {
      return drop(no_time, 1);
    }
    if (pending_.poses == 0) first_row_at_ = now;
    ++pending_.poses;
    last_time_ns_ = pending_.last_ns = view_.info().time_ns;
    if (pending_.days.empty() || pending_.days.back() / kDayNs != last_time_ns_ / kDayNs) {
      pending_.days.push_back(last_time_ns_);
    }
    if (last_time_ns_ - last_written_ns_ > 0 && state_ != 2) {
      lag_s_ = static_cast<double>(last_time_ns_ - last_written_ns_) / 1e9;
    }
  }

  void to_spool(SpoolBatch& batch) {
    try {
      const std::uint64_t before = spool_->dropped();
      const std::uint64_t full_before = spool_->disk_full_drops();
      spool_->append(batch);
      drop(spool_full, spool_->dropped() - before);
      disk_full_.store(spool_->disk_full_drops(), std::memory_order_relaxed);
      if (spool_->disk_full_drops() > full_before && full_before == 0) {
        // Once: the counter tells how often since.
        spdlog::warn(
            "PostgreSQL spool {}: the disk is full: the oldest segment was dropped to make room "
            "(toolpose_postgres_spool_disk_full_total counts them)",
            args_.spool);
      }
    } catch (const SpoolError& e) {
      drop(spool_error, batch.poses);
      if (logged_spool_ != e.what()) spdlog::error("PostgreSQL: {}", e.what());
      logged_spool_ = e.what();
    }
    batch = SpoolBatch{};
  }

  void committed(std::uint64_t rows, std::int64_t last_ns) {
    written_.fetch_add(rows, std::memory_order_relaxed);
    last_written_ns_ = std::max(last_written_ns_, last_ns);
  }

  // The pending batch, straight to the database (after a batch held from a transient error).
  void write_batch() {
    if (held_.poses > 0 && !write_one(held_, true)) return;
    if (pending_.poses == 0) return;
    SpoolBatch batch = std::move(pending_);
    pending_ = SpoolBatch{};
    write_one(batch, false);
  }

  // One batch; false when it failed. Only an error of the data itself refuses it; any other
  // (docs/interface.md, "Running unattended": read-only, a lock timeout, a connection lost) keeps
  // it — in the spool, or without one held in memory — and the connection is made again after
  // the backoff.
  bool write_one(SpoolBatch& batch, bool again) {
    in_write_ = true;
    try {
      committed(writer_->write(batch.rows, batch.days, again), batch.last_ns);
      in_write_ = false;
      batch = SpoolBatch{};
      backoff_ = kMinBackoff;
      return true;
    } catch (const PostgresError& e) {
      in_write_ = false;
      if (writer_->connected() && e.fault() == PostgresFault::data) {
        log_once(e.what());
        drop(refused, batch.poses);
        batch = SpoolBatch{};
        return false;
      }
      transient_errors_.fetch_add(1, std::memory_order_relaxed);
      if (!spool_ && writer_->connected()) {
        // No spool: the batch is held, the connection kept, and the poses since stay in the
        // history (the buffer without a spool) until the backoff is over.
        if (&batch != &held_) {
          held_ = std::move(batch);
          batch = SpoolBatch{};
        }
        log_once(e.what());
        paused_until_ = Clock::now() + backoff_;
        backoff_ = std::min<Clock::duration>(backoff_ * 2, kMaxBackoff);
        return false;
      }
      // Whether the commit arrived is not known: written again, without doubles.
      if (spool_) to_spool(batch);
      if (&batch != &held_ && batch.poses > 0) drop(unreachable, batch.poses);
      disconnected(e.what());
      return false;
    }
  }

  // The oldest segment of the spool, batch by batch; removed once all of it is committed.
  void drain_one() {
    std::optional<SpoolSegment> segment = spool_->oldest();
    if (!segment) return;
    if (segment->unreadable) {
      spdlog::error("PostgreSQL: a spool segment cannot be read; kept as {}",
                    segment->path.string());
      return;
    }
    try {
      if (segment->run) writer_->add_run(*segment->run);
      for (const SpoolBatch& b : segment->batches) {
        committed(writer_->write(b.rows, b.days, true), b.last_ns);
      }
      spool_->remove(*segment);
    } catch (const PostgresError& e) {
      // Only an error of the data keeps the segment aside; any other is retried after the
      // backoff, on a new connection.
      if (!writer_->connected() || e.fault() != PostgresFault::data) return disconnected(e.what());
      // The database will not take it (its rows do not fit the table): kept aside for a person,
      // not retried for ever.
      std::uint64_t poses = 0;
      for (const SpoolBatch& b : segment->batches) poses += b.poses;
      drop(refused, poses);
      const std::filesystem::path aside = segment->path.string() + ".refused";
      std::error_code ec;
      std::filesystem::rename(segment->path, aside, ec);
      spdlog::error("PostgreSQL: {}; spool segment kept as {}", e.what(), aside.string());
      spool_->remove(*segment);
    }
  }

  void run() {
    while (!stopping_) {
      const auto now = Clock::now();
      if (!writer_ && now >= retry_at_) connect();
      wakeup_.want(true);  // before the look: a pose after it still wakes us
      collect();
      if (writer_ && spool_ && !spool_->empty()) {
        drain_one();
      } else if (writer_ && Clock::now() >= paused_until_ &&
                 (held_.poses > 0 || batch_due(Clock::now()))) {
        write_batch();
      }
      if (writer_ && Clock::now() >= maintain_at_) {
        try {
          maintain();
        } catch (const PostgresError& e) {
          if (!writer_->connected()) disconnected(e.what());
          maintain_at_ = Clock::now() + kMaintenance;
          spdlog::warn("{}", e.what());
        }
      }
      collect();
      auto until = now + std::chrono::seconds(1);
      if (pending_.poses > 0) until = std::min(until, first_row_at_ + kBatchAge);
      if (!writer_) until = std::min(until, retry_at_);
      if (writer_ && spool_ && !spool_->empty()) until = now;  // more to drain
      const auto ms = std::chrono::duration_cast<std::chrono::milliseconds>(until - Clock::now());
      pollfd fd{wakeup_.fd(), POLLIN, 0};
      poll(&fd, 1, static_cast<int>(std::clamp<long>(ms.count(), 0, 1000)));
      if (fd.revents & POLLIN) wakeup_.drain();
    }
    // A clean stop writes what it holds: to the database when it is there and nothing is
    // spooled, else to the spool, for the next start.
    paused_until_ = {};
    take_poses();
    if (pending_.poses > 0) {
      if (writing_direct()) {
        write_batch();
      } else if (spool_) {
        to_spool(pending_);
      } else {
        drop(unreachable, pending_.poses);
      }
    }
    if (held_.poses > 0) drop(unreachable, held_.poses);  // no spool, and not written
    writer_.reset();
    state_ = 0;
    std::lock_guard lock(mu_);
    done_ = true;
    done_cv_.notify_all();
  }

  PostgresTarget target_;
  PostgresArgs args_;
  Telemetry& telemetry_;
  PoseView view_;
  RunRow run_;
  std::string run_field_;
  std::optional<Spool> spool_;
  std::optional<PostgresWriter> writer_;
  mutable std::mutex mu_;
  std::condition_variable done_cv_;
  bool done_ = false;
  SpoolBatch pending_;
  bool in_write_ = false;
  Clock::time_point first_row_at_{};
  Clock::time_point due_{};
  Clock::time_point retry_at_{};
  Clock::time_point maintain_at_{};
  Clock::duration backoff_ = kMinBackoff;
  std::uint64_t next_ = 0;
  std::int64_t last_time_ns_ = 0;
  std::int64_t last_written_ns_ = 0;
  std::string logged_;
  std::string logged_spool_;
  SpoolBatch held_;  // without a spool: the batch a transient error kept, written first
  Clock::time_point paused_until_{};  // without a spool: no poses taken, none written, until
  std::atomic<std::uint64_t> transient_errors_{0};
  std::atomic<std::uint64_t> disk_full_{0};
  PoseWakeup wakeup_;
  std::thread thread_;
  std::atomic<bool> stopping_{false};
  std::atomic<bool> cancel_{false};
  std::atomic<int> state_{0};  // 0 disconnected, 1 connecting, 2 connected
  std::atomic<double> lag_s_{0};
  std::atomic<std::uint64_t> written_{0};
  std::atomic<std::uint64_t> spooled_bytes_{0};
  std::atomic<std::uint64_t> spooled_poses_{0};
  std::atomic<std::uint64_t> torn_{0};
  std::atomic<std::uint64_t> partitions_dropped_{0};
  std::atomic<std::uint64_t> dropped_[kReasons] = {};
};

void add_postgres_options(CLI::App& app, PostgresArgs& args) {
  auto* postgres = app.add_option(
      "--postgres", args.conninfo,
      "Write the poses to PostgreSQL: a libpq connection string (no password in it: a passfile)");
  cli::add_sink_rate(app, "--postgres-rate-hz", args.rate_hz, "Poses written", postgres);
  auto* spool = app.add_option("--postgres-spool", args.spool,
                               "While the database is away, keep the poses in this directory "
                               "and write them once it is back (default: none, they are dropped)")
                    ->needs(postgres);
  app.add_option("--postgres-spool-max", args.spool_max,
                 "The spool's bound: the oldest poses are dropped beyond it (bytes, or with "
                 "KiB/MiB/GiB; default 1 GiB, at least 1 MiB)")
      ->transform(CLI::AsSizeValue(false))
      ->check(CLI::Range(std::uint64_t{1} << 20, std::uint64_t{1} << 50))
      ->needs(spool);
  app.add_option("--postgres-retention-days", args.retention_days,
                 "Drop the day partitions of toolpose_poses older than this many days (checked "
                 "at the connect and hourly; default: keep everything)")
      ->check(CLI::Range(1, 36500))
      ->needs(postgres);
}

std::unique_ptr<Sink> make_postgres_sink(const PostgresArgs& args, SinkContext& context) {
  if (args.conninfo.empty()) return nullptr;
  PostgresTarget target;
  try {
    target = check_conninfo(args.conninfo);
  } catch (const std::invalid_argument& e) {
    throw SinkError(e.what(), 2);
  }
  try {
    return std::make_unique<PostgresSink>(std::move(target), args, context);
  } catch (const SpoolError& e) {
    throw SinkError(e.what(), 1);
  }
}

// The registry's entry (the list in service/CMakeLists.txt).
std::unique_ptr<SinkKind> sink_kind_postgres() {
  return std::make_unique<BasicSinkKind<PostgresArgs>>("postgres", add_postgres_options,
                                                       make_postgres_sink);
}

}  // namespace toolpose::service
