#pragma once
/// Poses in PostgreSQL (docs/interface.md, "PostgreSQL"): the connection string's rules, the
/// schema and its migrations, a pose as a COPY row, and a writer on libpq's C API (non-blocking
/// mode) that `toolpose replay --postgres` and the live sink use. The row format, the schema and
/// the checks are pure functions.

#include <atomic>
#include <cstdint>
#include <functional>
#include <span>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "toolpose/machine/pose.hpp"
#include "toolpose/machine/pose_json.hpp"

struct pg_conn;
struct pg_result;

namespace toolpose::service {

/// A connection string (libpq key=value or URI) checked: `shown` is what may be logged (host,
/// port, database, user). Throws std::invalid_argument naming the problem: libpq cannot read it,
/// or it holds a password (docs/interface.md: use a passfile).
struct PostgresTarget {
  std::string conninfo;
  std::string shown;
};
PostgresTarget check_conninfo(const std::string& conninfo);

/// The schema version this build writes (toolpose_schema.version).
inline constexpr int kSchemaVersion = 2;
/// The statements that create the schema at kSchemaVersion in an empty database.
std::string schema_sql();
/// One step of the schema's history: the statements that bring version `from` to `from + 1`.
struct Migration {
  int from;
  std::string_view what;
  std::string_view sql;
};
std::span<const Migration> migrations();

/// The day partition of toolpose_poses that holds `ns` (UTC): its name and bounds.
struct DayPartition {
  std::string name;  ///< toolpose_poses_YYYYMMDD
  std::string from;  ///< YYYY-MM-DD
  std::string to;    ///< the day after
};
DayPartition day_partition(std::int64_t ns);
inline constexpr std::int64_t kDayNs = 86'400'000'000'000;
/// Whether retention of `days` drops the partition named `name` at `now_ns`: once the whole of
/// its day is more than `days` days old. False for a name that is not a day partition's.
bool partition_expired(std::string_view name, std::int64_t now_ns, int days);

/// The pose as a tuple of `COPY toolpose_poses (kCopyColumns) FROM STDIN (FORMAT binary)`,
/// appended (PostgreSQL's binary COPY: a field count, then each field's length and big-endian
/// bytes; the writer adds the stream's header and trailer). `run_field` is copy_run_field's.
/// False (and nothing appended) for a pose without time, which is not stored.
bool append_copy_row(std::string& out, std::string_view run_field, const machine::Machine& m,
                     const machine::Pose& pose, const machine::LivePoseInfo& info);
/// The run's uuid as a binary COPY field (made once per run). Throws std::invalid_argument for
/// text that is not a UUID.
std::string copy_run_field(std::string_view run);
/// The signature, flags and header extension that open a binary COPY stream.
inline constexpr std::string_view kCopyHeader{"PGCOPY\n\xFF\r\n\0\0\0\0\0\0\0\0\0", 19};
/// The columns of that COPY, in order.
inline constexpr std::string_view kCopyColumns =
    "run, sequence, time, timestamp_ns, x, y, z, qw, qx, qy, qz, feed, valid, skew_ns, tool, "
    "joints";

/// A row of toolpose_runs. The run id is made by toolpose (a random UUID), so that poses can be
/// spooled before the database has seen the run.
struct RunRow {
  std::string run;
  std::string machine;
  std::string started;  ///< ISO time
  std::string version;
  std::string label;
  std::string machine_document;  ///< JSON
};
/// A random (version 4) UUID in its text form.
std::string new_run_id();

/// What an error of the database means for the rows (docs/interface.md, "Running
/// unattended"): `data` — classes 22 and 23, the rows themselves do not fit: refused, never
/// retried; `transient` — everything else (a lost connection, classes 08, 40, 53, 57, 25006
/// read-only, 55P03 lock timeout, and errors a person fixes, as a permission): the rows are kept
/// and written again.
enum class PostgresFault { transient, data };
/// By SQLSTATE (five characters; "" for a connection that is gone).
PostgresFault classify_sqlstate(std::string_view sqlstate);

/// A failure talking to the database: what() says what toolpose tried and what PostgreSQL said.
class PostgresError : public std::runtime_error {
 public:
  explicit PostgresError(const std::string& what, std::string sqlstate = {})
      : std::runtime_error(what), sqlstate_(std::move(sqlstate)) {}
  /// The server's SQLSTATE, "" when none came (a connection lost, a timeout).
  const std::string& sqlstate() const { return sqlstate_; }
  PostgresFault fault() const { return classify_sqlstate(sqlstate_); }

