// The PostgreSQL historian's pure parts (docs/interface.md, "PostgreSQL"): connection strings,
// day partitions and retention, run ids, a pose as a binary COPY tuple (decoded here field by
// field, by PostgreSQL's documented layout), and the spool: records, torn tails, the bound, the
// order, the lock. The service test runs all of it against a real PostgreSQL 15.
#include "toolpose/service/historian.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <bit>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <set>

#include <gtest/gtest.h>

#include "toolpose/can/frame.hpp"
#include "toolpose/machine/axis_decoder.hpp"
#include "toolpose/machine/machine_file.hpp"
#include "toolpose/service/spool.hpp"

namespace toolpose::service {
namespace {

constexpr std::int64_t kSecond = 1'000'000'000;
constexpr std::int64_t k20251206 = 1765065600LL * kSecond - kDayNs;  // 2025-12-06T00:00:00Z

TEST(Conninfo, APasswordIsRefusedInEitherForm) {
  for (const char* s : {"host=db password=hunter2", "postgresql://u:hunter2@db/x"}) {
    try {
      check_conninfo(s);
      FAIL() << s;
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find("holds a password; keep it in a passfile"),
                std::string::npos);
      EXPECT_EQ(std::string(e.what()).find("hunter2"), std::string::npos);
    }
  }
}

TEST(Conninfo, OnlyHostPortDatabaseAndUserAreShown) {
  EXPECT_EQ(check_conninfo("host=db port=5433 dbname=shop user=tp sslmode=verify-full "
                           "application_name=x sslkey=/k")
                .shown,
            "host=db port=5433 dbname=shop user=tp");
  EXPECT_EQ(check_conninfo("postgresql://tp@db:5433/shop?sslmode=require").shown,
            "host=db port=5433 dbname=shop user=tp");
  EXPECT_EQ(check_conninfo("").shown, "(libpq's defaults)");
  EXPECT_THROW(check_conninfo("host=x port"), std::invalid_argument);
  EXPECT_THROW(check_conninfo("nosuchkey=1"), std::invalid_argument);
}

TEST(Partitions, ADayIsUtcMidnightToMidnight) {
  const DayPartition p = day_partition(k20251206 + kDayNs - 1);
  EXPECT_EQ(p.name, "toolpose_poses_20251206");
  EXPECT_EQ(p.from, "2025-12-06");
  EXPECT_EQ(p.to, "2025-12-07");
  EXPECT_EQ(day_partition(k20251206 + kDayNs).name, "toolpose_poses_20251207");
  EXPECT_EQ(day_partition(-1).name, "toolpose_poses_19691231");
}

TEST(Partitions, RetentionDropsADayOnceAllOfItIsOlderThanTheBound) {
  const std::string day = "toolpose_poses_20251206";
  // Its day ends at 2025-12-07T00:00Z: with 1 day kept, it goes at 2025-12-08T00:00Z.
  EXPECT_FALSE(partition_expired(day, k20251206 + 2 * kDayNs - 1, 1));
  EXPECT_TRUE(partition_expired(day, k20251206 + 2 * kDayNs, 1));
  EXPECT_FALSE(partition_expired(day, k20251206 + 31 * kDayNs - 1, 30));
  EXPECT_TRUE(partition_expired(day, k20251206 + 31 * kDayNs, 30));
  // What is not a day partition's name is never dropped.
  for (const char* other : {"toolpose_poses", "toolpose_poses_2025120", "toolpose_poses_2025120x",
                            "toolpose_runs_20251206", "toolpose_poses_202512061"}) {
    EXPECT_FALSE(partition_expired(other, k20251206 + 1000 * kDayNs, 1)) << other;
  }
}

TEST(RunId, RandomVersion4Uuids) {
  std::set<std::string> seen;
  for (int i = 0; i < 1000; ++i) {
    const std::string id = new_run_id();
    ASSERT_EQ(id.size(), 36u);
    EXPECT_EQ(id[8], '-');
    EXPECT_EQ(id[14], '4');
    EXPECT_NE(std::string("89ab").find(id[19]), std::string::npos) << id;
    seen.insert(id);
  }
  EXPECT_EQ(seen.size(), 1000u);
  const std::string field = copy_run_field("0123abcd-4567-89ef-0123-456789abcdef");
  ASSERT_EQ(field.size(), 20u);
  EXPECT_EQ(field.substr(0, 4), std::string("\0\0\0\x10", 4));
  EXPECT_EQ(static_cast<unsigned char>(field[4]), 0x01);
  EXPECT_EQ(static_cast<unsigned char>(field[19]), 0xef);
  EXPECT_THROW(copy_run_field("not-a-uuid"), std::invalid_argument);
}

// A binary COPY tuple read back: its fields, null as nullopt.
std::vector<std::optional<std::string>> fields_of(std::string_view b, std::size_t& at) {
  auto be = [&](int n) {
    std::uint64_t v = 0;
    for (int k = 0; k < n; ++k) v = v << 8 | static_cast<unsigned char>(b[at++]);
    return v;
  };
  std::vector<std::optional<std::string>> out;
  const auto count = be(2);
  for (std::uint64_t i = 0; i < count; ++i) {
    const auto length = static_cast<std::int32_t>(be(4));
    if (length < 0) {
      out.push_back(std::nullopt);
      continue;
    }
    out.emplace_back(std::string(b.substr(at, static_cast<std::size_t>(length))));
    at += static_cast<std::size_t>(length);
  }
  return out;
}

std::uint64_t be_of(const std::string& s) {
  std::uint64_t v = 0;
  for (unsigned char c : s) v = v << 8 | c;
  return v;
}

TEST(CopyRow, EveryColumnInPostgresBinaryLayout) {
  const machine::MachineSetup setup =
      machine::load_setup(TOOLPOSE_SOURCE_DIR "/examples/machines/mill-turn-5axis.json");
  const machine::Machine& m = *setup.machine;
  machine::PoseSolver solver(m);
  machine::Pose pose;
  std::vector<double> values(m.values.size(), 0.0);
  for (std::size_t i = 0; i < values.size(); ++i) values[i] = 0.1 * static_cast<double>(i + 1);
  solver.solve(values, kinematics::EulerOrder::ZYX, pose);
  pose.velocity = machine::PoseVelocity{};
  pose.velocity->feed_mm_min = 1234.5;
  machine::LivePoseInfo info;
  info.sequence = 42;
  info.time_ns = k20251206 + 5 * kSecond + 123'456'789;  // ...:05.123456789
  info.skew_ns = -7;
  info.tool_number = 3;
  info.samples.resize(m.values.size());
  const std::string run = copy_run_field(new_run_id());
  std::string out = "prefix";
  ASSERT_TRUE(append_copy_row(out, run, m, pose, info));
  std::size_t at = 6;
  const auto f = fields_of(out, at);
  EXPECT_EQ(at, out.size());
  ASSERT_EQ(f.size(), 16u);  // kCopyColumns
  EXPECT_EQ(*f[0], run.substr(4));
  EXPECT_EQ(be_of(*f[1]), 42u);
  // timestamptz: microseconds since 2000-01-01, the nanoseconds cut off.
  EXPECT_EQ(static_cast<std::int64_t>(be_of(*f[2])), (info.time_ns / 1000) - 946'684'800'000'000);
  EXPECT_EQ(static_cast<std::int64_t>(be_of(*f[3])), info.time_ns);
  for (int k = 0; k < 3; ++k) {
    EXPECT_EQ(std::bit_cast<double>(be_of(*f[4 + k])), pose.T_reference_tool.p[k] + 0.0);
  }
  EXPECT_EQ(std::bit_cast<double>(be_of(*f[7])), pose.quaternion.w());
  EXPECT_EQ(std::bit_cast<double>(be_of(*f[11])), 1234.5);
  EXPECT_EQ(*f[12], std::string(1, machine::live_pose_valid(m, pose, info) ? '\1' : '\0'));
  EXPECT_EQ(static_cast<std::int64_t>(be_of(*f[13])), -7);
  EXPECT_EQ(be_of(*f[14]), 3u);
  // jsonb: version 1, then the joints as JSON.
  ASSERT_FALSE(f[15]->empty());
  EXPECT_EQ((*f[15])[0], '\1');
  EXPECT_EQ(f[15]->substr(1, 2), "{\"");
  EXPECT_NE(f[15]->find("\"X\": 0."), std::string::npos);
  // Without a velocity or tools, feed and tool are null; without a time, no row at all.
  pose.velocity.reset();
  const machine::MachineSetup xyc = machine::load_setup("");
  machine::PoseSolver solver2(*xyc.machine);
  machine::Pose pose2;
  solver2.solve(std::vector<double>(xyc.machine->values.size(), 1.0), kinematics::EulerOrder::ZYX,
                pose2);
  info.samples.resize(xyc.machine->values.size());
  std::string row;
  ASSERT_TRUE(append_copy_row(row, run, *xyc.machine, pose2, info));
  at = 0;
  const auto g = fields_of(row, at);
  EXPECT_FALSE(g[11].has_value());
  EXPECT_FALSE(g[14].has_value());
  EXPECT_EQ(g[15]->substr(1), "{\"C\": 1.0, \"X\": 1.0, \"Y\": 1.0}");
  info.time_ns = can::kNoTimestamp;
  row.clear();
  EXPECT_FALSE(append_copy_row(row, run, *xyc.machine, pose2, info));
  EXPECT_TRUE(row.empty());
}

TEST(Schema, MigrationsRunFromEveryOlderVersionToThisOne) {
  int next = 1;
  for (const Migration& m : migrations()) {
    EXPECT_EQ(m.from, next);
    EXPECT_FALSE(m.sql.empty());
    ++next;
  }
  EXPECT_EQ(next, kSchemaVersion);
  EXPECT_NE(schema_sql().find("PRIMARY KEY (run, time, sequence)"), std::string::npos);
}

// ---- the spool ----

RunRow run_row() {
  RunRow r;
  r.run = new_run_id();
  r.machine = "mill-turn-xyc";
  r.started = "2026-12-17T10:00:00.000000Z";
  r.version = "toolpose test";
  r.label = "toolposed";
  r.machine_document = R"({"name": "mill-turn-xyc"})";
  return r;
}

SpoolBatch batch(std::uint64_t poses, char fill, std::size_t bytes = 1000) {
  SpoolBatch b;
  b.rows = std::string(bytes, fill);
  b.days = {k20251206, k20251206 + kDayNs};
  b.poses = poses;
  b.last_ns = k20251206 + kDayNs + static_cast<std::int64_t>(poses);
  return b;
}

class SpoolTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::filesystem::temp_directory_path() /
           ("toolpose-spool-" + std::to_string(getpid()) + "-" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    std::filesystem::remove_all(dir_);
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }
  std::vector<std::filesystem::path> segments() const {
    std::vector<std::filesystem::path> out;
    for (const auto& e : std::filesystem::directory_iterator(dir_)) {
      if (e.path().extension() == ".spool") out.push_back(e.path());
    }
    std::sort(out.begin(), out.end());
    return out;
  }
  std::filesystem::path dir_;
};

