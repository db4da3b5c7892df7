// The frames of a simulated machining program (generate_sim_frames, docs/interface.md, "sim"):
// the machine's messages, the program's values each cycle, each cycle's frames in time order.
#include "sim_command.hpp"
#include "sim_tools.hpp"

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <limits>
#include <optional>
#include <ostream>
#include <string_view>

#include "toolpose/can/candump.hpp"
#include "toolpose/can/canopen.hpp"
#include "toolpose/can/decode.hpp"
#include "toolpose/kinematics/angles.hpp"
#include "toolpose/machine/machine_file.hpp"
#include "toolpose/machine/pose.hpp"
#include "toolpose/machine/pose_json.hpp"

namespace toolpose::tools {

namespace kin = toolpose::kinematics;

namespace {

struct Channel {
  int value;  // index into Machine::values
  const can::Signal* signal;
  double scale;
  double offset;
  bool rate = false;  // the value's velocity signal (its rate, mm/s or deg/s)
};

struct Message {
  const can::Message* message;
  std::vector<Channel> channels;
  std::size_t node = 0;                     // CANopen: index into the bus's nodes
  const can::Signal* statusword = nullptr;  // CANopen: 0x6041, when this PDO maps it
};

constexpr std::int64_t kNever = std::numeric_limits<std::int64_t>::max();

// "X@1.5" → per node of the axis X, the time (ns after the start) of the event; refused past the
// program's end (`duration_s`), where it could not happen.
void parse_node_events(const std::vector<std::string>& specs, const char* option,
                       const machine::MachineSetup& setup, double duration_s,
                       std::vector<std::int64_t>& at_ns) {
  for (const std::string& spec : specs) {
    const auto sign = spec.rfind('@');
    if (!setup.canopen) {
      throw UsageError(std::string(option) + ": needs a CANopen machine (can.canopen)");
    }
    const std::string axis = spec.substr(0, sign == std::string::npos ? spec.size() : sign);
    double seconds = -1;
    if (sign != std::string::npos) {
      try {
        std::size_t used = 0;
        seconds = std::stod(spec.substr(sign + 1), &used);
        if (used != spec.size() - sign - 1) seconds = -1;
      } catch (const std::exception&) {
        seconds = -1;
      }
    }
    if (!(seconds >= 0) || seconds > 1e7) {
      throw UsageError(std::string(option) + ": expected AXIS@SECONDS, got '" + spec + "'");
    }
    if (seconds > duration_s) {
      char end[32];
      std::snprintf(end, sizeof end, "%g", duration_s);
      throw UsageError(std::string(option) + ": " + spec + " is after the end of the program (" +
                       end + " s: give a time up to --duration)");
    }
    const auto mapping =
        std::find_if(setup.machine->axes.begin(), setup.machine->axes.end(),
                     [&](const machine::AxisMapping& a) { return a.joint == axis; });
    if (mapping == setup.machine->axes.end() || mapping->node == 0) {
      throw UsageError(std::string(option) + ": no CANopen axis '" + axis + "'");
    }
    for (std::size_t k = 0; k < setup.canopen->nodes.size(); ++k) {
      if (setup.canopen->nodes[k].id == mapping->node) {
        at_ns[k] = std::min(at_ns[k], static_cast<std::int64_t>(std::llround(seconds * 1e9)));
      }
    }
  }
}

// The synchronous TPDO of `message`'s node with its COB-ID, or nullptr.
const can::Tpdo* tpdo_of(const can::CanopenBus& bus, const can::Message& message) {
  const can::CanopenNode* node = bus.find_node(can::pdo_node(message));
  if (!node) return nullptr;
  for (const can::Tpdo& p : node->tpdos) {
    if (p.cob_id == message.id && p.extended == message.extended) return &p;
  }
  return nullptr;
}

// The machine's geometry for the IK, checked against its own forward kinematics.
kin::MillTurnGeometry geometry_of(const machine::Machine& m, int x, int y, int z, int c,
                                  const machine::Tool* tool) {
  machine::PoseSolver solver(m);
  solver.set_tool(tool);
  machine::Pose pose;
  std::vector<double> values(m.values.size(), 0.0);
  solver.solve(values, kin::EulerOrder::ZYX, pose);
  kin::MillTurnGeometry g;
  g.tip_offset = pose.T_reference_tool.p;  // at C = 0 the spindle frame is the base frame
  g.has_z = z >= 0;
  const double samples[][4] = {{37, 11, 5, 33}, {-8, 3, -2, -140}, {120, -40, 9, 271}};
  for (const auto& s : samples) {
    std::fill(values.begin(), values.end(), 0.0);
    values[x] = s[0];
    values[y] = s[1];
    if (z >= 0) values[z] = s[2];
    values[c] = s[3];
    solver.solve(values, kin::EulerOrder::ZYX, pose);
    const Eigen::Vector3d expected =
        kin::tool_tip_in_spindle(g, {s[0], s[1], z >= 0 ? s[2] : 0.0, kin::deg_to_rad(s[3])});
    if ((pose.T_reference_tool.p - expected).norm() > 1e-6) {
      throw machine::InputFileError(
          m.source + ": machine '" + m.name +
          "' is not an X/Y/(Z)/C mill-turn with the spindle turning about "
          "base z and slides along base x, y, z: sim cannot drive it");
    }
  }
  return g;
}

int value_index(const machine::Machine& m, const char* name) {
  auto v = m.find_value(name);
  return v ? *v : -1;
}

// The sweep program: every movable value at time t of a sweep lasting `duration_s`.
void sweep_values(const machine::Machine& m, double t, double duration_s,
                  std::vector<double>& values) {
  const double phase = duration_s > 0 ? t / duration_s : 0;  // 0 → 1 over the program
  const double there_and_back = (1 - std::cos(2 * kin::kPi * phase)) / 2;  // 0 → 1 → 0, smooth
  for (std::size_t i = 0; i < m.values.size(); ++i) {
    const machine::JointValue& v = m.values[i];
    if (v.limits) {
      values[i] = v.limits->lower + (v.limits->upper - v.limits->lower) * there_and_back;
    } else if (v.angle) {
      values[i] = 360 * phase;  // continuous: one turn
    } else if (v.unit == "mm") {
      values[i] = 100 * there_and_back;
    } else {  // a quaternion component: a turn about the joint's z axis
      const double half = kin::kPi * phase;
      const char c = v.name.back();
      values[i] = c == 'w' ? std::cos(half) : c == 'z' ? std::sin(half) : 0.0;
    }
  }
}

}  // namespace

// five-axis: the machine's X, Y, Z put the tool tip at a point of the base frame for a B angle
// (tool centre point control), from the kinematics: p(X, Y, Z, B) = p(0, 0, 0, B) + A·(X, Y, Z)
// for slides that carry the head, A the slides' Jacobian columns.
class TipControl {
 public:
  TipControl(const machine::Machine& m, int x, int y, int z, int b)
      : solver_(m, {0, m.tool_index}), x_(x), y_(y), z_(z), b_(b), zero_(m.values.size()) {}

