#include "toolpose/service/historian.hpp"

#include <poll.h>

#include <algorithm>
#include <chrono>
#include <ctime>
#include <stdexcept>

#include <libpq-fe.h>

#include "toolpose/can/frame.hpp"
#include "toolpose/can/time_format.hpp"

namespace toolpose::service {

PostgresTarget check_conninfo(const std::string& conninfo) {
  char* error = nullptr;
  PQconninfoOption* options = PQconninfoParse(conninfo.c_str(), &error);
  if (!options) {
    std::string why = error ? error : "out of memory";
    PQfreemem(error);
    while (!why.empty() && (why.back() == '\n' || why.back() == ' ')) why.pop_back();
    throw std::invalid_argument("--postgres: not a connection string: " + why);
  }
  PostgresTarget t;
  t.conninfo = conninfo;
  std::string host, port, dbname, user;
  bool password = false;
  for (PQconninfoOption* o = options; o->keyword; ++o) {
    if (!o->val) continue;
    const std::string_view key = o->keyword;
    if (key == "password") password = true;
    if (key == "host") host = o->val;
    if (key == "port") port = o->val;
    if (key == "dbname") dbname = o->val;
    if (key == "user") user = o->val;
  }
  PQconninfoFree(options);
  if (password) {
    throw std::invalid_argument(
        "--postgres: the connection string holds a password; keep it in a passfile (libpq's "
        "~/.pgpass, PGPASSFILE=FILE or passfile=FILE in the string, mode 0600) instead");
  }
  auto part = [&](const char* name, const std::string& v) {
    if (v.empty()) return;
    if (!t.shown.empty()) t.shown += ' ';
    t.shown += name;
    t.shown += '=';
    t.shown += v;
  };
  part("host", host);
  part("port", port);
  part("dbname", dbname);
  part("user", user);
  if (t.shown.empty()) t.shown = "(libpq's defaults)";
  return t;
}

std::string schema_sql() {
  // Partitioned by the pose's time, a partition a day: a unique key of a partitioned table must
  // hold the partition key, so the primary key is (run, sequence, time) — as unique as (run,
  // sequence), since a pose's time is fixed by it (docs/interface.md, "PostgreSQL").
  return R"sql(
CREATE TABLE IF NOT EXISTS toolpose_schema (version integer NOT NULL);
CREATE TABLE IF NOT EXISTS toolpose_runs (
  run uuid PRIMARY KEY,
  machine text NOT NULL,
  started timestamptz NOT NULL,
  version text NOT NULL,
  label text,
  machine_document jsonb);
CREATE INDEX IF NOT EXISTS toolpose_runs_machine ON toolpose_runs (machine, started);
CREATE TABLE IF NOT EXISTS toolpose_poses (
  run uuid NOT NULL REFERENCES toolpose_runs (run),
  sequence bigint NOT NULL,
  time timestamptz NOT NULL,
  timestamp_ns bigint NOT NULL,
  x double precision, y double precision, z double precision,
  qw double precision, qx double precision, qy double precision, qz double precision,
  feed double precision,
  valid boolean NOT NULL,
  skew_ns bigint,
  tool integer,
  joints jsonb NOT NULL,
  PRIMARY KEY (run, sequence, time)) PARTITION BY RANGE (time);
CREATE INDEX IF NOT EXISTS toolpose_poses_run_time ON toolpose_poses (run, time);
CREATE INDEX IF NOT EXISTS toolpose_poses_time ON toolpose_poses (time);
)sql";
}

DayPartition day_partition(std::int64_t ns) {
  const std::int64_t day = (ns >= 0 ? ns : ns - 86'400'000'000'000 + 1) / 86'400'000'000'000;
  auto date = [](std::int64_t d) {
    const std::time_t t = static_cast<std::time_t>(d * 86400);
    std::tm tm{};
    gmtime_r(&t, &tm);
    char buf[16];
    std::strftime(buf, sizeof buf, "%Y-%m-%d", &tm);
    return std::string(buf);
  };
  DayPartition p;
  p.from = date(day);
  p.to = date(day + 1);
  p.name = "toolpose_poses_" + p.from.substr(0, 4) + p.from.substr(5, 2) + p.from.substr(8, 2);
  return p;
}

