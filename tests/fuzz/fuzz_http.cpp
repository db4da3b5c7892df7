// libFuzzer: HTTP requests through Beast's real parser (the server's limits: 8 KiB headers, bodies
// up to 64 KiB) and then the router, with a history holding a few poses; the writes (PUT, DELETE
// of docs/interface.md, "Writes") go to a machine with an inline tool table (never a file).
#include <cstdint>
#include <cstdlib>
#include <memory>
#include <string_view>

#include <spdlog/spdlog.h>
#include <boost/beast/core/flat_buffer.hpp>
#include <boost/beast/http.hpp>

#include "toolpose/can/dbc.hpp"
#include "toolpose/machine/machine_file.hpp"
#include "toolpose/machine/pose_pipeline.hpp"
#include "toolpose/service/api.hpp"

namespace {

// The default machine with tools held at its tool frame, the table inline.
toolpose::machine::MachineSetup with_tools() {
  namespace m = toolpose::machine;
  std::string text(m::default_machine_text());
  text.insert(
      text.rfind('}'),
      R"(, "tools": {"mount_frame": "tool", "table": [{"number": 3, "offset": [0, 0, 50]}]})");
  m::MachineSetup s = m::load_setup("");
  s.machine = std::make_shared<const m::Machine>(m::parse_machine(text, "fuzz.json", {}));
  s.decoder = std::make_shared<const m::AxisDecoder>(*s.machine, *s.dbc);
  s.tools = std::make_shared<m::ToolBoard>(s.machine->tools->table);
  return s;
}

struct World {
  toolpose::machine::MachineSetup setup = with_tools();
  toolpose::service::Telemetry telemetry{64, 3};
  std::unique_ptr<toolpose::service::Api> api;
  World() {
    spdlog::set_level(spdlog::level::off);  // every write logs a line: not here
    toolpose::machine::PosePipeline pipeline(setup, {});
    for (int k = 0; k < 100; ++k) {
      for (std::uint32_t id = 0x181; id <= 0x183; ++id) {
        toolpose::can::CanFrame f;
        f.id = id;
        f.length = 8;
        f.data[0] = static_cast<std::uint8_t>(k);
        f.timestamp_ns = 1'000'000'000 + k * 1'000'000 + (id - 0x181) * 100'000;
        pipeline.on_frame(
            f, [&](const toolpose::machine::Pose& p, const toolpose::machine::LivePoseInfo& i) {
              telemetry.publish_pose(p, i);
            });
      }
    }
    api = std::make_unique<toolpose::service::Api>(setup, telemetry, toolpose::service::ApiConfig{},
                                                   "<html></html>");
  }
};

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  namespace http = boost::beast::http;
  static World world;
  http::request_parser<http::string_body> parser;
  parser.header_limit(8 * 1024);
  parser.body_limit(64 * 1024);
  parser.eager(true);
  boost::beast::error_code ec;
  parser.put(boost::asio::buffer(data, size), ec);
  if (ec || !parser.is_header_done()) return 0;
  const auto& req = parser.get();
  const std::string_view method(req.method_string().data(), req.method_string().size());
  const toolpose::service::ApiRequest request{
      method, std::string_view(req.target().data(), req.target().size())};
  const toolpose::service::Routed routed = toolpose::service::route_request(request);
  const bool write = !routed.error && (method == "PUT" || method == "DELETE");
  toolpose::service::ApiResponse r;
  if (write) {
    // No offload is set: the write answers before write_async returns.
    bool answered = false;
    world.api->write_async(routed, method, req.body(), "fuzz",
                           [&](toolpose::service::ApiResponse a) {
                             r = std::move(a);
                             answered = true;
                           });
    if (!answered) std::abort();
  } else {
    r = world.api->handle(routed);
  }
  if (r.status < 200 || r.status > 599 || r.body.empty()) std::abort();
  return 0;
}
