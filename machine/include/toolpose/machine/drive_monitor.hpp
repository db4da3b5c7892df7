#pragma once
/// The state of a CANopen machine's drives, read from the bus (docs/interface.md, "CANopen
/// drives"): each node's NMT state and last heartbeat, its CiA 402 state from the statusword its
/// TPDOs map, and the emergency not yet reset. Frame times only, no clock: replay and tests are
/// deterministic. Allocates nothing per frame.

#include <cstdint>
#include <span>
#include <vector>

#include "toolpose/can/canopen.hpp"
#include "toolpose/can/dbc.hpp"
#include "toolpose/can/frame.hpp"

namespace toolpose::machine {

/// One node's state as a pose carries it (24 bytes: the history keeps one per node per pose).
struct DriveSample {
  std::int64_t heartbeat_ns = can::kNoTimestamp;  ///< frame time of the last heartbeat
  std::int64_t emcy_time_ns = can::kNoTimestamp;  ///< of the active emergency
  std::uint16_t statusword = 0;
  std::uint16_t emcy_code = 0;
  can::NmtState nmt = can::NmtState::unknown;
  std::uint8_t emcy_register = 0;
  bool has_statusword = false;
  bool emcy_active = false;

  /// Heartbeat age at `now_ns` in ms; NaN when either time is unknown.
  double heartbeat_age_ms(std::int64_t now_ns) const;
  /// The heartbeat has been seen and is older than the timeout at `now_ns`.
  bool heartbeat_lost(std::int64_t now_ns, double timeout_ms) const;
  /// Fault, or an active emergency, or not operational: /healthz says degraded.
  bool trouble() const {
    return nmt != can::NmtState::operational || emcy_active ||
           (has_statusword && can::cia402_state(statusword) == can::Cia402State::fault);
  }
};

/// Counts of the protocol frames read, for /metrics and the replay summary.
struct DriveCounters {
  std::uint64_t sync_frames = 0;
  std::uint64_t heartbeat_frames = 0;
  std::uint64_t emcy_frames = 0;
  std::uint64_t nmt_frames = 0;
  /// Protocol frames of the wrong length (an EMCY that is not 8 bytes, an empty heartbeat).
  std::uint64_t malformed_frames = 0;
};

/// Which node each movable value of a CANopen machine comes from, for the outputs.
struct DriveLayout {
  std::vector<unsigned> node_ids;  ///< per node, in the bus's order
  std::vector<int> node_of_value;  ///< per Machine::values entry: index into node_ids, or −1
  double heartbeat_timeout_ms = 500;
};

class DriveMonitor {
 public:
  /// `pdos` is can::pdo_database(bus); both must outlive the monitor.
  DriveMonitor(const can::CanopenBus& bus, const can::Database& pdos);

  /// Reads one frame: heartbeat, EMCY, NMT and SYNC frames, and the statusword from the TPDOs
  /// that map it. Returns what the frame was.
  can::CanopenKind on_frame(const can::CanFrame& frame);
  /// Whether the last frame given to on_frame was used: a SYNC, a well-formed NMT command, a
  /// heartbeat or EMCY of a node on the bus, a statusword. Such frames count as decoded
  /// (docs/interface.md, "What the interfaces show").
  bool last_frame_read() const { return last_read_; }

  /// Per node, in the bus's order (CanopenBus::nodes).
  std::span<const DriveSample> nodes() const { return nodes_; }
  const can::CanopenBus& bus() const { return bus_; }
  /// The index of node `id` in nodes(), −1 when it is not on the bus.
  int index_of(unsigned id) const;
  /// EMCY frames per node (same order).
  std::span<const std::uint64_t> emcy_counts() const { return emcy_counts_; }
  const DriveCounters& counters() const { return counters_; }

 private:
  bool last_read_ = false;
  struct Status {
    std::uint32_t key;  // id | extended << 31
    const can::Message* message;
    const can::Signal* signal;
    std::size_t node;
  };
  const can::CanopenBus& bus_;
  std::vector<DriveSample> nodes_;
  std::vector<std::uint64_t> emcy_counts_;
  std::vector<Status> status_;
  DriveCounters counters_;
};

}  // namespace toolpose::machine
