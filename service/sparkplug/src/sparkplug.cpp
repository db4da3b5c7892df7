// The Sparkplug B edge node (docs/interface.md, "Sparkplug B"): births, deaths, DDATA by alias,
// rebirth on command, the primary host's STATE, on the connection code the MQTT publisher uses.

#include "toolpose/service/sparkplug.hpp"

#include <unistd.h>

#include <array>
#include <atomic>
#include <chrono>

#include <spdlog/spdlog.h>
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "toolpose/can/time_format.hpp"
#include "toolpose/machine/pose_json.hpp"
#include "toolpose/service/cli.hpp"
#include "toolpose/service/log_limit.hpp"
#include "toolpose/service/mqtt.hpp"
#include "toolpose/service/mqtt_client.hpp"
#include "toolpose/service/prometheus.hpp"

namespace toolpose::service {

namespace {

using Clock = std::chrono::steady_clock;

std::uint64_t now_ms() {
  return static_cast<std::uint64_t>(std::chrono::duration_cast<std::chrono::milliseconds>(
                                        std::chrono::system_clock::now().time_since_epoch())
                                        .count());
}

enum class NodeState : int { disconnected, connecting, waiting, online };

// The message types /metrics counts, in toolpose_sparkplug_messages_total{type}.
enum Message : std::size_t { nbirth, ndeath, dbirth, ddata, ddeath, kMessages };
constexpr const char* kMessageNames[kMessages] = {"NBIRTH", "NDEATH", "DBIRTH", "DDATA", "DDEATH"};

}  // namespace

class SparkplugNode : public Sink {
 public:
  struct Config {
    MqttEndpoint endpoint;
    std::string group, node, device, primary_host, version;
    double rate_hz = 10;
  };

  SparkplugNode(Config c, SinkContext& context)
      : config_(std::move(c)),
        telemetry_(context.telemetry),
        view_(context.setup, context.telemetry, context.api_config.stale_ms,
              context.api_config.euler_order),
        metrics_(sparkplug_device_metrics(*context.setup.machine, view_.drive_layout())),
        client_(config_.endpoint, context.telemetry, pacing_, hooks()) {
    const std::string ns = "spBv1.0/" + config_.group + "/";
    t_nbirth_ = ns + "NBIRTH/" + config_.node;
    t_ndeath_ = ns + "NDEATH/" + config_.node;
    t_ncmd_ = ns + "NCMD/" + config_.node;
    t_dbirth_ = ns + "DBIRTH/" + config_.node + "/" + config_.device;
    t_ddata_ = ns + "DDATA/" + config_.node + "/" + config_.device;
    t_ddeath_ = ns + "DDEATH/" + config_.node + "/" + config_.device;
    t_dcmd_ = ns + "DCMD/" + config_.node + "/" + config_.device;
    if (!config_.primary_host.empty()) t_state_ = "spBv1.0/STATE/" + config_.primary_host;
    pacing_.rate_hz = config_.rate_hz;
  }

  std::string_view name() const override { return "sparkplug"; }
  void start() override { client_.start(); }
  void stop() override { client_.stop(); }
  void join() override { client_.join(); }

  bool append_health(std::string& out) const override {
    const MqttState cs = client_.state();
    const auto ns = static_cast<NodeState>(state_.load(std::memory_order_relaxed));
    const char* s = cs == MqttState::connecting  ? "connecting"
                    : cs != MqttState::connected ? "disconnected"
                    : ns == NodeState::online    ? "online"
                                                 : "waiting_for_primary_host";
    out += ",\"sparkplug\":{\"state\":\"";
    out += s;
    out += "\",\"broker\":";
    machine::append_string(out, config_.endpoint.url);
    out += ",\"group\":";
    machine::append_string(out, config_.group);
    out += ",\"node\":";
    machine::append_string(out, config_.node);
    out += ",\"device\":";
    machine::append_string(out, config_.device);
    out += ",\"bdseq\":" + std::to_string(bd_seq_shown_.load(std::memory_order_relaxed)) + "}";
    return cs == MqttState::connected && ns == NodeState::online;
  }

