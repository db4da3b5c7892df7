#include "toolpose/service/mqtt.hpp"

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <charconv>
#include <chrono>
#include <cstring>
#include <fstream>
#include <stdexcept>
#include <thread>

#include <unistd.h>

#include <mosquitto.h>
#include <spdlog/spdlog.h>
#include <CLI/CLI.hpp>

#include "toolpose/can/time_format.hpp"
#include "toolpose/machine/pose_json.hpp"
#include "toolpose/service/cli.hpp"
#include "toolpose/service/mqtt_client.hpp"
#include "toolpose/service/prometheus.hpp"

namespace toolpose::service {

MqttUrl parse_mqtt_url(std::string_view url) {
  const std::string text(url);
  MqttUrl u;
  std::string_view rest;
  if (url.rfind("mqtt://", 0) == 0) {
    rest = url.substr(7);
  } else if (url.rfind("mqtts://", 0) == 0) {
    rest = url.substr(8);
    u.tls = true;
    u.port = 8883;
  } else {
    throw std::invalid_argument(
        "--mqtt: expected mqtt://HOST[:PORT] or mqtts://HOST[:PORT], got '" + text + "'");
  }
  if (!rest.empty() && rest.back() == '/') rest.remove_suffix(1);
  std::string_view port;
  bool port_given = false;
  if (!rest.empty() && rest.front() == '[') {  // [::1]:1883
    const auto close = rest.find(']');
    if (close == std::string_view::npos)
      throw std::invalid_argument("--mqtt: ']' missing in '" + text + "'");
    u.host = std::string(rest.substr(1, close - 1));
    rest.remove_prefix(close + 1);
    if (!rest.empty()) {
      if (rest.front() != ':') {
        throw std::invalid_argument("--mqtt: expected :PORT after ']' in '" + text + "'");
      }
      port = rest.substr(1);
      port_given = true;
    }
  } else {
    const auto colon = rest.rfind(':');
    u.host = std::string(rest.substr(0, colon));
    if (colon != std::string_view::npos) {
      port = rest.substr(colon + 1);
      port_given = true;
    }
  }
  if (u.host.empty() || u.host.find_first_of("/@?#: ") != std::string::npos) {
    throw std::invalid_argument("--mqtt: no broker host in '" + text + "'");
  }
  if (port_given) {
    int p = 0;
    const auto [end, ec] = std::from_chars(port.data(), port.data() + port.size(), p);
    if (port.empty() || ec != std::errc() || end != port.data() + port.size() || p < 1 ||
        p > 65535) {
      throw std::invalid_argument("--mqtt: the port must be 1–65535 in '" + text + "'");
    }
    u.port = p;
  }
  return u;
}

std::string read_password_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    throw std::invalid_argument("--mqtt-password-file: cannot read " + path + ": " +
                                std::strerror(errno));
  }
  std::string line;
  std::getline(in, line);
  if (!line.empty() && line.back() == '\r') line.pop_back();
  if (line.empty()) throw std::invalid_argument("--mqtt-password-file: " + path + " is empty");
  return line;
}

std::string topic_level(std::string_view name) {
  std::string out(name);
  for (char& c : out) {
    if (c == '+' || c == '#' || c == '/' || c == '\0') c = '_';
  }
  return out.empty() ? "_" : out;
}

// The publisher's counts (docs/interface.md, "MQTT"), read by /metrics on other threads; not
// in the anonymous namespace, as MqttPublisher::Impl holds them.
struct MqttCounters {
  std::atomic<std::uint64_t> status_published{0};
  std::atomic<std::uint64_t> machine_published{0};
  std::atomic<std::uint64_t> pose_published{0};
  std::atomic<std::uint64_t> health_published{0};
  std::atomic<std::uint64_t> poses_dropped{0};    ///< not delivered: disconnected, backlog full
  std::atomic<std::uint64_t> poses_decimated{0};  ///< left out to keep to --mqtt-rate-hz
};

namespace {

using Clock = std::chrono::steady_clock;

constexpr auto kHealthEvery = std::chrono::seconds(10);
constexpr std::string_view kOffline = "{\"state\":\"offline\"}";

}  // namespace

