#include "toolpose/service/prometheus.hpp"

#include <cstdio>

namespace toolpose::service {
namespace prometheus {

void header(std::string& out, const char* name, const char* help, const char* type) {
  out += "# HELP ";
  out += name;
  out += ' ';
  out += help;
  out += "\n# TYPE ";
  out += name;
  out += ' ';
  out += type;
  out += '\n';
}

void counter(std::string& out, const char* name, const char* help, std::uint64_t value) {
  header(out, name, help, "counter");
  out += name;
  out += ' ' + std::to_string(value) + '\n';
}

void gauge(std::string& out, const char* name, const char* help, double value) {
  header(out, name, help, "gauge");
  out += name;
  out += ' ';
  char buf[32];
  const int n = std::snprintf(buf, sizeof buf, "%.17g", value);
  out.append(buf, static_cast<std::size_t>(n));
  out += '\n';
}

void counters(std::string& out, const char* name, const char* help, const char* label,
              std::initializer_list<std::pair<const char*, std::uint64_t>> values) {
  header(out, name, help, "counter");
  for (const auto& [value, n] : values) {
    out += name;
    out += '{';
    out += label;
    out += "=\"";
    out += value;
    out += "\"} " + std::to_string(n) + '\n';
  }
}

}  // namespace prometheus

}  // namespace toolpose::service