  void append_metrics(std::string& out) const override {
    prometheus::counters(out, "toolpose_sparkplug_messages_total",
                         "Sparkplug B messages handed to the client, per type.", "type",
                         {{kMessageNames[nbirth], messages_[nbirth].load()},
                          {kMessageNames[ndeath], messages_[ndeath].load()},
                          {kMessageNames[dbirth], messages_[dbirth].load()},
                          {kMessageNames[ddata], messages_[ddata].load()},
                          {kMessageNames[ddeath], messages_[ddeath].load()}});
    prometheus::counter(out, "toolpose_sparkplug_rebirths_total",
                        "Rebirths asked for by NCMD or DCMD.", rebirths_.load());
    prometheus::counters(out, "toolpose_sparkplug_commands_total",
                         "NCMD and DCMD messages received, by what became of them.", "result",
                         {{"rebirth", rebirths_.load()},
                          {"ignored", commands_ignored_.load()},
                          {"malformed", commands_malformed_.load()}});
    prometheus::counters(out, "toolpose_sparkplug_states_total",
                         "STATE messages of the primary host received, by what they said.",
                         "result",
                         {{"online", states_[0].load()},
                          {"offline", states_[1].load()},
                          {"stale", states_[2].load()},
                          {"malformed", states_[3].load()}});
    prometheus::counter(out, "toolpose_sparkplug_poses_dropped_total",
                        "Poses not published: broker unreachable, or no birth yet.",
                        poses_dropped_.load());
  }

 private:
  MqttClient::Hooks hooks() {
    MqttClient::Hooks h;
    h.before_connect = [this] {
      // bdSeq: one more for each MQTT session (one that got its CONNACK), 255 → 0.
      if (session_up_) bd_seq_ = (bd_seq_ + 1) % 256;
      session_up_ = false;
      bd_seq_shown_.store(bd_seq_, std::memory_order_relaxed);
      client_.set_will(t_ndeath_, ndeath_bytes(), 1, false);
    };
    h.connected = [this] {
      session_up_ = true;
      client_.subscribe(t_ncmd_, 0);
      client_.subscribe(t_dcmd_, 0);
      if (t_state_.empty()) {
        births();
      } else {
        set_state(NodeState::waiting);
        spdlog::info("Sparkplug: waiting for primary host {} ({})", config_.primary_host, t_state_);
        client_.subscribe(t_state_, 1);
      }
    };
    h.message = [this](const std::string& topic, std::string_view payload) {
      on_message(topic, payload);
    };
    h.work = [this] { publish_data(); };
    h.idle = [this] { drop_poses(); };
    h.lost = [this] { set_state(NodeState::disconnected); };
    h.goodbye = [this] {
      if (state() == NodeState::online) publish_deaths();
    };
    return h;
  }

  NodeState state() const { return static_cast<NodeState>(state_.load()); }
  void set_state(NodeState s) { state_.store(static_cast<int>(s)); }

  std::uint64_t next_seq() {
    const std::uint64_t s = seq_;
    seq_ = (seq_ + 1) % 256;
    return s;
  }

  bool send(Message type, const std::string& topic, const SparkplugPayload& p) {
    if (!client_.publish(topic, encode_sparkplug(p), type == ddata ? 0 : 1, false)) return false;
    messages_[type].fetch_add(1, std::memory_order_relaxed);
    return true;
  }

  // NDEATH: only the session's bdSeq, no seq (the will, and a clean stop's last message).
  SparkplugPayload ndeath_payload() const {
    SparkplugPayload p;
    p.timestamp_ms = now_ms();
    SparkplugMetric bd;
    bd.name = "bdSeq";
    bd.type = SparkplugType::int64;
    bd.value = static_cast<std::int64_t>(bd_seq_);
    p.metrics.push_back(bd);
    return p;
  }
  std::string ndeath_bytes() const { return encode_sparkplug(ndeath_payload()); }

  // The values of the newest pose (or none yet), as the device's metrics say them now.
  void current_values(std::vector<SparkplugValue>& out, std::uint64_t& time_ms) {
    const auto bounds = telemetry_.history_bounds();
    if (!bounds.empty && bounds.last_sequence != loaded_ && view_.load(bounds.last_sequence)) {
      loaded_ = bounds.last_sequence;
    }
    values_at(out, time_ms);
  }
  void values_at(std::vector<SparkplugValue>& out, std::uint64_t& time_ms) {
    const Freshness fresh = view_.freshness();
    sparkplug_values(metrics_, view_, fresh, loaded_ != 0, out);
    const std::int64_t t = loaded_ != 0 ? view_.info().time_ns : can::kNoTimestamp;
    time_ms = t == can::kNoTimestamp || t <= 0 ? now_ms() : static_cast<std::uint64_t>(t / 1000000);
  }