  void set_tool(const machine::Tool* tool) { solver_.set_tool(tool); }

  void place(const Eigen::Vector3d& tip_in_base, double b_deg, std::vector<double>& values) {
    std::fill(zero_.begin(), zero_.end(), 0.0);
    zero_[static_cast<std::size_t>(b_)] = b_deg;
    Eigen::Matrix<double, 6, Eigen::Dynamic> J;
    const Eigen::Vector3d p0 = solver_.jacobian(zero_, J).p;
    Eigen::Matrix3d A;
    A << J.col(x_).head<3>(), J.col(y_).head<3>(), J.col(z_).head<3>();
    const Eigen::Vector3d xyz = A.colPivHouseholderQr().solve(tip_in_base - p0);
    values[static_cast<std::size_t>(x_)] = xyz.x();
    values[static_cast<std::size_t>(y_)] = xyz.y();
    values[static_cast<std::size_t>(z_)] = xyz.z();
    values[static_cast<std::size_t>(b_)] = b_deg;
  }

 private:
  machine::PoseSolver solver_;
  int x_, y_, z_, b_;
  std::vector<double> zero_;
};

namespace {

// The options a program needs, checked before anything is made.
SimProgram checked_program(const SimOptions& o) {
  const auto program = parse_sim_program(o.program);
  if (!program) throw UsageError("unknown program '" + o.program + "'");
  check_sim_params(*program, o);
  if (!(o.rate_hz > 0) || o.rate_hz > 1e6) throw UsageError("--rate: must be in (0, 1000000]");
  if (!(o.duration_s >= 0) || o.duration_s > 1e7) throw UsageError("--duration: must be ≥ 0");
  if (o.params.holes < 1) throw UsageError("--holes: must be at least 1");
  if (!(o.start_s >= 0) || o.start_s > 9e9) throw UsageError("--start: must be ≥ 0");
  can::CanFrame probe;
  if (!probe.set_interface(o.interface)) throw UsageError("--interface: longer than 15 characters");
  return *program;
}

// One run of a program (generate_sim_frames): the machine's messages, the program's values each
// cycle, and the frames of each cycle in time order.
class SimRun {
 public:
  SimRun(const SimOptions& o, const machine::MachineSetup& setup,
         const std::function<void(const can::CanFrame&)>& on_frame)
      : o_(o),
        setup_(setup),
        m_(*setup.machine),
        on_frame_(on_frame),
        program_(checked_program(o)),
        sweep_(program_ == SimProgram::sweep),
        five_axis_(program_ == SimProgram::five_axis),
        x_(value_index(m_, "X")),
        y_(value_index(m_, "Y")),
        z_(value_index(m_, "Z")),
        b_(value_index(m_, "B")),
        c_(value_index(m_, "C")),
        resolved_(machine::axis_decoder_of(setup)),
        tool_signal_(resolved_->tool_bound()),
        bus_(setup.canopen.get()),
        sync_id_(m_.sync_cob_id),
        period_ns_(static_cast<std::int64_t>(std::llround(1e9 / o.rate_hz))),
        cycles_(static_cast<std::int64_t>(std::floor(o.duration_s * o.rate_hz + 1e-9)) + 1),
        program_duration_(static_cast<double>((cycles_ - 1) * period_ns_) / 1e9),
        start_ns_(static_cast<std::int64_t>(std::llround(o.start_s * 1e9))),
        values_(m_.values.size(), 0.0),
        held_(m_.values.size(), 0.0),
        rates_(m_.values.size(), 0.0),
        ahead_(m_.values.size()),
        behind_(m_.values.size()),
        outside_(m_.values.size(), 0) {
    check_joints();
    choose_tools();
    bind_messages();
    gap_ns_ = std::min<std::int64_t>(120'000,
                                     period_ns_ / static_cast<std::int64_t>(messages_.size() + 1));
    frame_.set_interface(o.interface);
    // The tool number goes out every 10 ms and at each change, half a period before the cycle it
    // applies to: between bursts, as a PLC's cyclic state message. On a CANopen bus it is in its
    // node's TPDO, on every SYNC.
    tool_refresh_cycles_ =
        std::max<std::int64_t>(1, std::llround(10e6 / static_cast<double>(period_ns_)));
  }

