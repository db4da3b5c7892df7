#include "toolpose/service/metrics.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "toolpose/machine/pose_json.hpp"
#include "toolpose/service/log_limit.hpp"
#include "toolpose/service/prometheus.hpp"

namespace toolpose::service {
namespace {

using prometheus::counter;
using prometheus::gauge;
using prometheus::header;

std::string seconds(double v) {
  char buf[32];
  const int n = std::snprintf(buf, sizeof buf, "%g", v);
  return std::string(buf, static_cast<std::size_t>(n));
}

}  // namespace

namespace {

// The CANopen families (docs/interface.md, "What the interfaces show").
void canopen_metrics(std::string& out, const Telemetry& t, const machine::DriveLayout* layout,
                     std::int64_t now_ns) {
  const SyncTelemetry sync = t.sync();
  if (!layout && sync.syncs == 0) return;
  counter(out, "toolpose_canopen_sync_total", "SYNC frames received.", sync.syncs);
  counter(out, "toolpose_canopen_periods_incomplete_total",
          "SYNC periods formed without every axis (at the next SYNC).", sync.incomplete);
  if (!layout) return;
  const DriveTelemetry d = t.drives();
  auto node_label = [&](std::size_t k) { return std::to_string(layout->node_ids[k]); };
  header(out, "toolpose_canopen_emcy_total", "Emergency messages received, per node.", "counter");
  for (std::size_t k = 0; k < d.nodes.size(); ++k) {
    out += "toolpose_canopen_emcy_total{node=\"" + node_label(k) + "\"} " +
           std::to_string(d.emcy_counts[k]) + '\n';
  }
  header(out, "toolpose_canopen_heartbeat_age_seconds",
         "Age of the node's last heartbeat (NaN: none seen).", "gauge");
  for (std::size_t k = 0; k < d.nodes.size(); ++k) {
    const double age = d.nodes[k].heartbeat_age_ms(now_ns) / 1e3;
    char buf[32];
    const int n = std::snprintf(buf, sizeof buf, "%.17g", age);
    out += "toolpose_canopen_heartbeat_age_seconds{node=\"" + node_label(k) + "\"} ";
    out += std::isnan(age) ? std::string("NaN") : std::string(buf, static_cast<std::size_t>(n));
    out += '\n';
  }
  header(out, "toolpose_canopen_nmt_state", "1 for the node's NMT state, 0 for the others.",
         "gauge");
  constexpr can::NmtState kStates[] = {can::NmtState::boot_up, can::NmtState::stopped,
                                       can::NmtState::operational, can::NmtState::pre_operational,
                                       can::NmtState::unknown};
  for (std::size_t k = 0; k < d.nodes.size(); ++k) {
    for (can::NmtState s : kStates) {
      out += "toolpose_canopen_nmt_state{node=\"" + node_label(k) + "\",state=\"";
      out += can::nmt_state_name(s);
      out += d.nodes[k].nmt == s ? "\"} 1\n" : "\"} 0\n";
    }
  }
  counter(out, "toolpose_canopen_heartbeat_frames_total", "Heartbeat frames received.",
          d.counters.heartbeat_frames);
  counter(out, "toolpose_canopen_malformed_frames_total",
          "CANopen protocol frames of the wrong length (EMCY, heartbeat, NMT).",
          d.counters.malformed_frames);
}

}  // namespace

namespace {

// The source's frames: received, decoded, dropped, restamped, the bus's error frames.
void frame_metrics(std::string& out, const Counters& c) {
  counter(out, "toolpose_frames_received_total", "CAN frames received from the source.",
          c.frames_received.load());
  counter(out, "toolpose_frames_decoded_total", "Frames that carried a mapped axis signal.",
          c.frames_decoded.load());
  counter(out, "toolpose_frames_unmapped_total",
          "Frames with no mapped signal (other ids, error and remote frames).",
          c.frames_unmapped.load());
  counter(out, "toolpose_frames_dropped_total",
          "Frames the kernel dropped before they were read (SO_RXQ_OVFL).",
          c.frames_dropped.load());
  counter(out, "toolpose_frames_restamped_total",
          "Frames without a stamp of the source's clock, stamped from the same clock's domain.",
          c.frames_restamped.load());
  counter(out, "toolpose_frames_held_back_total",
          "Frames stamped before the previous one, held back to its time (never backwards).",
          c.frames_held_back.load());
  counter(out, "toolpose_clock_steps_total",
          "Steps back of the source's clock (CLOCK_REALTIME): frame times then go on shifted.",
          c.clock_steps.load());
  counter(out, "toolpose_decode_errors_total",
          "Frames of mapped messages too short for their signals.", c.decode_errors.load());
  counter(out, "toolpose_error_frames_total", "CAN error frames received.", c.error_frames.load());
  // Each class an error frame carries (docs/interface.md, "Bus state"); a frame may carry several.
  header(out, "toolpose_can_error_frames_total", "CAN error frames by SocketCAN error class.",
         "counter");
  for (std::size_t k = 0; k < can::kErrorClasses; ++k) {
    out += "toolpose_can_error_frames_total{class=\"";
    out += can::to_string(static_cast<can::ErrorClass>(k));
    out += "\"} " + std::to_string(c.error_classes[k].load()) + '\n';
  }
  counter(out, "toolpose_malformed_lines_total", "Malformed lines in replayed recordings.",
          c.malformed_lines.load());
}

// HTTP's own: responses by code, refused tokens and connections, TLS handshakes.
void http_metrics(std::string& out, const HttpCounters& c,
                  const std::vector<std::pair<int, std::uint64_t>>& responses) {
  header(out, "toolpose_http_requests_total",
         "HTTP requests answered, by the status code of the response (an event stream counts once, "
         "when it starts).",
         "counter");
  auto sorted = responses;
  std::sort(sorted.begin(), sorted.end());
  for (const auto& [code, n] : sorted) {
    out += "toolpose_http_requests_total{code=\"" + std::to_string(code) + "\"} " +
           std::to_string(n) + '\n';
  }
  prometheus::counters(
      out, "toolpose_http_auth_failures_total",
      "Requests refused for their token (docs/interface.md, \"Tokens\"), by reason.", "reason",
      {{"missing", c.auth_missing.load()},
       {"unknown", c.auth_unknown.load()},
       {"read_only_token", c.auth_read_only_token.load()},
       {"no_tokens", c.auth_no_tokens.load()}});
  counter(out, "toolpose_http_connections_refused_total",
          "HTTP connections answered 503 busy: --max-connections were open.",
          c.connections_refused.load());
  counter(out, "toolpose_tls_handshake_failures_total",
          "HTTPS connections whose TLS handshake failed (a protocol version, a client "
          "certificate, plain HTTP on the TLS port).",
          c.tls_handshake_failures.load());
}

// The service's housekeeping: logs held back, SIGHUP's reloads, internal errors.
void service_metrics(std::string& out, const Counters& c) {
  counter(out, "toolpose_log_lines_suppressed_total",
          "Repeated warnings not logged: at most one line a second per kind.",
          log_limiter().suppressed());
  prometheus::counters(out, "toolpose_reloads_total",
                       "Files SIGHUP reloaded (token file, TLS pair), by result; a file that does "
                       "not load keeps the one in use.",
                       "result",
                       {{"ok", c.reloads_ok.load()}, {"failed", c.reloads_failed.load()}});
  counter(out, "toolpose_sighups_total",
          "SIGHUPs handled, once their reloads are done (with nothing to reload too).",
          c.sighups.load());
  counter(out, "toolpose_internal_errors_total",
          "Exceptions out of a handler on the I/O thread: logged, counted, served on.",
          c.internal_errors.load());
}

// The history's memory and the frame-to-pose latency histogram.
void latency_metrics(std::string& out, const Telemetry& t) {
  gauge(out, "toolpose_history_bytes", "Memory held by the pose history.",
        static_cast<double>(t.history_memory_bytes()));
  header(out, "toolpose_pose_latency_seconds", "Frame receipt to pose published.", "histogram");
  const auto cumulative = t.latency.cumulative();
  for (std::size_t i = 0; i < LatencyHistogram::kBounds.size(); ++i) {
    out += "toolpose_pose_latency_seconds_bucket{le=\"" + seconds(LatencyHistogram::kBounds[i]) +
           "\"} " + std::to_string(cumulative[i]) + '\n';
  }
  out += "toolpose_pose_latency_seconds_bucket{le=\"+Inf\"} " + std::to_string(cumulative.back()) +
         '\n';
  out += "toolpose_pose_latency_seconds_sum " + seconds(t.latency.sum_seconds()) + '\n';
  out += "toolpose_pose_latency_seconds_count " + std::to_string(t.latency.count()) + '\n';
  gauge(out, "toolpose_pose_latency_max_seconds", "Largest frame-receipt-to-pose latency so far.",
        static_cast<double>(t.latency.max_ns()) / 1e9);
}

}  // namespace

std::string render_metrics(const Telemetry& t,
                           const std::vector<std::pair<int, std::uint64_t>>& responses,
                           const HttpCounters& http, const machine::DriveLayout* drive_layout,
                           std::int64_t now_ns, bool tools) {
  const Counters& c = t.counters;
  std::string out;
  out.reserve(4096);
  frame_metrics(out, c);
  counter(out, "toolpose_poses_total", "Poses formed.", c.poses.load());
  if (tools) {  // docs/interface.md, "Tools"
    counter(out, "toolpose_tool_changes_total", "Active tool numbers heard that changed the tool.",
            c.tool_changes.load());
    counter(out, "toolpose_tool_errors_total",
            "Tool-number samples that were no tool number (not used; the tool stayed).",
            c.tool_errors.load());
  }
  http_metrics(out, http, responses);
  service_metrics(out, c);
  latency_metrics(out, t);
  canopen_metrics(out, t, drive_layout, now_ns);
  return out;
}

}  // namespace toolpose::service
