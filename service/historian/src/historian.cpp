#include "toolpose/service/historian.hpp"

#include <algorithm>
#include <array>
#include <bit>
#include <ctime>
#include <random>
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
  // Partitioned by the pose's time, a partition a day. A unique key of a partitioned table must
  // hold the partition key, so the primary key is (run, time, sequence): as unique as (run,
  // sequence), since a pose's time is fixed by it, and the index that "the poses of run R between
  // T1 and T2" reads. A BRIN index on time serves "the last hour": poses arrive in time order,
  // and it costs almost nothing to keep. Its new page ranges match every query until they are
  // summarized: autovacuum does that (autosummarize), and the writers summarize what they wrote
  // (summarize()) (docs/interface.md, "PostgreSQL").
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
CREATE INDEX IF NOT EXISTS toolpose_runs_label ON toolpose_runs (label);
CREATE TABLE IF NOT EXISTS toolpose_poses (
  run uuid NOT NULL,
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
  PRIMARY KEY (run, time, sequence)) PARTITION BY RANGE (time);
CREATE INDEX IF NOT EXISTS toolpose_poses_time ON toolpose_poses USING brin (time)
  WITH (autosummarize = on);
)sql";
}

std::span<const Migration> migrations() {
  // Version 1 (toolpose 0.3's first historian) had a foreign key from the poses to their run,
  // the primary key (run, sequence, time) and B-tree indexes on (run, time) and time. Version 2
  // writes twice as fast: no foreign key (toolpose adds the run before its poses), and one
  // B-tree instead of three (docs/performance.md, "replay --postgres").
  static constexpr Migration kMigrations[] = {
      {1, "no foreign key; primary key (run, time, sequence); BRIN on time",
       R"sql(
ALTER TABLE toolpose_poses DROP CONSTRAINT IF EXISTS toolpose_poses_run_fkey;
ALTER TABLE toolpose_poses DROP CONSTRAINT toolpose_poses_pkey;
ALTER TABLE toolpose_poses ADD PRIMARY KEY (run, time, sequence);
DROP INDEX IF EXISTS toolpose_poses_run_time;
DROP INDEX IF EXISTS toolpose_poses_time;
CREATE INDEX toolpose_poses_time ON toolpose_poses USING brin (time) WITH (autosummarize = on);
CREATE INDEX IF NOT EXISTS toolpose_runs_label ON toolpose_runs (label);
)sql"},
  };
  return kMigrations;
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

bool partition_expired(std::string_view name, std::int64_t now_ns, int days) {
  constexpr std::string_view prefix = "toolpose_poses_";
  if (name.size() != prefix.size() + 8 || name.substr(0, prefix.size()) != prefix) return false;
  std::tm tm{};
  int ymd = 0;
  for (char c : name.substr(prefix.size())) {
    if (c < '0' || c > '9') return false;
    ymd = ymd * 10 + (c - '0');
  }
  tm.tm_year = ymd / 10000 - 1900;
  tm.tm_mon = ymd / 100 % 100 - 1;
  tm.tm_mday = ymd % 100;
  const std::int64_t start_ns = static_cast<std::int64_t>(timegm(&tm)) * 1'000'000'000;
  return start_ns + kDayNs <= now_ns - days * kDayNs;
}

std::string new_run_id() {
  std::random_device random;
  std::array<std::uint8_t, 16> b{};
  for (std::size_t i = 0; i < b.size(); i += 4) {
    const std::uint32_t v = random();
    for (std::size_t k = 0; k < 4; ++k) b[i + k] = static_cast<std::uint8_t>(v >> (8 * k));
  }
  b[6] = static_cast<std::uint8_t>((b[6] & 0x0F) | 0x40);  // version 4
  b[8] = static_cast<std::uint8_t>((b[8] & 0x3F) | 0x80);  // RFC 4122 variant
  static constexpr char hex[] = "0123456789abcdef";
  std::string out;
  for (std::size_t i = 0; i < b.size(); ++i) {
    if (i == 4 || i == 6 || i == 8 || i == 10) out += '-';
    out += hex[b[i] >> 4];
    out += hex[b[i] & 15];
  }
  return out;
}

namespace {

void put_be(std::string& out, std::uint64_t v, int bytes) {
  for (int k = bytes - 1; k >= 0; --k) out += static_cast<char>((v >> (8 * k)) & 0xFF);
}

// A field: its length (int32) and its bytes, big-endian.
void field_i64(std::string& out, std::int64_t v) {
  put_be(out, 8, 4);
  put_be(out, static_cast<std::uint64_t>(v), 8);
}

void field_f64(std::string& out, double v) {
  put_be(out, 8, 4);
  put_be(out, std::bit_cast<std::uint64_t>(v + 0.0), 8);  // + 0.0: no negative zero
}

void field_null(std::string& out) {
  put_be(out, 0xFFFFFFFFu, 4);  // length -1
}

int hex_value(char c) {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  return -1;
}

// PostgreSQL's timestamptz: microseconds since 2000-01-01 UTC. Nanoseconds are cut off, as in
// every toolpose time (time_format.hpp).
constexpr std::int64_t kPostgresEpochUs = 946'684'800'000'000;

}  // namespace

std::string copy_run_field(std::string_view run) {
  std::string out;
  put_be(out, 16, 4);
  int half = -1;
  for (char c : run) {
    const int v = hex_value(c);
    if (v < 0) continue;  // the dashes
    if (half < 0) {
      half = v;
    } else {
      out += static_cast<char>(half << 4 | v);
      half = -1;
    }
  }
  if (out.size() != 20) throw std::invalid_argument("not a UUID: " + std::string(run));
  return out;
}

bool append_copy_row(std::string& out, std::string_view run_field, const machine::Machine& m,
                     const machine::Pose& pose, const machine::LivePoseInfo& info) {
  if (info.time_ns == can::kNoTimestamp) return false;
  put_be(out, 16, 2);  // the number of fields
  out += run_field;
  field_i64(out, static_cast<std::int64_t>(info.sequence));
  const std::int64_t us =
      (info.time_ns >= 0 ? info.time_ns : info.time_ns - 999) / 1000 - kPostgresEpochUs;
  field_i64(out, us);
  field_i64(out, info.time_ns);
  for (int k = 0; k < 3; ++k) field_f64(out, pose.T_reference_tool.p[k]);
  for (double q :
       {pose.quaternion.w(), pose.quaternion.x(), pose.quaternion.y(), pose.quaternion.z()}) {
    field_f64(out, q);
  }
  if (pose.velocity) {
    field_f64(out, pose.velocity->feed_mm_min);
  } else {
    field_null(out);
  }
  put_be(out, 1, 4);
  out += machine::live_pose_valid(m, pose, info) ? '\1' : '\0';
  field_i64(out, info.skew_ns);
  if (m.tools && info.tool_number >= 0) {
    put_be(out, 4, 4);
    put_be(out, static_cast<std::uint32_t>(info.tool_number), 4);
  } else {
    field_null(out);
  }
  // jsonb: a version byte (1), then the JSON text. Its length is written once it is known.
  const std::size_t length_at = out.size();
  out.append(4, '\0');
  out += '\1';
  out += '{';
  for (std::size_t i = 0; i < m.values.size(); ++i) {
    if (i) out += ", ";
    machine::append_string(out, m.values[i].name);
    out += ": ";
    machine::append_number(out, pose.values[i] + 0.0);
  }
  out += '}';
  const auto length = static_cast<std::uint32_t>(out.size() - length_at - 4);
  for (int k = 0; k < 4; ++k) {
    out[length_at + k] = static_cast<char>((length >> (8 * (3 - k))) & 0xFF);
  }
  return true;
}

}  // namespace toolpose::service