 private:
  std::string sqlstate_;
};

/// One connection in libpq's non-blocking mode: every call polls the socket, and gives up when
/// `cancel` is set (the connection is then broken). For the command line and the live sink's
/// own thread.
class PostgresWriter {
 public:
  /// Called about every 200 ms while a call waits for the database.
  using Tick = std::function<void()>;
  /// Connects and brings the schema to kSchemaVersion (creating or migrating it under an
  /// advisory lock). Throws PostgresError. The connect gives up after the string's
  /// connect_timeout (default 10 s), or when `cancel` is set.
  explicit PostgresWriter(const PostgresTarget& target, const std::atomic<bool>* cancel = nullptr,
                          Tick tick = {});
  ~PostgresWriter();
  PostgresWriter(const PostgresWriter&) = delete;
  PostgresWriter& operator=(const PostgresWriter&) = delete;

  /// The version the schema was migrated from at the connect, 0 when none was.
  int migrated_from() const { return migrated_from_; }
  /// The run's row, unless it is there already.
  void add_run(const RunRow& run);
  /// Creates the day partitions of the days `days_ns` fall in, where missing.
  void make_partitions(std::span<const std::int64_t> days_ns);
  /// Summarizes the new page ranges of the time index (BRIN) in the partitions of `days_ns`:
  /// until then a query by time reads all of them.
  void summarize(std::span<const std::int64_t> days_ns);
  /// Drops the day partitions expired at `now_ns` (partition_expired); returns their names.
  std::vector<std::string> drop_expired(std::int64_t now_ns, int days);
  /// Writes COPY rows (append_copy_row's) in one transaction, after make_partitions(days_ns);
  /// returns the rows stored. With `again`, rows that are stored already (a batch whose commit
  /// was not confirmed, then spooled) are skipped. Throws PostgresError; nothing of the batch is
  /// then stored.
  std::uint64_t write(std::string_view rows, std::span<const std::int64_t> days_ns,
                      bool again = false);

  /// A COPY left open across calls, for a replay: begin, put rows as they are made (the
  /// server works on them meanwhile), commit. One transaction.
  void copy_begin(std::span<const std::int64_t> days_ns);
  void copy_put(std::string_view rows);
  std::uint64_t copy_commit();

  /// False once the connection is broken.
  bool connected() const;

  /// How long a statement waits for a lock another session holds (lock_timeout).
  static constexpr int kLockTimeoutSeconds = 5;

 private:
  void connect(const PostgresTarget& target);
  void prepare_schema();
  void wait(short events, const char* what);
  void flush(const char* what);
  pg_result* next_result(const char* what);
  void send(const std::string& sql, const char* what);
  std::uint64_t finish(const char* what, pg_result** keep = nullptr);
  void exec(const std::string& sql, const char* what);
  std::string query_value(const std::string& sql, const char* what);
  [[noreturn]] void lost(const char* what, const std::string& why);
  void copy_start(const std::string& sql, const char* what);
  std::uint64_t copy_end(const char* what);
  pg_conn* conn_ = nullptr;
  const std::atomic<bool>* cancel_;
  Tick tick_;
  bool broken_ = false;
  bool schema_ready_ = false;
  int migrated_from_ = 0;
  std::vector<std::string> partitions_;  // made already (this connection)
};

}  // namespace toolpose::service