struct MqttPublisher::Impl {
  Impl(MqttConfig c, const machine::MachineSetup& setup, Telemetry& t, ApiConfig given,
       const Sinks* sinks_)
      : config(std::move(c)),
        telemetry(t),
        view(setup, t, given.stale_ms, given.euler_order),
        machine_document(setup),
        api_config(std::move(given)),
        sinks(sinks_),
        topic_status(config.topic_prefix + "/status"),
        topic_machine(config.topic_prefix + "/machine"),
        topic_pose(config.topic_prefix + "/pose"),
        topic_health(config.topic_prefix + "/health"),
        client(endpoint_of(config), t, pacing, hooks()) {
    pacing.rate_hz = config.rate_hz;
  }

  static MqttEndpoint endpoint_of(const MqttConfig& c) {
    return {c.url, c.broker, c.client_id, c.username, c.password, c.ca_file, "MQTT"};
  }

  MqttClient::Hooks hooks() {
    MqttClient::Hooks h;
    h.before_connect = [this] { client.set_will(topic_status, kOffline, 1, true); };
    h.connected = [this] { announce_connected(); };
    h.work = [this] {
      publish_poses();
      publish_health(false);
    };
    h.idle = [this] { drop_poses(); };
    // A clean stop: the retained status says offline, as the will would.
    h.goodbye = [this] { publish(topic_status, kOffline, 1, true, counters.status_published); };
    return h;
  }

  // After each connect: the retained topics again, then poses from the newest one on.
  void announce_connected() {
    spdlog::info("MQTT: topics {}/...", config.topic_prefix);
    publish_status("online");
    publish(topic_machine, machine_document.json(view), 1, true, counters.machine_published);
    publish_health(true);
    const auto bounds = telemetry.history_bounds();
    pacing.next_sequence = bounds.empty ? 1 : bounds.last_sequence;
  }

  bool publish(const std::string& topic, std::string_view message, int qos, bool retain,
               std::atomic<std::uint64_t>& counter) {
    if (!client.publish(topic, message, qos, retain)) return false;
    counter.fetch_add(1, std::memory_order_relaxed);
    return true;
  }

  void publish_status(const char* state_name) {
    std::string s = "{\"state\":\"";
    s += state_name;
    s += "\",\"time\":";
    can::append_json_time(s, std::chrono::duration_cast<std::chrono::nanoseconds>(
                                 std::chrono::system_clock::now().time_since_epoch())
                                 .count());
    s += ",\"version\":\"";
    s += config.version;
    s += "\"}";
    publish(topic_status, s, 1, true, counters.status_published);
  }

  // /healthz as a retained message, when its status changed or every 10 s.
  void publish_health(bool force) {
    const auto now = Clock::now();
    if (!force && now < health_due) {
      // The status may have changed: looked at once a second at most.
      if (now < health_checked + std::chrono::seconds(1)) return;
    }
    health_checked = now;
    const HealthReport health = health_report(view, telemetry, api_config, sinks);
    if (!force && now < health_due && health.status == last_health_status) return;
    if (publish(topic_health, health.body, 1, true, counters.health_published)) {
      last_health_status = health.status;
      health_due = now + kHealthEvery;
    }
  }

  // New poses since the last one sent: every one (rate 0) or the newest when the rate allows.
  void publish_poses() {
    const auto bounds = telemetry.history_bounds();
    if (bounds.empty || bounds.last_sequence < pacing.next_sequence) return;
    MqttCounters& m = counters;
    const auto now = Clock::now();
    auto send = [&](std::uint64_t seq) {
      if (client.pending() >= MqttClient::kMaxPending) {
        m.poses_dropped.fetch_add(1, std::memory_order_relaxed);
        return;
      }
      payload.clear();
      if (!view.render(seq, payload)) {
        m.poses_dropped.fetch_add(1, std::memory_order_relaxed);
        return;
      }
      if (!publish(topic_pose, payload, config.qos, false, m.pose_published)) {
        m.poses_dropped.fetch_add(1, std::memory_order_relaxed);
      }
    };
    if (config.rate_hz == 0) {
      std::uint64_t from = pacing.next_sequence;
      if (from < bounds.first_sequence) {  // fell out of the history: counted, not hidden
        m.poses_dropped.fetch_add(bounds.first_sequence - from, std::memory_order_relaxed);
        from = bounds.first_sequence;
      }
      for (std::uint64_t seq = from; seq <= bounds.last_sequence; ++seq) send(seq);
      pacing.next_sequence = bounds.last_sequence + 1;
      return;
    }
    if (now < pacing.due) return;
    m.poses_decimated.fetch_add(bounds.last_sequence - pacing.next_sequence,
                                std::memory_order_relaxed);
    send(bounds.last_sequence);
    pacing.next_sequence = bounds.last_sequence + 1;
    pacing.due = now + period_of(config.rate_hz);  // at most rate_hz a second
  }