  std::vector<std::string> run() {
    power_up();
    for (std::int64_t k = 0; k < cycles_; ++k) cycle(k);
    emit_until(kNever);
    return warnings();
  }

 private:
  void check_joints() {
    const std::size_t expected = 3 + (z_ >= 0 ? 1 : 0);
    if (five_axis_ && (x_ < 0 || y_ < 0 || z_ < 0 || b_ < 0 || c_ < 0 || m_.values.size() != 5)) {
      throw machine::InputFileError(m_.source + ": machine '" + m_.name +
                                    "': five-axis needs exactly the joints X, Y, Z, B, C");
    }
    if (five_axis_) tip_control_.emplace(m_, x_, y_, z_, b_);
    if (!sweep_ && !five_axis_ && (x_ < 0 || y_ < 0 || c_ < 0 || m_.values.size() != expected)) {
      throw machine::InputFileError(m_.source + ": machine '" + m_.name + "': " + o_.program +
                                    " needs exactly the joints X, Y, C (and optionally Z); sweep "
                                    "drives any machine");
    }
  }

  // The tools put in (docs/interface.md, "Tools"): when, and the frame that says so.
  void choose_tools() {
    tool_plan_ = plan_tools(o_, m_, tool_signal_.message != nullptr);
    tool_number_ = tool_at(0);
    if (m_.tools) tool_ = m_.tools->table.find(tool_number_);
    if (five_axis_) tip_control_->set_tool(tool_);
    if (!sweep_ && !five_axis_) geometry_ = geometry_of(m_, x_, y_, z_, c_, tool_);
  }

