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

#include <mosquitto.h>
#include <poll.h>
#include <spdlog/spdlog.h>
#include <sys/eventfd.h>
#include <unistd.h>
#include <CLI/CLI.hpp>

#include "toolpose/can/time_format.hpp"
#include "toolpose/machine/pose_json.hpp"
#include "toolpose/service/cli.hpp"
#include "toolpose/service/metrics.hpp"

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

namespace {

using Clock = std::chrono::steady_clock;

enum class MqttState : int { disconnected, connecting, connected };

// The publisher's connection state and counts (docs/interface.md, "MQTT"), read by /healthz and
// /metrics on other threads.
struct MqttCounters {
  std::atomic<MqttState> state{MqttState::disconnected};
  std::atomic<std::uint64_t> status_published{0};
  std::atomic<std::uint64_t> machine_published{0};
  std::atomic<std::uint64_t> pose_published{0};
  std::atomic<std::uint64_t> health_published{0};
  std::atomic<std::uint64_t> poses_dropped{0};    ///< not delivered: disconnected, backlog full
  std::atomic<std::uint64_t> poses_decimated{0};  ///< left out to keep to --mqtt-rate-hz
  std::atomic<std::uint64_t> reconnects{0};
};

// libmosquitto's global state: initialised once for the process, cleaned up at exit.
void init_mosquitto_library() {
  static const bool initialised = [] {
    mosquitto_lib_init();
    std::atexit([] { mosquitto_lib_cleanup(); });
    return true;
  }();
  (void)initialised;
}

// The most messages libmosquitto may hold unsent: past it, poses are dropped (counted) rather than
// queued without bound while the broker or the network is slow.
constexpr int kMaxPending = 10000;
constexpr auto kHealthEvery = std::chrono::seconds(10);
constexpr auto kMinBackoff = std::chrono::milliseconds(500);
constexpr auto kMaxBackoff = std::chrono::seconds(30);
// A broker that takes longer to answer the CONNECT (a full listen backlog drops the SYNs, a
// firewall drops the packets) is given up and tried again after the backoff.
constexpr auto kConnectTimeout = std::chrono::seconds(10);

}  // namespace

struct MqttPublisher::Impl {
  Impl(MqttConfig c, const machine::MachineSetup& setup, Telemetry& t, ApiConfig given,
       const Sinks* sinks_)
      : config(std::move(c)),
        telemetry(t),
        view(setup, t, given.stale_ms, given.euler_order),
        machine_document(setup),
        api_config(std::move(given)),
        sinks(sinks_) {
    wake_fd = eventfd(0, EFD_NONBLOCK | EFD_CLOEXEC);
    if (wake_fd < 0) throw std::runtime_error(std::string("eventfd: ") + std::strerror(errno));
    // Called on the data path: a system call only when the publisher waits for a pose (every
    // pose at rate 0; the first one after each due time otherwise), an atomic exchange else.
    listener = telemetry.add_pose_listener([this] {
      if (!want_wake.exchange(false, std::memory_order_acq_rel)) return;
      const std::uint64_t one = 1;
      (void)!write(wake_fd, &one, sizeof one);  // non-blocking; a full counter still wakes
    });
    topic_status = config.topic_prefix + "/status";
    topic_machine = config.topic_prefix + "/machine";
    topic_pose = config.topic_prefix + "/pose";
    topic_health = config.topic_prefix + "/health";
  }
  ~Impl() {
    if (mosq) mosquitto_destroy(mosq);
    if (wake_fd >= 0) close(wake_fd);
  }

  void set_state(MqttState s) { counters.state.store(s, std::memory_order_relaxed); }
  MqttState state() const { return counters.state.load(std::memory_order_relaxed); }

