#pragma once
/// A sink: one reader that sends poses somewhere (docs/architecture.md, "Sinks"). The event
/// streams of the HTTP server, the MQTT publisher, the SHDR adapter and the Sparkplug B node are
/// sinks; run_service wires a list of them. Each one
/// - declares its own options (an `add_options` function beside it) and is made from them, or not
///   at all when they do not ask for it;
/// - reads poses through its own PoseView, woken by the telemetry's coalesced pose listener
///   (Telemetry::add_pose_listener): once per burst of new poses until it calls poses_taken();
/// - reports its status: one member of /healthz and its /metrics families, which the API
///   iterates without knowing the sink.
/// Adding a sink is one new file and one line in run_service's list.

#include <chrono>
#include <memory>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

namespace boost::asio {
class io_context;
}
namespace toolpose::machine {
struct MachineSetup;
}

namespace toolpose::service {

class Sinks;
class Telemetry;
struct ApiConfig;

/// What a sink is made with (its `make_..._sink` function, beside its options).
struct SinkContext {
  const machine::MachineSetup& setup;
  Telemetry& telemetry;
  const ApiConfig& api_config;  ///< the readers' settings (stale time, the source's name)
  boost::asio::io_context& io;  ///< the HTTP thread's, for sinks that run on it
  const Sinks& sinks;           ///< the service's, for a sink that publishes /healthz
  std::string version;          ///< toolposed's, for a sink that announces it
};

/// Options a sink could not be made from: the message for stderr (`toolposed: ` is added) and
/// the exit code, 2 for a usage error, 1 for a file or a port.
class SinkError : public std::runtime_error {
 public:
  SinkError(const std::string& what, int exit_code)
      : std::runtime_error(what), exit_code_(exit_code) {}
  int exit_code() const { return exit_code_; }

 private:
  int exit_code_;
};

/// The time between two sends at `rate_hz` (> 0, a valid rate: docs/interface.md, "Rates"), for
/// the sinks that decimate to the newest pose.
inline std::chrono::steady_clock::duration period_of(double rate_hz) {
  return std::chrono::duration_cast<std::chrono::steady_clock::duration>(
      std::chrono::duration<double>(1.0 / rate_hz));
}

class Sink {
 public:
  virtual ~Sink() = default;
  /// The /healthz key and the log's name: "mqtt", "shdr", "sparkplug", "http".
  virtual std::string_view name() const = 0;
  /// Starts sending (after the HTTP port listens, before the source starts).
  virtual void start() {}
  /// Asks it to stop and returns at once (on the I/O thread, from the signal handler): it says
  /// goodbye where the protocol has one and closes its connections.
  virtual void stop() {}
  /// Waits until it has stopped (a thread of its own ends), within the service's 5 s.
  virtual void join() {}
  /// Appends `,"NAME":{...}` to /healthz (nothing when it has no status to show); false when it
  /// makes the service `degraded` (a broker not connected, say).
  virtual bool append_health(std::string& out) const {
    (void)out;
    return true;
  }
  /// Appends its /metrics families (Prometheus text format; metrics.hpp has the helpers).
  virtual void append_metrics(std::string& out) const { (void)out; }
};

/// The sinks of a service, in the order they start; they stop in reverse.
class Sinks {
 public:
  /// Takes a sink (a null one, for options that did not ask for it, is skipped).
  void add(std::unique_ptr<Sink> sink) {
    if (!sink) return;
    all_.push_back(sink.get());
    owned_.push_back(std::move(sink));
  }
  /// A sink owned elsewhere (the HTTP server), which must outlive the list's use.
  void add(Sink& sink) { all_.push_back(&sink); }
  void start() {
    for (Sink* s : all_) s->start();
  }
  void stop() {
    for (auto it = all_.rbegin(); it != all_.rend(); ++it) (*it)->stop();
  }
  void join() {
    for (auto it = all_.rbegin(); it != all_.rend(); ++it) (*it)->join();
  }
  /// Every sink's member of /healthz; false when any degrades the service.
  bool append_health(std::string& out) const {
    bool ok = true;
    for (const Sink* s : all_) ok = s->append_health(out) && ok;
    return ok;
  }
  void append_metrics(std::string& out) const {
    for (const Sink* s : all_) s->append_metrics(out);
  }
  const std::vector<Sink*>& all() const { return all_; }

 private:
  std::vector<Sink*> all_;
  std::vector<std::unique_ptr<Sink>> owned_;
};

}  // namespace toolpose::service
