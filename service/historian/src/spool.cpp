#include "toolpose/service/spool.hpp"

#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cstring>
#include <fstream>
#include <sstream>

#include <zlib.h>
#include <nlohmann/json.hpp>

namespace toolpose::service {

namespace {

void put_u32(std::string& out, std::uint32_t v) {
  for (int k = 0; k < 4; ++k) out += static_cast<char>((v >> (8 * k)) & 0xFF);
}

void put_i64(std::string& out, std::int64_t v) {
  const auto u = static_cast<std::uint64_t>(v);
  for (int k = 0; k < 8; ++k) out += static_cast<char>((u >> (8 * k)) & 0xFF);
}

std::uint64_t get_le(std::string_view b, std::size_t at, int bytes) {
  std::uint64_t v = 0;
  for (int k = 0; k < bytes; ++k) {
    v |= static_cast<std::uint64_t>(static_cast<unsigned char>(b[at + k])) << (8 * k);
  }
  return v;
}

std::uint32_t crc_of(std::string_view body) {
  return static_cast<std::uint32_t>(
      crc32(0, reinterpret_cast<const Bytef*>(body.data()), static_cast<uInt>(body.size())));
}

std::string record(const std::string& body) {
  std::string out;
  out.reserve(body.size() + 8);
  put_u32(out, static_cast<std::uint32_t>(body.size()));
  put_u32(out, crc_of(body));
  out += body;
  return out;
}

std::string errno_text() {
  return std::strerror(errno);
}

// Segments toolpose writes are numbered from 0 up: a number at or beyond 2^63 (twenty digits can
// say more than a uint64_t holds) is no segment of ours, and is left alone, not parsed into an
// exception or a wrapped next number.
constexpr std::uint64_t kMaxSegmentNumber = std::uint64_t{1} << 63;

bool is_segment_name(const std::string& name) {
  if (name.size() != 26 || !name.ends_with(".spool")) return false;
  std::uint64_t number = 0;
  const auto [end, ec] = std::from_chars(name.data(), name.data() + 20, number);
  return ec == std::errc() && end == name.data() + 20 && number < kMaxSegmentNumber;
}

std::uint64_t segment_number(const std::string& name) {
  std::uint64_t number = 0;
  std::from_chars(name.data(), name.data() + 20, number);  // is_segment_name said it fits
  return number;
}

std::string read_file(const std::filesystem::path& path, bool& ok) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  ok = static_cast<bool>(in) || in.eof();
  return std::move(s).str();
}

}  // namespace

std::string spool_run_record(const RunRow& run) {
  const nlohmann::json j = {{"run", run.run},         {"machine", run.machine},
                            {"started", run.started}, {"version", run.version},
                            {"label", run.label},     {"machine_document", run.machine_document}};
  return record("R" + j.dump());
}

std::string spool_batch_record(const SpoolBatch& batch) {
  std::string body = "P";
  put_u32(body, static_cast<std::uint32_t>(batch.poses));
  put_i64(body, batch.last_ns);
  put_u32(body, static_cast<std::uint32_t>(batch.days.size()));
  for (std::int64_t d : batch.days) put_i64(body, d);
  body += batch.rows;
  return record(body);
}

SpoolSegment parse_spool_segment(std::string_view b) {
  SpoolSegment s;
  s.bytes = b.size();
  if (!b.starts_with(kSpoolHeader)) {
    s.torn = true;
    return s;
  }
  std::size_t at = kSpoolHeader.size();
  while (at < b.size()) {
    const std::size_t left = b.size() - at;
    if (left < 8) break;
    const std::uint64_t length = get_le(b, at, 4);
    if (length == 0 || length > left - 8) break;
    const std::string_view body = b.substr(at + 8, length);
    if (crc_of(body) != get_le(b, at + 4, 4)) break;
    if (body[0] == 'R') {
      const auto j = nlohmann::json::parse(body.substr(1), nullptr, false);
      if (!j.is_object()) break;
      RunRow run;
      try {
        run.run = j.at("run").get<std::string>();
        run.machine = j.at("machine").get<std::string>();
        run.started = j.at("started").get<std::string>();
        run.version = j.at("version").get<std::string>();
        run.label = j.at("label").get<std::string>();
        run.machine_document = j.at("machine_document").get<std::string>();
      } catch (const nlohmann::json::exception&) {
        break;
      }
      s.run = std::move(run);
    } else if (body[0] == 'P' && body.size() >= 17) {
      SpoolBatch batch;
      batch.poses = get_le(body, 1, 4);
      batch.last_ns = static_cast<std::int64_t>(get_le(body, 5, 8));
      const std::uint64_t days = get_le(body, 13, 4);
      if (days > (body.size() - 17) / 8) break;
      for (std::uint64_t d = 0; d < days; ++d) {
        batch.days.push_back(static_cast<std::int64_t>(get_le(body, 17 + 8 * d, 8)));
      }
      batch.rows = std::string(body.substr(17 + 8 * days));
      s.batches.push_back(std::move(batch));
    } else {
      break;
    }
    at += 8 + length;
  }
  s.torn = at < b.size();
  return s;
}

