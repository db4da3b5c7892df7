#pragma once
/// /metrics in the Prometheus text exposition format (version 0.0.4).

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "toolpose/service/telemetry.hpp"

namespace toolpose::service {

/// All counters, gauges and the latency histogram; `responses` are (status code, count) pairs.
std::string render_metrics(const Telemetry& t,
                           const std::vector<std::pair<int, std::uint64_t>>& responses);

}  // namespace toolpose::service
