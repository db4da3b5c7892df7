// The route table and the request routing of the HTTP API (docs/interface.md, "HTTP API"):
// targets split and percent-decoded, routes matched, typed query parameters read and checked.
#include <algorithm>
#include <charconv>
#include <cstdlib>

#include "toolpose/machine/pose_json.hpp"
#include "toolpose/machine/rate.hpp"
#include "toolpose/service/api.hpp"

namespace toolpose::service {

using machine::append_string;

namespace {

bool percent_decode(std::string_view in, std::string& out) {
  out.clear();
  for (std::size_t i = 0; i < in.size(); ++i) {
    if (in[i] == '%') {
      // Exactly two hex digits (from_chars takes no sign for an unsigned type).
      unsigned byte = 0;
      const char* first = in.data() + i + 1;
      if (i + 2 >= in.size() || std::from_chars(first, first + 2, byte, 16).ptr != first + 2)
        return false;
      out += static_cast<char>(byte);
      i += 2;
    } else {
      out += in[i] == '+' ? ' ' : in[i];
    }
  }
  return true;
}

}  // namespace

bool parse_target(std::string_view target, Target& out) {
  const std::size_t q = target.find('?');
  out.path = target.substr(0, q);
  out.query.clear();
  if (q == std::string_view::npos) return true;
  std::string_view rest = target.substr(q + 1);
  while (!rest.empty()) {
    const std::size_t amp = rest.find('&');
    const std::string_view pair = rest.substr(0, amp);
    rest = amp == std::string_view::npos ? std::string_view() : rest.substr(amp + 1);
    if (pair.empty()) continue;
    const std::size_t eq = pair.find('=');
    std::string key, value;
    if (!percent_decode(pair.substr(0, eq), key)) return false;
    if (eq != std::string_view::npos && !percent_decode(pair.substr(eq + 1), value)) return false;
    out.query.emplace_back(std::move(key), std::move(value));
  }
  return true;
}

std::optional<std::uint64_t> parse_count(std::string_view s) {
  if (s.empty() || s.size() > 19) return std::nullopt;
  std::uint64_t v = 0;
  const auto [p, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
  if (ec != std::errc() || p != s.data() + s.size()) return std::nullopt;
  return v;
}

ApiResponse error_response(int status, std::string_view code, std::string_view message) {
  ApiResponse r;
  r.status = status;
  r.body = "{\"error\":{\"code\":";
  append_string(r.body, code);
  r.body += ",\"message\":";
  append_string(r.body, message);
  r.body += "}}";
  return r;
}

const std::vector<RouteSpec>& routes() {
  static const std::vector<RouteSpec> table = {
      {"/",
       Resource::dashboard,
       {{"reference", ParamType::frame, ""}, {"tool", ParamType::frame, ""}}},
      {"/api/v1/pose",
       Resource::pose,
       {{"reference", ParamType::frame, ""}, {"tool", ParamType::frame, ""}}},
      {"/api/v1/poses",
       Resource::poses,
       {{"reference", ParamType::frame, ""},
        {"tool", ParamType::frame, ""},
        {"from", ParamType::integer, "from must be a sequence number"},
        {"count", ParamType::integer, "count must be a whole number", Api::kMaxCount},
        {"last", ParamType::integer, "last must be a whole number", Api::kMaxCount}}},
      {"/api/v1/axes", Resource::axes, {}},
      {"/api/v1/machine", Resource::machine, {}},
      {"/api/v1/tools", Resource::tools, {}},
      {"/api/v1/tool", Resource::tool, {}, "PUT"},
      {"/api/v1/tools/", Resource::tool_entry, {}, "PUT, DELETE", true},
      {"/api/v1/stream",
       Resource::stream,
       {{"reference", ParamType::frame, ""},
        {"tool", ParamType::frame, ""},
        {"from", ParamType::integer, "from must be a sequence number"},
        {"max_rate_hz", ParamType::rate, "every pose"},
        {"access_token", ParamType::frame, ""}}},  // read as text, checked by the server
      {"/healthz", Resource::healthz, {}},
      {"/api/v1/mtconnect/devices", Resource::mtconnect_devices, {}},
      {"/metrics", Resource::metrics, {}},
  };
  return table;
}

std::optional<std::uint64_t> Routed::integer(std::string_view name) const {
  for (const auto& [k, v] : integers) {
    if (k == name) return v;
  }
  return std::nullopt;
}

const std::string* Routed::string(std::string_view name) const {
  for (const auto& [k, v] : strings) {
    if (k == name) return &v;
  }
  return nullptr;
}

std::optional<double> Routed::number(std::string_view name) const {
  for (const auto& [k, v] : numbers) {
    if (k == name) return v;
  }
  return std::nullopt;
}

namespace {

// `methods` ("GET, HEAD") holds `method`.
bool allows(std::string_view methods, std::string_view method) {
  for (std::string_view rest = methods; !rest.empty();) {
    const std::size_t comma = rest.find(", ");
    if (rest.substr(0, comma) == method) return true;
    rest = comma == std::string_view::npos ? std::string_view{} : rest.substr(comma + 2);
  }
  return false;
}

// The query parameter number `k` of `t` checked against the route's and read into `out`; the
// error response when it is not one.
std::optional<ApiResponse> read_param(const RouteSpec& route, const Target& t, std::size_t k,
                                      Routed& out) {
  const std::string& name = t.query[k].first;
  const std::string& text = t.query[k].second;
  const auto spec = std::find_if(route.params.begin(), route.params.end(),
                                 [&](const ParamSpec& p) { return p.name == name; });
  if (spec == route.params.end()) {
    std::string known;
    for (const ParamSpec& p : route.params)
      known += (known.empty() ? "" : ", ") + std::string(p.name);
    return error_response(400, "bad_request",
                          "unknown query parameter '" + name + "' (" + std::string(route.path) +
                              " takes " + (known.empty() ? std::string("none") : known) + ")");
  }
  for (std::size_t j = 0; j < k; ++j) {
    if (t.query[j].first == name) {
      return error_response(400, "bad_request", "query parameter '" + name + "' is given twice");
    }
  }
  if (spec->type == ParamType::integer) {
    const auto v = parse_count(text);
    if (!v) return error_response(400, "bad_request", std::string(spec->error));
    if (*v > spec->max) {
      return error_response(400, "bad_request",
                            name + " must be at most " + std::to_string(spec->max));
    }
    out.integers.emplace_back(spec->name, *v);
  } else if (spec->type == ParamType::frame) {
    out.strings.emplace_back(spec->name, text);
  } else {
    const std::optional<double> v = machine::parse_rate(text);
    if (!v) {
      return error_response(400, "bad_request", machine::rate_error(spec->name, text, spec->error));
    }
    out.numbers.emplace_back(spec->name, *v);
  }
  return std::nullopt;
}

}  // namespace

Routed route_request(const ApiRequest& request) {
  Routed out;
  Target t;
  if (!parse_target(request.target, t)) {
    out.error = error_response(400, "bad_request", "malformed query string");
    return out;
  }
  const auto& table = routes();
  std::optional<std::uint64_t> number;
  const auto it = std::find_if(table.begin(), table.end(), [&](const RouteSpec& r) {
    if (!r.numbered) return r.path == t.path;
    if (t.path.substr(0, r.path.size()) != r.path) return false;
    number = parse_count(t.path.substr(r.path.size()));
    return number.has_value();
  });
  if (it == table.end()) {
    out.error = error_response(404, "not_found", "no such resource: " + std::string(t.path));
    return out;
  }
  if (number) out.integers.emplace_back("number", *number);
  if (!allows(it->methods, request.method)) {
    out.error = error_response(
        405, "method_not_allowed",
        std::string(request.method) + " is not allowed; use " + std::string(it->methods));
    out.error->allow = std::string(it->methods);
    return out;
  }
  for (std::size_t k = 0; k < t.query.size(); ++k) {
    if (auto error = read_param(*it, t, k, out)) {
      out.error = std::move(error);
      return out;
    }
  }
  out.route = &*it;
  return out;
}

}  // namespace toolpose::service
