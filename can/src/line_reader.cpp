#include "toolpose/can/line_reader.hpp"

#include <fcntl.h>
#include <sys/stat.h>

#include <cerrno>
#include <cstring>

#include <unistd.h>
#include <zlib.h>

namespace toolpose::can {

struct LineReader::Gz {
  gzFile file = nullptr;
  int fd = -1;
  ~Gz() {
    if (file) gzclose(file);
  }
};

LineReader::LineReader(const std::string& path, std::size_t block_size)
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