namespace {

// COPY's text format escapes a backslash, a tab and line ends in a value. The one text value is
// JSON from append_string, which has none of the last three raw (it writes \t, \n, \r): only its
// backslashes are doubled.
void append_copy_json(std::string& out, std::string_view json) {
  for (char c : json) {
    if (c == '\\') out += '\\';
    out += c;
  }
}

void append_double(std::string& out, double v) {
  machine::append_number(out, v + 0.0);
}

}  // namespace

bool append_copy_row(std::string& out, std::string_view run, const machine::Machine& m,
                     const machine::Pose& pose, const machine::LivePoseInfo& info) {
  if (info.time_ns == can::kNoTimestamp) return false;
  out += run;
  out += '\t';
  out += std::to_string(info.sequence);
  out += '\t';
  out += can::iso_time(info.time_ns);
  out += '\t';
  out += std::to_string(info.time_ns);
  for (int k = 0; k < 3; ++k) {
    out += '\t';
    append_double(out, pose.T_reference_tool.p[k]);
  }
  for (double q :
       {pose.quaternion.w(), pose.quaternion.x(), pose.quaternion.y(), pose.quaternion.z()}) {
    out += '\t';
    append_double(out, q);
  }
  out += '\t';
  if (pose.velocity) {
    append_double(out, pose.velocity->feed_mm_min);
  } else {
    out += "\\N";
  }
  out += '\t';
  out += machine::live_pose_valid(m, pose, info) ? 't' : 'f';
  out += '\t';
  out += std::to_string(info.skew_ns);
  out += '\t';
  if (m.tools && info.tool_number >= 0) {
    out += std::to_string(info.tool_number);
  } else {
    out += "\\N";
  }
  out += '\t';
  std::string joints = "{";
  for (std::size_t i = 0; i < m.values.size(); ++i) {
    if (i) joints += ", ";
    machine::append_string(joints, m.values[i].name);
    joints += ": ";
    append_double(joints, pose.values[i]);
  }
  joints += '}';
  append_copy_json(out, joints);
  out += '\n';
  return true;
}

PostgresWriter::PostgresWriter(const PostgresTarget& target, const std::atomic<bool>* stop) {
  // The connection is made without blocking (PQconnectStart, PQconnectPoll in a poll loop), so
  // that a database host that drops packets holds no one: the attempt gives up after the
  // string's connect_timeout (default 10 s), or at once when `stop` is set (docs/interface.md,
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
    if (stop && stop->load()) {
      failure = "stopping";
      break;
    }
    if (std::chrono::steady_clock::now() > deadline) {
      failure = "no answer within " + std::to_string(timeout_s) + " s";
      break;
    }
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
  // One writer at a time creates the schema (an advisory lock, held for the transaction).
  exec("BEGIN; SELECT pg_advisory_xact_lock(7357001);" + schema_sql() +
           "INSERT INTO toolpose_schema (version) SELECT " + std::to_string(kSchemaVersion) +
           " WHERE NOT EXISTS (SELECT 1 FROM toolpose_schema); COMMIT;",
       "creating the schema");
  PGresult* r = PQexec(conn_, "SELECT max(version) FROM toolpose_schema");
  const int version =
      PQresultStatus(r) == PGRES_TUPLES_OK && PQntuples(r) == 1 && !PQgetisnull(r, 0, 0)
          ? std::atoi(PQgetvalue(r, 0, 0))
          : 0;
  PQclear(r);
  if (version > kSchemaVersion) {
    PQfinish(conn_);
    conn_ = nullptr;
    throw PostgresError("the database's toolpose schema is version " + std::to_string(version) +
                        ", newer than this toolpose's " + std::to_string(kSchemaVersion) +
                        ": upgrade toolpose");
  }
}

int PostgresWriter::socket() const {
  return conn_ ? PQsocket(conn_) : -1;
}

bool PostgresWriter::connected() const {
  return conn_ && PQstatus(conn_) == CONNECTION_OK;
}

