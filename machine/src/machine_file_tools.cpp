#include "machine_file_tools.hpp"

#include <algorithm>

#include "toolpose/can/canopen.hpp"
#include "toolpose/can/eds.hpp"
#include "toolpose/machine/machine_file.hpp"
#include "toolpose/machine/pose_json.hpp"
#include "toolpose/machine/tools.hpp"

namespace toolpose::machine {
namespace {

using json = nlohmann::ordered_json;
using Reader = JsonReader;

// One inline tool: {"number", "pocket", "offset", "rpy", "diameter", "comment"}.
Tool read_tool(const Reader& r, const json& j, const std::string& path) {
  r.expect_object(j, path);
  r.only_keys(j, path, {"number", "pocket", "offset", "rpy", "diameter", "comment"});
  auto whole = [&](const json& v, const std::string& at, std::int64_t lowest) {
    if (!v.is_number_integer() || v.get<std::int64_t>() < lowest ||
        v.get<std::int64_t>() > 2147483647) {
      r.fail(at, lowest > 0 ? "expected a positive whole number (tool 0 is \"no tool\")"
                            : "expected a whole number, not negative");
    }
    return static_cast<std::int32_t>(v.get<std::int64_t>());
  };
  Tool t;
  t.number = whole(r.required(j, path, "number"), Reader::member(path, "number"), 1);
  t.pocket =
      j.contains("pocket") ? whole(j["pocket"], Reader::member(path, "pocket"), 0) : t.number;
  t.offset_mm = r.vec3(r.required(j, path, "offset"), Reader::member(path, "offset"));
  if (j.contains("rpy")) t.rpy_deg = r.vec3(j["rpy"], Reader::member(path, "rpy"));
  if (j.contains("diameter"))
    t.diameter_mm = r.number(j["diameter"], Reader::member(path, "diameter"));
  if (j.contains("comment")) {
    const std::string at = Reader::member(path, "comment");
    if (!j["comment"].is_string()) r.fail(at, "expected a string");
    t.comment = j["comment"].get<std::string>();
  }
  update_transform(t);
  return t;
}

// The machine file's `tools` (docs/interface.md, "Tools"), before the tree is built: the frames
// it names are checked against the joints' frames.
// The mount frame must be a frame of the joints, the tip frame a new one.
void check_tool_frames(const Reader& r, const std::string& at, const json& spec,
                       const std::vector<JointDescription>& joints, const Tools& t) {
  bool mount_known = false;
  for (const JointDescription& d : joints) {
    mount_known = mount_known || d.parent == t.mount_frame || d.child == t.mount_frame;
    if (d.parent == t.tip_frame || d.child == t.tip_frame) {
      r.fail(spec.contains("tip_frame") ? at + ".tip_frame" : at,
             "frame '" + t.tip_frame + "' is a frame of joint '" + d.name +
                 "' already: the tip frame is a new frame (give tip_frame another name)");
    }
  }
  if (!mount_known) {
    std::vector<std::string> frames;
    for (const JointDescription& d : joints) {
      for (const std::string* f : {&d.parent, &d.child}) {
        if (std::find(frames.begin(), frames.end(), *f) == frames.end()) frames.push_back(*f);
      }
    }
    std::string list;
    for (const std::string& f : frames) list += (list.empty() ? "" : ", ") + f;
    r.fail(at + ".mount_frame", "unknown frame '" + t.mount_frame + "' (frames: " + list + ")");
  }
}

// `tools.table`: a tool table file (docs/interface.md, "Tools") or an array of tools.
void read_tool_table(const Reader& r, const std::string& at, const json& spec,
                     const std::filesystem::path& base_dir, Tools& t) {
  auto it = spec.find("table");
  if (it == spec.end()) return;
  if (it->is_string()) {
    t.table_file = r.string(*it, at + ".table");
    t.table_path = (base_dir / t.table_file).string();
    std::string text;
    try {
      text = read_text_file(t.table_path, "tool table");
    } catch (const InputFileError& e) {  // name the machine file and key too
      r.fail(at + ".table", e.what());
    }
    t.table = parse_tool_table(text, t.table_path);
  } else if (it->is_array()) {
    for (std::size_t k = 0; k < it->size(); ++k) {
      const std::string path = at + ".table[" + std::to_string(k) + "]";
      Tool tool = read_tool(r, (*it)[k], path);
      if (t.table.find(tool.number)) {
        r.fail(Reader::member(path, "number"),
               "tool " + std::to_string(tool.number) + " listed twice");
      }
      t.table.put(std::move(tool));
    }
  } else {
    r.fail(at + ".table", "expected a tool table file name or an array of tools");
  }
}

// `tools.active`: the signal, or on a CANopen machine the node and object, of the active tool.
void read_active_tool(const Reader& r, const std::string& at, const json& spec, bool canopen,
                      Tools& t) {
  auto it = spec.find("active");
  if (it == spec.end()) return;
  r.expect_object(*it, at + ".active");
  r.only_keys(*it, at + ".active", {"signal", "node", "object"});
  if (it->contains("signal")) {
    if (it->contains("node") || it->contains("object"))
      r.fail(at + ".active", "give either signal or node and object, not both");
    t.active.kind = ActiveToolSource::Kind::signal;
    t.active.signal = r.string((*it)["signal"], at + ".active.signal");
    const auto dot = t.active.signal.find('.');
    if (dot == 0 || (dot != std::string::npos && dot + 1 == t.active.signal.size())) {
      r.fail(at + ".active.signal",
             "expected \"Signal\" or \"Message.Signal\", got '" + t.active.signal + "'");
    }
  } else {
    if (!canopen) {
      r.fail(at + ".active",
             "expected {\"signal\": \"NAME\"} (node and object are for CANopen machines)");
    }
    const json& node = r.required(*it, at + ".active", "node");
    if (!node.is_number_unsigned() || node.get<unsigned>() < 1 || node.get<unsigned>() > 127)
      r.fail(at + ".active.node", "expected a node id from 1 to 127");
    t.active.kind = ActiveToolSource::Kind::canopen;
    t.active.node = node.get<unsigned>();
    const std::string object =
        r.string(r.required(*it, at + ".active", "object"), at + ".active.object");
    const auto parsed = can::parse_canopen_object(object);
    if (!parsed) {
      r.fail(at + ".active.object",
             "expected an object such as \"0x2000\" or \"0x2000sub1\", got '" + object + "'");
    }
    t.active.object_index = parsed->first;
    t.active.object_sub = parsed->second;
  }
}

}  // namespace

Tools detail::read_tools(const Reader& r, const std::string& at, const json& spec,
                         const std::vector<JointDescription>& joints,
                         const std::filesystem::path& base_dir, bool canopen) {
  r.expect_object(spec, at);
  r.only_keys(spec, at, {"mount_frame", "tip_frame", "table", "active"});
  Tools t;
  t.mount_frame = r.string(r.required(spec, at, "mount_frame"), at + ".mount_frame");
  if (spec.contains("tip_frame")) t.tip_frame = r.string(spec["tip_frame"], at + ".tip_frame");
  check_tool_frames(r, at, spec, joints, t);
  read_tool_table(r, at, spec, base_dir, t);
  read_active_tool(r, at, spec, canopen, t);
  return t;
}

namespace detail {

void read_machine_tools(const Reader& r, const json& doc, Machine& m,
                        const std::filesystem::path& base_dir) {
  auto it = doc.find("tools");
  if (it == doc.end()) return;
  const auto can = doc.find("can");
  const bool canopen = can != doc.end() && can->is_object() && can->contains("canopen");
  m.tools = read_tools(r, "tools", *it, m.joints, base_dir, canopen);
}

}  // namespace detail

nlohmann::ordered_json tool_to_json(const Tool& t) {
  json j = {{"number", t.number}, {"pocket", t.pocket}, {"offset", json_vector(t.offset_mm)}};
  if (!t.rpy_deg.isZero()) j["rpy"] = json_vector(t.rpy_deg);
  if (t.diameter_mm) j["diameter"] = json_number(*t.diameter_mm);
  if (!t.comment.empty()) j["comment"] = t.comment;
  return j;
}

nlohmann::ordered_json tools_to_json(const Tools& t) {
  json j = {{"mount_frame", t.mount_frame}, {"tip_frame", t.tip_frame}};
  json table = json::array();
  for (const Tool& tool : t.table.tools) table.push_back(tool_to_json(tool));
  j["table"] = std::move(table);                          // inline: a saved copy loads anywhere
  if (t.active.kind != ActiveToolSource::Kind::option) {  // as the API says it, less "source"
    json active = active_tool_json(t.active);
    active.erase("source");
    j["active"] = std::move(active);
  }
  return j;
}

nlohmann::ordered_json active_tool_json(const ActiveToolSource& a) {
  switch (a.kind) {
    case ActiveToolSource::Kind::signal:
      return {{"source", "signal"}, {"signal", a.signal}};
    case ActiveToolSource::Kind::canopen:
      return {{"source", "canopen"},
              {"node", a.node},
              {"object", can::canopen_object_name(a.object_index, a.object_sub)}};
    case ActiveToolSource::Kind::option:
      break;
  }
  return {{"source", "option"}};
}

}  // namespace toolpose::machine