TEST_F(SpoolTest, RecordsRoundTripInOrderAcrossSegmentsAndStarts) {
  const RunRow run = run_row();
  {
    Spool spool(dir_, 1 << 20, run);  // segments of 128 KiB
    EXPECT_TRUE(spool.empty());
    EXPECT_EQ(std::filesystem::status(dir_).permissions() & std::filesystem::perms::all,
              std::filesystem::perms::owner_all);
    // 300 batches of 1 kB: more than one segment.
    for (int i = 0; i < 300; ++i) spool.append(batch(static_cast<std::uint64_t>(i + 1), 'a'));
    EXPECT_EQ(spool.poses(), 300u * 301 / 2);
    EXPECT_GT(segments().size(), 1u);
  }
  Spool again(dir_, 4 << 20, run_row());
  EXPECT_EQ(again.found_poses(), 300u * 301 / 2);
  EXPECT_EQ(again.torn(), 0u);
  std::uint64_t next = 1;
  while (auto segment = again.oldest()) {
    ASSERT_TRUE(segment->run);
    EXPECT_EQ(segment->run->run, run.run);
    EXPECT_EQ(segment->run->machine_document, run.machine_document);
    EXPECT_FALSE(segment->torn);
    for (const SpoolBatch& b : segment->batches) {
      EXPECT_EQ(b.poses, next);
      EXPECT_EQ(b.rows, std::string(1000, 'a'));
      EXPECT_EQ(b.days, batch(1, 'a').days);
      EXPECT_EQ(b.last_ns, batch(next, 'a').last_ns);
      ++next;
    }
    again.remove(*segment);
  }
  EXPECT_EQ(next, 301u);
  EXPECT_TRUE(again.empty());
  EXPECT_TRUE(segments().empty());
}