  // While disconnected, poses are dropped as they come (counted).
  void drop_poses() {
    const auto bounds = telemetry.history_bounds();
    if (bounds.empty) return;
    if (pacing.next_sequence == 0) pacing.next_sequence = bounds.last_sequence + 1;
    if (bounds.last_sequence >= pacing.next_sequence) {
      counters.poses_dropped.fetch_add(bounds.last_sequence - pacing.next_sequence + 1,
                                       std::memory_order_relaxed);
      pacing.next_sequence = bounds.last_sequence + 1;
    }
  }

  MqttConfig config;
  Telemetry& telemetry;
  PoseView view;  // this thread's own: renders the payloads
  MachineDocument machine_document;
  ApiConfig api_config;
  const Sinks* sinks;  // the service's, for the health topic
  MqttCounters counters;
  std::string topic_status, topic_machine, topic_pose, topic_health;
  PosePacing pacing;
  Clock::time_point health_due{};
  Clock::time_point health_checked{};
  std::string last_health_status;
  std::string payload;
  MqttClient client;  // last: its thread uses everything above
};

CLI::Option* add_mqtt_options(CLI::App& app, MqttArgs& args) {
  auto* mqtt = app.add_option("--mqtt", args.url,
                              "Publish to this MQTT broker: mqtt://HOST[:1883] or "
                              "mqtts://HOST[:8883] (TLS)");
  app.add_option("--mqtt-topic", args.topic, "Topic prefix (default: toolpose/<machine name>)")
      ->needs(mqtt);
  cli::add_sink_rate(app, "--mqtt-rate-hz", args.rate_hz, "Pose messages", mqtt);
  app.add_option("--mqtt-qos", args.qos, "QoS of the pose messages")
      ->capture_default_str()
      ->check(CLI::IsMember({0, 1}))
      ->needs(mqtt);
  app.add_option("--mqtt-client-id", args.client_id,
                 "Client id (default: toolpose-<machine name>-<host name>)")
      ->needs(mqtt);
  auto* user = app.add_option("--mqtt-username", args.username,
                              "User name at the broker (--mqtt and --sparkplug)");
  app.add_option("--mqtt-password-file", args.password_file,
                 "File whose first line is the password (never given on the command line)")
      ->needs(user);
  app.add_option(
      "--mqtt-ca", args.ca,
      "CA certificate (PEM) that signed the broker's (mqtts, for --mqtt and --sparkplug; "
      "default: the system's)");
  return mqtt;
}

void MqttSinkKind::add_options(CLI::App& app, SinkKinds&) {
  add_mqtt_options(app, args_);
}

std::string MqttSinkKind::check() const {
  if (!args_.url.empty()) return {};
  std::string needs = "--mqtt";
  for (const auto& [option, given] : sharers_) {
    if (given()) return {};
    needs += " or " + option;
  }
  for (const auto& [name, value] :
       {std::pair{"--mqtt-username", &args_.username}, std::pair{"--mqtt-ca", &args_.ca}}) {
    if (!value->empty()) return std::string(name) + " requires " + needs;
  }
  return {};
}

std::unique_ptr<Sink> MqttSinkKind::make(SinkContext& context) const {
  return make_mqtt_sink(args_, context);
}

// The registry's entry (the list in service/CMakeLists.txt).
std::unique_ptr<SinkKind> sink_kind_mqtt() {
  return std::make_unique<MqttSinkKind>();
}

