#pragma once
/// The PostgreSQL sink's spool (docs/interface.md, "PostgreSQL"): while the database is away,
/// batches of poses go to append-only segment files in a directory, and come back out in order
/// once it is there again. A segment is removed only after its poses are committed.
///
/// A segment is `NNNNNNNNNNNNNNNNNNNN.spool` (a 20-digit number: name order is write order): the
/// line `toolpose spool 1\n`, then records. A record is its length (u32, little-endian), the
/// CRC-32 of its body (zlib's), and the body: `R` and the run's row as JSON (every segment's
/// first record), or `P`, the number of poses (u32), the newest pose's time (i64), the number of
/// days (u32), the days' times (i64 each: the partitions the batch needs) and the COPY rows. Each
/// record is written with one write and made durable (fdatasync) before append() returns. A record
/// that ends early or whose checksum does not match (power lost while writing it) ends its segment:
/// it and what follows are skipped, counted, and never fatal.

#include <cstdint>
#include <filesystem>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "toolpose/service/historian.hpp"

namespace toolpose::service {

/// A batch of COPY rows and the days it spans.
struct SpoolBatch {
  std::string rows;
  std::vector<std::int64_t> days;
  std::uint64_t poses = 0;
  std::int64_t last_ns = 0;  ///< the time of its newest pose
};

/// A segment read back: its run, its batches in order, and what could not be read.
struct SpoolSegment {
  std::filesystem::path path;
  std::optional<RunRow> run;
  std::vector<SpoolBatch> batches;
  std::uint64_t bytes = 0;
  bool torn = false;  ///< a record that ends early or fails its checksum ended the segment
  /// The file could not be read: renamed to `path` (NAME.spool.unreadable) and out of the
  /// spool; nothing in it is used.
  bool unreadable = false;
};

/// A segment's bytes as records, pure: what read() makes of them.
SpoolSegment parse_spool_segment(std::string_view bytes);
/// The bytes of one record.
std::string spool_run_record(const RunRow& run);
std::string spool_batch_record(const SpoolBatch& batch);
inline constexpr std::string_view kSpoolHeader = "toolpose spool 1\n";

class SpoolError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

class Spool {
 public:
  /// Opens DIR (made, mode 0700, when missing) for the run `run`: takes its lock (one toolposed
  /// per spool), and reads the segments left by an earlier run (their poses are counted; a torn
  /// one is counted in torn()). Files that are not segments are left alone, and listed in
  /// ignored(). Throws SpoolError naming DIR and the reason.
  Spool(std::filesystem::path dir, std::uint64_t max_bytes, RunRow run);
  ~Spool();
  Spool(const Spool&) = delete;
  Spool& operator=(const Spool&) = delete;

  /// Appends the batch as one record and makes it durable. Beyond max_bytes the oldest segments
  /// are removed first (their poses counted in dropped()); a batch larger than the bound alone is
  /// dropped itself. A full disk (ENOSPC, EDQUOT) is met the same way: the oldest whole segment
  /// goes (counted in dropped() and disk_full_drops()), and the write is tried again. Throws
  /// SpoolError when the write fails otherwise, or with no older segment left to remove (the
  /// batch is then not spooled).
  void append(const SpoolBatch& batch);
  /// The oldest segment, read back (the one being written is closed first, so that new batches
  /// go to a new one). Kept from the bound until remove() or release().
  std::optional<SpoolSegment> oldest();
  /// The segment is stored: its file goes.
  void remove(const SpoolSegment& segment);

  bool empty() const { return segments_.empty(); }
  std::uint64_t bytes() const { return bytes_; }
  std::uint64_t poses() const;
  /// Poses removed to keep the bound, since the start.
  std::uint64_t dropped() const { return dropped_; }
  /// Segments removed because the disk was full, since the start.
  std::uint64_t disk_full_drops() const { return disk_full_drops_; }
  /// Torn records (records that end early or fail their checksum) met since the start.
  std::uint64_t torn() const { return torn_; }
  /// Segments found at the start, and their poses.
  std::size_t found_segments() const { return found_segments_; }
  std::uint64_t found_poses() const { return found_poses_; }
  const std::vector<std::string>& ignored() const { return ignored_; }
  const std::filesystem::path& dir() const { return dir_; }

 private:
  struct Segment {
    std::filesystem::path path;
    std::uint64_t bytes = 0;
    std::uint64_t poses = 0;
  };
  // A new segment for the records from now on, its header durable: 0, or the errno (nothing is
  // left of it then). `path` names it either way.
  int open_segment(std::filesystem::path& path);
  void close_segment();
  void remove_front();
  void sync_dir();

  std::filesystem::path dir_;
  std::uint64_t max_bytes_;
  std::uint64_t segment_bytes_;
  std::string run_record_;
  int lock_fd_ = -1;
  int dir_fd_ = -1;
  int fd_ = -1;  // the segment being written (segments_.back()), -1 when none is
  std::vector<Segment> segments_;
  std::uint64_t next_number_ = 1;
  std::uint64_t bytes_ = 0;
  std::uint64_t dropped_ = 0;
  std::uint64_t disk_full_drops_ = 0;
  // Writes the record at the end of the open segment and syncs it; on failure cuts it off again
  // and returns the errno (0: written).
  int write_record(const std::string& rec);
  std::uint64_t torn_ = 0;
  std::size_t found_segments_ = 0;
  std::uint64_t found_poses_ = 0;
  bool front_busy_ = false;  // oldest() handed out the front segment
  std::vector<std::string> ignored_;
};

}  // namespace toolpose::service