  // NBIRTH (seq 0, the session's bdSeq) and DBIRTH with every metric: on the first connect, after
  // the primary host comes online, and on a rebirth.
  void births() {
    seq_ = 0;
    SparkplugPayload n;
    n.timestamp_ms = now_ms();
    n.seq = next_seq();
    auto node_metric = [&](std::string name, SparkplugType type, SparkplugValue v) {
      SparkplugMetric m;
      m.name = std::move(name);
      m.type = type;
      m.value = std::move(v);
      m.timestamp_ms = n.timestamp_ms;
      n.metrics.push_back(std::move(m));
    };
    node_metric("bdSeq", SparkplugType::int64, static_cast<std::int64_t>(bd_seq_));
    node_metric("Node Control/Rebirth", SparkplugType::boolean, false);
    node_metric("Properties/Version", SparkplugType::string, config_.version);
    send(nbirth, t_nbirth_, n);

    std::uint64_t time_ms = 0;
    current_values(sent_, time_ms);
    SparkplugPayload d;
    d.timestamp_ms = now_ms();
    d.seq = next_seq();
    d.metrics = metrics_;
    for (std::size_t i = 0; i < metrics_.size(); ++i) {
      d.metrics[i].value = sent_[i];
      d.metrics[i].timestamp_ms = time_ms;
    }
    send(dbirth, t_dbirth_, d);
    set_state(NodeState::online);
    const auto bounds = telemetry_.history_bounds();
    pacing_.next_sequence = bounds.empty ? 1 : bounds.last_sequence + 1;
    next_check_ = Clock::now() + std::chrono::seconds(1);
    spdlog::info("Sparkplug: born as {}/{}/{} (bdSeq {}), {} metrics", config_.group, config_.node,
                 config_.device, bd_seq_, metrics_.size());
  }

  void publish_deaths() {
    SparkplugPayload d;
    d.timestamp_ms = now_ms();
    d.seq = next_seq();
    send(ddeath, t_ddeath_, d);
    send(ndeath, t_ndeath_, ndeath_payload());
  }

  // DDATA with the metrics whose value changed since the last message, each with its time.
  void send_changes(const std::vector<SparkplugValue>& values, std::uint64_t time_ms) {
    SparkplugPayload p;
    p.with_names = false;
    for (std::size_t i = 0; i < metrics_.size(); ++i) {
      if (values[i] == sent_[i]) continue;
      SparkplugMetric m;
      m.alias = metrics_[i].alias;
      m.type = metrics_[i].type;
      m.value = values[i];
      m.timestamp_ms = time_ms;
      p.metrics.push_back(std::move(m));
    }
    if (p.metrics.empty()) return;
    if (client_.pending() >= MqttClient::kMaxPending) {
      poses_dropped_.fetch_add(1, std::memory_order_relaxed);
      return;
    }
    p.timestamp_ms = now_ms();
    p.seq = next_seq();
    if (send(ddata, t_ddata_, p)) sent_ = values;
  }

  void publish_data() {
    if (state() != NodeState::online) return drop_poses();
    const auto bounds = telemetry_.history_bounds();
    const auto now = Clock::now();
    std::uint64_t time_ms = 0;
    if (!bounds.empty && bounds.last_sequence >= pacing_.next_sequence &&
        (config_.rate_hz == 0 || now >= pacing_.due)) {
      std::uint64_t from = config_.rate_hz == 0 ? pacing_.next_sequence : bounds.last_sequence;
      if (from < bounds.first_sequence) {  // fell out of the history: counted, not hidden
        poses_dropped_.fetch_add(bounds.first_sequence - from, std::memory_order_relaxed);
        from = bounds.first_sequence;
      }
      for (std::uint64_t s = from; s <= bounds.last_sequence; ++s) {
        if (!view_.load(s)) continue;
        loaded_ = s;
        values_at(values_, time_ms);
        send_changes(values_, time_ms);
      }
      pacing_.next_sequence = bounds.last_sequence + 1;
      if (config_.rate_hz > 0) pacing_.due = now + period_of(config_.rate_hz);
      next_check_ = now + std::chrono::seconds(1);
    } else if (now >= next_check_) {
      // No new pose for a second: what time alone changes (an axis going stale, the source
      // stopping), with the source's clock as the time.
      values_at(values_, time_ms);
      send_changes(values_, now_ms());
      next_check_ = now + std::chrono::seconds(1);
    }
  }

