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
/// A sink's folder registers a SinkKind (its options and its factory); adding a sink is its
/// folder and one `add_subdirectory` line in service/CMakeLists.txt, whose list generates the
/// registry (SinkKinds::registered). Nothing else in the service names a sink.

#include <chrono>
#include <memory>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

namespace boost::asio {
class io_context;
}
namespace CLI {
class App;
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

class SinkKinds;

/// A kind of sink, as the registry knows it: the options it declares on toolposed's command line
/// (their values kept in the kind) and the factory that makes the sink from them.
class SinkKind {
 public:
  virtual ~SinkKind() = default;
  /// The registry's name: the sink's name() ("mqtt", "shdr", "sparkplug", "postgres").
  virtual std::string_view name() const = 0;
  /// Declares its options on `app`; `kinds` is the whole registry, for a kind that shares
  /// another's options (Sparkplug B uses the MQTT broker's credentials).
  virtual void add_options(CLI::App& app, SinkKinds& kinds) = 0;
  /// After parsing: a usage error's message (without `toolposed: `), empty when the options
  /// are consistent.
  virtual std::string check() const { return {}; }
  /// The sink, or null when its options do not ask for it; throws SinkError.
  virtual std::unique_ptr<Sink> make(SinkContext& context) const = 0;
};

/// The kind of most sinks: options in one struct, a function that declares them and one that
/// makes the sink from them.
template <class Args>
class BasicSinkKind : public SinkKind {
 public:
  using AddOptions = void (*)(CLI::App&, Args&);
  using Make = std::unique_ptr<Sink> (*)(const Args&, SinkContext&);
  BasicSinkKind(std::string_view name, AddOptions add, Make factory)
      : name_(name), add_options_(add), make_(factory) {}
  std::string_view name() const override { return name_; }
  void add_options(CLI::App& app, SinkKinds&) override { add_options_(app, args_); }
  std::unique_ptr<Sink> make(SinkContext& context) const override { return make_(args_, context); }

 private:
  std::string_view name_;
  AddOptions add_options_;
  Make make_;
  Args args_;
};

/// The registry: every kind of sink toolposed is built with, in the order of service/
/// CMakeLists.txt's list (their options' order in --help, the order they start).
class SinkKinds {
 public:
  /// The kinds the build registered (a source the build generates from the list).
  static SinkKinds registered();

  void add(std::unique_ptr<SinkKind> kind) { kinds_.push_back(std::move(kind)); }
  /// The kind named `name`, null when the build has none.
  SinkKind* find(std::string_view name) const {
    for (const auto& k : kinds_)
      if (k->name() == name) return k.get();
    return nullptr;
  }
  void add_options(CLI::App& app) {
    for (auto& k : kinds_) k->add_options(app, *this);
  }
  /// The first usage error of any kind, empty when none.
  std::string check() const {
    for (const auto& k : kinds_)
      if (std::string e = k->check(); !e.empty()) return e;
    return {};
  }
  /// Makes every sink the options ask for into `sinks`; throws SinkError.
  void make(SinkContext& context, Sinks& sinks) const {
    for (const auto& k : kinds_) sinks.add(k->make(context));
  }
  const std::vector<std::unique_ptr<SinkKind>>& all() const { return kinds_; }

 private:
  std::vector<std::unique_ptr<SinkKind>> kinds_;
};

}  // namespace toolpose::service
