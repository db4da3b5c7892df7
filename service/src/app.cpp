#include "toolpose/service/app.hpp"

#include <sys/resource.h>
#include <sys/stat.h>
#include <unistd.h>

#include <condition_variable>
#include <cstdio>
#include <functional>
#include <iostream>
#include <mutex>
#include <optional>
#include <thread>

#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>
#include <boost/asio/io_context.hpp>
#include <boost/asio/ip/address.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/signal_set.hpp>

#include "toolpose/can/candump.hpp"
#include "toolpose/can/candump_file.hpp"
#include "toolpose/service/api.hpp"
#include "toolpose/service/auth.hpp"
#include "toolpose/service/data_path.hpp"
#include "toolpose/service/resolve.hpp"
#include "toolpose/service/server.hpp"
#include "toolpose/service/systemd.hpp"
#include "toolpose/service/tls.hpp"

namespace toolpose::embedded {
extern const std::string_view demo_recording;
extern const std::string_view dashboard_html;
}  // namespace toolpose::embedded

namespace toolpose::service {

namespace net = boost::asio;

namespace {

// A private key others can read is worth a warning (not a refusal: a key in a container's
// read-only secret mount often is 0644); docs/security.md shows LoadCredential=.
void warn_if_others_can_read(const std::string& path) {
  struct stat st {};
  if (::stat(path.c_str(), &st) == 0 && (st.st_mode & 077) != 0) {
    spdlog::warn(
        "TLS: the key {} has mode {:04o}: others may read it (chmod 600, or hand it over "
        "with systemd's LoadCredential=)",
        path, st.st_mode & 07777);
  }
}

// Many clients need many descriptors: take the hard limit as the soft one.
void raise_file_limit() {
  rlimit r{};
  if (getrlimit(RLIMIT_NOFILE, &r) == 0 && r.rlim_cur < r.rlim_max) {
    r.rlim_cur = r.rlim_max;
    setrlimit(RLIMIT_NOFILE, &r);
  }
}

// --demo plays the default machine's recording: another machine is refused when that recording
// never carries some of its axes, naming them (rather than serving no_pose for ever).
std::string demo_mismatch(const machine::MachineSetup& setup,
                          const machine::PipelineOptions& options) {
  machine::PosePipeline pipeline(setup, options);
  std::string_view text = embedded::demo_recording;
  can::CanFrame frame;
  while (!text.empty()) {
    const std::size_t nl = text.find('\n');
    if (can::parse_candump_line(text.substr(0, nl), frame).kind == can::LineKind::frame)
      pipeline.on_frame(frame);
    text = nl == std::string_view::npos ? std::string_view() : text.substr(nl + 1);
  }
  if (pipeline.assembler().all_seen()) return {};
  return "--demo plays examples/recordings/circle.log, a recording of the default machine "
         "mill-turn-xyc (X, Y, C at 0x181-0x183); for machine '" +
         setup.machine->name + "' it forms no pose (never heard " + pipeline.unheard_axis_list() +
         "): give --replay FILE with a recording of this machine (toolpose sim makes one)";
}

// The HTTP server's options: limits, CORS, tokens, TLS (docs/interface.md, "HTTPS", "Tokens").
// An exit code when a file does not load (said on stderr), nothing when all is well.
std::optional<int> server_options_of(const ServiceOptions& o, ServerOptions& out) {
  out.max_connections = o.max_connections;
  out.stream_coalesce = std::chrono::microseconds(std::llround(o.stream_coalesce_ms * 1000));
  out.cors_origins = o.cors_origins;
  if (!o.api_tokens.empty()) {
    try {
      std::vector<ApiToken> tokens = load_token_file(o.api_tokens);
      std::string names;
      for (const ApiToken& t : tokens) {
        names +=
            (names.empty() ? "" : ", ") + t.name + (t.role == Role::write ? " (write)" : " (read)");
      }
      spdlog::info("tokens: {} from {}{}", names, o.api_tokens,
                   o.read_needs_token ? "; reads need a token" : "");
      out.auth = Authorizer(std::move(tokens), o.read_needs_token);
    } catch (const TokenFileError& e) {
      std::cerr << "toolposed: --api-tokens: " << e.what() << '\n';
      return 1;
    }
  }
  if (!o.tls_cert.empty()) {
    try {
      out.tls = std::make_shared<TlsContexts>(TlsFiles{o.tls_cert, o.tls_key, o.tls_client_ca});
    } catch (const TlsError& e) {
      std::cerr << "toolposed: " << e.what() << '\n';
      return 1;
    }
    spdlog::info(
        "TLS: {}{}", describe_certificate(*out.tls->current()),
        o.tls_client_ca.empty() ? "" : "; clients need a certificate from " + o.tls_client_ca);
    warn_if_others_can_read(o.tls_key);
  }
  return std::nullopt;
}

// SIGHUP with --api-tokens: the token file again (docs/interface.md, "Tokens"); a file that
// does not load keeps the tokens in use.
void reload_tokens(const ServiceOptions& o, HttpServer& server, Counters& counters) {
  try {
    std::vector<ApiToken> tokens = load_token_file(o.api_tokens);
    const std::size_t n = tokens.size();
    server.set_authorizer(Authorizer(std::move(tokens), o.read_needs_token));
    spdlog::info("SIGHUP: tokens reloaded: {} from {}", n, o.api_tokens);
    counters.reloads_ok.fetch_add(1, std::memory_order_relaxed);
  } catch (const TokenFileError& e) {
    spdlog::error("SIGHUP: --api-tokens: {}; the tokens in use are kept", e.what());
    counters.reloads_failed.fetch_add(1, std::memory_order_relaxed);
  }
}

// systemd's STATUS= line: the source's state and the poses a second since the last one.
std::function<std::string()> status_text(const Telemetry& telemetry, const ApiConfig& api) {
  struct Last {
    std::uint64_t poses = 0;
    std::chrono::steady_clock::time_point at = std::chrono::steady_clock::now();
  };
  auto last = std::make_shared<Last>();
  return [&telemetry, &api, last] {
    const auto now = std::chrono::steady_clock::now();
    const std::uint64_t poses = telemetry.counters.poses.load(std::memory_order_relaxed);
    const double seconds = std::chrono::duration<double>(now - last->at).count();
    const double rate = seconds > 0 ? static_cast<double>(poses - last->poses) / seconds : 0;
    last->poses = poses;
    last->at = now;
    const auto [state, detail] = telemetry.source_state();
    return fmt::format("source {} {} ({}); {:.0f} poses/s", api.source_kind, api.source_name,
                       can::to_string(state), rate);
  };
}

// Stops the I/O loop when the shutdown takes longer than `limit` (a peer that holds a write, a
// handler that waits): a thread that sleeps until then or until cancelled.
class StopDeadline {
 public:
  StopDeadline(net::io_context& io, std::chrono::seconds limit) : io_(io), limit_(limit) {}
  ~StopDeadline() { cancel(); }
  void start() {
    if (thread_.joinable()) return;
    thread_ = std::thread([this] {
      std::unique_lock lock(mutex_);
      if (wake_.wait_for(lock, limit_, [this] { return cancelled_; })) return;
      spdlog::warn("shutdown: still busy after {} s: the I/O thread stops now", limit_.count());
      io_.stop();
    });
  }
  void cancel() {
    {
      std::lock_guard lock(mutex_);
      cancelled_ = true;
    }
    wake_.notify_all();
    if (thread_.joinable()) thread_.join();
  }