PostgresWriter::~PostgresWriter() {
  if (conn_) PQfinish(conn_);
}

void PostgresWriter::exec(const std::string& sql, const char* what) {
  PGresult* r = PQexec(conn_, sql.c_str());
  const ExecStatusType s = PQresultStatus(r);
  if (s != PGRES_COMMAND_OK && s != PGRES_TUPLES_OK) {
    std::string why = PQerrorMessage(conn_);
    while (!why.empty() && (why.back() == '\n' || why.back() == ' ')) why.pop_back();
    PQclear(r);
    PQclear(PQexec(conn_, "ROLLBACK"));
    throw PostgresError(std::string("PostgreSQL: ") + what + ": " + why);
  }
  PQclear(r);
}

std::string PostgresWriter::start_run(const std::string& machine, const std::string& version,
                                      const std::string& label,
                                      const std::string& machine_document) {
  const char* params[4] = {machine.c_str(), version.c_str(), label.c_str(),
                           machine_document.c_str()};
  PGresult* r = PQexecParams(conn_,
                             "INSERT INTO toolpose_runs (run, machine, started, version, label, "
                             "machine_document) VALUES (gen_random_uuid(), $1, now(), $2, $3, "
                             "$4::jsonb) RETURNING run",
                             4, nullptr, params, nullptr, nullptr, 0);
  if (PQresultStatus(r) != PGRES_TUPLES_OK || PQntuples(r) != 1) {
    const std::string why = PQerrorMessage(conn_);
    PQclear(r);
    throw PostgresError("PostgreSQL: adding the run: " + why);
  }
  std::string run = PQgetvalue(r, 0, 0);
  PQclear(r);
  return run;
}

void PostgresWriter::write(const std::string& rows, const std::vector<std::int64_t>& days_ns) {
  for (std::int64_t ns : days_ns) {
    const DayPartition p = day_partition(ns);
    if (std::find(partitions_.begin(), partitions_.end(), p.name) != partitions_.end()) continue;
    exec("CREATE TABLE IF NOT EXISTS " + p.name +
             " PARTITION OF toolpose_poses FOR VALUES FROM ('" + p.from + "') TO ('" + p.to + "')",
         ("creating partition " + p.name).c_str());
    partitions_.push_back(p.name);
  }
  exec("BEGIN", "starting a batch");
  PGresult* copy =
      PQexec(conn_, ("COPY toolpose_poses (" + std::string(kCopyColumns) + ") FROM STDIN").c_str());
  const bool copying = PQresultStatus(copy) == PGRES_COPY_IN;
  PQclear(copy);
  if (!copying) {
    const std::string why = PQerrorMessage(conn_);
    PQclear(PQexec(conn_, "ROLLBACK"));
    throw PostgresError("PostgreSQL: starting COPY: " + why);
  }
  // In pieces of at most 1 MiB: libpq takes any size, the server's messages are capped at 1 GB.
  for (std::size_t at = 0; at < rows.size();) {
    const std::size_t n = std::min<std::size_t>(rows.size() - at, 1 << 20);
    if (PQputCopyData(conn_, rows.data() + at, static_cast<int>(n)) != 1) {
      throw PostgresError(std::string("PostgreSQL: COPY: ") + PQerrorMessage(conn_));
    }
    at += n;
  }
  if (PQputCopyEnd(conn_, nullptr) != 1) {
    throw PostgresError(std::string("PostgreSQL: COPY: ") + PQerrorMessage(conn_));
  }
  PGresult* r = PQgetResult(conn_);
  const bool ok = PQresultStatus(r) == PGRES_COMMAND_OK;
  const std::string why = ok ? "" : PQerrorMessage(conn_);
  PQclear(r);
  while ((r = PQgetResult(conn_)) != nullptr) PQclear(r);
  if (!ok) {
    PQclear(PQexec(conn_, "ROLLBACK"));
    throw PostgresError("PostgreSQL: COPY: " + why);
  }
  exec("COMMIT", "committing a batch");
}

}  // namespace toolpose::service