Spool::Spool(std::filesystem::path dir, std::uint64_t max_bytes, RunRow run)
    : dir_(std::move(dir)),
      max_bytes_(max_bytes),
      segment_bytes_(std::clamp<std::uint64_t>(max_bytes / 8, 128 << 10, 64 << 20)),
      run_record_(spool_run_record(run)) {
  auto fail = [&](const std::string& why) {
    if (dir_fd_ >= 0) close(dir_fd_);
    if (lock_fd_ >= 0) close(lock_fd_);
    throw SpoolError("--postgres-spool " + dir_.string() + ": " + why);
  };
  std::error_code ec;
  if (!std::filesystem::exists(dir_, ec)) {
    if (mkdir(dir_.c_str(), 0700) != 0 && errno != EEXIST) fail(errno_text());
  }
  dir_fd_ = open(dir_.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (dir_fd_ < 0) fail(errno_text());
  lock_fd_ = open((dir_ / "lock").c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0600);
  if (lock_fd_ < 0) fail(errno_text());
  if (flock(lock_fd_, LOCK_EX | LOCK_NB) != 0) {
    fail(errno == EWOULDBLOCK ? "another toolposed spools there" : errno_text());
  }
  std::vector<std::string> names;
  for (const auto& entry : std::filesystem::directory_iterator(dir_, ec)) {
    const std::string name = entry.path().filename().string();
    if (name == "lock") continue;
    if (is_segment_name(name) && entry.is_regular_file()) {
      names.push_back(name);
    } else {
      ignored_.push_back(name);
    }
  }
  if (ec) fail(ec.message());
  std::sort(names.begin(), names.end());
  std::sort(ignored_.begin(), ignored_.end());
  for (const std::string& name : names) {
    bool ok = false;
    const std::string bytes = read_file(dir_ / name, ok);
    if (!ok) fail("cannot read " + name);
    const SpoolSegment s = parse_spool_segment(bytes);
    Segment seg{dir_ / name, bytes.size(), 0};
    for (const SpoolBatch& b : s.batches) seg.poses += b.poses;
    if (s.torn) ++torn_;
    found_poses_ += seg.poses;
    bytes_ += seg.bytes;
    segments_.push_back(seg);
    next_number_ = std::max<std::uint64_t>(next_number_, segment_number(name) + 1);
  }
  found_segments_ = segments_.size();
}

Spool::~Spool() {
  close_segment();
  if (dir_fd_ >= 0) close(dir_fd_);
  if (lock_fd_ >= 0) close(lock_fd_);  // and its lock
}

std::uint64_t Spool::poses() const {
  std::uint64_t n = 0;
  for (const Segment& s : segments_) n += s.poses;
  return n;
}

void Spool::sync_dir() {
  fsync(dir_fd_);
}

int Spool::open_segment(std::filesystem::path& path) {
  char name[32];
  std::snprintf(name, sizeof name, "%020llu.spool", static_cast<unsigned long long>(next_number_));
  path = dir_ / name;
  const int fd = open(path.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_APPEND | O_CLOEXEC, 0600);
  if (fd < 0) return errno;
  const std::string head = std::string(kSpoolHeader) + run_record_;
  const ssize_t n = write(fd, head.data(), head.size());
  if (n != static_cast<ssize_t>(head.size()) || fdatasync(fd) != 0) {
    const int err = n < 0 || n == static_cast<ssize_t>(head.size()) ? errno : ENOSPC;
    close(fd);
    unlink(path.c_str());
    return err;
  }
  sync_dir();  // the new name is durable too
  ++next_number_;
  fd_ = fd;
  segments_.push_back(Segment{path, head.size(), 0});
  bytes_ += head.size();
  return 0;
}

void Spool::close_segment() {
  if (fd_ < 0) return;
  close(fd_);
  fd_ = -1;
}

void Spool::remove_front() {
  const std::size_t i = front_busy_ ? 1 : 0;
  if (fd_ >= 0 && i + 1 == segments_.size()) close_segment();
  dropped_ += segments_[i].poses;
  bytes_ -= segments_[i].bytes;
  unlink(segments_[i].path.c_str());
  segments_.erase(segments_.begin() + static_cast<std::ptrdiff_t>(i));
}

void Spool::append(const SpoolBatch& batch) {
  const std::string rec = spool_batch_record(batch);
  const std::uint64_t fixed = kSpoolHeader.size() + run_record_.size();
  if (rec.size() + fixed > max_bytes_) {
    dropped_ += batch.poses;
    return;
  }
  // The bound: the oldest segments go first (not one that is being written to the database).
  while (bytes_ + rec.size() + (fd_ < 0 ? fixed : 0) > max_bytes_ &&
         segments_.size() > (front_busy_ ? 1u : 0u)) {
    remove_front();
  }
  if (bytes_ + rec.size() + (fd_ < 0 ? fixed : 0) > max_bytes_) {
    dropped_ += batch.poses;
    return;
  }
  if (fd_ >= 0 && segments_.back().bytes + rec.size() > segment_bytes_) close_segment();
  for (;;) {
    std::filesystem::path path;
    int err = fd_ < 0 ? open_segment(path) : 0;
    if (err == 0) {
      path = segments_.back().path;
      err = write_record(rec);
      if (err == 0) break;
    }
    // A full disk: the oldest whole segment goes, as the bound does (never the one written
    // to, nor one being written to the database), and the record is tried again.
    const std::size_t oldest = front_busy_ ? 1 : 0;
    const std::size_t open = fd_ >= 0 ? 1 : 0;
    if ((err == ENOSPC || err == EDQUOT) && segments_.size() > oldest + open) {
      ++disk_full_drops_;
      remove_front();
      continue;
    }
    throw SpoolError("spool " + path.string() + ": " +
                     (err > 0 ? std::strerror(err) : "nothing written"));
  }
  Segment& seg = segments_.back();
  seg.bytes += rec.size();
  seg.poses += batch.poses;
  bytes_ += rec.size();
}

int Spool::write_record(const std::string& rec) {
  const Segment& seg = segments_.back();
  std::size_t done = 0;
  int err = 0;
  while (done < rec.size()) {
    const ssize_t n = write(fd_, rec.data() + done, rec.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      err = n < 0 ? errno : -1;
      break;
    }
    done += static_cast<std::size_t>(n);
  }
  if (err == 0 && fdatasync(fd_) != 0) err = errno;
  // What was written of the record is cut off again, so that the segment stays whole.
  if (err != 0 && ftruncate(fd_, static_cast<off_t>(seg.bytes)) != 0) close_segment();
  return err;
}

std::optional<SpoolSegment> Spool::oldest() {
  if (segments_.empty()) return std::nullopt;
  if (fd_ >= 0 && segments_.size() == 1) close_segment();
  bool ok = false;
  const std::string bytes = read_file(segments_.front().path, ok);
  if (!ok) {
    // Not a torn record but a file that cannot be read (an I/O error): kept aside for a
    // person, never removed, and out of the spool.
    SpoolSegment s;
    s.path = segments_.front().path.string() + ".unreadable";
    s.unreadable = true;
    std::error_code ec;
    std::filesystem::rename(segments_.front().path, s.path, ec);
    bytes_ -= segments_.front().bytes;
    segments_.erase(segments_.begin());
    return s;
  }
  SpoolSegment s = parse_spool_segment(bytes);
  s.path = segments_.front().path;
  front_busy_ = true;
  return s;
}

void Spool::remove(const SpoolSegment& segment) {
  const auto it = std::find_if(segments_.begin(), segments_.end(),
                               [&](const Segment& s) { return s.path == segment.path; });
  if (it == segments_.end()) return;
  if (it == segments_.begin()) front_busy_ = false;
  if (fd_ >= 0 && it + 1 == segments_.end()) close_segment();
  bytes_ -= it->bytes;
  unlink(it->path.c_str());
  segments_.erase(it);
  sync_dir();
}

}  // namespace toolpose::service
