// The writes of the HTTP API (docs/interface.md, "Writes"): the active tool and the tool table,
// written back to its file before the answer.
#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <filesystem>

#include <spdlog/spdlog.h>

#include "toolpose/can/eds.hpp"
#include "toolpose/machine/machine_file.hpp"
#include "toolpose/machine/pose_json.hpp"
#include "toolpose/service/api.hpp"

namespace toolpose::service {

namespace {

// A write's JSON body: an object, or the 400 naming what is wrong.
std::optional<ApiResponse> json_object(std::string_view body, nlohmann::json& out) {
  try {
    out = nlohmann::json::parse(body);
  } catch (const nlohmann::json::exception& e) {  // a syntax error, or a number out of range
    return error_response(400, "bad_request", std::string("the body is not JSON: ") + e.what());
  }
  if (!out.is_object()) return error_response(400, "bad_request", "the body must be a JSON object");
  return std::nullopt;
}

std::optional<ApiResponse> only_fields(const nlohmann::json& j,
                                       std::initializer_list<std::string_view> allowed) {
  for (const auto& [key, value] : j.items()) {
    if (std::find(allowed.begin(), allowed.end(), key) == allowed.end()) {
      std::string list;
      for (std::string_view a : allowed) list += (list.empty() ? "" : ", ") + std::string(a);
      return error_response(400, "bad_request",
                            "unknown field '" + key + "' (expected " + list + ")");
    }
  }
  return std::nullopt;
}

// A whole number within [lowest, 2147483647], or nullopt.
std::optional<std::int32_t> whole(const nlohmann::json& v, std::int64_t lowest) {
  if (!v.is_number_integer()) return std::nullopt;
  const auto n = v.get<std::int64_t>();
  if (n < lowest || n > 2147483647) return std::nullopt;
  return static_cast<std::int32_t>(n);
}

// The table in LinuxCNC's format into `path`, as a new file renamed over the old (a crash leaves
// the old table or the new, never half of one): written, fsynced, renamed, the folder fsynced.
// Returns why it failed, or "".
std::string write_table_file(const std::string& path, const machine::ToolTable& table) {
  const std::string tmp = path + ".toolpose-new";
  const std::string text =
      "; written by toolposed (docs/interface.md, \"Writes\")\n" + machine::tool_table_text(table);
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) return tmp + ": " + std::strerror(errno);
  std::size_t done = 0;
  while (done < text.size()) {
    const ssize_t n = ::write(fd, text.data() + done, text.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      const std::string why = tmp + ": " + std::strerror(errno);
      ::close(fd);
      ::unlink(tmp.c_str());
      return why;
    }
    done += static_cast<std::size_t>(n);
  }
  // fsync, then close whatever fsync said: a failed fsync must not leak the descriptor.
  const int synced = ::fsync(fd) == 0 ? 0 : errno;
  const int closed = ::close(fd) == 0 ? 0 : errno;
  if (synced != 0 || closed != 0) {
    const std::string why = tmp + ": " + std::strerror(synced != 0 ? synced : closed);
    ::unlink(tmp.c_str());
    return why;
  }
  if (::rename(tmp.c_str(), path.c_str()) != 0) {
    const std::string why = path + ": " + std::strerror(errno);
    ::unlink(tmp.c_str());
    return why;
  }
  const std::string dir = std::filesystem::path(path).parent_path().string();
  const int dfd = ::open(dir.empty() ? "." : dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (dfd >= 0) {
    ::fsync(dfd);
    ::close(dfd);
  }
  return {};
}

}  // namespace

Api::WriteOutcome Api::begin_write(const Routed& routed, std::string_view method,
                                   std::string_view body, const std::string& who) {
  const machine::Machine& m = *setup_.machine;
  if (!m.tools || !setup_.tools) {
    return error_response(404, "not_found",
                          "machine '" + m.name + "' has no tools (docs/interface.md, \"Tools\")");
  }
  if (routed.route->resource == Resource::tool) return put_tool(routed, body, who);
  if (method == "DELETE") return delete_tool_entry(routed, who);
  return put_tool_entry(routed, body, who);
}

void Api::count_write(const Routed& routed, const ApiResponse& r) {
  if (r.status != 200) return;
  const std::string endpoint =
      routed.route->resource == Resource::tool ? "/api/v1/tool" : "/api/v1/tools/N";
  auto it = std::find_if(writes_.begin(), writes_.end(),
                         [&](const auto& w) { return w.first == endpoint; });
  if (it == writes_.end()) it = writes_.insert(writes_.end(), {endpoint, 0});
  ++it->second;
}

ApiResponse Api::commit(TableChange& change, const std::string& why) {
  if (!why.empty()) {
    spdlog::error("{}: {}", change.failed, why);
    return error_response(500, "write_failed", "the tool table was not changed: " + why);
  }
  const std::string& file = setup_.machine->tools->table_path;
  setup_.tools->replace(std::move(change.next));
  spdlog::info("{}{}", change.done, file.empty() ? std::string() : " (" + file + ")");
  return change.answer;
}

void Api::set_offload(Offload offload) {
  offload_ = std::move(offload);
}

void Api::write_async(const Routed& routed, std::string_view method, std::string_view body,
                      const std::string& who, std::function<void(ApiResponse)> done) {
  // One write at a time, in the order they came: each one's table is the one before it wrote.
  queued_writes_.push_back({routed, std::string(method), std::string(body), who, std::move(done)});
  if (!writing_) next_write();
}

void Api::next_write() {
  while (!queued_writes_.empty()) {
    QueuedWrite w = std::move(queued_writes_.front());
    queued_writes_.pop_front();
    WriteOutcome outcome = begin_write(w.routed, w.method, w.body, w.who);
    const std::string& file = setup_.machine->tools->table_path;
    if (auto* answer = std::get_if<ApiResponse>(&outcome)) {
      count_write(w.routed, *answer);
      w.done(std::move(*answer));
      continue;
    }
    auto change = std::make_shared<TableChange>(std::move(std::get<TableChange>(outcome)));
    if (file.empty()) {
      ApiResponse r = commit(*change, {});
      count_write(w.routed, r);
      w.done(std::move(r));
      continue;
    }
    // The file's write, fsync and rename off the I/O thread (slow storage stalls no client);
    // the table changes, and the answer goes, when it is done.
    writing_ = true;
    auto job = [file, change] { return write_table_file(file, change->next); };
    auto then = [this, change, routed = w.routed, done = std::move(w.done)](std::string why) {
      ApiResponse r = commit(*change, why);
      count_write(routed, r);
      writing_ = false;
      done(std::move(r));
      next_write();
    };
    if (offload_) {
      offload_(std::move(job), std::move(then));
    } else {
      then(job());
    }
    return;
  }
}

ApiResponse Api::put_tool(const Routed&, std::string_view body, const std::string& who) {
  const machine::Tools& tools = *setup_.machine->tools;
  if (tools.active.kind != machine::ActiveToolSource::Kind::option) {
    const std::string source =
        tools.active.kind == machine::ActiveToolSource::Kind::signal
            ? "signal " + tools.active.signal
            : "node " + std::to_string(tools.active.node) + "'s object " +
                  can::canopen_object_name(tools.active.object_index, tools.active.object_sub);
    return error_response(409, "conflict",
                          "the active tool comes from " + source +
                              " (tools.active): it cannot "
                              "be set over HTTP");
  }
  nlohmann::json j;
  if (auto e = json_object(body, j)) return *e;
  if (auto e = only_fields(j, {"number"})) return *e;
  if (!j.contains("number")) return error_response(400, "bad_request", "number: missing");
  const auto n = whole(j["number"], 0);
  if (!n) {
    return error_response(400, "bad_request",
                          "number: expected a tool number from 0 (no tool) to 2147483647");
  }
  setup_.tools->request_tool(*n);
  spdlog::info("tools: {} set the active tool to {}", who, *n);
  std::string tool;
  machine::append_tool_json(tool, *setup_.machine, *n, view_.current_tools());
  ApiResponse r;
  r.body = tool.substr(std::string_view(",\"tool\":").size());
  return r;
}

Api::WriteOutcome Api::put_tool_entry(const Routed& routed, std::string_view body,
                                      const std::string& who) {
  const auto number = routed.integer("number");
  if (!number || *number < 1 || *number > 2147483647) {
    return error_response(400, "bad_request", "the tool number must be from 1 to 2147483647");
  }
  nlohmann::json j;
  if (auto e = json_object(body, j)) return *e;
  if (auto e = only_fields(j, {"offset", "rpy", "pocket", "diameter", "comment"})) return *e;
  machine::Tool t;
  t.number = static_cast<std::int32_t>(*number);
  auto vec3 = [&](const char* key, Eigen::Vector3d& out) -> std::optional<ApiResponse> {
    const nlohmann::json& v = j[key];
    const bool numbers =
        v.is_array() && v.size() == 3 &&
        std::all_of(v.begin(), v.end(), [](const auto& x) { return x.is_number(); });
    if (!numbers)
      return error_response(400, "bad_request", std::string(key) + ": expected [x, y, z]");
    for (std::size_t k = 0; k < 3; ++k) out[static_cast<Eigen::Index>(k)] = v[k].get<double>();
    return std::nullopt;
  };
  if (!j.contains("offset")) return error_response(400, "bad_request", "offset: missing");
  if (auto e = vec3("offset", t.offset_mm)) return *e;
  if (j.contains("rpy")) {
    if (auto e = vec3("rpy", t.rpy_deg)) return *e;
  }
  t.pocket = t.number;
  if (j.contains("pocket")) {
    const auto p = whole(j["pocket"], 0);
    if (!p) return error_response(400, "bad_request", "pocket: expected a whole number ≥ 0");
    t.pocket = *p;
  }
  if (j.contains("diameter")) {
    if (!j["diameter"].is_number() || j["diameter"].get<double>() < 0) {
      return error_response(400, "bad_request", "diameter: expected a number of mm ≥ 0");
    }
    t.diameter_mm = j["diameter"].get<double>();
  }
  if (j.contains("comment")) {
    if (!j["comment"].is_string())
      return error_response(400, "bad_request", "comment: expected a string");
    t.comment = j["comment"].get<std::string>();
    if (t.comment.find_first_of("\n\r;") != std::string::npos) {
      return error_response(400, "bad_request",
                            "comment: no line breaks and no ';' (the tool table's comment mark)");
    }
  }
  if (!t.rpy_deg.isZero() && !setup_.machine->tools->table_path.empty()) {
    return error_response(400, "bad_request",
                          "rpy: the table is a LinuxCNC file, which has no orientation");
  }
  machine::update_transform(t);
  TableChange change;
  change.next = *view_.current_tools();
  const machine::Tool* before = change.next.find(t.number);
  const bool existed = before != nullptr;
  if (before) t.other_words = before->other_words;  // LinuxCNC's I, J, Q... stay as they were
  change.next.put(t);
  change.failed = "tools: " + who + " could not write tool " + std::to_string(t.number);
  change.done =
      "tools: " + who + (existed ? " replaced" : " added") + " tool " + std::to_string(t.number);
  change.answer.body = machine::tool_to_json(t).dump();
  return change;
}

Api::WriteOutcome Api::delete_tool_entry(const Routed& routed, const std::string& who) {
  const auto number = routed.integer("number");
  TableChange change;
  change.next = *view_.current_tools();
  const machine::Tool* t = number && *number <= 2147483647
                               ? change.next.find(static_cast<std::int32_t>(*number))
                               : nullptr;
  if (!t) {
    return error_response(404, "not_found",
                          "no tool " + std::to_string(number.value_or(0)) + " in the table");
  }
  change.answer.body = machine::tool_to_json(*t).dump();
  change.next.erase(static_cast<std::int32_t>(*number));
  change.failed = "tools: " + who + " could not remove tool " + std::to_string(*number);
  change.done = "tools: " + who + " removed tool " + std::to_string(*number);
  return change;
}

}  // namespace toolpose::service
