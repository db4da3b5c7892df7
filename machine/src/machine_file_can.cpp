#include "machine_file_can.hpp"

#include <algorithm>
#include <charconv>

#include "toolpose/can/canopen.hpp"
#include "toolpose/machine/machine_file.hpp"
#include "toolpose/machine/pose_json.hpp"

namespace toolpose::machine {
namespace {

using json = nlohmann::ordered_json;
using Reader = JsonReader;

// A COB-ID or mapping value as JSON: a number, or a string in EDS notation ("0x080").
std::uint64_t unsigned_value(const Reader& r, const json& j, const std::string& path,
                             std::uint64_t max) {
  std::int64_t v = -1;
  if (j.is_number_unsigned()) {
    v = j.get<std::int64_t>();
  } else if (j.is_string()) {
    try {
      v = can::eds_number(j.get<std::string>(), 0);
    } catch (const std::invalid_argument& e) {
      r.fail(path, e.what());
    }
  } else {
    r.fail(path, "expected a number or a string such as \"0x180\"");
  }
  if (v < 0 || static_cast<std::uint64_t>(v) > max) {
    r.fail(path, "out of range (0–" + can::hex_text(static_cast<std::uint32_t>(max), 0) + ")");
  }
  return static_cast<std::uint64_t>(v);
}

// `tpdo` of a node without an EDS: the COB-ID and the mapping, typed by the CiA 402 objects
// whose types are known.
std::vector<can::Tpdo> read_tpdo_list(const Reader& r, const json& list, const std::string& path) {
  if (!list.is_array() || list.empty()) r.fail(path, "expected a non-empty array of PDOs");
  std::vector<can::Tpdo> out;
  for (std::size_t k = 0; k < list.size(); ++k) {
    const std::string at = path + "[" + std::to_string(k) + "]";
    const json& spec = list[k];
    r.expect_object(spec, at);
    r.only_keys(spec, at, {"cob_id", "mapping", "transmission_type"});
    can::Tpdo p;
    p.number = static_cast<unsigned>(k + 1);
    const auto cob = unsigned_value(r, r.required(spec, at, "cob_id"), at + ".cob_id", 0x7FF);
    p.cob_id = static_cast<std::uint32_t>(cob);
    if (spec.contains("transmission_type")) {
      p.transmission_type = static_cast<std::uint8_t>(
          unsigned_value(r, spec["transmission_type"], at + ".transmission_type", 255));
    } else {
      p.transmission_type = 1;  // the listed PDOs are the synchronous ones
    }
    const json& mapping = r.required(spec, at, "mapping");
    if (!mapping.is_array() || mapping.empty()) {
      r.fail(at + ".mapping", "expected a non-empty array of mapping entries (\"0x60640020\")");
    }
    unsigned bits = 0;
    for (std::size_t e = 0; e < mapping.size(); ++e) {
      const std::string epath = at + ".mapping[" + std::to_string(e) + "]";
      can::PdoEntry entry;
      try {
        entry = can::pdo_entry(
            static_cast<std::uint32_t>(unsigned_value(r, mapping[e], epath, 0xFFFFFFFF)));
      } catch (const std::invalid_argument& err) {
        r.fail(epath, err.what());
      }
      if (!entry.dummy) {
        const auto type = can::cia402_known_type(entry.index, entry.sub);
        const std::string name = can::canopen_object_name(entry.index, entry.sub);
        if (!type) {
          r.fail(epath, name +
                            " has no known data type: without an EDS only 0x6041, 0x6061, 0x6064, "
                            "0x606C and 0x6077 can be mapped; give the node an \"eds\"");
        }
        entry.data_type = static_cast<std::uint16_t>(*type);
        if (*can::canopen_type_bits(entry.data_type) != entry.bits) {
          r.fail(epath, name + " is " + can::canopen_type_name(entry.data_type) + ", not " +
                            std::to_string(entry.bits) + " bits");
        }
      }
      bits += entry.bits;
      if (bits > 64)
        r.fail(epath,
               "the mapping reaches " + std::to_string(bits) + " bits: a PDO holds at most 64");
      p.mapping.push_back(entry);
    }
    out.push_back(std::move(p));
  }
  return out;
}

can::CanopenBus read_canopen(const Reader& r, const json& spec,
                             const std::filesystem::path& base_dir) {
  const std::string path = "can.canopen";
  r.expect_object(spec, path);
  r.only_keys(spec, path, {"sync_cob_id", "heartbeat_timeout_ms", "nodes"});
  can::CanopenBus bus;
  if (spec.contains("sync_cob_id")) {
    bus.sync_cob_id = static_cast<std::uint32_t>(
        unsigned_value(r, spec["sync_cob_id"], path + ".sync_cob_id", 0x7FF));
  }
  bus.heartbeat_timeout_ms = r.number_or(spec, path, "heartbeat_timeout_ms", 500);
  if (!(bus.heartbeat_timeout_ms > 0)) {
    r.fail(path + ".heartbeat_timeout_ms", "must be a positive number of milliseconds");
  }
  const json& nodes = r.required(spec, path, "nodes");
  const std::string npath = path + ".nodes";
  r.expect_object(nodes, npath);
  if (nodes.empty()) r.fail(npath, "no nodes: name each drive's node id and its \"eds\"");
  for (const auto& [key, node] : nodes.items()) {
    const std::string at = npath + "." + key;
    unsigned id = 0;
    const auto [end, ec] = std::from_chars(key.data(), key.data() + key.size(), id);
    if (ec != std::errc() || end != key.data() + key.size() || id < 1 || id > 127) {
      r.fail(at, "a node id is a number 1–127 (as a string key: \"1\")");
    }
    r.expect_object(node, at);
    r.only_keys(node, at, {"eds", "tpdo"});
    can::CanopenNode n;
    n.id = id;
    if (node.contains("eds") == node.contains("tpdo")) {
      r.fail(at, "give the node's \"eds\" (an EDS or DCF file) or its \"tpdo\" list, one of them");
    }
    if (node.contains("eds")) {
      n.eds = r.string(node["eds"], at + ".eds");
      n.eds_path = (base_dir / n.eds).lexically_normal().string();
    } else {
      n.tpdos = read_tpdo_list(r, node["tpdo"], at + ".tpdo");
    }
    bus.nodes.push_back(std::move(n));
  }
  std::sort(bus.nodes.begin(), bus.nodes.end(),
            [](const can::CanopenNode& a, const can::CanopenNode& b) { return a.id < b.id; });
  return bus;
}

}  // namespace

namespace {

// `can`: a DBC (with an optional SYNC COB-ID) or a CANopen bus.
void read_can_section(const Reader& r, const json& doc, Machine& m,
                      const std::filesystem::path& base_dir) {
  auto it = doc.find("can");
  if (it == doc.end()) return;
  r.expect_object(*it, "can");
  r.only_keys(*it, "can", {"dbc", "sync_cob_id", "canopen"});
  if (it->contains("canopen")) {
    if (it->contains("dbc") || it->contains("sync_cob_id")) {
      r.fail("can", "give can.dbc (with an optional sync_cob_id) or can.canopen, not both");
    }
    m.canopen = read_canopen(r, (*it)["canopen"], base_dir);
    m.sync_cob_id = m.canopen->sync_cob_id;
  } else {
    m.dbc = r.string(r.required(*it, "can", "dbc"), "can.dbc");
    m.dbc_path = (base_dir / m.dbc).lexically_normal().string();
    if (it->contains("sync_cob_id")) {
      m.sync_cob_id = static_cast<std::uint32_t>(
          unsigned_value(r, (*it)["sync_cob_id"], "can.sync_cob_id", 0x7FF));
    }
  }
}

// No CAN layout given: the default one, one message per movable value in file order. Two
// values whose names differ only in characters the layout replaces get _2, _3, ...
void default_axes(Machine& m) {
  m.default_layout = true;
  std::vector<std::string> used;
  for (const JointValue& v : m.values) {
    std::string name = default_layout_name(v.name);
    for (int n = 2; std::find(used.begin(), used.end(), name) != used.end(); ++n) {
      name = default_layout_name(v.name) + "_" + std::to_string(n);
    }
    used.push_back(name);
    AxisMapping a;
    a.joint = v.name;
    a.message = name + "_AXIS";
    a.signal = name + "_ActualPosition";
    m.axes.push_back(std::move(a));
  }
}

// An axis of a CANopen machine: its node, its position object and its velocity object.
void read_canopen_axis(const Reader& r, const json& spec, const std::string& path, const Machine& m,
                       AxisMapping& a) {
  r.only_keys(spec, path,
              {"node", "object", "scale", "offset", "velocity_object", "velocity_scale"});
  const json& node = r.required(spec, path, "node");
  if (!node.is_number_unsigned() || !m.canopen->find_node(node.get<unsigned>())) {
    std::string ids;
    for (const auto& n : m.canopen->nodes) ids += (ids.empty() ? "" : ", ") + std::to_string(n.id);
    r.fail(path + ".node", "expected the id of a node of can.canopen.nodes (" + ids + ")");
  }
  a.node = node.get<unsigned>();
  const std::string object =
      spec.contains("object") ? r.string(spec["object"], path + ".object") : "0x6064";
  const auto parsed = can::parse_canopen_object(object);
  if (!parsed) {
    r.fail(path + ".object",
           "expected an object such as \"0x6064\" or \"0x2000sub1\", got '" + object + "'");
  }
  a.object_index = parsed->first;
  a.object_sub = parsed->second;
  a.signal = can::canopen_object_name(a.object_index, a.object_sub);
  a.velocity_required = spec.contains("velocity_object");
  const std::string velocity =
      a.velocity_required ? r.string(spec["velocity_object"], path + ".velocity_object") : "0x606C";
  const auto v = can::parse_canopen_object(velocity);
  if (!v) {
    r.fail(path + ".velocity_object",
           "expected an object such as \"0x606C\", got '" + velocity + "'");
  }
  a.velocity_signal = can::canopen_object_name(v->first, v->second);
}

// An axis of a DBC machine: its signal ("Signal" or "Message.Signal") and its velocity signal.
void read_dbc_axis(const Reader& r, const json& spec, const std::string& path, AxisMapping& a) {
  r.only_keys(spec, path, {"signal", "scale", "offset", "velocity_signal", "velocity_scale"});
  if (spec.contains("velocity_signal")) {
    const std::string v = r.string(spec["velocity_signal"], path + ".velocity_signal");
    const auto dot = v.find('.');
    a.velocity_message = dot == std::string::npos ? "" : v.substr(0, dot);
    a.velocity_signal = dot == std::string::npos ? v : v.substr(dot + 1);
    a.velocity_required = true;
    if (a.velocity_signal.empty() || (dot != std::string::npos && a.velocity_message.empty())) {
      r.fail(path + ".velocity_signal",
             "expected \"Signal\" or \"Message.Signal\", got '" + v + "'");
    }
  } else if (spec.contains("velocity_scale")) {
    r.fail(path + ".velocity_scale", "goes with velocity_signal");
  }
  const std::string signal = r.string(r.required(spec, path, "signal"), path + ".signal");
  if (auto dot = signal.find('.'); dot != std::string::npos) {
    a.message = signal.substr(0, dot);
    a.signal = signal.substr(dot + 1);
    if (a.message.empty() || a.signal.empty()) {
      r.fail(path + ".signal", "expected \"Signal\" or \"Message.Signal\", got '" + signal + "'");
    }
  } else {
    a.signal = signal;
  }
}

}  // namespace

void detail::read_can(const Reader& r, const json& doc, Machine& m,
                      const std::filesystem::path& base_dir) {
  read_can_section(r, doc, m, base_dir);
  auto it = doc.find("axes");
  if (m.dbc.empty() && !m.canopen && (it == doc.end() || (it->is_object() && it->empty()))) {
    return default_axes(m);
  }
  if (it == doc.end()) return;
  r.expect_object(*it, "axes");
  if (!it->empty() && m.dbc.empty() && !m.canopen) {
    r.fail("can", "missing: the axes are mapped to CAN signals, so can.dbc must name the DBC file");
  }
  for (const auto& [name, spec] : it->items()) {
    const std::string path = "axes." + name;
    if (!m.find_value(name)) {
      std::string list;
      for (const auto& v : m.values) list += (list.empty() ? "" : ", ") + v.name;
      r.fail(path, "no movable joint value '" + name + "' (values: " + list + ")");
    }
    r.expect_object(spec, path);
    AxisMapping a;
    a.joint = name;
    if (m.canopen) {
      read_canopen_axis(r, spec, path, m, a);
    } else {
      read_dbc_axis(r, spec, path, a);
    }
    a.scale = r.number_or(spec, path, "scale", 1);
    a.scale_given = spec.contains("scale");
    a.offset = r.number_or(spec, path, "offset", 0);
    a.velocity_scale_given = spec.contains("velocity_scale");
    a.velocity_scale = r.number_or(spec, path, "velocity_scale", m.canopen ? a.scale : 1);
    m.axes.push_back(std::move(a));
  }
}

std::string default_layout_name(std::string_view value_name) {
  std::string n(value_name);
  for (char& c : n) {
    const bool ok =
        (c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '_';
    if (!ok) c = '_';
  }
  return n;
}

can::Database default_layout_dbc(const Machine& m) {
  can::Database db;
  db.version = "toolpose default layout";
  for (std::size_t k = 0; k < m.values.size(); ++k) {
    const std::uint32_t id = 0x181 + static_cast<std::uint32_t>(k);
    if (id > 0x7FF) {
      throw InputFileError(m.source + ": can: missing, and the default layout has room for " +
                           std::to_string(0x7FF - 0x181 + 1) + " values, not " +
                           std::to_string(m.values.size()));
    }
    // The names read_can gave the value's mapping (unique, in value order).
    const bool mapped = k < m.axes.size() && m.axes[k].joint == m.values[k].name;
    const std::string name = default_layout_name(m.values[k].name);
    can::Message msg;
    msg.id = id;
    msg.name = mapped ? m.axes[k].message : name + "_AXIS";
    msg.size = 8;
    can::Signal s;
    s.name = mapped ? m.axes[k].signal : name + "_ActualPosition";
    s.start_bit = 0;
    s.length = 32;
    s.byte_order = can::ByteOrder::intel;
    s.value_type = can::ValueType::signed_integer;
    s.factor = 0.0001;
    s.factor_divisor = 10000;
    s.unit = m.values[k].unit;
    s.required_bytes = 4;
    msg.signals.push_back(std::move(s));
    db.messages.push_back(std::move(msg));
  }
  return db;
}

}  // namespace toolpose::machine
