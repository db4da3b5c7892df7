// libFuzzer: HTTP requests through Beast's real parser (the server's limits: 8 KiB headers, no
// body) and then the router, with a history holding a few poses.
#include <cstdint>
#include <cstdlib>
#include <memory>
#include <string_view>

#include <boost/beast/core/flat_buffer.hpp>
#include <boost/beast/http.hpp>

#include "toolpose/machine/pose_pipeline.hpp"
#include "toolpose/service/api.hpp"

namespace {

struct World {
  toolpose::machine::MachineSetup setup = toolpose::machine::load_setup("");
  toolpose::service::Telemetry telemetry{64, 3};
  std::unique_ptr<toolpose::service::Api> api;
  World() {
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
  http::request_parser<http::empty_body> parser;
  parser.header_limit(8 * 1024);
  parser.body_limit(0);
  parser.eager(true);
  boost::beast::error_code ec;
  parser.put(boost::asio::buffer(data, size), ec);
  if (ec || !parser.is_header_done()) return 0;
  const auto& req = parser.get();
  const toolpose::service::ApiResponse r =
      world.api->handle({std::string_view(req.method_string().data(), req.method_string().size()),
                         std::string_view(req.target().data(), req.target().size())});
  if (r.status < 200 || r.status > 599 || r.body.empty()) std::abort();
  return 0;
}
