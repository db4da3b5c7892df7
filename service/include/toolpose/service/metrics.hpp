#pragma once
/// /metrics in the Prometheus text exposition format (version 0.0.4).

#include <cstdint>
#include <initializer_list>
#include <string>
#include <utility>
#include <vector>

#include "toolpose/service/telemetry.hpp"

namespace toolpose::service {

/// All counters, gauges and the latency histogram; `responses` are (status code, count) pairs.
/// CANopen machines (`drive_layout` set) and machines with SYNC add the toolpose_canopen_
/// families, heartbeat ages taken at `now_ns` (the source's clock); machines with tools
/// (`tools`) the toolpose_tool_ counters.
std::string render_metrics(const Telemetry& t,
                           const std::vector<std::pair<int, std::uint64_t>>& responses,
                           const machine::DriveLayout* drive_layout = nullptr,
                           std::int64_t now_ns = 0, bool tools = false);

/// The text format's pieces, for the sinks' own families.
namespace prometheus {
/// `# HELP` and `# TYPE` lines.
void header(std::string& out, const char* name, const char* help, const char* type);
/// A counter with no labels: header and sample.
void counter(std::string& out, const char* name, const char* help, std::uint64_t value);
/// A gauge with no labels: header and sample.
void gauge(std::string& out, const char* name, const char* help, double value);
/// A counter with one label: header, then `name{label="value"} count` per pair.
void counters(std::string& out, const char* name, const char* help, const char* label,
              std::initializer_list<std::pair<const char*, std::uint64_t>> values);
}  // namespace prometheus

}  // namespace toolpose::service
