// The sink registry (docs/architecture.md, "The sink registry"): the kinds the build's list
// registered, in its order, each declaring its options on toolposed's command line, and the
// checks a kind makes across kinds (the MQTT broker's credentials, shared by Sparkplug B).
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <CLI/CLI.hpp>

#include "toolpose/service/options.hpp"
#include "toolpose/service/sink.hpp"

namespace toolpose::service {
namespace {

// parse_options on `args` (after the program's name); the exit code, or -1 when it would run.
int parse(std::vector<std::string> args, ServiceOptions& o, std::string& err) {
  args.insert(args.begin(), "toolposed");
  std::vector<char*> argv;
  for (std::string& a : args) argv.push_back(a.data());
  testing::internal::CaptureStderr();
  const auto code = parse_options(static_cast<int>(argv.size()), argv.data(), o);
  err = testing::internal::GetCapturedStderr();
  return code ? *code : -1;
}

TEST(SinkRegistry, HoldsTheBuildsSinksInTheListsOrder) {
  const SinkKinds kinds = SinkKinds::registered();
  std::vector<std::string> names;
  for (const auto& k : kinds.all()) names.emplace_back(k->name());
  EXPECT_EQ(names, (std::vector<std::string>{"mqtt", "shdr", "sparkplug", "postgres"}));
  EXPECT_NE(kinds.find("sparkplug"), nullptr);
  EXPECT_EQ(kinds.find("opcua"), nullptr);
}

TEST(SinkRegistry, EveryKindDeclaresTheOptionNamedAfterIt) {
  SinkKinds kinds = SinkKinds::registered();
  CLI::App app;
  kinds.add_options(app);
  for (const auto& k : kinds.all()) {
    const std::string option = "--" + std::string(k->name());
    EXPECT_NO_THROW(app.get_option(option)) << option;
  }
}

TEST(SinkRegistry, NoSinkOptionsAskForNoSinkAndPassTheChecks) {
  ServiceOptions o;
  std::string err;
  EXPECT_EQ(parse({"--demo"}, o, err), -1) << err;
  EXPECT_EQ(o.sinks.check(), "");
}

TEST(SinkRegistry, BrokerCredentialsNeedAConnectionToABrokerOfEitherKind) {
  std::string err;
  {
    ServiceOptions o;
    EXPECT_EQ(parse({"--demo", "--mqtt-username", "machine7"}, o, err), 2);
    EXPECT_NE(err.find("toolposed: --mqtt-username requires --mqtt or --sparkplug"),
              std::string::npos)
        << err;
  }
  {
    ServiceOptions o;
    EXPECT_EQ(parse({"--demo", "--mqtt-ca", "ca.pem"}, o, err), 2);
    EXPECT_NE(err.find("--mqtt-ca requires --mqtt or --sparkplug"), std::string::npos) << err;
  }
  {  // Sparkplug B's connection uses them: accepted without --mqtt.
    ServiceOptions o;
    EXPECT_EQ(parse({"--demo", "--mqtt-username", "machine7", "--sparkplug",
                     "mqtt://127.0.0.1:1883", "--sparkplug-group", "plant"},
                    o, err),
              -1)
        << err;
  }
  {
    ServiceOptions o;
    EXPECT_EQ(
        parse({"--demo", "--mqtt-username", "machine7", "--mqtt", "mqtt://127.0.0.1"}, o, err), -1)
        << err;
  }
}

}  // namespace
}  // namespace toolpose::service
