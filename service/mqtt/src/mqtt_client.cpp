#include "toolpose/service/mqtt_client.hpp"

#include "toolpose/service/log_limit.hpp"

#include <poll.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <stdexcept>

#include <mosquitto.h>
#include <spdlog/spdlog.h>

namespace toolpose::service {

namespace {

// libmosquitto's global state: initialised once for the process, cleaned up at exit.
void init_mosquitto_library() {
  static const bool initialised = [] {
    mosquitto_lib_init();
    std::atexit([] { mosquitto_lib_cleanup(); });
    return true;
  }();
  (void)initialised;
}

constexpr auto kMinBackoff = std::chrono::milliseconds(500);
constexpr auto kMaxBackoff = std::chrono::seconds(30);
// A broker that takes longer to answer the CONNECT (a full listen backlog drops the SYNs, a
// firewall drops the packets) is given up and tried again after the backoff.
constexpr auto kConnectTimeout = std::chrono::seconds(10);

}  // namespace

MqttClient::MqttClient(MqttEndpoint endpoint, Telemetry& telemetry, PosePacing& pacing, Hooks hooks)
    : endpoint_(std::move(endpoint)),
      telemetry_(telemetry),
      pacing_(pacing),
      hooks_(std::move(hooks)),
      wakeup_(telemetry),
      backoff_(kMinBackoff) {
  create();
}

MqttClient::~MqttClient() {
  join();
  if (mosq_) mosquitto_destroy(mosq_);
}

void MqttClient::create() {
  init_mosquitto_library();
  mosq_ = mosquitto_new(endpoint_.client_id.c_str(), true, this);
  if (!mosq_) throw std::runtime_error("mosquitto_new failed");
  mosquitto_int_option(mosq_, MOSQ_OPT_PROTOCOL_VERSION, MQTT_PROTOCOL_V311);
  if (!endpoint_.username.empty()) {
    mosquitto_username_pw_set(mosq_, endpoint_.username.c_str(),
                              endpoint_.password.empty() ? nullptr : endpoint_.password.c_str());
  }
  if (endpoint_.broker.tls) {
    const int rc = endpoint_.ca_file.empty()
                       ? mosquitto_int_option(mosq_, MOSQ_OPT_TLS_USE_OS_CERTS, 1)
                       : mosquitto_tls_set(mosq_, endpoint_.ca_file.c_str(), nullptr, nullptr,
                                           nullptr, nullptr);
    if (rc != MOSQ_ERR_SUCCESS) {
      throw std::invalid_argument("--mqtt-ca: " + endpoint_.ca_file + ": " +
                                  mosquitto_strerror(rc));
    }
    mosquitto_tls_opts_set(mosq_, 1 /* SSL_VERIFY_PEER */, nullptr, nullptr);
    mosquitto_tls_insecure_set(mosq_, false);  // the host name must match the certificate
  }
  mosquitto_connect_callback_set(mosq_, [](mosquitto*, void* self, int rc) {
    static_cast<MqttClient*>(self)->on_connect(rc);
  });
  mosquitto_disconnect_callback_set(mosq_, [](mosquitto*, void* self, int rc) {
    static_cast<MqttClient*>(self)->on_disconnect(rc);
  });
  mosquitto_publish_callback_set(
      mosq_, [](mosquitto*, void* self, int) { --static_cast<MqttClient*>(self)->pending_; });
  mosquitto_message_callback_set(mosq_, [](mosquitto*, void* self, const mosquitto_message* m) {
    // Kept for after the loop call: a hook may publish, which must not happen in here.
    static_cast<MqttClient*>(self)->inbox_.emplace_back(
        m->topic, std::string(static_cast<const char*>(m->payload),
                              static_cast<std::size_t>(std::max(0, m->payloadlen))));
  });
}

void MqttClient::set_will(const std::string& topic, std::string_view payload, int qos,
                          bool retain) {
  mosquitto_will_set(mosq_, topic.c_str(), static_cast<int>(payload.size()), payload.data(), qos,
                     retain);
}

bool MqttClient::publish(const std::string& topic, std::string_view payload, int qos, bool retain) {
  const int rc = mosquitto_publish(mosq_, nullptr, topic.c_str(), static_cast<int>(payload.size()),
                                   payload.data(), qos, retain);
  if (rc != MOSQ_ERR_SUCCESS) {
    // Counted and said, never silent (docs/interface.md, "Running unattended"); not connected
    // is the usual reason, and /healthz says that already.
    publish_failures_.fetch_add(1, std::memory_order_relaxed);
    warn_limited(endpoint_.log_name + "-publish", "{}: publishing to {} failed: {}",
                 endpoint_.log_name, topic, mosquitto_strerror(rc));
    return false;
  }
  ++pending_;
  return true;
}

void MqttClient::subscribe(const std::string& topic, int qos) {
  mosquitto_subscribe(mosq_, nullptr, topic.c_str(), qos);
}

void MqttClient::disconnect(const std::string& why) {
  spdlog::info("{}: disconnecting from {}: {}", endpoint_.log_name, endpoint_.url, why);
  const auto deadline = Clock::now() + std::chrono::seconds(2);
  while (pending_ > 0 && Clock::now() < deadline &&
         mosquitto_loop(mosq_, 50, 1) == MOSQ_ERR_SUCCESS) {
  }
  mosquitto_disconnect(mosq_);
  mosquitto_loop(mosq_, 50, 1);
  if (state() == MqttState::connected && hooks_.lost) hooks_.lost();
  set_state(MqttState::disconnected);
  connected_socket_ = false;
  just_connected_ = false;
  retry_at_ = Clock::now() + backoff_;
  pending_ = 0;
}

void MqttClient::on_connect(int rc) {
  if (rc != 0) {
    // Refused (bad credentials, not authorised, ...): said once per reason, never the password.
    log_once(endpoint_.log_name + ": " + endpoint_.url +
             " refused the connection: " + mosquitto_connack_string(rc));
    lost();
    return;
  }
  set_state(MqttState::connected);
  backoff_ = kMinBackoff;
  logged_.clear();
  spdlog::info("{}: connected to {} as {}", endpoint_.log_name, endpoint_.url, endpoint_.client_id);
  // Announced by run() once the loop call that brought the CONNACK has returned: publishing
  // from inside libmosquitto's callback takes its locks in another order.
  just_connected_ = true;
}

void MqttClient::on_disconnect(int rc) {
  if (stopping_) return;
  // Only a connection that was up is "lost"; a refused one has said why already.
  if (rc != 0 && state() == MqttState::connected) {
    log_once(endpoint_.log_name + ": connection to " + endpoint_.url + " lost");
  } else if (rc != 0 && state() == MqttState::connecting) {
    // Closed before the CONNACK: a TLS handshake that failed (a certificate the CA did not sign,
    // a host name that does not match), or not an MQTT broker.
    log_once(endpoint_.log_name + ": cannot connect to " + endpoint_.url + ": " +
             mosquitto_strerror(rc) + " before the broker answered");
  }
  lost();
}

// The connection is gone: reconnect after the backoff, which doubles up to 30 s.
void MqttClient::lost() {
  if (!connected_socket_ && state() == MqttState::disconnected) return;  // said already
  if (state() == MqttState::connected && hooks_.lost) hooks_.lost();
  set_state(MqttState::disconnected);
  connected_socket_ = false;
  just_connected_ = false;
  retry_at_ = Clock::now() + backoff_;
  backoff_ = std::min<Clock::duration>(backoff_ * 2, kMaxBackoff);
  pending_ = 0;
}

void MqttClient::log_once(const std::string& line) {
  if (line == logged_) return;
  logged_ = line;
  spdlog::warn("{} (retrying with backoff up to 30 s)", line);
}

// Starts a connection without waiting for it (docs/interface.md, "Limits"): the TCP connect
// completes, and the CONNECT goes out, in this thread's poll loop, so a stop never waits for a
// broker. (A host name is still resolved here; an address, or /etc/hosts, takes no time.)
void MqttClient::connect() {
  set_state(MqttState::connecting);
  connect_started_ = Clock::now();
  if (attempts_++ > 0) reconnects_.fetch_add(1, std::memory_order_relaxed);
  if (hooks_.before_connect) hooks_.before_connect();
  const int rc = attempts_ == 1 ? mosquitto_connect_async(mosq_, endpoint_.broker.host.c_str(),
                                                          endpoint_.broker.port, 30)
                                : mosquitto_reconnect_async(mosq_);
  if (rc != MOSQ_ERR_SUCCESS) {
    const std::string why = rc == MOSQ_ERR_ERRNO ? std::strerror(errno) : mosquitto_strerror(rc);
    log_once(endpoint_.log_name + ": cannot connect to " + endpoint_.url + ": " + why);
    lost();
    return;
  }
  connected_socket_ = true;  // CONNACK comes through the loop
}

bool MqttClient::pose_held() const {
  const auto bounds = telemetry_.history_bounds();
  return !bounds.empty && bounds.last_sequence >= pacing_.next_sequence;
}

void MqttClient::turn_socket(short revents) {
  if (connected_socket_) {
    int rc = MOSQ_ERR_SUCCESS;
    if (revents & (POLLIN | POLLHUP | POLLERR)) rc = mosquitto_loop_read(mosq_, 1);
    if (rc == MOSQ_ERR_SUCCESS && connected_socket_ && mosquitto_want_write(mosq_)) {
      rc = mosquitto_loop_write(mosq_, 1);
    }
    if (rc == MOSQ_ERR_SUCCESS && connected_socket_) rc = mosquitto_loop_misc(mosq_);
    if (rc != MOSQ_ERR_SUCCESS && rc != MOSQ_ERR_NO_CONN && connected_socket_) {
      const std::string why = rc == MOSQ_ERR_ERRNO ? std::strerror(errno) : mosquitto_strerror(rc);
      if (state() == MqttState::connected) {
        log_once(endpoint_.log_name + ": connection to " + endpoint_.url + " lost: " + why);
      } else {
        log_once(endpoint_.log_name + ": cannot connect to " + endpoint_.url + ": " + why +
                 " before the broker answered");
      }
      lost();
    }
  }
  if (connected_socket_ && state() == MqttState::connecting &&
      Clock::now() - connect_started_ > kConnectTimeout) {
    log_once(endpoint_.log_name + ": cannot connect to " + endpoint_.url + ": no answer within " +
             std::to_string(kConnectTimeout.count()) + " s");
    lost();
  }
}

void MqttClient::run_hooks() {
  if (state() == MqttState::connected && just_connected_) {
    just_connected_ = false;
    if (hooks_.connected) hooks_.connected();
  }
  std::vector<std::pair<std::string, std::string>> inbox;
  inbox.swap(inbox_);
  for (const auto& [topic, payload] : inbox) {
    if (hooks_.message && state() == MqttState::connected) hooks_.message(topic, payload);
  }
  if (state() == MqttState::connected) {
    if (hooks_.work) hooks_.work();
    if (state() == MqttState::connected && mosquitto_want_write(mosq_)) {
      mosquitto_loop_write(mosq_, 1);
    }
  } else if (hooks_.idle) {
    hooks_.idle();
  }
}

void MqttClient::say_goodbye() {
  if (state() != MqttState::connected) return;
  if (hooks_.goodbye) hooks_.goodbye();
  const auto deadline = Clock::now() + std::chrono::seconds(2);
  while (pending_ > 0 && Clock::now() < deadline &&
         mosquitto_loop(mosq_, 50, 1) == MOSQ_ERR_SUCCESS) {
  }
  mosquitto_disconnect(mosq_);
  mosquitto_loop(mosq_, 50, 1);
}

void MqttClient::run() {
  while (!stopping_.load()) {
    const auto now = Clock::now();
    if (!connected_socket_ && now >= retry_at_) connect();
    const int sock = connected_socket_ ? mosquitto_socket(mosq_) : -1;
    pollfd fds[2] = {{wakeup_.fd(), POLLIN, 0}, {sock, 0, 0}};
    if (sock >= 0) {
      fds[1].events = static_cast<short>(POLLIN | (mosquitto_want_write(mosq_) ? POLLOUT : 0));
    }
    // Sleep until poses come, the socket is ready, a reconnect or a decimated pose is due, or a
    // second passes (keep-alive, health). Woken by the data path only when waiting for a pose:
    // set the wish first, then look, so that a pose after the look still wakes us.
    const bool connected = state() == MqttState::connected;
    bool has_new_pose = connected && pose_held();
    const bool wait_for_pose =
        connected && !has_new_pose && (pacing_.rate_hz == 0 || now >= pacing_.due);
    wakeup_.want(wait_for_pose);
    if (wait_for_pose) has_new_pose = pose_held();
    auto until = now + std::chrono::seconds(1);
    if (!connected_socket_) until = std::min(until, retry_at_);
    if (has_new_pose) until = pacing_.rate_hz == 0 ? now : std::min(until, pacing_.due);
    // Rate-limited and not yet due: look again when it is (a pose may have come meanwhile).
    if (connected && pacing_.rate_hz > 0 && now < pacing_.due) until = std::min(until, pacing_.due);
    const auto wait_ms = std::max<long>(
        0, std::chrono::duration_cast<std::chrono::milliseconds>(until - now).count());
    const int n = poll(fds, sock >= 0 ? 2 : 1, static_cast<int>(std::min<long>(wait_ms, 1000)));
    if (n < 0 && errno != EINTR) break;
    if (fds[0].revents & POLLIN) wakeup_.drain();
    turn_socket(fds[1].revents);
    run_hooks();
  }
  say_goodbye();
  set_state(MqttState::disconnected);
}

void MqttClient::start() {
  thread_ = std::thread([this] { run(); });
}

void MqttClient::stop() {
  if (!thread_.joinable()) return;
  stopping_ = true;
  wakeup_.wake();
}

void MqttClient::join() {
  stop();
  if (thread_.joinable()) thread_.join();
}

}  // namespace toolpose::service