TEST_F(SpoolTest, ATwentyDigitNameBeyondTheNumbersItWritesIsLeftAloneNotAnException) {
  {
    Spool spool(dir_, 4 << 20, run_row());
    spool.append(batch(3, 'a'));
  }
  // Twenty digits say more than a uint64_t holds: it used to throw out_of_range from the start.
  for (const char* name : {"99999999999999999999.spool", "18446744073709551615.spool"}) {
    std::ofstream(dir_ / name) << "not ours";
  }
  Spool again(dir_, 4 << 20, run_row());
  EXPECT_EQ(again.found_poses(), 3u);
  std::vector<std::string> ignored = again.ignored();
  std::sort(ignored.begin(), ignored.end());
  EXPECT_EQ(ignored,
            (std::vector<std::string>{"18446744073709551615.spool", "99999999999999999999.spool"}));
  again.append(batch(4, 'b'));  // numbered after the segment of ours, not wrapped to 0
  const auto names = segments();
  ASSERT_EQ(names.size(), 4u);
  const std::string first = names[0].filename().string(), second = names[1].filename().string();
  EXPECT_EQ(first.substr(0, 19), std::string(19, '0'));
  EXPECT_EQ(std::stoull(second.substr(0, 20)), std::stoull(first.substr(0, 20)) + 1);
}

