#include "replay_summary.hpp"

#include <algorithm>

#include "toolpose/can/canopen.hpp"
#include "toolpose/machine/pose_json.hpp"

namespace toolpose::tools {
namespace {

using machine::Pose;

void append_time_or_null(std::string& out, bool has, std::int64_t ns) {
  can::append_json_time(out, has ? ns : can::kNoTimestamp);
}

// The chosen channels' poses and states together (docs/interface.md, "Channels and buses").
struct ChannelCounts {
  std::uint64_t poses = 0, tool_changes = 0, tool_errors = 0, reference_changes = 0,
                reference_errors = 0;
  bool tools = false, references = false;
  machine::PosePipeline* latest = nullptr;  // the channel of the latest pose
  explicit ChannelCounts(const std::vector<machine::PosePipeline*>& channels) {
    for (machine::PosePipeline* p : channels) {
      const machine::FrameCounters& c = p->counters();
      poses += c.poses;
      tools = tools || p->machine().tools;
      tool_changes += c.tool_changes;
      tool_errors += c.tool_errors;
      references = references || p->decoder().reference_bound().message;
      reference_changes += c.reference_changes;
      reference_errors += c.reference_errors;
      if (c.poses && (!latest || p->last_info().time_ns > latest->last_info().time_ns)) latest = p;
    }
  }
};

// `"decode_errors_by_message":{...}` of every chosen channel, by name; a message of two
// channels' joints fails in both and is counted once.
void append_decode_errors(std::string& s, const std::vector<machine::PosePipeline*>& channels) {
  auto by_name = channels.front()->counters().decode_errors_by_message;
  for (machine::PosePipeline* p : channels) {
    for (const auto& e : p->counters().decode_errors_by_message) {
      auto it = std::find_if(by_name.begin(), by_name.end(),
                             [&](const auto& b) { return b.message == e.message; });
      if (it == by_name.end()) {
        by_name.push_back(e);
      } else {
        it->count = std::max(it->count, e.count);
      }
    }
  }
  std::sort(by_name.begin(), by_name.end(), [](const auto& a, const auto& b) {
    return message_label(*a.message) < message_label(*b.message);
  });
  s += ",\"decode_errors_by_message\":{";
  bool first = true;
  for (const auto& [message, count] : by_name) {
    if (count == 0) continue;
    if (!first) s += ',';
    first = false;
    machine::append_string(s, message_label(*message));
    s += ':' + std::to_string(count);
  }
  s += '}';
}

}  // namespace

// `--format summary`: the counts, the span and the last pose (docs/interface.md, "replay").
// `tally` counts the frames; `channels` are the chosen channels' pipelines, whose poses are
// counted (per channel on a machine with channels) and whose latest pose is the last one.
void append_summary(std::string& s, const can::LineCounts& lc, const FrameTally& tally,
                    const std::vector<machine::PosePipeline*>& channels, const TimeSpan& span) {
  machine::PosePipeline& frames = *channels.front();  // SYNC and drives: every channel sees them
  const machine::Machine& whole = frames.machine();
  const machine::FrameCounters& fc = tally.counts;
  const ChannelCounts cc(channels);
  s += "{\"lines\":" + std::to_string(lc.lines);
  s += ",\"frames\":" + std::to_string(lc.frames);
  s += ",\"skipped_lines\":" + std::to_string(lc.skipped);
  s += ",\"malformed_lines\":" + std::to_string(lc.malformed);
  s += ",\"decoded_frames\":" + std::to_string(fc.decoded);
  s += ",\"unmapped_frames\":" + std::to_string(fc.unmapped);
  s += ",\"decode_errors\":" + std::to_string(fc.decode_errors);
  s += ",\"poses\":" + std::to_string(cc.poses);
  if (whole.channels_given) {  // docs/interface.md, "Channels and buses"
    s += ",\"poses_by_channel\":{";
    for (std::size_t k = 0; k < channels.size(); ++k) {
      if (k) s += ',';
      machine::append_string(s, channels[k]->machine().channels[0].name);
      s += ':' + std::to_string(channels[k]->counters().poses);
    }
    s += '}';
  }
  if (cc.tools) {  // docs/interface.md, "Tools"
    s += ",\"tool_changes\":" + std::to_string(cc.tool_changes);
    s += ",\"tool_errors\":" + std::to_string(cc.tool_errors);
  }
  if (cc.references) {
    s += ",\"reference_changes\":" + std::to_string(cc.reference_changes);
    s += ",\"reference_errors\":" + std::to_string(cc.reference_errors);
  }
  if (whole.sync_cob_id) {
    const auto& sc = frames.assembler().sync_counts();
    s += ",\"sync_frames\":" + std::to_string(frames.counters().sync_frames);
    s += ",\"periods\":" + std::to_string(sc.periods);
    s += ",\"periods_incomplete\":" + std::to_string(sc.incomplete);
  }
  if (const machine::DriveMonitor* drives = frames.drives()) {
    s += ",\"emcy_frames\":" + std::to_string(drives->counters().emcy_frames);
    s += ",\"heartbeat_frames\":" + std::to_string(drives->counters().heartbeat_frames);
    s += ",\"nmt_frames\":" + std::to_string(drives->counters().nmt_frames);
  }
  s += ",\"first_time\":";
  append_time_or_null(s, span.have, span.first);
  s += ",\"last_time\":";
  append_time_or_null(s, span.have, span.last);
  s += ",\"last_pose\":";
  if (const Pose* last = cc.latest ? cc.latest->last_pose() : nullptr) {
    machine::append_live_pose_json(s, cc.latest->machine(), *last, cc.latest->last_info());
  } else {
    s += "null";
  }
  append_decode_errors(s, channels);
  s += "}\n";
}

}  // namespace toolpose::tools