  void create_client() {
    init_mosquitto_library();
    mosq = mosquitto_new(config.client_id.c_str(), true, this);
    if (!mosq) throw std::runtime_error("mosquitto_new failed");
    mosquitto_int_option(mosq, MOSQ_OPT_PROTOCOL_VERSION, MQTT_PROTOCOL_V311);
    const std::string offline = "{\"state\":\"offline\"}";
    mosquitto_will_set(mosq, topic_status.c_str(), static_cast<int>(offline.size()), offline.data(),
                       1, true);
    if (!config.username.empty()) {
      mosquitto_username_pw_set(mosq, config.username.c_str(),
                                config.password.empty() ? nullptr : config.password.c_str());
    }
    if (config.broker.tls) {
      const int rc =
          config.ca_file.empty()
              ? mosquitto_int_option(mosq, MOSQ_OPT_TLS_USE_OS_CERTS, 1)
              : mosquitto_tls_set(mosq, config.ca_file.c_str(), nullptr, nullptr, nullptr, nullptr);
      if (rc != MOSQ_ERR_SUCCESS) {
        throw std::invalid_argument("--mqtt-ca: " + config.ca_file + ": " + mosquitto_strerror(rc));
      }
      mosquitto_tls_opts_set(mosq, 1 /* SSL_VERIFY_PEER */, nullptr, nullptr);
      mosquitto_tls_insecure_set(mosq, false);  // the host name must match the certificate
    }
    mosquitto_connect_callback_set(
        mosq, [](mosquitto*, void* self, int rc) { static_cast<Impl*>(self)->on_connect(rc); });
    mosquitto_disconnect_callback_set(
        mosq, [](mosquitto*, void* self, int rc) { static_cast<Impl*>(self)->on_disconnect(rc); });
    mosquitto_publish_callback_set(
        mosq, [](mosquitto*, void* self, int) { --static_cast<Impl*>(self)->pending; });
  }

  void on_connect(int rc) {
    if (rc != 0) {
      // Refused (bad credentials, not authorised, ...): said once per reason, never the password.
      log_once("MQTT: " + config.url + " refused the connection: " + mosquitto_connack_string(rc));
      lost();
      return;
    }
    set_state(MqttState::connected);
    backoff = kMinBackoff;
    logged.clear();
    spdlog::info("MQTT: connected to {} as {}, topics {}/...", config.url, config.client_id,
                 config.topic_prefix);
    // Published by run() once the loop call that brought the CONNACK has returned: publishing
    // from inside libmosquitto's callback takes its locks in another order.
    just_connected = true;
  }

  // After each connect: the retained topics again, then poses from the newest one on.
  void announce_connected() {
    just_connected = false;
    publish_status("online");
    publish(topic_machine, machine_document.json(view), 1, true, counters.machine_published);
    publish_health(true);
    const auto bounds = telemetry.history_bounds();
    next_sequence = bounds.empty ? 1 : bounds.last_sequence;
  }

  void on_disconnect(int rc) {
    if (stopping) return;
    // Only a connection that was up is "lost"; a refused one has said why already.
    if (rc != 0 && state() == MqttState::connected) {
      log_once("MQTT: connection to " + config.url + " lost");
    } else if (rc != 0 && state() == MqttState::connecting) {
      // Closed before the CONNACK: a TLS handshake that failed (a certificate the CA did not
      // sign, a host name that does not match), or not an MQTT broker.
      log_once("MQTT: cannot connect to " + config.url + ": " + mosquitto_strerror(rc) +
               " before the broker answered");
    }
    lost();
  }

  // The connection is gone: reconnect after the backoff, which doubles up to 30 s.
  void lost() {
    if (!connected_socket && state() == MqttState::disconnected) return;  // said already
    set_state(MqttState::disconnected);
    connected_socket = false;
    just_connected = false;
    retry_at = Clock::now() + backoff;
    backoff = std::min<Clock::duration>(backoff * 2, kMaxBackoff);
    pending = 0;
  }

  void log_once(const std::string& line) {
    if (line == logged) return;
    logged = line;
    spdlog::warn("{} (retrying with backoff up to 30 s)", line);
  }

