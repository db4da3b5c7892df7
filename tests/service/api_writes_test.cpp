// The tool table's file is written off the I/O thread (docs/interface.md, "Writes"): a write
// waits for its file without holding the API, writes run one at a time in order, and the table
// changes only once its file is written.
#include <filesystem>
#include <fstream>
#include <functional>
#include <sstream>
#include <string>

#include <unistd.h>

#include <gtest/gtest.h>

#include "toolpose/machine/axis_decoder.hpp"
#include "toolpose/service/api.hpp"
#include "toolpose/service/telemetry.hpp"

namespace toolpose::service {
namespace {

std::string read(const std::filesystem::path& p) {
  std::ifstream in(p);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

class ApiWrites : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ =
        std::filesystem::temp_directory_path() / ("toolpose-writes-" + std::to_string(::getpid()));
    std::filesystem::remove_all(dir_);
    std::filesystem::create_directories(dir_);
    const std::filesystem::path examples =
        std::filesystem::path(TOOLPOSE_SOURCE_DIR) / "examples" / "machines";
    for (const char* f : {"mill-turn-5axis.json", "mill-turn-5axis.dbc", "mill-turn-5axis.tbl"})
      std::filesystem::copy_file(examples / f, dir_ / f);
    setup_ = machine::load_setup((dir_ / "mill-turn-5axis.json").string());
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }
  std::filesystem::path dir_;
  machine::MachineSetup setup_;
};

TEST_F(ApiWrites, TheFileIsWrittenOffTheCallersThreadAndTheAnswerWaitsForIt) {
  Telemetry telemetry(100, setup_.machine->values.size(), 0, true);
  Api api(setup_, telemetry, ApiConfig{}, "");
  // The offload holds the jobs: the storage is as slow as the test wants.
  std::vector<std::pair<std::function<std::string()>, std::function<void(std::string)>>> held;
  api.set_offload([&](std::function<std::string()> job, std::function<void(std::string)> then) {
    held.emplace_back(std::move(job), std::move(then));
  });
  const std::string before = read(dir_ / "mill-turn-5axis.tbl");
  std::vector<ApiResponse> answers;
  const Routed put = route_request({"PUT", "/api/v1/tools/41"});
  ASSERT_FALSE(put.error);
  api.write_async(put, "PUT", R"({"offset": [0, 0, 120.5], "diameter": 8})", "setter",
                  [&](ApiResponse r) { answers.push_back(std::move(r)); });
  const Routed del = route_request({"DELETE", "/api/v1/tools/41"});
  api.write_async(del, "DELETE", "", "setter",
                  [&](ApiResponse r) { answers.push_back(std::move(r)); });
  // The first write waits for its file; the second waits its turn; reads are served meanwhile.
  ASSERT_EQ(held.size(), 1u);
  EXPECT_TRUE(answers.empty());
  EXPECT_EQ(read(dir_ / "mill-turn-5axis.tbl"), before);
  EXPECT_EQ(api.handle(ApiRequest{"GET", "/api/v1/tools"}).status, 200);
  EXPECT_EQ(api.handle(ApiRequest{"GET", "/api/v1/tools"}).body.find("\"number\":41"),
            std::string::npos);  // not changed before its file is written
  // The storage answers: the table changes, the first answer goes, the second write starts.
  held[0].second(held[0].first());
  ASSERT_EQ(answers.size(), 1u);
  EXPECT_EQ(answers[0].status, 200);
  EXPECT_NE(read(dir_ / "mill-turn-5axis.tbl").find("T41"), std::string::npos);
  ASSERT_EQ(held.size(), 2u);
  held[1].second(held[1].first());
  ASSERT_EQ(answers.size(), 2u);
  EXPECT_EQ(answers[1].status, 200);  // the delete saw the table the put wrote
  EXPECT_EQ(read(dir_ / "mill-turn-5axis.tbl").find("T41"), std::string::npos);
}

TEST_F(ApiWrites, AFileThatCannotBeWrittenLeavesTheTableAsItWas) {
  Telemetry telemetry(100, setup_.machine->values.size(), 0, true);
  Api api(setup_, telemetry, ApiConfig{}, "");
  std::filesystem::remove_all(dir_);  // the folder is gone: the new file cannot be made
  std::optional<ApiResponse> answer;
  api.write_async(route_request({"PUT", "/api/v1/tools/42"}), "PUT", R"({"offset": [0, 0, 50]})",
                  "setter", [&](ApiResponse r) { answer = std::move(r); });
  ASSERT_TRUE(answer);  // no offload: at once
  EXPECT_EQ(answer->status, 500);
  EXPECT_NE(answer->body.find("write_failed"), std::string::npos);
  EXPECT_EQ(api.handle(ApiRequest{"GET", "/api/v1/tools"}).body.find("\"number\":42"),
            std::string::npos);
}

}  // namespace
}  // namespace toolpose::service
