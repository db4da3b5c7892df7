#include "toolpose/machine/axis_decoder.hpp"

#include <algorithm>
#include <charconv>

#include "toolpose/can/canopen.hpp"
#include "toolpose/can/decode.hpp"
#include "toolpose/machine/machine_file.hpp"
#include "toolpose/machine/names.hpp"
#include "toolpose/machine/units.hpp"

namespace toolpose::machine {
namespace {

std::uint32_t key_of(std::uint32_t id, bool extended) {
  return id | (extended ? 0x80000000u : 0u);
}

[[noreturn]] void fail(const Machine& m, const std::string& path, const std::string& why) {
  throw InputFileError(m.source + ": " + path + ": " + why);
}

// " (closest: A, B, C)": the three signal names of the DBC nearest to `name`.
std::string closest_signals(const can::Database& db, std::string_view name) {
  std::vector<std::pair<std::size_t, const std::string*>> all;
  for (const can::Message& m : db.messages) {
    for (const can::Signal& s : m.signals) all.push_back({edit_distance(name, s.name), &s.name});
  }
  if (all.empty()) return " (the DBC has no signals)";
  std::stable_sort(all.begin(), all.end(),
                   [](const auto& a, const auto& b) { return a.first < b.first; });
  std::string out = " (closest: ";
  for (std::size_t k = 0; k < std::min<std::size_t>(3, all.size()); ++k)
    out += (k ? ", " : "") + *all[k].second;
  return out + ")";
}

std::string shortest(double v) {
  char buf[32];
  const auto [end, ec] = std::to_chars(buf, buf + sizeof buf, v);
  return std::string(buf, end);
}

// The signal's unit against the joint's: refused when both are lengths or angles that differ
// (or one is a length and the other an angle) unless the file gave a scale; a warning when the
// signal's unit is neither.
void check_units(const Machine& m, const JointValue& joint, const AxisMapping& a,
                 const can::Signal& s, std::vector<std::string>& warnings) {
  const auto joint_unit = length_or_angle_unit(joint.unit);
  if (!joint_unit || s.unit.empty()) return;  // quaternion components; a unit-less signal
  const std::string path = "axes." + joint.name;
  const auto signal_unit = length_or_angle_unit(s.unit);
  if (!signal_unit) {
    warnings.push_back(path + ": signal " + s.name + " is in '" + s.unit +
                       "', which is neither a length nor an angle (joint " + joint.name +
                       " is in " + joint.unit + ")");
    return;
  }
  if (a.scale_given) return;
  if (signal_unit->quantity != joint_unit->quantity) {
    fail(m, path,
         "signal " + s.name + " is in " + s.unit + ", joint " + joint.name + " in " + joint.unit +
             ": " + (signal_unit->quantity == Quantity::length ? "a length" : "an angle") +
             " cannot drive " +
             (joint_unit->quantity == Quantity::length ? "a length" : "an angle") +
             "; give \"scale\" if the DBC's unit is wrong");
  }
  if (signal_unit->to_interface != joint_unit->to_interface) {
    fail(m, path,
         "signal " + s.name + " is in " + s.unit + ", joint " + joint.name + " in " + joint.unit +
             ": give \"scale\": " + shortest(signal_unit->to_interface / joint_unit->to_interface));
  }
}

// A DBC signal of axis `a` (its position, field "signal", or its velocity, "velocity_signal"):
// `Message.Signal`, or a signal name that must be in one message only.
void resolve_signal(const Machine& m, const can::Database& db, const std::string& path,
                    const std::string& message_name, const std::string& signal_name,
                    const can::Message*& message, const can::Signal*& signal) {
  if (!message_name.empty()) {
    message = db.find_message(message_name);
    if (!message) fail(m, path, "no message '" + message_name + "' in the DBC");
    signal = message->find_signal(signal_name);
    if (!signal) {
      fail(m, path,
           "message '" + message_name + "' has no signal '" + signal_name + "'" +
               closest_signals(db, signal_name));
    }
    return;
  }
  for (const can::Message& candidate : db.messages) {
    if (const can::Signal* s = candidate.find_signal(signal_name)) {
      if (signal) {
        fail(m, path,
             "signal '" + signal_name + "' is in messages '" + message->name + "' and '" +
                 candidate.name + "': write it as Message.Signal");
      }
      message = &candidate;
      signal = s;
    }
  }
  if (!signal)
    fail(m, path, "no signal '" + signal_name + "' in the DBC" + closest_signals(db, signal_name));
}

// A CANopen object of node `node` (at `path`: an axis's "object" or "velocity_object", the
// active tool's): its node's TPDO that maps it. An object not mapped is refused when `required`,
// else left null.
void resolve_object(const Machine& m, const can::Database& db, const std::string& path,
                    unsigned node, const std::string& object, bool required,
                    const can::Message*& message, const can::Signal*& signal) {
  std::string mapped;
  for (const can::Message& candidate : db.messages) {
    if (can::pdo_node(candidate) != node) continue;
    for (const can::Signal& s : candidate.signals) {
      if (mapped.find(s.name) == std::string::npos) mapped += (mapped.empty() ? "" : ", ") + s.name;
    }
    if (const can::Signal* s = candidate.find_signal(object)) {
      if (signal) {
        fail(m, path,
             "node " + std::to_string(node) + " maps " + object + " in " + message->name + " and " +
                 candidate.name + ": which one is the axis?");
      }
      message = &candidate;
      signal = s;
    }
  }
  if (!signal && required) {
    fail(
        m, path,
        "object " + object + " is mapped by no TPDO of node " + std::to_string(node) +
            (mapped.empty() ? " (the node has no valid TPDO)" : " (its TPDOs map " + mapped + ")"));
  }
}

// A velocity signal's unit against the joint's per second: refused when it is another rate
// unit (rpm for a joint in deg, m/min for one in mm) unless velocity_scale is given; a warning
// when it is no rate unit at all.
void check_rate_units(const Machine& m, const JointValue& joint, const AxisMapping& a,
                      const can::Signal& s, std::vector<std::string>& warnings) {
  const auto joint_unit = length_or_angle_unit(joint.unit);
  if (!joint_unit || s.unit.empty() || a.velocity_scale_given) return;
  const std::string path = "axes." + joint.name + ".velocity_signal";
  const auto signal_unit = rate_unit(s.unit);
  if (!signal_unit) {
    warnings.push_back(path + ": signal " + s.name + " is in '" + s.unit +
                       "', which is no velocity unit (joint " + joint.name + " is in " +
                       joint.unit + "/s)");
    return;
  }
  if (signal_unit->quantity != joint_unit->quantity) {
    fail(m, path,
         "signal " + s.name + " is in " + s.unit + ", joint " + joint.name + " in " + joint.unit +
             "/s: give \"velocity_scale\" if the DBC's unit is wrong");
  }
  if (signal_unit->to_interface != joint_unit->to_interface) {
    fail(m, path,
         "signal " + s.name + " is in " + s.unit + ", joint " + joint.name + " in " + joint.unit +
             "/s: give \"velocity_scale\": " +
             shortest(signal_unit->to_interface / joint_unit->to_interface));
  }
}

}  // namespace

AxisDecoder::AxisDecoder(const Machine& m, const can::Database& db) : axis_count_(m.values.size()) {
  for (std::size_t v = 0; v < m.values.size(); ++v) {
    const std::string& name = m.values[v].name;
    const auto it = std::find_if(m.axes.begin(), m.axes.end(),
                                 [&](const AxisMapping& a) { return a.joint == name; });
    if (it == m.axes.end()) {
      fail(m, "axes", "joint '" + name + "' has no CAN signal: every movable joint needs one");
    }
    const can::Message* message = nullptr;
    const can::Signal* signal = nullptr;
    if (it->node != 0) {
      resolve_object(m, db, "axes." + name + ".object", it->node, it->signal, true, message,
                     signal);
    } else {
      resolve_signal(m, db, "axes." + name + ".signal", it->message, it->signal, message, signal);
    }
    const std::string path = "axes." + name + (it->node ? "" : ".signal");
    for (std::size_t k = 0; k < bound_.size(); ++k) {
      if (bound_[k].signal == signal) {
        fail(m, path,
             (it->node ? "object " + signal->name + " of node " + std::to_string(it->node)
                       : "signal " + signal->name) +
                 " is bound to joint " + m.values[k].name +
                 " already: two joints cannot be bound to one " + (it->node ? "object" : "signal"));
      }
    }
    check_units(m, m.values[v], *it, *signal, warnings_);
    bound_.push_back({message, signal, it->scale, it->offset});
    add_binding(m, path, message,
                {static_cast<int>(v), signal, it->scale, can::exact_divisor(it->scale), it->offset,
                 Kind::value});
    bind_velocity(m, db, *it, static_cast<int>(v));
  }
  if (m.tools) bind_tool(m, db, m.tools->active);
  if (!m.channels.empty() && m.channels[0].reference) bind_reference(m, db, m.channels[0]);
  std::sort(entries_.begin(), entries_.end(),
            [](const Entry& a, const Entry& b) { return a.key < b.key; });
  for (std::size_t k = 0; k < entries_.size(); ++k) {
    if (entries_[k].key < standard_index_.size())
      standard_index_[entries_[k].key] = static_cast<std::int16_t>(k);
  }
}

void AxisDecoder::bind_velocity(const Machine& m, const can::Database& db, const AxisMapping& a,
                                int value) {
  velocity_bound_.emplace_back();
  if (a.velocity_signal.empty()) return;
  const can::Message* message = nullptr;
  const can::Signal* signal = nullptr;
  const std::string path = "axes." + a.joint + (a.node ? ".velocity_object" : ".velocity_signal");
  if (a.node != 0) {
    resolve_object(m, db, path, a.node, a.velocity_signal, a.velocity_required, message, signal);
    if (!signal) return;  // 0x606C not mapped: rates from the positions
  } else {
    resolve_signal(m, db, path, a.velocity_message, a.velocity_signal, message, signal);
    check_rate_units(m, m.values[value], a, *signal, warnings_);
  }
  for (const Bound& b : bound_) {
    if (b.signal == signal) {
      fail(m, path, signal->name + " is a joint's position already: it cannot be a velocity");
    }
  }
  velocity_bound_.back() = Bound{message, signal, a.velocity_scale, 0};
  add_binding(
      m, path, message,
      {value, signal, a.velocity_scale, can::exact_divisor(a.velocity_scale), 0, Kind::rate});
}

void AxisDecoder::bind_tool(const Machine& m, const can::Database& db,
                            const ActiveToolSource& source) {
  if (source.kind == ActiveToolSource::Kind::option) return;
  const can::Message* message = nullptr;
  const can::Signal* signal = nullptr;
  std::string path;
  if (source.kind == ActiveToolSource::Kind::canopen) {
    path = "tools.active.object";
    resolve_object(m, db, path, source.node,
                   can::canopen_object_name(source.object_index, source.object_sub), true, message,
                   signal);
  } else {
    path = "tools.active.signal";
    const auto dot = source.signal.find('.');
    resolve_signal(m, db, path, dot == std::string::npos ? "" : source.signal.substr(0, dot),
                   dot == std::string::npos ? source.signal : source.signal.substr(dot + 1),
                   message, signal);
  }
  check_free(m, path, signal, "the tool number");
  tool_bound_ = {message, signal, 1, 0};
  add_binding(m, path, message, {-1, signal, 1, 1, 0, Kind::tool});
}

void AxisDecoder::check_free(const Machine& m, const std::string& path, const can::Signal* signal,
                             std::string_view what) const {
  for (std::size_t k = 0; k < bound_.size(); ++k) {
    if (bound_[k].signal == signal || velocity_bound_[k].signal == signal) {
      fail(m, path,
           signal->name + " is bound to joint " + m.values[k].name +
               " already: " + std::string(what) + " needs a signal of its own");
    }
  }
  if (tool_bound_.signal == signal) {
    fail(m, path,
         signal->name + " is the active tool's already: " + std::string(what) +
             " needs a signal of its own");
  }
}

// A channel's reference picked by a signal (docs/interface.md, "Channels and buses").
void AxisDecoder::bind_reference(const Machine& m, const can::Database& db, const Channel& c) {
  const can::Message* message = nullptr;
  const can::Signal* signal = nullptr;
  const std::string path = c.reference->path + ".signal";
  resolve_signal(m, db, path, c.reference->message, c.reference->signal, message, signal);
  check_free(m, path, signal, "the reference's selector");
  reference_bound_ = {message, signal, 1, 0};
  add_binding(m, path, message, {-1, signal, 1, 1, 0, Kind::reference});
}

void AxisDecoder::add_binding(const Machine& m, const std::string& path,
                              const can::Message* message, const Binding& binding) {
  const std::uint32_t key = key_of(message->id, message->extended);
  auto entry =
      std::find_if(entries_.begin(), entries_.end(), [&](const Entry& e) { return e.key == key; });
  if (entry == entries_.end()) {
    entries_.push_back({key, message, {}});
    entry = entries_.end() - 1;
  }
  if (entry->bindings.size() == kMaxSamplesPerFrame) {
    fail(m, path, "more than 16 axes in one message");
  }
  entry->bindings.push_back(binding);
}

FrameClass AxisDecoder::decode(const can::CanFrame& frame,
                               std::span<AxisSample, kMaxSamplesPerFrame> out,
                               std::size_t& count) const {
  count = 0;
  if (frame.error || frame.remote) return FrameClass::unmapped;
  const std::uint32_t key = key_of(frame.id, frame.extended);
  const Entry* it;
  if (key < standard_index_.size()) {
    const int k = standard_index_[key];
    if (k < 0) return FrameClass::unmapped;
    it = &entries_[static_cast<std::size_t>(k)];
  } else {
    const auto found = std::lower_bound(entries_.begin(), entries_.end(), key,
                                        [](const Entry& e, std::uint32_t k) { return e.key < k; });
    if (found == entries_.end() || found->key != key) return FrameClass::unmapped;
    it = &*found;
  }
  bool short_frame = false;
  for (const Binding& b : it->bindings) {
    can::SignalValue v;
    switch (can::decode_signal(*it->message, *b.signal, frame.payload(), v)) {
      case can::DecodeStatus::ok:
        out[count++] = {
            b.axis,
            (b.scale_divisor != 0 ? v.value / b.scale_divisor : b.scale * v.value) + b.offset,
            v.out_of_range,
            b.kind == Kind::rate,
            b.kind == Kind::tool,
            b.kind == Kind::reference};
        break;
      case can::DecodeStatus::too_short:
        short_frame = true;
        break;
      case can::DecodeStatus::not_present:
        break;
    }
  }
  if (short_frame) {
    count = 0;  // never use part of a frame that is broken
    return FrameClass::decode_error;
  }
  return count > 0 ? FrameClass::decoded : FrameClass::unmapped;
}

std::vector<AxisDecoder::MappedId> AxisDecoder::mapped_ids() const {
  std::vector<MappedId> ids;
  for (const Entry& e : entries_) ids.push_back({e.message->id, e.message->extended});
  return ids;
}

std::vector<AxisDecoder::MappedId> receive_ids(const MachineSetup& setup) {
  std::vector<AxisDecoder::MappedId> ids = axis_decoder_of(setup)->mapped_ids();
  auto add = [&](std::uint32_t id, bool extended) {
    for (const auto& e : ids) {
      if (e.id == id && e.extended == extended) return;
    }
    ids.push_back({id, extended});
  };
  if (setup.canopen) {
    for (const can::Message& m : setup.dbc->messages) add(m.id, m.extended);  // the statuswords
    add(0x000, false);
    for (const can::CanopenNode& n : setup.canopen->nodes) {
      add(0x080 + n.id, false);
      add(0x700 + n.id, false);
    }
  }
  if (setup.machine->sync_cob_id) add(*setup.machine->sync_cob_id, false);
  return ids;
}

std::shared_ptr<const AxisDecoder> axis_decoder_of(const MachineSetup& setup) {
  if (setup.decoder) return setup.decoder;
  return std::make_shared<const AxisDecoder>(*setup.machine, *setup.dbc);
}

MachineSetup channel_setup(const MachineSetup& whole, std::size_t k) {
  if (!whole.machine->channels_given) return whole;
  MachineSetup s = whole;
  s.machine = std::make_shared<const Machine>(channel_machine(*whole.machine, k));
  s.decoder = std::make_shared<const AxisDecoder>(*s.machine, *s.dbc);
  s.tools = s.machine->tools ? std::make_shared<ToolBoard>(s.machine->tools->table) : nullptr;
  return s;
}

MachineSetup load_setup(const std::string& machine_path, const std::string& dbc_override) {
  MachineSetup s;
  if (machine_path.empty()) {
    s.machine =
        std::shared_ptr<const Machine>(std::shared_ptr<const Machine>{}, &default_machine());
  } else {
    s.machine = std::make_shared<const Machine>(load_machine_file(machine_path));
  }
  std::string path = dbc_override.empty() ? s.machine->dbc_path : dbc_override;
  if (path.empty() && machine_path.empty()) {
    s.dbc = std::shared_ptr<const can::Database>(std::shared_ptr<const can::Database>{},
                                                 &can::default_dbc());
    s.dbc_name = "<embedded mill-turn.dbc>";
  } else if (s.machine->canopen && dbc_override.empty()) {
    auto bus = std::make_shared<can::CanopenBus>(*s.machine->canopen);
    for (can::CanopenNode& node : bus->nodes) {
      if (node.eds_path.empty()) continue;
      const can::EdsFile eds = can::load_eds_file(node.eds_path);
      node.tpdos =
          can::eds_tpdos(eds, can::eds_node_id(eds, node.id, "the machine file uses it for node"));
    }
    try {
      s.dbc = std::make_shared<const can::Database>(can::pdo_database(*bus));
    } catch (const std::invalid_argument& e) {
      throw InputFileError(s.machine->source + ": can.canopen: " + e.what());
    }
    s.canopen = std::move(bus);
    s.dbc_name = "<CANopen TPDOs>";
  } else if (path.empty() && s.machine->default_layout) {
    s.dbc = std::make_shared<const can::Database>(default_layout_dbc(*s.machine));
    s.dbc_name = "<default layout>";
  } else if (path.empty()) {
    throw InputFileError(s.machine->source + ": can: missing: no can.dbc names the DBC file");
  } else {
    try {
      s.dbc = std::make_shared<const can::Database>(can::load_dbc_file(path));
    } catch (const can::DbcError& e) {
      // A DBC the machine file names but that is not there: name the machine file and key too.
      if (!dbc_override.empty() ||
          std::string_view(e.what()).find(": cannot open DBC file") == std::string_view::npos)
        throw;
      throw InputFileError(s.machine->source + ": can.dbc: " + e.what());
    }
    s.dbc_name = path;
  }
  s.decoder = std::make_shared<const AxisDecoder>(*s.machine, *s.dbc);
  if (s.machine->tools) s.tools = std::make_shared<ToolBoard>(s.machine->tools->table);
  for (const std::string& w : s.decoder->warnings())
    s.warnings.push_back(s.machine->source + ": " + w);
  if (!s.dbc->warnings.empty()) {
    s.warnings.push_back(s.dbc_name + ": " + std::to_string(s.dbc->warnings.size()) +
                         " warnings (toolpose decode --check --dbc FILE lists them)");
  }
  return s;
}

}  // namespace toolpose::machine
