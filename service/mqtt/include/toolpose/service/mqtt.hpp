#pragma once
/// The MQTT publisher (docs/interface.md, "MQTT"): one more reader of the pose history, with
/// libmosquitto as the client. It runs on its own thread, woken when poses are published; it never
/// blocks the data path, decimates to the configured rate (the newest pose wins), and counts what
/// it cannot deliver. Topics under the prefix: `status` (retained; `offline` is the will and the
/// clean stop), `machine` (retained, on each connect), `pose`, `health` (retained, on a change
/// of status and every 10 s). While the broker is unreachable it reconnects with backoff from
/// 0.5 s doubling to 30 s, and publishes the retained topics again after each connect.

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "toolpose/service/documents.hpp"
#include "toolpose/service/sink.hpp"
#include "toolpose/service/telemetry.hpp"

namespace CLI {
class App;
class Option;
}  // namespace CLI

namespace toolpose::service {

/// The MQTT options as given (docs/guides/mqtt.md).
struct MqttArgs {
  std::string url;  ///< --mqtt; empty: no publisher
  std::string topic;
  double rate_hz = 10;
  int qos = 0;
  std::string client_id;
  std::string username;       ///< also the Sparkplug connection's
  std::string password_file;  ///< also the Sparkplug connection's
  std::string ca;             ///< also the Sparkplug connection's
};
/// Declares --mqtt and its options; returns --mqtt. The credentials and CA apply to any
/// connection to a broker (`--mqtt` or `--sparkplug`): run_service checks that one is given.
CLI::Option* add_mqtt_options(CLI::App& app, MqttArgs& args);

/// A broker address: `mqtt://HOST[:PORT]` (1883) or `mqtts://HOST[:PORT]` (8883, TLS). IPv6
/// literals in brackets (`mqtt://[::1]:1883`).
struct MqttUrl {
  std::string host;
  int port = 1883;
  bool tls = false;
};
/// Throws std::invalid_argument saying what is wrong.
MqttUrl parse_mqtt_url(std::string_view url);

struct MqttConfig {
  std::string url;  ///< as given, for /healthz and the log
  MqttUrl broker;
  std::string topic_prefix;  ///< `toolpose/<machine name>` by default
  double rate_hz = 10;       ///< pose messages per second at most; 0: every pose
  int qos = 0;               ///< of the pose messages (0 or 1)
  std::string client_id;     ///< `toolpose-<machine name>-<host name>` by default
  std::string username;
  std::string password;  ///< read from --mqtt-password-file; never logged
  std::string
      ca_file;  ///< the CA that signed the broker's certificate (mqtts); empty: the system's
  std::string version;  ///< toolposed's, for the status message
};

/// The password in a file: its first line, without the line end. Throws std::invalid_argument
/// naming the file when it cannot be read or is empty.
std::string read_password_file(const std::string& path);

/// A topic level from a machine name: MQTT's wildcard and separator characters (`+`, `#`, `/`)
/// and NUL become `_`.
std::string topic_level(std::string_view name);

class MqttPublisher : public Sink {
 public:
  /// `api_config` as the HTTP API's (the payloads are its objects); `sinks` the service's (the
  /// health topic is /healthz). Registers itself as a pose listener of `telemetry`: construct it
  /// before the data path starts.
  MqttPublisher(MqttConfig config, const machine::MachineSetup& setup, Telemetry& telemetry,
                ApiConfig api_config, const Sinks* sinks = nullptr);
  ~MqttPublisher() override;
  MqttPublisher(const MqttPublisher&) = delete;
  MqttPublisher& operator=(const MqttPublisher&) = delete;

  std::string_view name() const override { return "mqtt"; }
  void start() override;
  /// Tells the thread to publish `status` offline (retained) and disconnect; join() waits for it.
  void stop() override;
  void join() override;
  /// `"mqtt": {"state", "broker"}`; degraded while not connected.
  bool append_health(std::string& out) const override;
  void append_metrics(std::string& out) const override;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// The publisher the options ask for, null without --mqtt. Throws SinkError: a URL that is not
/// one (exit 2), a password file that cannot be read (exit 1).
std::unique_ptr<Sink> make_mqtt_sink(const MqttArgs& args, SinkContext& context);

/// The MQTT publisher's kind in the sink registry. Its broker options (user name, password
/// file, CA) serve every connection to a broker: another kind that connects to one (Sparkplug B)
/// says so with share_broker, and the options then need --mqtt or that kind's option.
class MqttSinkKind : public SinkKind {
 public:
  std::string_view name() const override { return "mqtt"; }
  void add_options(CLI::App& app, SinkKinds& kinds) override;
  std::string check() const override;
  std::unique_ptr<Sink> make(SinkContext& context) const override;

  const MqttArgs& args() const { return args_; }
  /// `option` (`--sparkplug`) connects to a broker too, when `given` says it was given.
  void share_broker(std::string option, std::function<bool()> given) {
    sharers_.emplace_back(std::move(option), std::move(given));
  }

 private:
  MqttArgs args_;
  std::vector<std::pair<std::string, std::function<bool()>>> sharers_;
};

}  // namespace toolpose::service