// A spool on a full disk drops its oldest whole segment and keeps the newest batch (it used to
// drop the newest). A 320 KiB tmpfs stands for the disk: root only (mount), else skipped.
TEST(SpoolDiskFull, TheOldestSegmentGoesFirstAndTheNewestBatchIsKept) {
  const std::filesystem::path mount =
      std::filesystem::temp_directory_path() / ("toolpose-full-" + std::to_string(getpid()));
  std::filesystem::create_directories(mount);
  const std::string cmd = "mount -t tmpfs -o size=320k tmpfs " + mount.string() + " 2>/dev/null";
  if (geteuid() != 0 || std::system(cmd.c_str()) != 0) {
    std::filesystem::remove(mount);
    GTEST_SKIP() << "needs root to mount a small tmpfs";
  }
  struct Unmount {
    std::filesystem::path at;
    ~Unmount() {
      EXPECT_EQ(std::system(("umount " + at.string()).c_str()), 0);
      std::filesystem::remove_all(at);
    }
  } unmount{mount};
  {
    // A bound above the disk: only the disk limits. Segments of 128 KiB, batches of 20 kB.
    Spool spool(mount / "spool", 1 << 20, run_row());
    std::uint64_t appended = 0;
    for (int i = 0; i < 40; ++i) {
      spool.append(batch(1, static_cast<char>('a' + i % 26), 20000));
      ++appended;
    }
    EXPECT_GT(spool.disk_full_drops(), 0u);
    EXPECT_EQ(spool.poses() + spool.dropped(), appended);  // each batch kept or counted
    // The newest batch is the last record of the newest segment.
    std::optional<SpoolSegment> last;
    while (auto s = spool.oldest()) {
      last = s;
      spool.remove(*s);
    }
    ASSERT_TRUE(last);
    EXPECT_EQ(last->batches.back().rows, std::string(20000, static_cast<char>('a' + 39 % 26)));
  }
}