  std::int32_t tool_at(double t) const {
    std::int32_t n = tool_plan_.empty() ? 0 : tool_plan_.front().number;
    for (const ToolChange& change : tool_plan_) {
      if (change.at_s <= t + 1e-12) n = change.number;
    }
    return n;
  }

  Message& message_of(const can::Message* message) {
    auto it = std::find_if(messages_.begin(), messages_.end(),
                           [&](const Message& e) { return e.message == message; });
    if (it == messages_.end()) it = messages_.insert(messages_.end(), {message, {}});
    return *it;
  }

  // Which message carries which axis: the decoder's resolution, the one answer to that.
  void bind_messages() {
    const machine::AxisDecoder& decoder = *resolved_;
    for (std::size_t v = 0; v < decoder.bound().size(); ++v) {
      const machine::AxisDecoder::Bound& b = decoder.bound()[v];
      message_of(b.message).channels.push_back({static_cast<int>(v), b.signal, b.scale, b.offset});
    }
    for (std::size_t v = 0; v < decoder.velocity_bound().size(); ++v) {
      const machine::AxisDecoder::Bound& b = decoder.velocity_bound()[v];
      if (!b.message) continue;
      message_of(b.message).channels.push_back({static_cast<int>(v), b.signal, b.scale, 0, true});
    }
    fault_ns_.assign(bus_ ? bus_->nodes.size() : 0, kNever);
    silence_ns_ = fault_ns_;
    parse_node_events(o_.faults, "--fault", setup_, o_.duration_s, fault_ns_);
    parse_node_events(o_.silences, "--silence", setup_, o_.duration_s, silence_ns_);
    faulted_.assign(fault_ns_.size(), false);
    if (bus_) bind_pdos();
    std::sort(messages_.begin(), messages_.end(),
              [](const Message& a, const Message& b) { return a.message->id < b.message->id; });
    for (const Message& msg : messages_) {  // velocity signals on the bus: rates are computed
      for (const Channel& ch : msg.channels) have_rates_ = have_rates_ || ch.rate;
    }
  }

  // Every synchronous TPDO goes on the bus, those without an axis too (the statusword).
  void bind_pdos() {
    for (const can::Message& pdo : setup_.dbc->messages) {
      const can::Tpdo* tpdo = tpdo_of(*bus_, pdo);
      if (!tpdo || !tpdo->synchronous()) continue;
      Message& msg = message_of(&pdo);
      for (std::size_t k = 0; k < bus_->nodes.size(); ++k) {
        if (bus_->nodes[k].id == can::pdo_node(pdo)) msg.node = k;
      }
      msg.statusword = pdo.find_signal("0x6041");
    }
    messages_.erase(std::remove_if(messages_.begin(), messages_.end(),
                                   [&](const Message& e) {
                                     const can::Tpdo* t = tpdo_of(*bus_, *e.message);
                                     return !t || !t->synchronous();
                                   }),
                    messages_.end());
  }

