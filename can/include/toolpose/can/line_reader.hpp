#pragma once
/// Reads a text file (or stdin) line by line in large blocks; gzip-compressed files are
/// decompressed transparently (zlib reads uncompressed files unchanged).

#include <cstdint>
#include <functional>
#include <memory>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

namespace toolpose::can {

/// A file that cannot be opened or read; what() names it and the reason.
class InputError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Ends a read that waits on a pipe (standard input, a FIFO) from another thread: the reader then
/// sees the end of its input. Regular files never wait, and are read without it.
class ReadCancel {
 public:
  ReadCancel();
  ~ReadCancel();
  ReadCancel(const ReadCancel&) = delete;
  ReadCancel& operator=(const ReadCancel&) = delete;
  /// From any thread; every reader given this one ends its wait, now and later.
  void cancel();
  int fd() const { return fd_; }
  /// Called about once a second while a reader waits on its pipe (a watchdog's heartbeat: a
  /// quiet pipe is no hung thread). Set before the reader reads.
  std::function<void()> idle;

 private:
  int fd_ = -1;
};

class LineReader {
 public:
  /// Opens `path`, or standard input for "-". Throws InputError. A pipe (stdin, a FIFO) is read
  /// as its data comes, never waiting for a block to fill, gzip-compressed or not; `cancel`, when
  /// given, ends such a read's wait.
  explicit LineReader(const std::string& path, std::size_t block_size = 1 << 20,
                      const ReadCancel* cancel = nullptr);
  /// Reads lines from text already in memory (e.g. a recording compiled into the program); the
  /// text must outlive the reader. `name` is used in messages.
  LineReader(std::string name, std::string_view text);
  ~LineReader();
  LineReader(const LineReader&) = delete;
  LineReader& operator=(const LineReader&) = delete;

  /// The next line without its '\n' (valid until the next call); false at the end. A last line
  /// without a newline is still returned. Throws InputError on a read error.
  bool next(std::string_view& line);

  /// The text after the line last returned that is already read (at least 64 KiB of it when the
  /// file has that much), without consuming it: for looking ahead. Invalidates the line last
  /// returned.
  std::string_view buffered();

  /// 1-based number of the line last returned.
  std::uint64_t line_number() const { return line_number_; }
  /// Bytes of the (compressed) file consumed so far, and its size (0 when unknown, e.g. stdin).
  std::uint64_t position() const;
  std::uint64_t size() const { return size_; }
  const std::string& name() const { return name_; }

 private:
  bool fill();
  // A pipe's bytes as they come (poll, then read), inflated when they start as gzip: the number
  // of bytes put at `out`, 0 at the end or when cancelled.
  std::size_t read_stream(char* out, std::size_t room);

  struct Gz;
  std::unique_ptr<Gz> gz_;
  std::string name_;
  std::vector<char> buffer_;
  std::size_t begin_ = 0;  // start of unread data
  std::size_t end_ = 0;    // end of valid data
  bool eof_ = false;
  std::uint64_t line_number_ = 0;
  std::uint64_t size_ = 0;
  std::string_view memory_;  // the text, for in-memory readers
  bool in_memory_ = false;
};

}  // namespace toolpose::can
