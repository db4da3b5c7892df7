#include "machine_file_channels.hpp"

#include <charconv>
#include <set>
#include <stdexcept>

#include "machine_file_tools.hpp"

namespace toolpose::machine::detail {
namespace {

using json = nlohmann::ordered_json;

bool valid_name(std::string_view name) {
  if (name.empty()) return false;
  for (char c : name) {
    const bool ok = (c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') ||
                    c == '_' || c == '-';
    if (!ok) return false;
  }
  return true;
}

// `reference` of a channel: {"signal": "Message.Signal", "frames": {"1": "main_spindle", ...}}.
ReferenceSelect read_reference(const JsonReader& r, const json& spec, const std::string& at) {
  r.expect_object(spec, at);
  r.only_keys(spec, at, {"signal", "frames"});
  ReferenceSelect select;
  select.path = at;
  const std::string signal = r.string(r.required(spec, at, "signal"), at + ".signal");
  const auto dot = signal.find('.');
  select.message = dot == std::string::npos ? "" : signal.substr(0, dot);
  select.signal = dot == std::string::npos ? signal : signal.substr(dot + 1);
  if (select.signal.empty() || (dot != std::string::npos && select.message.empty())) {
    r.fail(at + ".signal", "expected \"Signal\" or \"Message.Signal\", got '" + signal + "'");
  }
  const json& frames = r.required(spec, at, "frames");
  r.expect_object(frames, at + ".frames");
  if (frames.empty()) {
    r.fail(at + ".frames",
           "no frames: map each value of the signal to a frame, {\"1\": \"FRAME\"}");
  }
  for (const auto& [key, frame] : frames.items()) {
    const std::string path = at + ".frames." + key;
    std::int64_t value = 0;
    const auto [end, ec] = std::from_chars(key.data(), key.data() + key.size(), value);
    if (ec != std::errc() || end != key.data() + key.size()) {
      r.fail(path, "a key is the signal's value, an integer (\"1\")");
    }
    select.frames.push_back({value, r.string(frame, path), -1});
  }
  return select;
}

Channel read_channel(const JsonReader& r, const json& spec, const std::string& at, Machine& m,
                     const std::filesystem::path& base_dir, bool canopen) {
  r.expect_object(spec, at);
  r.only_keys(spec, at, {"name", "tool_frame", "reference_frame", "reference", "tools"});
  Channel c;
  c.name = r.string(r.required(spec, at, "name"), at + ".name");
  if (!valid_name(c.name)) {
    r.fail(at + ".name", "'" + c.name + "' is not a channel name: letters, digits, _ and - only");
  }
  c.tool_frame = r.string(r.required(spec, at, "tool_frame"), at + ".tool_frame");
  const bool fixed = spec.contains("reference_frame");
  if (fixed == spec.contains("reference")) {
    r.fail(at, fixed ? "give reference_frame or reference, not both"
                     : "missing: reference_frame (a fixed reference) or reference (one picked by "
                       "a signal)");
  }
  if (fixed) {
    c.reference_frame = r.string(spec["reference_frame"], at + ".reference_frame");
  } else {
    c.reference = read_reference(r, spec["reference"], at + ".reference");
    c.reference_frame = c.reference->frames.front().frame;
  }
  if (spec.contains("tools")) {
    c.tools = read_tools(r, at + ".tools", spec["tools"], m.joints, base_dir, canopen);
  }
  return c;
}

// The frame `name` (machine.hpp's frame_index), or the failure naming `path` and the frames.
int find_frame(const JsonReader& r, const Machine& m, const std::string& name,
               const std::string& path) {
  try {
    return frame_index(m, name);
  } catch (const std::invalid_argument& e) {
    r.fail(path, e.what());
  }
}

}  // namespace

void read_channels(const JsonReader& r, const json& doc, Machine& m,
                   const std::filesystem::path& base_dir) {
  auto it = doc.find("channels");
  if (it == doc.end()) return;
  for (const char* key : {"reference_frame", "tool_frame", "tools"}) {
    if (doc.contains(key)) {
      r.fail(key, "goes into each channel when the machine has channels");
    }
  }
  if (!it->is_array() || it->empty()) r.fail("channels", "expected a non-empty array of channels");
  const auto can = doc.find("can");
  const bool canopen = can != doc.end() && can->is_object() && can->contains("canopen");
  std::set<std::string> names, tips;
  for (std::size_t k = 0; k < it->size(); ++k) {
    const std::string at = "channels[" + std::to_string(k) + "]";
    Channel c = read_channel(r, (*it)[k], at, m, base_dir, canopen);
    if (!names.insert(c.name).second) {
      r.fail(at + ".name", "channel '" + c.name + "' is listed twice");
    }
    if (c.tools && !tips.insert(c.tools->tip_frame).second) {
      r.fail(at + ".tools.tip_frame", "tip frame '" + c.tools->tip_frame +
                                          "' is another channel's: give each channel's tools "
                                          "their own tip_frame");
    }
    m.channels.push_back(std::move(c));
  }
  m.channels_given = true;
  m.tools = m.channels.front().tools;
}

void resolve_channels(const JsonReader& r, Machine& m) {
  if (!m.channels_given) {
    Channel c;
    c.name = std::string(kMainChannel);
    c.tool_frame = m.tool_frame;
    c.tool_index = m.tool_index;
    c.reference_frame = m.reference_frame;
    c.reference_index = m.reference_index;
    c.tools = m.tools;
    for (std::size_t k = 0; k < m.values.size(); ++k) c.values.push_back(static_cast<int>(k));
    m.channels = {std::move(c)};
    return;
  }
  for (std::size_t k = 0; k < m.channels.size(); ++k) {
    Channel& c = m.channels[k];
    const std::string at = "channels[" + std::to_string(k) + "]";
    c.tool_index = find_frame(r, m, c.tool_frame, at + ".tool_frame");
    if (c.reference) {
      for (ReferenceSelect::Choice& choice : c.reference->frames) {
        choice.frame_index = find_frame(r, m, choice.frame,
                                        at + ".reference.frames." + std::to_string(choice.value));
      }
      c.reference_index = c.reference->frames.front().frame_index;
    } else {
      c.reference_index = find_frame(r, m, c.reference_frame, at + ".reference_frame");
    }
    c.values = channel_values(m, c);
  }
  const Channel& first = m.channels.front();
  m.reference_frame = first.reference_frame;
  m.reference_index = first.reference_index;
  m.tool_frame = first.tool_frame;
  m.tool_index = first.tool_index;
}

}  // namespace toolpose::machine::detail