 private:
  net::io_context& io_;
  std::chrono::seconds limit_;
  std::thread thread_;
  std::mutex mutex_;
  std::condition_variable wake_;
  bool cancelled_ = false;
};

}  // namespace

namespace {

// The machine and the pipeline's options from the command line; an exit code when they do not
// load (1) or do not fit (2).
std::optional<int> load_service_setup(const ServiceOptions& o, machine::MachineSetup& setup,
                                      machine::PipelineOptions& pipeline_options) {
  try {
    setup = machine::load_setup(o.machine_path);
    for (const std::string& w : setup.warnings) spdlog::warn("{}", w);
    // A machine with channels: the service forms the first channel's poses (docs/interface.md,
    // "Channels and buses"), with its joints, tools and reference.
    setup = machine::channel_setup(setup, 0);
    if (!o.reference.empty() || !o.tool.empty() || setup.machine->tool_index < 0) {
      try {
        setup.machine = std::make_shared<const machine::Machine>(
            machine::with_frames(*setup.machine, o.reference, o.tool));
      } catch (const std::invalid_argument& e) {
        std::cerr << "toolposed: " << e.what() << '\n';
        return 2;
      }
    }
    pipeline_options = machine::make_pipeline_options(o.pose_on, o.cycle_timeout_ms);
    pipeline_options.assembler.hold_first_frames = true;  // docs/interface.md
    pipeline_options.stale_ms = o.stale_ms;
    pipeline_options.tool_number = o.tool_number;
    pipeline_options = machine::resolve_pipeline_options(setup, pipeline_options);
    if (o.demo && !o.machine_path.empty()) {
      if (const std::string why = demo_mismatch(setup, pipeline_options); !why.empty()) {
        std::cerr << "toolposed: " << why << '\n';
        return 2;
      }
    }
  } catch (const std::exception& e) {
    std::cerr << "toolposed: " << e.what() << '\n';
    return 1;
  }
  return std::nullopt;
}

// A replay file must open and hold a frame (docs/interface.md, "candump lines"): said now, with
// exit code 1, not later in /healthz. Standard input is read once, by the source: a look at it
// here would take its first lines (docs/interface.md, "Running unattended").
std::optional<int> check_replay_file(const ServiceOptions& o) {
  if (!o.can_interface.empty() || o.demo || o.replay_file == "-") return std::nullopt;
  try {
    can::CandumpFile file(o.replay_file);
    can::CanFrame frame;
    can::CandumpFile::Event event;
    while ((event = file.next(frame)) != can::CandumpFile::Event::end &&
           event != can::CandumpFile::Event::frame) {
    }
    if (const std::string empty = file.no_frame_error(); !empty.empty()) {
      std::cerr << empty << '\n';
      return 1;
    }
  } catch (const std::exception& e) {
    std::cerr << "toolposed: " << e.what() << '\n';
    return 1;
  }
  return std::nullopt;
}

SourceConfig source_config_of(const ServiceOptions& o) {
  SourceConfig source;
  if (!o.can_interface.empty()) {
    source.kind = SourceConfig::Kind::socketcan;
    source.name = o.can_interface;
    source.receive_buffer_bytes = o.receive_buffer_bytes;
  } else if (o.demo) {
    source.name = "demo (examples/recordings/circle.log)";
    source.text = embedded::demo_recording;
    source.rate = 1;
    source.loop = true;
  } else {
    source.name = o.replay_file;
    source.rate = o.rate;
    source.loop = o.loop;
  }
  return source;
}

// SIGHUP: the certificate and key again, for new connections (docs/interface.md, "HTTPS"), and
// the token file ("Tokens"). Handled without TLS too, so that a stray HUP does not end the
// service.
class Hangup {
 public:
  Hangup(net::io_context& io, const ServiceOptions& o, HttpServer& server,
         const ServerOptions& server_options, Counters& counters)
      : signals_(io, SIGHUP),
        o_(o),
        server_(server),
        server_options_(server_options),
        counters_(counters) {
    wait();
  }
  void cancel() { signals_.cancel(); }