  // The program's values at time t; `c_before` keeps C continuous.
  void program_values(double t, double c_before, std::vector<double>& out) {
    if (sweep_) {
      sweep_values(m_, t, program_duration_, out);
    } else if (five_axis_) {
      // C turns the part under a tool tip held on a line along the spindle axis at the helix
      // radius, descending; B swings; X, Y, Z keep the tip there: a helix on the part.
      const ProgramParams& p = o_.params;
      const double phase = program_duration_ > 0 ? t / program_duration_ : 0;
      const double tip_z = p.helix_z_start_mm + (p.helix_z_end_mm - p.helix_z_start_mm) * phase;
      tip_control_->place({p.helix_radius_mm, 0, tip_z},
                          p.tilt_deg * std::sin(2 * kin::kPi * phase), out);
      out[static_cast<std::size_t>(c_)] = p.rpm * 6 * t;
    } else {
      const AxisValues a =
          program_axes(program_, o_.params, geometry_, program_duration_, t, c_before);
      out[x_] = a.x_mm;
      out[y_] = a.y_mm;
      out[c_] = a.c_deg;
      if (z_ >= 0) out[z_] = 0;
    }
  }

  can::CanFrame protocol(std::uint32_t id, std::int64_t t_ns,
                         std::initializer_list<std::uint8_t> d) const {
    can::CanFrame p;
    p.set_interface(o_.interface);
    p.id = id;
    p.length = static_cast<std::uint8_t>(d.size());
    std::copy(d.begin(), d.end(), p.data.begin());
    p.timestamp_ns = t_ns;
    return p;
  }

  // Frames of one cycle other than the PDOs (heartbeats, EMCY), in time order with them.
  void emit_until(std::int64_t t_ns) {
    std::stable_sort(pending_.begin(), pending_.end(),
                     [](const can::CanFrame& a, const can::CanFrame& b) {
                       return a.timestamp_ns < b.timestamp_ns;
                     });
    std::size_t n = 0;
    for (; n < pending_.size() && pending_[n].timestamp_ns < t_ns; ++n) on_frame_(pending_[n]);
    pending_.erase(pending_.begin(), pending_.begin() + static_cast<std::ptrdiff_t>(n));
  }

  can::CanFrame tool_frame(std::int64_t k, std::int32_t number) const {
    const can::Message& msg = *tool_signal_.message;
    can::CanFrame p;
    p.set_interface(o_.interface);
    p.id = msg.id;
    p.extended = msg.extended;
    p.length = static_cast<std::uint8_t>(std::min<std::uint32_t>(msg.size, 8));
    can::insert_raw(*tool_signal_.signal,
                    can::raw_from_physical(*tool_signal_.signal, static_cast<double>(number)),
                    p.data);
    p.timestamp_ns = start_ns_ + k * period_ns_ - period_ns_ / 2;
    return p;
  }

