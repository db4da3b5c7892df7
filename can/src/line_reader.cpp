#include "toolpose/can/line_reader.hpp"

#include <fcntl.h>
#include <poll.h>
#include <sys/eventfd.h>
#include <sys/stat.h>

#include <cerrno>
#include <cstring>

#include <unistd.h>
#include <zlib.h>

namespace toolpose::can {

ReadCancel::ReadCancel() : fd_(eventfd(0, EFD_CLOEXEC | EFD_NONBLOCK)) {
  if (fd_ < 0) throw InputError(std::string("eventfd: ") + std::strerror(errno));
}

ReadCancel::~ReadCancel() {
  ::close(fd_);
}

void ReadCancel::cancel() {
  const std::uint64_t one = 1;
  [[maybe_unused]] const ssize_t n = ::write(fd_, &one, sizeof one);  // stays readable
}

struct LineReader::Gz {
  gzFile file = nullptr;  // a regular file
  int fd = -1;
  // A pipe: read as its data comes, inflated when it starts as gzip.
  bool stream = false;
  const ReadCancel* cancel = nullptr;
  std::vector<unsigned char> raw = std::vector<unsigned char>(64 * 1024);
  std::size_t raw_begin = 0, raw_end = 0;
  enum class Kind { unknown, plain, gzip } kind = Kind::unknown;
  z_stream z{};
  bool z_open = false;
  bool raw_eof = false;
  std::uint64_t consumed = 0;
  ~Gz() {
    if (file) gzclose(file);
    if (stream && fd >= 0) ::close(fd);
    if (z_open) inflateEnd(&z);
  }
  // More raw bytes: false at the end of the pipe or when cancelled.
  bool read_raw(const std::string& name) {
    if (raw_begin == raw_end) raw_begin = raw_end = 0;
    for (;;) {
      pollfd fds[2] = {{fd, POLLIN, 0}, {cancel ? cancel->fd() : -1, POLLIN, 0}};
      const int ready = ::poll(fds, cancel ? 2 : 1, cancel ? 1000 : -1);
      if (ready < 0) {
        if (errno == EINTR) continue;
        throw InputError(name + ": read error: " + std::strerror(errno));
      }
      if (ready == 0) {  // a quiet pipe: the waiting thread is alive
        if (cancel->idle) cancel->idle();
        continue;
      }
      if (cancel && (fds[1].revents & POLLIN)) return false;
      const ssize_t n = ::read(fd, raw.data() + raw_end, raw.size() - raw_end);
      if (n < 0 && (errno == EINTR || errno == EAGAIN)) continue;
      if (n < 0) throw InputError(name + ": read error: " + std::strerror(errno));
      if (n == 0) return false;
      raw_end += static_cast<std::size_t>(n);
      consumed += static_cast<std::uint64_t>(n);
      return true;
    }
  }
};

std::size_t LineReader::read_stream(char* out, std::size_t room) {
  Gz& g = *gz_;
  for (;;) {
    if (g.raw_begin == g.raw_end && !g.raw_eof && !g.read_raw(name_)) g.raw_eof = true;
    if (g.kind == Gz::Kind::unknown) {
      // Two bytes tell gzip from text; a shorter input is text.
      if (g.raw_end - g.raw_begin < 2 && !g.raw_eof) {
        if (!g.read_raw(name_)) g.raw_eof = true;
        continue;
      }
      const bool gzip = g.raw_end - g.raw_begin >= 2 && g.raw[g.raw_begin] == 0x1f &&
                        g.raw[g.raw_begin + 1] == 0x8b;
      g.kind = gzip ? Gz::Kind::gzip : Gz::Kind::plain;
      if (gzip) {
        if (inflateInit2(&g.z, 15 + 32) != Z_OK) throw InputError(name_ + ": out of memory");
        g.z_open = true;
      }
    }
    if (g.raw_begin == g.raw_end) return 0;
    if (g.kind == Gz::Kind::plain) {
      const std::size_t n = std::min(room, g.raw_end - g.raw_begin);
      std::memcpy(out, g.raw.data() + g.raw_begin, n);
      g.raw_begin += n;
      return n;
    }
    g.z.next_in = g.raw.data() + g.raw_begin;
    g.z.avail_in = static_cast<uInt>(g.raw_end - g.raw_begin);
    g.z.next_out = reinterpret_cast<unsigned char*>(out);
    g.z.avail_out = static_cast<uInt>(room);
    const int rc = inflate(&g.z, Z_NO_FLUSH);
    g.raw_begin = g.raw_end - g.z.avail_in;
    const std::size_t n = room - g.z.avail_out;
    if (rc == Z_STREAM_END)
      inflateReset(&g.z);  // concatenated gzip members go on
    else if (rc != Z_OK && rc != Z_BUF_ERROR)
      throw InputError(name_ + ": read error: " + (g.z.msg ? g.z.msg : "corrupt gzip data"));
    if (n > 0) return n;
  }
}

LineReader::LineReader(const std::string& path, std::size_t block_size, const ReadCancel* cancel)
    : gz_(std::make_unique<Gz>()), name_(path == "-" ? "<stdin>" : path), buffer_(block_size) {
  if (path == "-") {
    gz_->fd = dup(STDIN_FILENO);
  } else {
    gz_->fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  }
  if (gz_->fd < 0) throw InputError(name_ + ": cannot open: " + std::strerror(errno));
  struct stat st {};
  if (fstat(gz_->fd, &st) == 0) {
    if (S_ISDIR(st.st_mode)) {
      ::close(gz_->fd);
      throw InputError(name_ + ": cannot open: is a directory");
    }
    if (S_ISREG(st.st_mode)) size_ = static_cast<std::uint64_t>(st.st_size);
    if (!S_ISREG(st.st_mode)) {
      // zlib's gzread fills its whole buffer before it returns: on a pipe that is a wait for
      // 256 KiB, or for ever. A pipe is read as its data comes instead.
      gz_->stream = true;
      gz_->cancel = cancel;
      return;
    }
  }
  gz_->file = gzdopen(gz_->fd, "rb");
  if (!gz_->file) {
    ::close(gz_->fd);
    throw InputError(name_ + ": cannot open: out of memory");
  }
  gzbuffer(gz_->file, 256 * 1024);
}

LineReader::LineReader(std::string name, std::string_view text)
    : gz_(std::make_unique<Gz>()), name_(std::move(name)), memory_(text), in_memory_(true) {
  size_ = text.size();
}

LineReader::~LineReader() = default;

std::uint64_t LineReader::position() const {
  if (in_memory_) return static_cast<std::uint64_t>(begin_);
  if (gz_->stream) return gz_->consumed;
  const z_off_t off = gzoffset(gz_->file);
  return off < 0 ? 0 : static_cast<std::uint64_t>(off);
}

bool LineReader::fill() {
  // Keep the unread tail, then read as much as fits behind it.
  if (begin_ > 0) {
    std::memmove(buffer_.data(), buffer_.data() + begin_, end_ - begin_);
    end_ -= begin_;
    begin_ = 0;
  }
  if (end_ == buffer_.size()) buffer_.resize(buffer_.size() * 2);  // a line longer than a block
  if (gz_->stream) {
    const std::size_t got = read_stream(buffer_.data() + end_, buffer_.size() - end_);
    if (got == 0) {
      eof_ = true;
      return false;
    }
    end_ += got;
    return true;
  }
  const int n =
      gzread(gz_->file, buffer_.data() + end_, static_cast<unsigned>(buffer_.size() - end_));
  if (n < 0) {
    int err = 0;
    const char* msg = gzerror(gz_->file, &err);
    throw InputError(name_ + ": read error: " + (err == Z_ERRNO ? std::strerror(errno) : msg));
  }
  if (n == 0) {
    eof_ = true;
    return false;
  }
  end_ += static_cast<std::size_t>(n);
  return true;
}

std::string_view LineReader::buffered() {
  if (in_memory_) return memory_.substr(begin_);
  while (!eof_ && end_ - begin_ < (64u << 10) && fill()) {
  }
  return {buffer_.data() + begin_, end_ - begin_};
}

bool LineReader::next(std::string_view& line) {
  if (in_memory_) {
    if (begin_ >= memory_.size()) return false;
    const std::size_t nl = memory_.find('\n', begin_);
    const std::size_t end = nl == std::string_view::npos ? memory_.size() : nl;
    line = memory_.substr(begin_, end - begin_);
    begin_ = nl == std::string_view::npos ? memory_.size() : nl + 1;
    ++line_number_;
    return true;
  }
  for (;;) {
    const char* start = buffer_.data() + begin_;
    if (const void* nl = std::memchr(start, '\n', end_ - begin_)) {
      const std::size_t len = static_cast<std::size_t>(static_cast<const char*>(nl) - start);
      line = std::string_view(start, len);
      begin_ += len + 1;
      ++line_number_;
      return true;
    }
    if (eof_ || !fill()) {
      if (begin_ == end_) return false;
      line = std::string_view(buffer_.data() + begin_, end_ - begin_);
      begin_ = end_;
      ++line_number_;
      return true;
    }
  }
}

}  // namespace toolpose::can
