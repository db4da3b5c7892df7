#pragma once
/// The text formats of can-utils' candump: parsing every line candump writes, and writing the log
/// format exactly as `candump -l` does.
///
/// Grammar (whitespace inside a line is one or more blanks or tabs):
///
///   line        := log-line | human-line | blank | '#' comment | notice
///   notice      := 'DROPCOUNT:' ...                  candump -d reporting kernel drops
///   log-line    := '(' SECONDS '.' FRACTION ')' IFACE COMPACT [ 'R' | 'T' ]
///                  FRACTION is 6 (candump -l) or 9 digits; the trailing R/T (received or
///                  transmitted, written by newer candump) is accepted and ignored.
///   COMPACT     := ID '#' DATA [ '_' RAWDLC ]        classic frame, 0–8 bytes
///                | ID '#' ('R'|'r') [ LEN [ '_' RAWDLC ] ]   remote frame, LEN 0–8
///                | ID '##' FLAGS FDDATA              CAN FD frame
///   ID          := 3 hex digits (standard, ≤ 7FF) | 8 hex digits (extended; an error frame when
///                  bit 29, CAN_ERR_FLAG 0x20000000, is set — recognised by that flag alone)
///   DATA        := { HEXBYTE [ '.' ] }               '.' separators are optional
///   RAWDLC      := one hex digit 9–F, only after exactly 8 data bytes (or remote LEN 8)
///   FLAGS       := one hex digit: BRS 0x1, ESI 0x2, FDF 0x4 (redundant: ## already says FD)
///   FDDATA      := DATA with 0–8, 12, 16, 20, 24, 32, 48 or 64 bytes
///   human-line  := [ '(' TIME ')' ] IFACE [ ('RX'|'TX') BRSFLAG ESIFLAG ] ID LENFIELD PAYLOAD
///                  the default `candump vcan0` output and its -ta/-td/-tz/-tA/-x/-a/-e
///                  variants, which start with blanks. Without TIME the frame has no time
///                  (timestamp_ns = kNoTimestamp). candump -e writes the error classes of an
///                  error frame on the next line, after a tab: CandumpFile counts that line as
///                  a notice (this function alone, without the previous line, cannot).
///   TIME        := SECONDS '.' FRACTION                -ta (absolute), -td (delta), -tz (from 0);
///                  fewer than 10 digits of SECONDS is a relative time (-td or -tz; CandumpFile
///                  tells which from the file)
///                | YYYY '-' MM '-' DD HH ':' MM ':' SS '.' FRACTION    -tA, read as UTC
///   LENFIELD    := '[' DIGIT ']' (classic) | '[' DIGIT DIGIT ']' (FD) | '{' HEXDIGIT '}' (-8)
///   PAYLOAD     := 'remote request' | { HEXBYTE } [ 'ERRORFRAME' ... | "'" ascii ... ]
///
/// Examples:
///   (1436509052.249713) vcan0 123#DEADBEEF           standard id 0x123, 4 bytes
///   (1436509052.249713) can0 12345678#11.22.33 R      extended id, '.' separators, received
///   (1436509052.249713) vcan0 123#R                   remote, length 0
///   (1436509052.249713) vcan0 123#R8_9                remote, length 8, raw DLC 9
///   (1436509052.249713) vcan0 123#1122334455667788_E  8 bytes on a DLC of 14
///   (1436509052.249713000) vcan0 123##1112233         FD with BRS, 3 bytes, nanoseconds
///   (1436509052.249713) vcan0 20000080#0000000000000000   error frame (bus error)
///     vcan0  123   [4]  DE AD BE EF                   default candump output
///    (1436509052.249713)  vcan0  12345678   [8]  11 22 33 44 55 66 77 88   candump -ta
///    (000.000125)  vcan0  123  [12]  00 01 02 03 04 05 06 07 08 09 0A 0B    -td, CAN FD
///    (2015-07-10 08:17:32.249713)  vcan0  123   [2]  remote request        -tA
///
/// The parser is a pure function over one line: no allocation, no regex, no locale.

#include <cstdint>
#include <span>
#include <string_view>

#include "toolpose/can/frame.hpp"

namespace toolpose::can {

/// The error-frame flag in a candump id (CAN_ERR_FLAG, bit 29).
inline constexpr std::uint32_t kCandumpErrorFlag = 0x20000000;

enum class LineKind {
  frame,      ///< a frame was parsed into the output
  skipped,    ///< blank line, '#' comment or candump notice (DROPCOUNT: ...)
  malformed,  ///< not a candump line; `error` says why
};

struct LineResult {
  LineKind kind = LineKind::skipped;
  std::string_view error;      ///< the reason for a malformed line (a static string)
  bool has_timestamp = false;  ///< the line carried a time (log lines always do)
  bool relative_time = false;  ///< a human line's time of fewer than 10 digits: -td or -tz
};

/// Parses one line (without its newline; a trailing '\r' is ignored) into `frame`.
LineResult parse_candump_line(std::string_view line, CanFrame& frame);

/// Longest line format_log_line writes: time, a 15-character interface, 8-digit id, 64 bytes.
inline constexpr std::size_t kMaxLogLineLength = 24 + 16 + 10 + 2 + 128 + 2;

/// Writes `frame` as `candump -l` does — `(SSSSSSSSSS.UUUUUU) IFACE COMPACT\n`, microseconds,
/// uppercase hex, no separators — into `out` (at least kMaxLogLineLength bytes). Returns the
/// number of bytes written.
std::size_t format_log_line(const CanFrame& frame, std::span<char> out);

}  // namespace toolpose::can