  // Power-up: each node's boot-up message, then the master starts them all.
  void power_up() {
    if (!bus_) return;
    for (std::size_t n = 0; n < bus_->nodes.size(); ++n) {
      on_frame_(protocol(0x700 + bus_->nodes[n].id,
                         start_ns_ - 2'000'000 + static_cast<std::int64_t>(n) * 20'000, {0x00}));
    }
    on_frame_(protocol(0x000, start_ns_ - 1'000'000, {0x01, 0x00}));
  }

  void cycle(std::int64_t k) {
    const double t = static_cast<double>(k * period_ns_) / 1e9;
    change_tool(k, t);
    sample(t);
    const std::int64_t cycle_ns = k * period_ns_;
    if (bus_) heartbeats(cycle_ns);
    faults(cycle_ns);
    emit_until(start_ns_ + cycle_ns);
    if (sync_id_) on_frame_(protocol(*sync_id_, start_ns_ + cycle_ns, {}));
    for (std::size_t n = 0; n < messages_.size(); ++n) pdo(n, t, cycle_ns);
  }

  void change_tool(std::int64_t k, double t) {
    if (const std::int32_t n = tool_at(t); n != tool_number_) {
      tool_number_ = n;
      tool_ = m_.tools->table.find(n);
      if (five_axis_) tip_control_->set_tool(tool_);
      if (!sweep_ && !five_axis_) geometry_ = geometry_of(m_, x_, y_, z_, c_, tool_);
      if (tool_signal_.message && !bus_) pending_.push_back(tool_frame(k, tool_number_));
    } else if (tool_signal_.message && !bus_ && k % tool_refresh_cycles_ == 0) {
      pending_.push_back(tool_frame(k, tool_number_));
    }
  }

  // The cycle's values, the limits they leave, and (for velocity signals) their rates by
  // central differences over a microsecond.
  void sample(double t) {
    program_values(t, previous_c_, values_);
    for (std::size_t i = 0; i < values_.size(); ++i) {
      const auto& lim = m_.values[i].limits;
      if (lim && (values_[i] < lim->lower - 1e-9 || values_[i] > lim->upper + 1e-9)) ++outside_[i];
    }
    if (have_rates_) {
      constexpr double h = 1e-6;
      program_values(t + h, values_[c_ >= 0 ? c_ : 0], ahead_);
      program_values(std::max(0.0, t - h), values_[c_ >= 0 ? c_ : 0], behind_);
      for (std::size_t i = 0; i < rates_.size(); ++i) {
        rates_[i] = (ahead_[i] - behind_[i]) / (t + h - std::max(0.0, t - h));
      }
    }
    if (c_ >= 0) previous_c_ = values_[c_];
  }

  void heartbeats(std::int64_t cycle_ns) {
    constexpr std::int64_t kHeartbeatNs = 100'000'000;
    for (; next_heartbeat_ < cycle_ns + period_ns_; next_heartbeat_ += kHeartbeatNs) {
      for (std::size_t n = 0; n < bus_->nodes.size(); ++n) {
        const std::int64_t beat_ns =
            next_heartbeat_ + period_ns_ / 2 + static_cast<std::int64_t>(n) * 20'000;
        if (beat_ns < silence_ns_[n] && next_heartbeat_ >= cycle_ns) {
          pending_.push_back(protocol(0x700 + bus_->nodes[n].id, start_ns_ + beat_ns, {0x05}));
        }
      }
    }
  }

  void faults(std::int64_t cycle_ns) {
    for (std::size_t n = 0; n < faulted_.size(); ++n) {
      if (faulted_[n] || fault_ns_[n] > cycle_ns) continue;
      faulted_[n] = true;  // EMCY 0x7305 (incremental sensor 1 fault), error register: generic
      pending_.push_back(protocol(0x080 + bus_->nodes[n].id, start_ns_ + fault_ns_[n],
                                  {0x05, 0x73, 0x01, 0, 0, 0, 0, 0}));
      for (const Message& msg : messages_) {
        if (msg.node != n) continue;
        for (const Channel& ch : msg.channels) {
          if (!ch.rate) held_[static_cast<std::size_t>(ch.value)] = values_[ch.value];
        }
      }
    }
  }

  // Message n of the cycle: its signals filled, after the SYNC (or first, without one).
  void pdo(std::size_t n, double t, std::int64_t cycle_ns) {
    const can::Message& msg = *messages_[n].message;
    if (bus_ && silence_ns_[messages_[n].node] <= cycle_ns) return;
    can::CanFrame& f = frame_;
    f.id = msg.id;
    f.extended = msg.extended;
    f.fd = msg.size > 8;
    f.length = static_cast<std::uint8_t>(f.fd ? msg.size : std::min<std::uint32_t>(msg.size, 8));
    f.data.fill(0);
    for (const can::Signal& s : msg.signals) {  // drive status: "Operation enabled" if known
      for (const can::ValueDescription& vd : s.values) {
        if (vd.label == "Operation enabled")
          can::insert_raw(s, static_cast<std::uint64_t>(vd.value), f.data);
      }
    }
    const bool fault = bus_ && faulted_[messages_[n].node];
    if (const can::Signal* sw = messages_[n].statusword) {
      const auto state = fault ? can::Cia402State::fault : can::Cia402State::operation_enabled;
      can::insert_raw(*sw, can::cia402_statusword(state), f.data);
    }
    // A CANopen tool changer's TPDO carries the tool number on every SYNC. It follows the axes'
    // PDOs (a higher COB-ID), so the pose of its own period is formed before it and the next
    // period's pose is the first to use it: it carries the tool of the next cycle.
    if (&msg == tool_signal_.message) {
      const double next = tool_at(t + static_cast<double>(period_ns_) / 1e9);
      can::insert_raw(*tool_signal_.signal, can::raw_from_physical(*tool_signal_.signal, next),
                      f.data);
    }
    for (const Channel& ch : messages_[n].channels) {
      const double v = ch.rate ? (fault ? 0.0 : rates_[static_cast<std::size_t>(ch.value)])
                       : fault ? held_[static_cast<std::size_t>(ch.value)]
                               : values_[ch.value];
      const double physical = (v - ch.offset) / ch.scale;
      can::insert_raw(*ch.signal, can::raw_from_physical(*ch.signal, physical), f.data);
    }
    f.timestamp_ns =
        start_ns_ + cycle_ns + static_cast<std::int64_t>(n + (sync_id_ ? 1 : 0)) * gap_ns_;
    emit_until(f.timestamp_ns);
    on_frame_(f);
  }

  std::vector<std::string> warnings() const {
    std::vector<std::string> out;
    for (std::size_t i = 0; i < outside_.size(); ++i) {
      if (outside_[i] == 0) continue;
      const machine::Limits& lim = *m_.values[i].limits;
      std::string w = o_.program + ": " + std::to_string(outside_[i]) + " of " +
                      std::to_string(cycles_) + " cycles put " + m_.values[i].name +
                      " outside its limits [";
      machine::append_number(w, lim.lower);
      w += ", ";
      machine::append_number(w, lim.upper);
      w += "] " + m_.values[i].unit + " (the poses are marked invalid)";
      out.push_back(std::move(w));
    }
    return out;
  }

  const SimOptions& o_;
  const machine::MachineSetup& setup_;
  const machine::Machine& m_;
  const std::function<void(const can::CanFrame&)>& on_frame_;
  const SimProgram program_;
  const bool sweep_, five_axis_;
  const int x_, y_, z_, b_, c_;
  std::optional<TipControl> tip_control_;
  const std::shared_ptr<const machine::AxisDecoder> resolved_;  // held: the bounds point into it
  const machine::AxisDecoder::Bound tool_signal_;
  std::vector<ToolChange> tool_plan_;
  const machine::Tool* tool_ = nullptr;
  std::int32_t tool_number_ = 0;
  kin::MillTurnGeometry geometry_{};
  std::vector<Message> messages_;
  bool have_rates_ = false;
  const can::CanopenBus* bus_;
  std::vector<std::int64_t> fault_ns_, silence_ns_;
  std::vector<bool> faulted_;
  const std::optional<std::uint32_t> sync_id_;
  const std::int64_t period_ns_, cycles_;
  const double program_duration_;
  const std::int64_t start_ns_;
  std::int64_t gap_ns_ = 0;
  std::int64_t tool_refresh_cycles_ = 1;
  std::vector<double> values_, held_;  // held: a faulted drive's axis stays put
  double previous_c_ = 0;
  std::vector<double> rates_, ahead_, behind_;
  can::CanFrame frame_;
  std::vector<can::CanFrame> pending_;
  std::int64_t next_heartbeat_ = 0;    // relative to the start
  std::vector<std::int64_t> outside_;  // cycles outside each joint's limits
};

}  // namespace

std::vector<std::string> generate_sim_frames(
    const SimOptions& o, const machine::MachineSetup& setup,
    const std::function<void(const can::CanFrame&)>& on_frame) {
  return SimRun(o, setup, on_frame).run();
}

}  // namespace toolpose::tools