TEST_F(SpoolTest, ATornLastRecordIsSkippedAndCountedNeverFatal) {
  {
    Spool spool(dir_, 4 << 20, run_row());
    spool.append(batch(1, 'a'));
    spool.append(batch(2, 'b'));
  }
  const auto path = segments().at(0);
  const auto size = std::filesystem::file_size(path);
  std::string whole;
  {
    std::ifstream in(path, std::ios::binary);
    whole.assign(std::istreambuf_iterator<char>(in), {});
  }
  // Cut anywhere inside the last record: the first stays, the rest is torn.
  const std::size_t second = size - spool_batch_record(batch(2, 'b')).size();
  for (std::size_t cut : {second + 1, second + 7, second + 8, second + 100, size - 1}) {
    const SpoolSegment s = parse_spool_segment(std::string_view(whole).substr(0, cut));
    ASSERT_EQ(s.batches.size(), 1u) << cut;
    EXPECT_TRUE(s.torn) << cut;
  }
  EXPECT_FALSE(parse_spool_segment(std::string_view(whole).substr(0, second)).torn);
  // A flipped byte fails the checksum.
  std::string flipped = whole;
  flipped[size - 10] ^= 1;
  EXPECT_TRUE(parse_spool_segment(flipped).torn);
  EXPECT_EQ(parse_spool_segment(flipped).batches.size(), 1u);
  // Not a segment at all; an empty file; a length of zero.
  EXPECT_TRUE(parse_spool_segment("garbage").torn);
  EXPECT_TRUE(parse_spool_segment("").torn);
  EXPECT_TRUE(parse_spool_segment(std::string(kSpoolHeader) + std::string(8, '\0')).torn);
  // On disk: the next start counts it and hands out what is whole.
  std::filesystem::resize_file(path, size - 3);
  Spool spool(dir_, 4 << 20, run_row());
  EXPECT_EQ(spool.torn(), 1u);
  EXPECT_EQ(spool.found_poses(), 1u);
  auto segment = spool.oldest();
  ASSERT_TRUE(segment);
  EXPECT_TRUE(segment->torn);
  ASSERT_EQ(segment->batches.size(), 1u);
  EXPECT_EQ(segment->batches[0].rows, std::string(1000, 'a'));
}

TEST_F(SpoolTest, TheBoundDropsTheOldestAndCountsTheirPoses) {
  Spool spool(dir_, 1 << 20, run_row());  // segments of 128 KiB
  for (int i = 0; i < 300; ++i) spool.append(batch(10, 'x', 10000));
  EXPECT_LE(spool.bytes(), 1u << 20);
  EXPECT_GT(spool.dropped(), 0u);
  EXPECT_EQ(spool.dropped() + spool.poses(), 3000u);
  // What is left is the newest: the segment numbers at the end.
  const auto segment = spool.oldest();
  ASSERT_TRUE(segment);
  EXPECT_GT(segment->path.filename().string(), "00000000000000000001.spool");
  // A segment that is being written to the database is not dropped from under it.
  const auto busy = segment->path;
  for (int i = 0; i < 300; ++i) spool.append(batch(10, 'y', 10000));
  EXPECT_TRUE(std::filesystem::exists(busy));
  spool.remove(*segment);
  EXPECT_FALSE(std::filesystem::exists(busy));
  // A batch larger than the bound is dropped itself.
  const auto before = spool.dropped();
  spool.append(batch(5, 'z', 2 << 20));
  EXPECT_EQ(spool.dropped(), before + 5);
}

TEST_F(SpoolTest, OneServicePerSpoolAndOtherFilesAreLeftAlone) {
  std::filesystem::create_directories(dir_);
  std::ofstream(dir_ / "notes.txt") << "mine";
  Spool spool(dir_, 4 << 20, run_row());
  EXPECT_EQ(spool.ignored(), std::vector<std::string>{"notes.txt"});
  try {
    Spool second(dir_, 4 << 20, run_row());
    FAIL();
  } catch (const SpoolError& e) {
    EXPECT_NE(std::string(e.what()).find("another toolposed spools there"), std::string::npos);
  }
  EXPECT_TRUE(std::filesystem::exists(dir_ / "notes.txt"));
  EXPECT_THROW(Spool("/proc/toolpose-spool", 4 << 20, run_row()), SpoolError);
}

}  // namespace
}  // namespace toolpose::service
