#pragma once
/// /metrics in the Prometheus text exposition format (version 0.0.4).

#include <cstdint>
#include <initializer_list>
#include <string>
#include <utility>
#include <vector>

#include "toolpose/service/http_counters.hpp"
#include "toolpose/service/telemetry.hpp"

namespace toolpose::service {

/// All counters, gauges and the latency histogram; `responses` are (status code, count) pairs,
/// `http` HTTP's other counters.
/// CANopen machines (`drive_layout` set) and machines with SYNC add the toolpose_canopen_
/// families, heartbeat ages taken at `now_ns` (the source's clock); machines with tools
/// (`tools`) the toolpose_tool_ counters.
std::string render_metrics(const Telemetry& t,
                           const std::vector<std::pair<int, std::uint64_t>>& responses,
                           const HttpCounters& http,
                           const machine::DriveLayout* drive_layout = nullptr,
                           std::int64_t now_ns = 0, bool tools = false);

}  // namespace toolpose::service
