#include "toolpose/machine/drive_monitor.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "toolpose/can/decode.hpp"

namespace toolpose::machine {

double DriveSample::heartbeat_age_ms(std::int64_t now_ns) const {
  if (heartbeat_ns == can::kNoTimestamp || now_ns == can::kNoTimestamp) {
    return std::numeric_limits<double>::quiet_NaN();
  }
  // A heartbeat after the pose's SYNC but before the pose was formed is not from the future.
  return std::max(0.0, static_cast<double>(now_ns - heartbeat_ns) / 1e6);
}

bool DriveSample::heartbeat_lost(std::int64_t now_ns, double timeout_ms) const {
  const double age = heartbeat_age_ms(now_ns);
  return !std::isnan(age) && age > timeout_ms;
}

DriveMonitor::DriveMonitor(const can::CanopenBus& bus, const can::Database& pdos)
    : bus_(bus), nodes_(bus.nodes.size()), emcy_counts_(bus.nodes.size(), 0) {
  for (const can::Message& m : pdos.messages) {
    const int node = index_of(can::pdo_node(m));
    if (node < 0) continue;
    const bool bound = std::any_of(status_.begin(), status_.end(), [&](const Status& st) {
      return st.node == static_cast<std::size_t>(node);
    });
    if (bound) continue;  // the first TPDO that maps it wins
    if (const can::Signal* s = m.find_signal("0x6041")) {
      status_.push_back(
          {m.id | (m.extended ? 0x80000000u : 0u), &m, s, static_cast<std::size_t>(node)});
    }
  }
}

int DriveMonitor::index_of(unsigned id) const {
  for (std::size_t k = 0; k < bus_.nodes.size(); ++k) {
    if (bus_.nodes[k].id == id) return static_cast<int>(k);
  }
  return -1;
}

can::CanopenKind DriveMonitor::on_frame(const can::CanFrame& frame) {
  const can::CanopenFrame c = can::classify_canopen(frame, bus_.sync_cob_id);
  const auto payload = frame.payload();
  const int node = c.node ? index_of(c.node) : -1;
  last_read_ = false;
  switch (c.kind) {
    case can::CanopenKind::sync:
      ++counters_.sync_frames;
      last_read_ = true;
      break;
    case can::CanopenKind::heartbeat: {
      ++counters_.heartbeat_frames;
      if (payload.size() != 1) {
        ++counters_.malformed_frames;
        break;
      }
      if (node < 0) break;
      last_read_ = true;
      DriveSample& d = nodes_[static_cast<std::size_t>(node)];
      d.nmt = can::nmt_state_of(payload[0]);
      d.heartbeat_ns = frame.timestamp_ns;
      if (d.nmt == can::NmtState::boot_up) {
        // A node that boots up has reset: its emergency and its statusword are gone.
        d.emcy_active = false;
        d.has_statusword = false;
      }
      break;
    }
    case can::CanopenKind::emcy: {
      ++counters_.emcy_frames;
      const auto e = can::decode_emcy(payload);
      if (!e) {
        ++counters_.malformed_frames;
        break;
      }
      if (node < 0) break;
      last_read_ = true;
      ++emcy_counts_[static_cast<std::size_t>(node)];
      DriveSample& d = nodes_[static_cast<std::size_t>(node)];
      d.emcy_active = e->code != 0x0000;  // 0x0000: error reset / no error
      d.emcy_code = e->code;
      d.emcy_register = e->error_register;
      d.emcy_time_ns = frame.timestamp_ns;
      break;
    }
    case can::CanopenKind::nmt: {
      ++counters_.nmt_frames;
      const auto cmd = can::decode_nmt(payload);
      if (!cmd) {
        ++counters_.malformed_frames;
        break;
      }
      // The command says what the master wants; the node's own heartbeat says what it is. Until
      // that heartbeat comes, the commanded state is the best knowledge (a stopped node stops
      // sending PDOs at once).
      last_read_ = true;
      for (std::size_t k = 0; k < nodes_.size(); ++k) {
        if (cmd->node == 0 || bus_.nodes[k].id == cmd->node) nodes_[k].nmt = cmd->resulting_state();
      }
      break;
    }
    case can::CanopenKind::sdo:
    case can::CanopenKind::other: {
      if (frame.error || frame.remote) break;
      const std::uint32_t key = frame.id | (frame.extended ? 0x80000000u : 0u);
      for (const Status& s : status_) {
        if (s.key != key) continue;
        can::SignalValue v;
        if (can::decode_signal(*s.message, *s.signal, payload, v) == can::DecodeStatus::ok) {
          DriveSample& d = nodes_[s.node];
          d.statusword = static_cast<std::uint16_t>(v.raw);
          d.has_statusword = true;
          last_read_ = true;
        }
      }
      break;
    }
  }
  return c.kind;
}

}  // namespace toolpose::machine