  void drop_poses() {
    const auto bounds = telemetry_.history_bounds();
    if (bounds.empty) return;
    if (pacing_.next_sequence == 0) pacing_.next_sequence = bounds.last_sequence + 1;
    if (bounds.last_sequence >= pacing_.next_sequence) {
      poses_dropped_.fetch_add(bounds.last_sequence - pacing_.next_sequence + 1,
                               std::memory_order_relaxed);
      pacing_.next_sequence = bounds.last_sequence + 1;
    }
  }

  void on_message(const std::string& topic, std::string_view payload) {
    if (topic == t_state_) return on_state(payload);
    if (topic != t_ncmd_ && topic != t_dcmd_) return;
    const auto command = decode_sparkplug(payload);
    if (!command) {
      commands_malformed_.fetch_add(1, std::memory_order_relaxed);
      warn_limited("sparkplug-command",
                   "Sparkplug: {}: not a Sparkplug B payload ({} bytes), ignored", topic,
                   payload.size());
      return;
    }
    if (!asks_rebirth(*command)) {
      commands_ignored_.fetch_add(1, std::memory_order_relaxed);  // no rebirth: nothing to do
      return;
    }
    rebirths_.fetch_add(1, std::memory_order_relaxed);
    if (state() != NodeState::online) return;  // births follow the primary host anyway
    spdlog::info("Sparkplug: rebirth asked for on {}", topic);
    births();
  }

  // spBv1.0/STATE/HOST_ID: {"online": true|false, "timestamp": MS} (Sparkplug 3.0).
  void on_state(std::string_view payload) {
    const auto j = nlohmann::json::parse(payload, nullptr, false);
    if (j.is_discarded() || !j.is_object() || !j.contains("online") || !j["online"].is_boolean()) {
      states_[3].fetch_add(1, std::memory_order_relaxed);
      warn_limited("sparkplug-state", "Sparkplug: {}: not a STATE message, ignored: {}", t_state_,
                   std::string(payload.substr(0, 200)));
      return;
    }
    const bool online = j["online"].get<bool>();
    const std::uint64_t ts = j.contains("timestamp") && j["timestamp"].is_number_unsigned()
                                 ? j["timestamp"].get<std::uint64_t>()
                                 : 0;
    if (online) {
      states_[0].fetch_add(1, std::memory_order_relaxed);
      host_online_ts_ = std::max(host_online_ts_, ts);
      if (state() == NodeState::waiting) {
        spdlog::info("Sparkplug: primary host {} is online", config_.primary_host);
        births();
      }
      return;
    }
    // Offline: a message not older than the last online one means the host went away.
    if (ts < host_online_ts_) {
      states_[2].fetch_add(1, std::memory_order_relaxed);
      return;
    }
    states_[1].fetch_add(1, std::memory_order_relaxed);
    if (state() == NodeState::online) {
      publish_deaths();
      client_.disconnect("primary host " + config_.primary_host + " went offline");
    }
  }

