#pragma once
/// Poses in PostgreSQL (docs/interface.md, "PostgreSQL"): the connection string's rules, the
/// schema, a pose as a COPY row, and a writer on libpq's C API that `toolpose replay --postgres`
/// uses (and the live sink will). The row format and the checks are pure functions.

#include <atomic>
#include <cstdint>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "toolpose/machine/pose.hpp"
#include "toolpose/machine/pose_json.hpp"

struct pg_conn;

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
inline constexpr int kSchemaVersion = 1;
/// The statements that create what is missing, at kSchemaVersion.
std::string schema_sql();
/// The day partition of toolpose_poses that holds `ns` (UTC): its name and bounds.
struct DayPartition {
  std::string name;  ///< toolpose_poses_YYYYMMDD
  std::string from;  ///< YYYY-MM-DD
  std::string to;    ///< the day after
};
DayPartition day_partition(std::int64_t ns);
/// The pose as a row of `COPY toolpose_poses FROM STDIN` (text format, its escapes), appended;
/// false (and nothing appended) for a pose without time, which is not stored.
bool append_copy_row(std::string& out, std::string_view run, const machine::Machine& m,
                     const machine::Pose& pose, const machine::LivePoseInfo& info);
/// The columns of that COPY, in order.
inline constexpr std::string_view kCopyColumns =
    "run, sequence, time, timestamp_ns, x, y, z, qw, qx, qy, qz, feed, valid, skew_ns, tool, "
    "joints";

/// A failure talking to the database: what() says what toolpose tried and what PostgreSQL said.
class PostgresError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// One connection, blocking calls: for the command line (and the live sink's own thread).
class PostgresWriter {
 public:
  /// Connects and brings the schema to kSchemaVersion. Throws PostgresError. The connect gives
  /// up after the string's connect_timeout (default 10 s) or when `stop` is set.
  explicit PostgresWriter(const PostgresTarget& target, const std::atomic<bool>* stop = nullptr);
  ~PostgresWriter();
  PostgresWriter(const PostgresWriter&) = delete;
  PostgresWriter& operator=(const PostgresWriter&) = delete;

  /// A new row of toolpose_runs; returns its uuid.
  std::string start_run(const std::string& machine, const std::string& version,
                        const std::string& label, const std::string& machine_document);
  /// Writes COPY rows (append_copy_row's) in one transaction, creating the day partitions
  /// `days_ns` fall in first. Throws PostgresError; nothing of the batch is then stored.
  void write(const std::string& rows, const std::vector<std::int64_t>& days_ns);
  /// The connection's socket (-1 when none): shut down from another thread, it ends a call that
  /// waits for a database that does not answer.
  int socket() const;
  /// False once the connection is broken.
  bool connected() const;

 private:
  void exec(const std::string& sql, const char* what);
  pg_conn* conn_ = nullptr;
  std::vector<std::string> partitions_;  // made already (this connection)
};

}  // namespace toolpose::service
