#include "decode_command.hpp"

#include <ostream>
#include <vector>

#include "input.hpp"
#include "toolpose/can/canopen.hpp"
#include "toolpose/can/decode.hpp"
#include "toolpose/can/time_format.hpp"
#include "toolpose/machine/axis_decoder.hpp"
#include "toolpose/machine/machine_file.hpp"
#include "toolpose/machine/pose_json.hpp"

namespace toolpose::tools {

using machine::append_number;
using machine::append_string;

void add_decode_options(CLI::App& cmd, DecodeOptions& o) {
  cmd.add_option("FILE", o.file, "candump log (- for stdin; .gz read transparently)");
  cmd.add_option("--dbc", o.dbc_path, "DBC file (default: the machine's)");
  cmd.add_option("--machine", o.machine_path, "Machine whose DBC to use (default: embedded)");
  cmd.add_flag("--all", o.all,
               "Also print frames of ids the DBC does not know (\"message\": null)");
  cmd.add_option("--eds", o.eds_path,
                 "One CANopen drive's EDS/DCF file: decode (or --check) with its transmit PDOs");
  cmd.add_option("--node", o.node,
                 "The node id of the --eds drive (default: a DCF's commissioned one, else 1)")
      ->check(CLI::Range(1u, 127u));
  cmd.add_flag("--check", o.check,
               "Load the DBC (and the machine's axes) and print one JSON object: its messages, "
               "signals and every warning (for CANopen, every node's TPDOs); no FILE");
}

namespace {

// The fields every decoded frame starts with, up to "extended" (and "remote", "error_frame").
void append_frame_head(std::string& out, const can::CanFrame& f) {
  out += "{\"timestamp_ns\":";
  can::append_json_timestamp(out, f.timestamp_ns);
  out += ",\"time\":";
  can::append_json_time(out, f.timestamp_ns);
  out += ",\"interface\":";
  append_string(out, f.interface_name());
  out += ",\"id\":" + std::to_string(f.id);
  out += f.extended ? ",\"extended\":true" : ",\"extended\":false";
  if (f.remote) out += ",\"remote\":true";
  if (f.error) out += ",\"error_frame\":true";
}

// `"Name":value,...` for the signals present; labels as their text, and with `raw_integers`
// integer signals as their raw integers (CANopen objects). True when the frame is too short for
// a present signal.
bool append_signals(std::string& out, const can::Message& m, std::span<const std::uint8_t> p,
                    bool raw_integers) {
  bool first = true;
  bool too_short = false;
  for (const can::Signal& s : m.signals) {
    can::SignalValue v;
    const can::DecodeStatus st = can::decode_signal(m, s, p, v);
    if (st == can::DecodeStatus::too_short) too_short = true;
    if (st != can::DecodeStatus::ok) continue;
    if (!first) out += ',';
    first = false;
    append_string(out, s.name);
    out += ':';
    if (v.label) {
      append_string(out, *v.label);
    } else if (raw_integers && s.value_type == can::ValueType::signed_integer) {
      out += std::to_string(can::raw_as_integer(s, v.raw));
    } else if (raw_integers && s.value_type == can::ValueType::unsigned_integer) {
      out += std::to_string(v.raw);
    } else {
      append_number(out, v.value);
    }
  }
  return too_short;
}

}  // namespace

void append_decoded_frame(std::string& out, const can::CanFrame& f, const can::Message* m) {
  append_frame_head(out, f);
  out += ",\"message\":";
  if (m) {
    append_string(out, m->name);
  } else {
    out += "null";
  }
  out += ",\"signals\":{";
  const bool too_short =
      m && !f.remote && !f.error && append_signals(out, *m, f.payload(), /*raw_integers=*/false);
  out += '}';
  if (too_short) {
    out += ",\"error\":\"frame has " + std::to_string(f.length) + " bytes, message " + m->name +
           " needs more\"";
  }
  out += "}\n";
}

namespace {

// A CANopen machine's frame (docs/interface.md, "What the interfaces show"): the protocol frames
// by their kind, the PDOs with their node and objects as integers; false for other frames.
bool append_canopen_frame(std::string& out, const can::CanFrame& f, const can::CanopenBus& bus,
                          const can::Database& pdos) {
  const can::CanopenFrame c = can::classify_canopen(f, bus.sync_cob_id);
  const auto p = f.payload();
  auto head = [&](const char* message, long node) {
    append_frame_head(out, f);
    out += ",\"message\":\"";
    out += message;
    out += "\",\"node\":";
    out += node < 0 ? "null" : std::to_string(node);
    out += ",\"signals\":{";
  };
  auto bad_length = [&](const char* what, const char* needs) {
    out += "},\"error\":\"" + std::string(what) + " frame has " + std::to_string(p.size()) +
           " bytes, CiA 301 needs " + needs + "\"}\n";
  };
  switch (c.kind) {
    case can::CanopenKind::sync:
      head("SYNC", -1);
      if (p.size() == 1) out += "\"counter\":" + std::to_string(p[0]);
      if (p.size() > 1) return bad_length("SYNC", "0 or 1"), true;
      out += "}}\n";
      return true;
    case can::CanopenKind::nmt: {
      const auto cmd = can::decode_nmt(p);
      head("NMT", cmd ? static_cast<long>(cmd->node) : -1);
      if (!cmd) return bad_length("NMT", "2"), true;
      out += "\"command\":";
      append_string(out, cmd->name());
      out += "}}\n";
      return true;
    }
    case can::CanopenKind::heartbeat:
      head("HEARTBEAT", c.node);
      if (p.size() != 1) return bad_length("HEARTBEAT", "1"), true;
      out += "\"state\":\"";
      out += can::nmt_state_name(can::nmt_state_of(p[0]));
      out += "\"}}\n";
      return true;
    case can::CanopenKind::emcy: {
      const auto e = can::decode_emcy(p);
      head("EMCY", c.node);
      if (!e) return bad_length("EMCY", "8"), true;
      out += "\"error_code\":\"" + can::hex_text(e->code, 4) + "\",\"error_register\":\"" +
             can::hex_text(e->error_register, 2) + "\",\"vendor\":\"";
      for (std::uint8_t b : e->vendor) out += can::hex_text(b, 2).substr(2);
      out += e->code == 0 ? "\",\"reset\":true}}\n" : "\"}}\n";
      return true;
    }
    case can::CanopenKind::sdo:
    case can::CanopenKind::other:
      break;
  }
  const can::Message* m = f.error || f.remote ? nullptr : pdos.find_message(f.id, f.extended);
  if (!m) return false;
  head(m->name.c_str(), can::pdo_node(*m));
  const bool too_short = append_signals(out, *m, p, /*raw_integers=*/true);
  out += '}';
  if (too_short) {
    out += ",\"error\":\"frame has " + std::to_string(f.length) + " bytes, " +
           can::message_label(*m) + " maps " + std::to_string(m->size) + "\"";
  }
  out += "}\n";
  return true;
}

// What decode reads frames with: a DBC, a machine's setup, or one drive's EDS/DCF as a bus of
// one node.
struct DecodeSetup {
  std::shared_ptr<const can::Database> db;
  std::shared_ptr<const can::CanopenBus> bus;
  std::string name;                   ///< the DBC's name, as --check prints it
  std::vector<std::string> warnings;  ///< the machine's (axes) warnings, named by its file
  std::vector<std::string> notices;   ///< what decoding prints on stderr (MachineSetup::warnings)
  std::shared_ptr<const machine::Machine> machine;           ///< with --machine
  machine::AxisDecoder::Bound tool{nullptr, nullptr, 1, 0};  ///< the active tool's signal
};

DecodeSetup load_decode_setup(const DecodeOptions& o) {
  DecodeSetup d;
  const int sources = !o.dbc_path.empty() + !o.machine_path.empty() + !o.eds_path.empty();
  if (sources > 1) throw UsageError("decode: give one of --dbc, --machine and --eds");
  if (!o.eds_path.empty()) {
    const can::EdsFile eds = can::load_eds_file(o.eds_path);
    can::CanopenBus bus;
    can::CanopenNode node;
    node.id = can::eds_node_id(eds, o.node, "--node is");
    node.eds = node.eds_path = o.eds_path;
    node.tpdos = can::eds_tpdos(eds, node.id);
    bus.nodes.push_back(std::move(node));
    try {
      d.db = std::make_shared<const can::Database>(can::pdo_database(bus));
    } catch (const std::invalid_argument& e) {
      throw can::EdsError(o.eds_path + ": " + e.what());
    }
    d.bus = std::make_shared<const can::CanopenBus>(std::move(bus));
    d.name = "<CANopen TPDOs>";
  } else if (!o.dbc_path.empty()) {
    d.db = std::make_shared<const can::Database>(can::load_dbc_file(o.dbc_path));
    d.name = o.dbc_path;
  } else {
    const machine::MachineSetup setup = machine::load_setup(o.machine_path);
    d.db = setup.dbc;
    d.bus = setup.canopen;
    d.name = setup.dbc_name;
    for (const std::string& w : setup.decoder->warnings())
      d.warnings.push_back(setup.machine->source + ": " + w);
    d.notices = setup.warnings;
    d.machine = setup.machine;
    d.tool = setup.decoder->tool_bound();
  }
  return d;
}

// `"canopen":{"sync_cob_id","nodes":[{"id","eds","tpdos":[...]}]}`: every node's transmit PDOs
// as toolpose laid them out (docs/interface.md, "CANopen drives").
void append_canopen_layout(std::string& out, const can::CanopenBus& bus) {
  out += ",\"canopen\":{\"sync_cob_id\":" + std::to_string(bus.sync_cob_id) + ",\"nodes\":[";
  for (std::size_t n = 0; n < bus.nodes.size(); ++n) {
    const can::CanopenNode& node = bus.nodes[n];
    if (n) out += ',';
    out += "{\"id\":" + std::to_string(node.id) + ",\"eds\":";
    if (node.eds.empty()) {
      out += "null";
    } else {
      append_string(out, node.eds);
    }
    out += ",\"tpdos\":[";
    for (std::size_t k = 0; k < node.tpdos.size(); ++k) {
      const can::Tpdo& t = node.tpdos[k];
      if (k) out += ',';
      out += "{\"number\":" + std::to_string(t.number) + ",\"cob_id\":" + std::to_string(t.cob_id) +
             (t.extended ? ",\"extended\":true" : ",\"extended\":false") +
             ",\"transmission_type\":" + std::to_string(t.transmission_type) + ",\"mapping\":[";
      for (std::size_t e = 0; e < t.mapping.size(); ++e) {
        const can::PdoEntry& m = t.mapping[e];
        if (e) out += ',';
        out += "{\"object\":";
        if (m.dummy) {
          out += "null";
        } else {
          append_string(out, can::canopen_object_name(m.index, m.sub));
        }
        out += ",\"bits\":" + std::to_string(m.bits) + ",\"type\":";
        append_string(out, can::canopen_type_name(m.data_type));
        out += '}';
      }
      out += "]}";
    }
    out += "]}";
  }
  out += "]}";
}

// decode --check: {"dbc", "messages", "signals", "warnings": [...]} (machine warnings included),
// and a CANopen bus's "canopen" layout.
Exit run_check(const DecodeOptions& o, const Io& io) {
  const DecodeSetup d = load_decode_setup(o);
  const std::string& name = d.name;
  const std::shared_ptr<const can::Database>& db = d.db;
  std::vector<std::string> warnings = d.warnings;
  for (const std::string& w : db->warnings) warnings.push_back(name + ":" + w);
  std::size_t signals = 0;
  for (const can::Message& m : db->messages) signals += m.signals.size();
  std::string out = "{\"dbc\":";
  append_string(out, name);
  out += ",\"messages\":" + std::to_string(db->messages.size());
  out += ",\"signals\":" + std::to_string(signals);
  out += ",\"warnings\":[";
  for (std::size_t k = 0; k < warnings.size(); ++k) {
    if (k) out += ',';
    append_string(out, warnings[k]);
  }
  out += ']';
  if (d.bus) append_canopen_layout(out, *d.bus);
  if (d.machine && d.machine->tools) {
    // docs/interface.md, "Tools": the table and where the active tool comes from.
    const machine::Tools& t = *d.machine->tools;
    nlohmann::ordered_json tools = {
        {"mount_frame", t.mount_frame},
        {"tip_frame", t.tip_frame},
        {"table",
         t.table_path.empty() ? nlohmann::ordered_json() : nlohmann::ordered_json(t.table_path)},
        {"active", machine::active_tool_json(t.active)}};
    if (d.tool.message) {
      tools["active"]["id"] = can::hex_text(d.tool.message->id, d.tool.message->extended ? 8 : 3);
      tools["active"]["message"] = d.tool.message->name;
    }
    nlohmann::ordered_json list = nlohmann::ordered_json::array();
    for (const machine::Tool& tool : t.table.tools) list.push_back(machine::tool_to_json(tool));
    tools["tools"] = std::move(list);
    out += ",\"tools\":" + tools.dump();
  }
  out += "}\n";
  io.out << out;
  return Exit::success;
}

}  // namespace

Exit run_decode(const DecodeOptions& o, const Io& io) {
  if (o.check) {
    if (!o.file.empty()) throw UsageError("decode --check takes no FILE");
    return run_check(o, io);
  }
  if (o.file.empty()) throw UsageError("decode: FILE is required (or --check)");
  const DecodeSetup d = load_decode_setup(o);
  print_warnings(d.notices, io.err);
  const std::shared_ptr<const can::Database>& db = d.db;
  const std::shared_ptr<const can::CanopenBus>& bus = d.bus;
  can::CandumpFile file(o.file);
  MalformedReport report(io.err, file.reader().name(), false);
  std::string out;
  try {
    read_frames(
        file, report,
        [&](const can::CanFrame& f) {
          if (bus && append_canopen_frame(out, f, *bus, *db)) {
            if (out.size() > (1u << 20)) {
              io.out << out;
              out.clear();
            }
            return;
          }
          const can::Message* m = f.error || bus ? nullptr : db->find_message(f.id, f.extended);
          if (!m && !o.all) return;
          if (f.remote && !o.all) return;
          append_decoded_frame(out, f, m);
          if (out.size() > (1u << 20)) {
            io.out << out;
            out.clear();
          }
        },
        [](std::uint64_t, std::uint64_t) {});
  } catch (const StrictError& e) {
    io.out << out;
    io.err << e.what() << '\n';
    return Exit::failure;
  }
  io.out << out;
  return Exit::success;
}

}  // namespace toolpose::tools