  bool publish(const std::string& topic, const std::string& message, int qos, bool retain,
               std::atomic<std::uint64_t>& counter) {
    const int rc = mosquitto_publish(mosq, nullptr, topic.c_str(), static_cast<int>(message.size()),
                                     message.data(), qos, retain);
    if (rc != MOSQ_ERR_SUCCESS) return false;
    ++pending;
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
    if (bounds.empty || bounds.last_sequence < next_sequence) return;
    MqttCounters& m = counters;
    const auto now = Clock::now();
    auto send = [&](std::uint64_t seq) {
      if (pending >= kMaxPending) {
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
      std::uint64_t from = next_sequence;
      if (from < bounds.first_sequence) {  // fell out of the history: counted, not hidden
        m.poses_dropped.fetch_add(bounds.first_sequence - from, std::memory_order_relaxed);
        from = bounds.first_sequence;
      }
      for (std::uint64_t seq = from; seq <= bounds.last_sequence; ++seq) send(seq);
      next_sequence = bounds.last_sequence + 1;
      return;
    }
    if (now < pose_due) return;
    m.poses_decimated.fetch_add(bounds.last_sequence - next_sequence, std::memory_order_relaxed);
    send(bounds.last_sequence);
    next_sequence = bounds.last_sequence + 1;
    pose_due = now + period_of(config.rate_hz);  // at most rate_hz a second
  }

  // While disconnected, poses are dropped as they come (counted).
  void drop_poses() {
    const auto bounds = telemetry.history_bounds();
    if (bounds.empty) return;
    if (next_sequence == 0) next_sequence = bounds.last_sequence + 1;
    if (bounds.last_sequence >= next_sequence) {
      counters.poses_dropped.fetch_add(bounds.last_sequence - next_sequence + 1,
                                       std::memory_order_relaxed);
      next_sequence = bounds.last_sequence + 1;
    }
  }

  bool new_pose_held() const {
    const auto bounds = telemetry.history_bounds();
    return !bounds.empty && bounds.last_sequence >= next_sequence;
  }

  // Starts a connection without waiting for it (docs/interface.md, "Limits"): the TCP connect
  // completes, and the CONNECT goes out, in this thread's poll loop, so a stop never waits for a
  // broker. (A host name is still resolved here; an address, or /etc/hosts, takes no time.)
  void connect() {
    set_state(MqttState::connecting);
    connect_started = Clock::now();
    if (attempts++ > 0) counters.reconnects.fetch_add(1, std::memory_order_relaxed);
    const int rc = attempts == 1 ? mosquitto_connect_async(mosq, config.broker.host.c_str(),
                                                           config.broker.port, 30)
                                 : mosquitto_reconnect_async(mosq);
    if (rc != MOSQ_ERR_SUCCESS) {
      const std::string why = rc == MOSQ_ERR_ERRNO ? std::strerror(errno) : mosquitto_strerror(rc);
      log_once("MQTT: cannot connect to " + config.url + ": " + why);
      lost();
      return;
    }
    connected_socket = true;  // CONNACK comes through the loop
  }

  void run() {
    while (!stopping.load()) {
      const auto now = Clock::now();
      if (!connected_socket && now >= retry_at) connect();
      const int sock = connected_socket ? mosquitto_socket(mosq) : -1;
      pollfd fds[2] = {{wake_fd, POLLIN, 0}, {sock, 0, 0}};
      if (sock >= 0)
        fds[1].events = static_cast<short>(POLLIN | (mosquitto_want_write(mosq) ? POLLOUT : 0));
      // Sleep until poses come, the socket is ready, a reconnect or a decimated pose is due, or
      // a second passes (keep-alive, health). Woken by the data path only when waiting for a
      // pose: set the wish first, then look, so that a pose after the look still wakes us.
      const bool connected = state() == MqttState::connected;
      has_new_pose = connected && new_pose_held();
      const bool wait_for_pose =
          connected && !has_new_pose && (config.rate_hz == 0 || now >= pose_due);
      want_wake.store(wait_for_pose, std::memory_order_release);
      if (wait_for_pose) {
        telemetry.poses_taken(listener);
        has_new_pose = new_pose_held();
      }
      auto until = now + std::chrono::seconds(1);
      if (!connected_socket) until = std::min(until, retry_at);
      if (has_new_pose) until = config.rate_hz == 0 ? now : std::min(until, pose_due);
      // Rate-limited and not yet due: look again when it is (a pose may have come meanwhile).
      if (connected && config.rate_hz > 0 && now < pose_due) until = std::min(until, pose_due);
      const auto wait_ms = std::max<long>(
          0, std::chrono::duration_cast<std::chrono::milliseconds>(until - now).count());
      const int n = poll(fds, sock >= 0 ? 2 : 1, static_cast<int>(std::min<long>(wait_ms, 1000)));
      if (n < 0 && errno != EINTR) break;
      if (fds[0].revents & POLLIN) {
        std::uint64_t count;
        (void)!read(wake_fd, &count, sizeof count);
      }
      if (connected_socket) {
        int rc = MOSQ_ERR_SUCCESS;
        if (fds[1].revents & (POLLIN | POLLHUP | POLLERR)) rc = mosquitto_loop_read(mosq, 1);
        if (rc == MOSQ_ERR_SUCCESS && connected_socket && mosquitto_want_write(mosq)) {
          rc = mosquitto_loop_write(mosq, 1);
        }
        if (rc == MOSQ_ERR_SUCCESS && connected_socket) rc = mosquitto_loop_misc(mosq);
        if (rc != MOSQ_ERR_SUCCESS && rc != MOSQ_ERR_NO_CONN && connected_socket) {
          const std::string why =
              rc == MOSQ_ERR_ERRNO ? std::strerror(errno) : mosquitto_strerror(rc);
          if (state() == MqttState::connected) {
            log_once("MQTT: connection to " + config.url + " lost: " + why);
          } else {
            log_once("MQTT: cannot connect to " + config.url + ": " + why +
                     " before the broker answered");
          }
          lost();
        }
      }
      if (connected_socket && state() == MqttState::connecting &&
          Clock::now() - connect_started > kConnectTimeout) {
        log_once("MQTT: cannot connect to " + config.url + ": no answer within " +
                 std::to_string(kConnectTimeout.count()) + " s");
        lost();
      }
      if (state() == MqttState::connected && just_connected) announce_connected();
      if (state() == MqttState::connected) {
        publish_poses();
        publish_health(false);
        if (mosquitto_want_write(mosq)) mosquitto_loop_write(mosq, 1);
      } else {
        drop_poses();
      }
    }
    if (state() == MqttState::connected) {
      // A clean stop: the retained status says offline (as the will would), then DISCONNECT.
      const std::string offline = "{\"state\":\"offline\"}";
      publish(topic_status, offline, 1, true, counters.status_published);
      const auto deadline = Clock::now() + std::chrono::seconds(2);
      while (pending > 0 && Clock::now() < deadline &&
             mosquitto_loop(mosq, 50, 1) == MOSQ_ERR_SUCCESS) {
      }
      mosquitto_disconnect(mosq);
      mosquitto_loop(mosq, 50, 1);
    }
    set_state(MqttState::disconnected);
  }

  MqttConfig config;
  Telemetry& telemetry;
  PoseView view;  // this thread's own: renders the payloads
  MachineDocument machine_document;
  ApiConfig api_config;
  const Sinks* sinks;  // the service's, for the health topic
  MqttCounters counters;
  std::string topic_status, topic_machine, topic_pose, topic_health;
  mosquitto* mosq = nullptr;
  int wake_fd = -1;
  std::size_t listener = 0;
  std::thread thread;
  std::atomic<bool> stopping{false};
  bool connected_socket = false;
  bool has_new_pose = false;
  bool just_connected = false;
  std::atomic<bool> want_wake{false};  // the publisher waits for a pose: the listener wakes it
  int attempts = 0;
  int pending = 0;  // published, not yet written out (or acknowledged, QoS 1)
  Clock::duration backoff = kMinBackoff;
  Clock::time_point retry_at{};
  Clock::time_point connect_started{};
  Clock::time_point pose_due{};
  Clock::time_point health_due{};
  Clock::time_point health_checked{};
  std::string last_health_status;
  std::string logged;  // the last warning, said once until something changes
  std::uint64_t next_sequence = 0;
  std::string payload;
};

CLI::Option* add_mqtt_options(CLI::App& app, MqttArgs& args) {
  auto* mqtt = app.add_option("--mqtt", args.url,
                              "Publish to this MQTT broker: mqtt://HOST[:1883] or "
                              "mqtts://HOST[:8883] (TLS)");
  app.add_option("--mqtt-topic", args.topic, "Topic prefix (default: toolpose/<machine name>)")
      ->needs(mqtt);
  app.add_option("--mqtt-rate-hz", args.rate_hz,
                 "Pose messages per second at most, the newest pose wins (0: every pose)")
      ->capture_default_str()
      ->check(cli::rate("every pose"))
      ->needs(mqtt);
  app.add_option("--mqtt-qos", args.qos, "QoS of the pose messages")
      ->capture_default_str()
      ->check(CLI::IsMember({0, 1}))
      ->needs(mqtt);
  app.add_option("--mqtt-client-id", args.client_id,
                 "Client id (default: toolpose-<machine name>-<host name>)")
      ->needs(mqtt);
  auto* user =
      app.add_option("--mqtt-username", args.username, "User name at the broker")->needs(mqtt);
  app.add_option("--mqtt-password-file", args.password_file,
                 "File whose first line is the password (never given on the command line)")
      ->needs(user);
  app.add_option("--mqtt-ca", args.ca,
                 "CA certificate (PEM) that signed the broker's (mqtts; default: the system's)")
      ->needs(mqtt);
  return mqtt;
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
                                   sinks)) {
  impl_->create_client();
}