std::unique_ptr<Sink> make_mqtt_sink(const MqttArgs& args, SinkContext& context) {
  if (args.url.empty()) return nullptr;
  MqttConfig mqtt;
  try {
    mqtt.url = args.url;
    mqtt.broker = parse_mqtt_url(args.url);
  } catch (const std::invalid_argument& e) {
    throw SinkError(e.what(), 2);
  }
  const std::string name = topic_level(context.setup.machine->name);
  mqtt.topic_prefix = args.topic.empty() ? "toolpose/" + name : args.topic;
  // A prefix the broker would refuse makes every publish and the will fail: refused now.
  if (mqtt.topic_prefix.find_first_of("+#") != std::string::npos) {
    throw SinkError("--mqtt-topic '" + mqtt.topic_prefix +
                        "': a topic to publish to cannot hold the wildcards + or # (they are for "
                        "subscriptions)",
                    2);
  }
  if (mosquitto_pub_topic_check((mqtt.topic_prefix + "/pose").c_str()) != MOSQ_ERR_SUCCESS) {
    throw SinkError("--mqtt-topic '" + mqtt.topic_prefix +
                        "': not a topic to publish to (empty levels are allowed, NUL and "
                        "invalid UTF-8 are not, at most 65535 bytes)",
                    2);
  }
  char host_name[256] = {};
  gethostname(host_name, sizeof host_name - 1);
  mqtt.client_id = args.client_id.empty() ? "toolpose-" + name + "-" + host_name : args.client_id;
  mqtt.rate_hz = args.rate_hz;
  mqtt.qos = args.qos;
  mqtt.username = args.username;
  mqtt.ca_file = args.ca;
  mqtt.version = context.version;
  try {
    if (!args.password_file.empty()) mqtt.password = read_password_file(args.password_file);
  } catch (const std::exception& e) {
    throw SinkError(e.what(), 1);
  }
  return std::make_unique<MqttPublisher>(std::move(mqtt), context.setup, context.telemetry,
                                         context.api_config, &context.sinks);
}

MqttPublisher::MqttPublisher(MqttConfig config, const machine::MachineSetup& setup,
                             Telemetry& telemetry, ApiConfig api_config, const Sinks* sinks)
    : impl_(std::make_unique<Impl>(std::move(config), setup, telemetry, std::move(api_config),
                                   sinks)) {}

MqttPublisher::~MqttPublisher() {
  join();
}

bool MqttPublisher::append_health(std::string& out) const {
  const MqttState ms = impl_->client.state();
  out += ",\"mqtt\":{\"state\":\"";
  out += ms == MqttState::connected    ? "connected"
         : ms == MqttState::connecting ? "connecting"
                                       : "disconnected";
  out += "\",\"broker\":";
  machine::append_string(out, impl_->config.url);
  out += '}';
  return ms == MqttState::connected;  // degraded while not connected
}

void MqttPublisher::append_metrics(std::string& out) const {
  const MqttCounters& m = impl_->counters;
  prometheus::gauge(out, "toolpose_mqtt_connected", "1 while connected to the MQTT broker.",
                    impl_->client.state() == MqttState::connected ? 1 : 0);
  prometheus::counters(out, "toolpose_mqtt_messages_published_total",
                       "MQTT messages handed to the client, per topic.", "topic",
                       {{"status", m.status_published.load()},
                        {"machine", m.machine_published.load()},
                        {"pose", m.pose_published.load()},
                        {"health", m.health_published.load()}});
  prometheus::counter(out, "toolpose_mqtt_poses_dropped_total",
                      "Poses not published: broker unreachable or slow, or out of the history.",
                      m.poses_dropped.load());
  prometheus::counter(out, "toolpose_mqtt_poses_decimated_total",
                      "Poses left out to keep to --mqtt-rate-hz (the newest wins).",
                      m.poses_decimated.load());
  prometheus::counter(out, "toolpose_mqtt_reconnects_total", "Connection attempts after the first.",
                      impl_->client.reconnects());
  prometheus::counter(out, "toolpose_mqtt_publish_failures_total",
                      "Publishes the MQTT client refused (not connected, mostly): logged too.",
                      impl_->client.publish_failures());
}

void MqttPublisher::start() {
  impl_->client.start();
}

void MqttPublisher::stop() {
  impl_->client.stop();
}

void MqttPublisher::join() {
  impl_->client.join();
}

}  // namespace toolpose::service