 private:
  void wait() {
    signals_.async_wait([this](const boost::system::error_code& e, int) {
      if (e) return;
      reload();
      counters_.sighups.fetch_add(1, std::memory_order_relaxed);  // after its reloads
      wait();
    });
  }
  void reload() {
    bool reloaded = false;
    if (!o_.api_tokens.empty()) {
      reloaded = true;
      reload_tokens(o_, server_, counters_);
    }
    if (!server_options_.tls) {
      if (!reloaded) spdlog::info("SIGHUP: nothing to reload (no --tls-cert)");
      return;
    }
    const TlsContexts::Reload r = server_options_.tls->reload();
    if (r.ok) {
      spdlog::info("{}", r.message);
    } else {
      spdlog::error("{}", r.message);
    }
    (r.ok ? counters_.reloads_ok : counters_.reloads_failed)
        .fetch_add(1, std::memory_order_relaxed);
  }
  net::signal_set signals_;
  const ServiceOptions& o_;
  HttpServer& server_;
  const ServerOptions& server_options_;
  Counters& counters_;
};

// The HTTP server on --listen; an exit code when the address does not resolve (2) or cannot be
// bound (1).
std::optional<int> listen_on(net::io_context& io, HttpServer& server, const std::string& listen) {
  std::string host;
  unsigned short port = 0;
  split_host_port(listen, host, port);
  const auto endpoint = resolve(io, host, port);
  if (!endpoint) {
    std::cerr << "toolposed: --listen: cannot resolve '" << host << "'\n";
    return 2;
  }
  try {
    server.listen(*endpoint);
  } catch (const boost::system::system_error& e) {
    std::cerr << "toolposed: cannot listen on " << listen << ": " << e.code().message() << '\n';
    return 1;
  }
  return std::nullopt;
}

// The start-up summary in the log, then the one line on stdout that says where it listens.
void announce(const ServiceOptions& o, const machine::MachineSetup& setup,
              const SourceConfig& source, const ApiConfig& api_config, const Telemetry& telemetry,
              const HttpServer& server, bool tls) {
  const auto bound = server.local_endpoint();
  const std::string shown = bound.address().is_v6() ? "[" + bound.address().to_string() + "]"
                                                    : bound.address().to_string();
  if (!o.version.empty()) spdlog::info("{}", o.version);
  spdlog::info("machine {} ({}), {} joints; DBC {}", setup.machine->name, setup.machine->source,
               setup.machine->values.size(), setup.dbc_name);
  spdlog::info("source: {} {}{}; history {} poses ({:.1f} MB)", api_config.source_kind, source.name,
               source.loop ? " (looped)" : "", o.history,
               static_cast<double>(telemetry.history_memory_bytes()) / 1e6);
  std::printf("toolposed: listening on %s://%s:%u\n", tls ? "https" : "http", shown.c_str(),
              bound.port());
  std::fflush(stdout);
}

ApiConfig api_config_of(const ServiceOptions& o, const SourceConfig& source) {
  ApiConfig api_config;
  api_config.stale_ms = o.stale_ms;
  api_config.source_kind = source.kind == SourceConfig::Kind::socketcan ? "socketcan" : "replay";
  api_config.source_name = source.name;
  api_config.mtconnect_uuid = o.mtconnect_uuid;
  return api_config;
}

// The service, its machine loaded and its source chosen: the readers of poses, the source, the
// I/O thread until a signal stops it.
int serve(const ServiceOptions& o, const machine::MachineSetup& setup,
          const machine::PipelineOptions& pipeline_options, const SourceConfig& source) {
  Telemetry telemetry(o.history, setup.machine->values.size(),
                      setup.canopen ? setup.canopen->nodes.size() : 0,
                      setup.machine->tools.has_value());
  DataPath data(setup, pipeline_options, telemetry,
                source.kind == SourceConfig::Kind::socketcan ? 1.0 : source.rate);
  const ApiConfig api_config = api_config_of(o, source);
  // The readers of poses (docs/architecture.md, "Sinks"): the HTTP server first, then each sink
  // its options ask for. /healthz and /metrics show every one of them.
  net::io_context io(1);  // first: the sinks' sockets and timers are on it
  // Installed before anything is announced: a signal that comes right after the "listening"
  // line must still shut down cleanly.
  net::signal_set signals(io, SIGINT, SIGTERM);
  Sinks sinks;
  Api api(setup, telemetry, api_config, embedded::dashboard_html, &sinks);
  ServerOptions server_options;
  if (const auto code = server_options_of(o, server_options)) return *code;
  HttpServer server(io, api, telemetry, server_options);
  Hangup hangup(io, o, server, server_options, telemetry.counters);
  sinks.add(server);
  if (const auto code = listen_on(io, server, o.listen)) return *code;
  // The sinks the options ask for (docs/architecture.md, "Sinks"): one line each.
  SinkContext context{setup, telemetry, api_config, io, sinks, o.version};
  try {
    o.sinks.make(context, sinks);
  } catch (const SinkError& e) {
    std::cerr << "toolposed: " << e.what() << '\n';
    return e.exit_code();
  }
  announce(o, setup, source, api_config, telemetry, server, server_options.tls != nullptr);

  SourceRunner runner(source, data, setup);
  sinks.start();
  runner.start();
  ServiceWatch watch(
      io, SystemdNotifier::from_environment(),
      {[&](std::int64_t now, std::int64_t max_age) { return runner.alive(now, max_age); },
       status_text(telemetry, api_config)});
  watch.ready();

  // The stop (docs/interface.md, "Limits", "Stopping"): every reader is told, and whatever still
  // runs on the I/O thread 4 s later is cut off, so that the service ends within 5 s. The
  // deadline is a thread of its own: a timer on the I/O thread would itself keep it running for
  // those 4 s.
  StopDeadline deadline(io, std::chrono::seconds(4));
  signals.async_wait([&](const boost::system::error_code& e, int signal) {
    if (e) return;
    spdlog::info("signal {}: shutting down", signal);
    watch.stopping();
    hangup.cancel();
    sinks.stop();
    runner.request_stop();  // never a join here: a source may wait on a pipe
    deadline.start();
  });
  run_guarded(io, [&](const char* what) {
    telemetry.counters.internal_errors.fetch_add(1, std::memory_order_relaxed);
    spdlog::error("internal error in a handler (served on): {}", what);
  });
  deadline.cancel();
  runner.stop();
  sinks.join();  // MQTT: the retained status says offline
  spdlog::info("stopped");
  return 0;
}

}  // namespace

int run_service(const ServiceOptions& o) {
  raise_file_limit();
  auto logger = spdlog::stderr_color_mt("toolposed");
  spdlog::set_default_logger(logger);
  spdlog::set_level(spdlog::level::from_str(o.log_level));
  machine::MachineSetup setup;
  machine::PipelineOptions pipeline_options;
  if (const auto code = load_service_setup(o, setup, pipeline_options)) return *code;
  if (const auto code = check_replay_file(o)) return *code;
  try {
    return serve(o, setup, pipeline_options, source_config_of(o));
  } catch (const std::bad_alloc&) {
    std::cerr << "toolposed: out of memory: stopping (systemd restarts the unit)\n";
    return 1;
  } catch (const std::exception& e) {
    std::cerr << "toolposed: " << e.what() << '\n';
    return 1;
  }
}

}  // namespace toolpose::service
