#pragma once
// The connection to a broker that the MQTT publisher and the Sparkplug B node share (the mqtt
// room's, public for sparkplug/): libmosquitto on a thread of its own, connecting without blocking
// it (mosquitto_connect_async, a 10 s CONNACK timeout), reconnecting with backoff from 0.5 s
// doubling to 30 s, TLS and credentials, a will, subscriptions, and a pose-paced loop woken by
// the telemetry's pose listener through an eventfd. The owner says what to do through hooks that
// run on this thread, never inside libmosquitto's callbacks.

#include <atomic>
#include <chrono>
#include <cstdint>
#include <functional>
#include <string>
#include <string_view>
#include <thread>
#include <vector>

#include "toolpose/service/mqtt.hpp"
#include "toolpose/service/pose_wakeup.hpp"
#include "toolpose/service/telemetry.hpp"

struct mosquitto;

namespace toolpose::service {

enum class MqttState : int { disconnected, connecting, connected };

/// Where and as whom to connect.
struct MqttEndpoint {
  std::string url;  ///< as given, for the log
  MqttUrl broker;
  std::string client_id;
  std::string username;
  std::string password;  ///< never logged
  std::string ca_file;   ///< mqtts: the CA of the broker's certificate; empty: the system's
  std::string log_name = "MQTT";  ///< how the log names this connection
};

/// Which poses the owner has sent and when it may send the next: the client sleeps until a pose
/// is held and due. `next_sequence` and `due` are the owner's to move.
struct PosePacing {
  double rate_hz = 10;  ///< 0: every pose
  std::uint64_t next_sequence = 0;
  std::chrono::steady_clock::time_point due{};
};

class MqttClient {
 public:
  using Clock = std::chrono::steady_clock;
  struct Hooks {
    std::function<void()> before_connect;  ///< each attempt: set the will (set_will)
    std::function<void()> connected;       ///< the CONNACK came: subscribe, announce
    /// A message on a subscribed topic.
    std::function<void(const std::string& topic, std::string_view payload)> message;
    std::function<void()> work;     ///< each turn while connected: publish what is due
    std::function<void()> idle;     ///< each turn while not connected (count what is lost)
    std::function<void()> lost;     ///< a connection that was up has ended
    std::function<void()> goodbye;  ///< a clean stop, still connected: the last messages
  };

  /// Registers a pose listener with `telemetry`: construct before the data path starts. Throws
  /// std::invalid_argument for a CA file libmosquitto refuses.
  MqttClient(MqttEndpoint endpoint, Telemetry& telemetry, PosePacing& pacing, Hooks hooks);
  ~MqttClient();
  MqttClient(const MqttClient&) = delete;
  MqttClient& operator=(const MqttClient&) = delete;

  void start();
  void stop();  ///< asks the thread to end; join() waits
  void join();

  // On the client's thread (in hooks):
  void set_will(const std::string& topic, std::string_view payload, int qos, bool retain);
  /// False when libmosquitto refused it (not connected, say).
  bool publish(const std::string& topic, std::string_view payload, int qos, bool retain);
  void subscribe(const std::string& topic, int qos);
  /// Ends the session on purpose (after the owner's last messages); reconnects after the backoff.
  void disconnect(const std::string& why);
  /// Messages handed over and not yet written (or acknowledged, QoS 1).
  int pending() const { return pending_; }
  static constexpr int kMaxPending = 10000;

  // Anywhere:
  MqttState state() const { return state_.load(std::memory_order_relaxed); }
  std::uint64_t reconnects() const { return reconnects_.load(std::memory_order_relaxed); }
  /// Publishes the client refused (not connected, a bad topic, out of memory).
  std::uint64_t publish_failures() const {
    return publish_failures_.load(std::memory_order_relaxed);
  }
  const MqttEndpoint& endpoint() const { return endpoint_; }

 private:
  void create();
  void on_connect(int rc);
  void on_disconnect(int rc);
  void lost();
  void log_once(const std::string& line);
  void connect();
  bool pose_held() const;
  void run();
  // One turn of run: the socket's reads, writes and housekeeping after poll (`revents` its
  // events), a lost connection or a CONNACK that is late said and dropped.
  void turn_socket(short revents);
  // One turn of run: the owner's hooks (connected, messages, work or idle).
  void run_hooks();
  // A clean stop: the owner's last messages (as the will would say), then DISCONNECT.
  void say_goodbye();
  void set_state(MqttState s) { state_.store(s, std::memory_order_relaxed); }

  MqttEndpoint endpoint_;
  Telemetry& telemetry_;
  PosePacing& pacing_;
  Hooks hooks_;
  mosquitto* mosq_ = nullptr;
  PoseWakeup wakeup_;
  std::thread thread_;
  std::atomic<bool> stopping_{false};
  std::atomic<MqttState> state_{MqttState::disconnected};
  std::atomic<std::uint64_t> reconnects_{0};
  std::atomic<std::uint64_t> publish_failures_{0};
  bool connected_socket_ = false;
  bool just_connected_ = false;
  int attempts_ = 0;
  int pending_ = 0;
  Clock::duration backoff_;
  Clock::time_point retry_at_{};
  Clock::time_point connect_started_{};
  std::string logged_;  // the last warning, said once until something changes
  std::vector<std::pair<std::string, std::string>> inbox_;  // messages, handled after the loop
};

}  // namespace toolpose::service
