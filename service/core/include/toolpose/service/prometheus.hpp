#pragma once
/// The Prometheus text exposition format's pieces (version 0.0.4), for every room's own
/// families: the HTTP API's /metrics and each sink's Sink::append_metrics.

#include <cstdint>
#include <initializer_list>
#include <string>
#include <utility>

namespace toolpose::service {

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