MqttPublisher::~MqttPublisher() {
  join();
}

bool MqttPublisher::append_health(std::string& out) const {
  const MqttState ms = impl_->state();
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
                    impl_->state() == MqttState::connected ? 1 : 0);
  prometheus::header(out, "toolpose_mqtt_messages_published_total",
                     "MQTT messages handed to the client, per topic.", "counter");
  const std::pair<const char*, const std::atomic<std::uint64_t>*> topics[] = {
      {"status", &m.status_published},
      {"machine", &m.machine_published},
      {"pose", &m.pose_published},
      {"health", &m.health_published}};
  for (const auto& [topic, n] : topics) {
    out += "toolpose_mqtt_messages_published_total{topic=\"";
    out += topic;
    out += "\"} " + std::to_string(n->load()) + '\n';
  }
  prometheus::counter(out, "toolpose_mqtt_poses_dropped_total",
                      "Poses not published: broker unreachable or slow, or out of the history.",
                      m.poses_dropped.load());
  prometheus::counter(out, "toolpose_mqtt_poses_decimated_total",
                      "Poses left out to keep to --mqtt-rate-hz (the newest wins).",
                      m.poses_decimated.load());
  prometheus::counter(out, "toolpose_mqtt_reconnects_total", "Connection attempts after the first.",
                      m.reconnects.load());
}

void MqttPublisher::start() {
  impl_->thread = std::thread([this] { impl_->run(); });
}

void MqttPublisher::stop() {
  if (!impl_->thread.joinable()) return;
  impl_->stopping = true;
  const std::uint64_t one = 1;
  (void)!write(impl_->wake_fd, &one, sizeof one);
}

void MqttPublisher::join() {
  stop();
  if (impl_->thread.joinable()) impl_->thread.join();
}

}  // namespace toolpose::service
