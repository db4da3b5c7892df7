// PostgresWriter (historian.hpp): one connection on libpq's C API in non-blocking mode, every
// call a send and a poll loop that a cancel flag or 30 s of silence ends (docs/architecture.md,
// "PostgreSQL").
#include <poll.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstring>

#include <libpq-fe.h>

#include "toolpose/service/historian.hpp"

namespace toolpose::service {

PostgresFault classify_sqlstate(std::string_view sqlstate) {
  const std::string_view cls = sqlstate.substr(0, 2);
  return cls == "22" || cls == "23" ? PostgresFault::data : PostgresFault::transient;
}

PostgresWriter::PostgresWriter(const PostgresTarget& target, const std::atomic<bool>* cancel,
                               Tick tick)
    : cancel_(cancel), tick_(std::move(tick)) {
  connect(target);
  // Whatever fails after the connect (a schema the role may not create, a lock that times out)
  // must not leave the connection, its socket and its server backend behind: a constructor that
  // throws runs no destructor.
  try {
    prepare_schema();
  } catch (...) {
    PQfinish(conn_);
    conn_ = nullptr;
    throw;
  }
}

void PostgresWriter::connect(const PostgresTarget& target) {
  // The connection is made without blocking (PQconnectStart, PQconnectPoll in a poll loop), so
  // that a database host that drops packets holds no one: the attempt gives up after the
  // string's connect_timeout (default 10 s), or at once when `cancel` is set (docs/interface.md,
  // "Limits").
  int timeout_s = 10;
  if (PQconninfoOption* options = PQconninfoParse(target.conninfo.c_str(), nullptr)) {
    for (PQconninfoOption* o = options; o->keyword; ++o) {
      if (std::string_view(o->keyword) == "connect_timeout" && o->val && std::atoi(o->val) > 0) {
        timeout_s = std::max(2, std::atoi(o->val));
      }
    }
    PQconninfoFree(options);
  }
  const char* keywords[] = {"dbname", nullptr};
  const char* values[] = {target.conninfo.c_str(), nullptr};
  conn_ = PQconnectStartParams(keywords, values, 1);  // 1: dbname is the whole connection string
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(timeout_s);
  PostgresPollingStatusType polling = PGRES_POLLING_WRITING;
  std::string failure;
  while (conn_ && PQstatus(conn_) != CONNECTION_BAD && polling != PGRES_POLLING_OK &&
         polling != PGRES_POLLING_FAILED) {
    pollfd fd{PQsocket(conn_),
              static_cast<short>(polling == PGRES_POLLING_READING ? POLLIN : POLLOUT), 0};
    const int ready = poll(&fd, 1, 200);
    if (cancel_ && cancel_->load()) {
      failure = "stopping";
      break;
    }
    if (std::chrono::steady_clock::now() > deadline) {
      failure = "no answer within " + std::to_string(timeout_s) + " s";
      break;
    }
    if (tick_) tick_();
    if (ready > 0) polling = PQconnectPoll(conn_);
  }
  if (!failure.empty()) {
    PQfinish(conn_);
    conn_ = nullptr;
    throw PostgresError("cannot connect to PostgreSQL (" + target.shown + "): " + failure);
  }
  if (PQstatus(conn_) != CONNECTION_OK) {
    std::string why = PQerrorMessage(conn_);
    while (!why.empty() && (why.back() == '\n' || why.back() == ' ')) why.pop_back();
    PQfinish(conn_);
    conn_ = nullptr;
    throw PostgresError("cannot connect to PostgreSQL (" + target.shown + "): " + why);
  }
  // "already exists, skipping" and the like are not for the user's terminal.
  PQsetNoticeProcessor(
      conn_, [](void*, const char*) {}, nullptr);
  PQsetnonblocking(conn_, 1);
}

void PostgresWriter::prepare_schema() {
  // A lock another session holds (the schema's, a partition's, a table's) is waited for at most
  // kLockTimeout, then the statement fails with 55P03 and the rows are kept (docs/interface.md,
  // "Running unattended"): no wait without a bound while poses pile up.
  exec("SET lock_timeout = '" + std::to_string(kLockTimeoutSeconds) + "s'", "setting lock_timeout");
  // One writer at a time looks at the schema and creates or migrates it: an advisory lock,
  // held for the transaction.
  exec("BEGIN; SELECT pg_advisory_xact_lock(7357001)", "locking the schema");
  int version = 0;
  if (query_value("SELECT to_regclass('toolpose_schema') IS NOT NULL", "reading the schema") ==
      "t") {
    const std::string v =
        query_value("SELECT max(version) FROM toolpose_schema", "reading the schema version");
    version = v.empty() ? 0 : std::atoi(v.c_str());
  }
  if (version > kSchemaVersion) {
    exec("ROLLBACK", "ending the schema check");
    throw PostgresError("the database's toolpose schema is version " + std::to_string(version) +
                        ", newer than this toolpose's " + std::to_string(kSchemaVersion) +
                        ": upgrade toolpose");
  }
  if (version == 0) {
    exec(schema_sql() + "INSERT INTO toolpose_schema (version) VALUES (" +
             std::to_string(kSchemaVersion) + ")",
         "creating the schema");
  } else if (version < kSchemaVersion) {
    for (const Migration& m : migrations()) {
      if (m.from < version) continue;
      exec(std::string(m.sql), ("migrating the schema from version " + std::to_string(m.from) +
                                " (" + std::string(m.what) + ")")
                                   .c_str());
    }
    exec("UPDATE toolpose_schema SET version = " + std::to_string(kSchemaVersion),
         "recording the schema version");
    migrated_from_ = version;
  }
  exec("COMMIT", "committing the schema");
  schema_ready_ = true;
}

PostgresWriter::~PostgresWriter() {
  if (conn_) PQfinish(conn_);
}

bool PostgresWriter::connected() const {
  return conn_ && !broken_ && PQstatus(conn_) == CONNECTION_OK;
}

void PostgresWriter::lost(const char* what, const std::string& why) {
  broken_ = true;
  std::string text = why;
  while (!text.empty() && (text.back() == '\n' || text.back() == ' ')) text.pop_back();
  throw PostgresError(std::string("PostgreSQL: ") + what + ": " + text);
}

// Waits for the socket (poll, 200 ms at a time): gives up when cancelled or when the server
// has not answered for kCallTimeout (after the schema is ready: a migration may take long),
// ticks meanwhile.
void PostgresWriter::wait(short events, const char* what) {
  constexpr auto kCallTimeout = std::chrono::seconds(30);
  const auto since = std::chrono::steady_clock::now();
  for (;;) {
    pollfd fd{PQsocket(conn_), events, 0};
    const int ready = poll(&fd, 1, 200);
    if (cancel_ && cancel_->load()) lost(what, "given up: stopping");
    if (tick_) tick_();
    if (ready > 0) return;
    if (ready < 0 && errno != EINTR) lost(what, std::strerror(errno));
    if (schema_ready_ && std::chrono::steady_clock::now() - since > kCallTimeout) {
      lost(what, "no answer within 30 s");
    }
  }
}

// Everything queued goes out; answers that arrive meanwhile are read (libpq's non-blocking
// rule: a full send buffer may wait for the server to be read).
void PostgresWriter::flush(const char* what) {
  for (;;) {
    const int r = PQflush(conn_);
    if (r == 0) return;
    if (r < 0) lost(what, PQerrorMessage(conn_));
    wait(POLLOUT | POLLIN, what);
    if (!PQconsumeInput(conn_)) lost(what, PQerrorMessage(conn_));
  }
}

pg_result* PostgresWriter::next_result(const char* what) {
  flush(what);
  while (PQisBusy(conn_)) {
    wait(POLLIN, what);
    if (!PQconsumeInput(conn_)) lost(what, PQerrorMessage(conn_));
  }
  return PQgetResult(conn_);
}

void PostgresWriter::send(const std::string& sql, const char* what) {
  if (!connected()) lost(what, "no connection");
  if (!PQsendQuery(conn_, sql.c_str())) lost(what, PQerrorMessage(conn_));
}

// The results of what was sent: the rows the last command touched, or PostgresError with the
// first error (the transaction rolled back). `keep` takes the first result, when asked.
std::uint64_t PostgresWriter::finish(const char* what, pg_result** keep) {
  std::string error;
  std::string sqlstate;
  std::uint64_t rows = 0;
  while (pg_result* r = next_result(what)) {
    const ExecStatusType s = PQresultStatus(r);
    if (s == PGRES_COMMAND_OK || s == PGRES_TUPLES_OK) {
      rows = std::strtoull(PQcmdTuples(r), nullptr, 10);
    } else if (error.empty()) {
      error = PQresultErrorMessage(r);
      if (const char* state = PQresultErrorField(r, PG_DIAG_SQLSTATE)) sqlstate = state;
    }
    if (keep && !*keep && error.empty()) {
      *keep = r;
    } else {
      PQclear(r);
    }
  }
  if (PQstatus(conn_) != CONNECTION_OK) lost(what, error.empty() ? PQerrorMessage(conn_) : error);
  if (!error.empty()) {
    if (keep && *keep) PQclear(*keep);
    if (PQtransactionStatus(conn_) == PQTRANS_INERROR) {
      send("ROLLBACK", "rolling back");
      finish("rolling back");
    }
    while (!error.empty() && (error.back() == '\n' || error.back() == ' ')) error.pop_back();
    throw PostgresError(std::string("PostgreSQL: ") + what + ": " + error, sqlstate);
  }
  return rows;
}

void PostgresWriter::exec(const std::string& sql, const char* what) {
  send(sql, what);
  finish(what);
}

std::string PostgresWriter::query_value(const std::string& sql, const char* what) {
  send(sql, what);
  pg_result* r = nullptr;
  finish(what, &r);
  std::string value;
  if (r && PQntuples(r) > 0 && !PQgetisnull(r, 0, 0)) value = PQgetvalue(r, 0, 0);
  PQclear(r);
  return value;
}

void PostgresWriter::add_run(const RunRow& run) {
  const char* params[6] = {run.run.c_str(),     run.machine.c_str(), run.started.c_str(),
                           run.version.c_str(), run.label.c_str(),   run.machine_document.c_str()};
  if (!connected()) lost("adding the run", "no connection");
  if (!PQsendQueryParams(conn_,
                         "INSERT INTO toolpose_runs (run, machine, started, version, label, "
                         "machine_document) VALUES ($1::uuid, $2, $3::timestamptz, $4, $5, "
                         "$6::jsonb) ON CONFLICT (run) DO NOTHING",
                         6, nullptr, params, nullptr, nullptr, 0)) {
    lost("adding the run", PQerrorMessage(conn_));
  }
  finish("adding the run");
}

void PostgresWriter::make_partitions(std::span<const std::int64_t> days_ns) {
  std::string sql;
  for (std::int64_t ns : days_ns) {
    const DayPartition p = day_partition(ns);
    if (std::find(partitions_.begin(), partitions_.end(), p.name) != partitions_.end()) continue;
    sql += "CREATE TABLE IF NOT EXISTS " + p.name +
           " PARTITION OF toolpose_poses FOR VALUES FROM ('" + p.from + "') TO ('" + p.to + "');";
    partitions_.push_back(p.name);
  }
  if (sql.empty()) return;
  // Two writers making the same day would race in the catalog: the schema's lock orders them.
  exec("BEGIN; SELECT pg_advisory_xact_lock(7357001);" + sql + "COMMIT", "creating partitions");
}

void PostgresWriter::summarize(std::span<const std::int64_t> days_ns) {
  std::string sql;
  for (std::int64_t ns : days_ns) {
    if (!sql.empty()) sql += " UNION ALL ";
    sql +=
        "SELECT brin_summarize_new_values(i.indexrelid) FROM pg_index i JOIN pg_class c ON "
        "c.oid = i.indexrelid JOIN pg_am a ON a.oid = c.relam WHERE a.amname = 'brin' AND "
        "i.indrelid = to_regclass('" +
        day_partition(ns).name + "')";
  }
  if (!sql.empty()) exec(sql, "summarizing the time index");
}

std::vector<std::string> PostgresWriter::drop_expired(std::int64_t now_ns, int days) {
  send(
      "SELECT c.relname FROM pg_inherits i JOIN pg_class c ON c.oid = i.inhrelid "
      "WHERE i.inhparent = 'toolpose_poses'::regclass ORDER BY 1",
      "listing partitions");
  pg_result* r = nullptr;
  finish("listing partitions", &r);
  std::vector<std::string> expired;
  for (int i = 0; r && i < PQntuples(r); ++i) {
    const std::string name = PQgetvalue(r, i, 0);
    if (partition_expired(name, now_ns, days)) expired.push_back(name);
  }
  PQclear(r);
  if (expired.empty()) return expired;
  std::string sql = "BEGIN; SELECT pg_advisory_xact_lock(7357001);";
  for (const std::string& name : expired) {
    sql += "DROP TABLE IF EXISTS " + name + ";";
    std::erase(partitions_, name);
  }
  exec(sql + "COMMIT", "dropping expired partitions");
  return expired;
}

void PostgresWriter::copy_start(const std::string& sql, const char* what) {
  send(sql, what);
  pg_result* r = next_result(what);
  const bool copying = r && PQresultStatus(r) == PGRES_COPY_IN;
  const std::string error = r ? PQresultErrorMessage(r) : "no answer";
  const char* state = r ? PQresultErrorField(r, PG_DIAG_SQLSTATE) : nullptr;
  const std::string sqlstate = state ? state : "";
  PQclear(r);
  if (!copying) {
    while ((r = next_result(what)) != nullptr) PQclear(r);
    if (PQstatus(conn_) != CONNECTION_OK) lost(what, error);
    exec("ROLLBACK", "rolling back");
    throw PostgresError(std::string("PostgreSQL: ") + what + ": " + error, sqlstate);
  }
  copy_put(kCopyHeader);
}

void PostgresWriter::copy_put(std::string_view rows) {
  // In pieces of at most 1 MiB (the server's messages are capped at 1 GB), each sent before the
  // next is queued: the socket's pace is the writer's.
  for (std::size_t at = 0; at < rows.size();) {
    const std::size_t n = std::min<std::size_t>(rows.size() - at, 1 << 20);
    int r;
    while ((r = PQputCopyData(conn_, rows.data() + at, static_cast<int>(n))) == 0) {
      flush("COPY");
    }
    if (r < 0) lost("COPY", PQerrorMessage(conn_));
    flush("COPY");
    at += n;
  }
}

std::uint64_t PostgresWriter::copy_end(const char* what) {
  copy_put(std::string_view("\xFF\xFF", 2));  // binary COPY's trailer: a field count of -1
  int r;
  while ((r = PQputCopyEnd(conn_, nullptr)) == 0) flush(what);
  if (r < 0) lost(what, PQerrorMessage(conn_));
  return finish(what);
}

void PostgresWriter::copy_begin(std::span<const std::int64_t> days_ns) {
  make_partitions(days_ns);
  exec("BEGIN", "starting a batch");
  copy_start("COPY toolpose_poses (" + std::string(kCopyColumns) + ") FROM STDIN (FORMAT binary)",
             "starting COPY");
}

std::uint64_t PostgresWriter::copy_commit() {
  const std::uint64_t n = copy_end("COPY");
  exec("COMMIT", "committing a batch");
  return n;
}

std::uint64_t PostgresWriter::write(std::string_view rows, std::span<const std::int64_t> days_ns,
                                    bool again) {
  if (!again) {
    copy_begin(days_ns);
    copy_put(rows);
    return copy_commit();
  }
  // A batch that may be stored in part already: COPY into a temporary table, then the rows
  // whose key is not there yet.
  make_partitions(days_ns);
  exec(
      "BEGIN; CREATE TEMP TABLE IF NOT EXISTS toolpose_staging (LIKE toolpose_poses) "
      "ON COMMIT DELETE ROWS",
      "starting a spooled batch");
  copy_start("COPY toolpose_staging (" + std::string(kCopyColumns) + ") FROM STDIN (FORMAT binary)",
             "starting COPY");
  copy_put(rows);
  copy_end("COPY");
  send("INSERT INTO toolpose_poses (" + std::string(kCopyColumns) + ") SELECT " +
           std::string(kCopyColumns) + " FROM toolpose_staging ON CONFLICT DO NOTHING",
       "storing a spooled batch");
  const std::uint64_t n = finish("storing a spooled batch");
  exec("COMMIT", "committing a batch");
  return n;
}

}  // namespace toolpose::service