  Config config_;
  Telemetry& telemetry_;
  PoseView view_;
  std::vector<SparkplugMetric> metrics_;
  std::vector<SparkplugValue> sent_;    // what the host was last told, per metric
  std::vector<SparkplugValue> values_;  // scratch
  std::uint64_t loaded_ = 0;            // the sequence the view holds (0: none yet)
  std::string t_nbirth_, t_ndeath_, t_ncmd_, t_dbirth_, t_ddata_, t_ddeath_, t_dcmd_, t_state_;
  std::uint64_t seq_ = 0;
  std::uint64_t bd_seq_ = 0;
  bool session_up_ = false;
  std::uint64_t host_online_ts_ = 0;
  Clock::time_point next_check_{};
  std::atomic<int> state_{static_cast<int>(NodeState::disconnected)};
  std::atomic<std::uint64_t> bd_seq_shown_{0};
  std::atomic<std::uint64_t> messages_[kMessages] = {};
  std::atomic<std::uint64_t> rebirths_{0};
  std::atomic<std::uint64_t> commands_ignored_{0}, commands_malformed_{0};
  std::array<std::atomic<std::uint64_t>, 4> states_{};  // online, offline, stale, malformed
  std::atomic<std::uint64_t> poses_dropped_{0};
  PosePacing pacing_;
  MqttClient client_;  // last: its thread uses everything above
};

void add_sparkplug_options(CLI::App& app, SparkplugArgs& args) {
  auto* sparkplug = app.add_option("--sparkplug", args.url,
                                   "Be a Sparkplug B edge node on this broker: mqtt://HOST[:1883] "
                                   "or mqtts://HOST[:8883] (its own connection)");
  app.add_option("--sparkplug-group", args.group, "Sparkplug group id (required with --sparkplug)")
      ->needs(sparkplug);
  app.add_option("--sparkplug-node", args.node, "Edge node id (default: the host name)")
      ->needs(sparkplug);
  app.add_option("--sparkplug-primary-host", args.primary_host,
                 "Publish births only while this primary host application is online (its STATE)")
      ->needs(sparkplug);
  cli::add_sink_rate(app, "--sparkplug-rate-hz", args.rate_hz, "DDATA messages", sparkplug);
}

std::unique_ptr<Sink> make_sparkplug_sink(const SparkplugArgs& args, const MqttArgs& mqtt,
                                          SinkContext& context) {
  if (args.url.empty()) return nullptr;
  if (args.group.empty()) throw SinkError("--sparkplug needs --sparkplug-group GROUP", 2);
  for (const auto& [option, id] : {std::pair{"--sparkplug-group", &args.group},
                                   std::pair{"--sparkplug-primary-host", &args.primary_host}}) {
    if (!id->empty() && sparkplug_id(*id) != *id) {
      throw SinkError(std::string(option) + ": '" + *id +
                          "' has characters a Sparkplug id cannot have (use A-Z, a-z, 0-9, _ "
                          "and -)",
                      2);
    }
  }
  SparkplugNode::Config c;
  try {
    c.endpoint.broker = parse_mqtt_url(args.url);
  } catch (const std::invalid_argument& e) {
    std::string why = e.what();
    if (why.rfind("--mqtt:", 0) == 0) why = "--sparkplug:" + why.substr(7);
    throw SinkError(why, 2);
  }
  c.endpoint.url = args.url;
  char host_name[256] = {};
  gethostname(host_name, sizeof host_name - 1);
  c.group = args.group;
  c.node = sparkplug_id(args.node.empty() ? std::string(host_name) : args.node);
  c.device = sparkplug_id(context.setup.machine->name);
  c.primary_host = args.primary_host;
  c.rate_hz = args.rate_hz;
  c.version = context.version;
  c.endpoint.client_id = "toolpose-spb-" + c.group + "-" + c.node;
  c.endpoint.username = mqtt.username;
  c.endpoint.ca_file = mqtt.ca;
  c.endpoint.log_name = "Sparkplug";
  try {
    if (!mqtt.password_file.empty()) c.endpoint.password = read_password_file(mqtt.password_file);
  } catch (const std::exception& e) {
    throw SinkError(e.what(), 1);
  }
  return std::make_unique<SparkplugNode>(std::move(c), context);
}

namespace {

// Sparkplug B's kind in the sink registry: its own options, the MQTT kind's broker credentials
// and CA (registered before it in service/CMakeLists.txt's list).
class SparkplugSinkKind : public SinkKind {
 public:
  std::string_view name() const override { return "sparkplug"; }
  void add_options(CLI::App& app, SinkKinds& kinds) override {
    add_sparkplug_options(app, args_);
    mqtt_ = dynamic_cast<MqttSinkKind*>(kinds.find("mqtt"));
    if (!mqtt_) throw std::logic_error("the sparkplug sink needs the mqtt sink registered first");
    mqtt_->share_broker("--sparkplug", [this] { return !args_.url.empty(); });
  }
  std::unique_ptr<Sink> make(SinkContext& context) const override {
    return make_sparkplug_sink(args_, mqtt_->args(), context);
  }

 private:
  SparkplugArgs args_;
  MqttSinkKind* mqtt_ = nullptr;
};

}  // namespace

// The registry's entry (the list in service/CMakeLists.txt).
std::unique_ptr<SinkKind> sink_kind_sparkplug() {
  return std::make_unique<SparkplugSinkKind>();
}

}  // namespace toolpose::service
