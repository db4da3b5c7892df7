#include "toolpose/machine/axis_decoder.hpp"

#include <algorithm>

#include "toolpose/can/decode.hpp"
#include "toolpose/machine/machine_file.hpp"

namespace toolpose::machine {
namespace {

std::uint32_t key_of(std::uint32_t id, bool extended) {
  return id | (extended ? 0x80000000u : 0u);
}

[[noreturn]] void fail(const Machine& m, const std::string& path, const std::string& why) {
  throw InputFileError(m.source + ": " + path + ": " + why);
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
    const std::string path = "axes." + name + ".signal";
    const can::Message* message = nullptr;
    const can::Signal* signal = nullptr;
    if (!it->message.empty()) {
      message = db.find_message(it->message);
      if (!message) fail(m, path, "no message '" + it->message + "' in the DBC");
      signal = message->find_signal(it->signal);
      if (!signal) {
        fail(m, path, "message '" + it->message + "' has no signal '" + it->signal + "'");
      }
    } else {
      for (const can::Message& candidate : db.messages) {
        if (const can::Signal* s = candidate.find_signal(it->signal)) {
          if (signal) {
            fail(m, path, "signal '" + it->signal + "' is in messages '" + message->name +
                              "' and '" + candidate.name + "': write it as Message.Signal");
          }
          message = &candidate;
          signal = s;
        }
      }
      if (!signal) fail(m, path, "no signal '" + it->signal + "' in the DBC");
    }
    const std::uint32_t key = key_of(message->id, message->extended);
    auto entry = std::find_if(entries_.begin(), entries_.end(), [&](const Entry& e) { return e.key == key; });
    if (entry == entries_.end()) {
      entries_.push_back({key, message, {}});
      entry = entries_.end() - 1;
    }
    if (entry->bindings.size() == kMaxSamplesPerFrame) {
      fail(m, path, "more than 16 axes in one message");
    }
    entry->bindings.push_back({static_cast<int>(v), signal, it->scale, it->offset});
  }
  std::sort(entries_.begin(), entries_.end(), [](const Entry& a, const Entry& b) { return a.key < b.key; });
  for (std::size_t k = 0; k < entries_.size(); ++k) {
    if (entries_[k].key < standard_index_.size()) standard_index_[entries_[k].key] = static_cast<std::int16_t>(k);
  }
}

FrameClass AxisDecoder::decode(const can::Frame& frame, std::span<AxisSample, kMaxSamplesPerFrame> out,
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
        out[count++] = {b.axis, b.scale * v.value + b.offset, v.out_of_range};
        break;
      case can::DecodeStatus::too_short: short_frame = true; break;
      case can::DecodeStatus::not_present: break;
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

MachineSetup load_setup(const std::string& machine_path, const std::string& dbc_override) {
  MachineSetup s;
  if (machine_path.empty()) {
    s.machine = std::shared_ptr<const Machine>(std::shared_ptr<const Machine>{}, &default_machine());
  } else {
    s.machine = std::make_shared<const Machine>(load_machine_file(machine_path));
  }
  std::string path = dbc_override.empty() ? s.machine->dbc_path : dbc_override;
  if (path.empty() && machine_path.empty()) {
    s.dbc = std::shared_ptr<const can::Database>(std::shared_ptr<const can::Database>{}, &can::default_dbc());
    s.dbc_name = "<embedded mill-turn.dbc>";
    return s;
  }
  if (path.empty()) {
    throw InputFileError(s.machine->source + ": can: missing: no can.dbc names the DBC file");
  }
  s.dbc = std::make_shared<const can::Database>(can::load_dbc_file(path));
  s.dbc_name = path;
  return s;
}

}  // namespace toolpose::machine
