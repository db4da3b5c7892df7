#include "toolpose/service/options.hpp"

#include <iostream>

#include <CLI/CLI.hpp>

#include "toolpose/service/cli.hpp"
#include "toolpose/service/resolve.hpp"

namespace toolpose::service {

namespace {

// Where the frames come from, and the machine they are decoded for.
void add_source_options(CLI::App& app, ServiceOptions& o) {
  app.add_option("--machine", o.machine_path, "Machine file (default: embedded mill-turn-xyc)");
  auto* can = app.add_option("--can", o.can_interface, "Read frames from this SocketCAN interface");
  auto* replay = app.add_option("--replay", o.replay_file, "Replay this candump log (- for stdin)");
  auto* demo =
      app.add_flag("--demo", o.demo, "Replay the bundled recording of the default machine, looped");
  can->excludes(replay)->excludes(demo);
  replay->excludes(demo);
  auto* rate =
      app.add_option("--rate", o.rate, "Replay speed factor (1 real time, 0 as fast as possible)")
          ->capture_default_str()
          ->check(cli::rate("as fast as possible"));
  auto* loop = app.add_flag("--loop", o.loop, "Replay the file again and again");
  rate->needs(replay);
  loop->needs(replay);
  app.add_option(
         "--rcvbuf", o.receive_buffer_bytes,
         "SO_RCVBUF of the CAN socket in bytes (default: the system's; the kernel doubles it)")
      ->check(CLI::Range(0, 1 << 30))
      ->needs(can);
}

// The HTTP port's limits, HTTPS, tokens and CORS.
void add_http_options(CLI::App& app, ServiceOptions& o) {
  app.add_option("--max-connections", o.max_connections,
                 "HTTP connections at most, event streams included; one more is answered 503 "
                 "busy")
      ->capture_default_str()
      ->check(CLI::Range(1, 1000000));
  app.add_option("--stream-coalesce-ms", o.stream_coalesce_ms,
                 "Event streams get the poses of this window in one write, at most one write a "
                 "window per client (0: each pose as it comes)")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 1000.0));
  // HTTPS (docs/interface.md, "HTTPS"): the pair together, the client CA only with it.
  auto* tls_cert = app.add_option("--tls-cert", o.tls_cert,
                                  "Server certificate chain (PEM): the port speaks HTTPS (TLS 1.2 "
                                  "and 1.3); SIGHUP reloads it");
  auto* tls_key =
      app.add_option("--tls-key", o.tls_key, "The certificate's private key (PEM, unencrypted)");
  tls_cert->needs(tls_key);
  tls_key->needs(tls_cert);
  app.add_option("--tls-client-ca", o.tls_client_ca,
                 "CA (PEM) that must have signed a client's certificate (mutual TLS)")
      ->needs(tls_cert);
  auto* tokens = app.add_option("--api-tokens", o.api_tokens,
                                "Token file: lines NAME ROLE TOKEN (ROLE read or write), mode 600; "
                                "writes need a write token (without it the API is read-only)");
  app.add_flag("--read-needs-token", o.read_needs_token,
               "Every endpoint but /healthz needs a read or write token")
      ->needs(tokens);
  app.add_option("--cors-origin", o.cors_origins,
                 "A web origin whose pages may call the API (https://hmi.plant.example; * for "
                 "any; repeatable): CORS headers and OPTIONS preflights, else OPTIONS is 405");
}

// How poses are formed and kept, and the log.
void add_pose_options(CLI::App& app, ServiceOptions& o) {
  app.add_option("--history", o.history, "Poses kept in the history")
      ->capture_default_str()
      ->check(CLI::Range(1, 100000000));
  cli::add_tool_number(app, o.tool_number,
                       "The active tool at the start (docs/interface.md, \"Tools\"): on a "
                       "machine whose tool comes from a signal, until its first frame");
  app.add_option("--stale-ms", o.stale_ms, "An axis not heard from for longer is stale")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  app.add_option("--pose-on", o.pose_on,
                 "cycle, frame or sync (default: sync for CANopen machines, else cycle)")
      ->check(CLI::IsMember({"cycle", "frame", "sync"}));
  app.add_option("--cycle-timeout", o.cycle_timeout_ms,
                 "ms of frame time before an open cycle is formed")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  app.add_option("--reference", o.reference,
                 "Frame the poses are relative to (default: the machine's reference_frame)");
  app.add_option("--tool", o.tool,
                 "Frame whose pose is served (default: the machine's tool_frame)");
  app.add_option("--log-level", o.log_level, "trace, debug, info, warn, error, critical or off")
      ->check(CLI::IsMember({"trace", "debug", "info", "warn", "error", "critical", "off"}))
      ->capture_default_str();
}

// What CLI11 cannot say: the sinks' own checks, that a source is given, a --listen that is one.
std::optional<int> check_options(const ServiceOptions& o) {
  if (const std::string e = o.sinks.check(); !e.empty()) {
    std::cerr << "toolposed: " << e << "\nRun with --help for more information.\n";
    return 2;
  }
  if (o.can_interface.empty() && o.replay_file.empty() && !o.demo) {
    std::cerr << "toolposed: give a source: --can IFACE, --replay FILE or --demo\nRun with --help "
                 "for more information.\n";
    return 2;
  }
  std::string host;
  unsigned short port = 0;
  if (!split_host_port(o.listen, host, port)) {
    const std::string p = o.listen.substr(o.listen.rfind(':') + 1);
    const bool digits = !p.empty() && p.size() < 12 && p.find_first_not_of("0123456789") == p.npos;
    if (o.listen.find(':') != std::string::npos && digits && std::stoll(p) > 65535) {
      std::cerr << "toolposed: --listen: port " << p
                << " is out of range: give 1-65535, or 0 for a free port\n";
    } else {
      std::cerr << "toolposed: --listen: expected HOST:PORT, got '" << o.listen << "'\n";
    }
    return 2;
  }
  return std::nullopt;
}

}  // namespace

std::optional<int> parse_options(int argc, char** argv, ServiceOptions& o) {
  CLI::App app{"toolposed — live tool pose of a mill-turn machine over HTTP/JSON"};
  if (!o.version.empty())
    app.set_version_flag("--version", o.version, "Print the version and exit");
  add_source_options(app, o);
  app.add_option("--listen", o.listen, "HOST:PORT to listen on (port 0 picks a free one)")
      ->capture_default_str();
  o.sinks.add_options(app);
  app.add_option("--mtconnect-uuid", o.mtconnect_uuid,
                 "uuid of the MTConnect Device (default: toolpose-<machine name>)");
  add_http_options(app, o);
  add_pose_options(app, o);
  cli::one_value_per_occurrence(app);
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    return cli::report_usage_error(app, e, "toolposed", std::cerr);
  }
  return check_options(o);
}

}  // namespace toolpose::service
