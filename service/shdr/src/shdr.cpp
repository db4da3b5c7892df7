#include "toolpose/service/shdr.hpp"

#include <atomic>
#include <deque>
#include <list>

#include <spdlog/spdlog.h>
#include <CLI/CLI.hpp>
#include <boost/asio/post.hpp>
#include <boost/asio/read_until.hpp>
#include <boost/asio/steady_timer.hpp>
#include <boost/asio/streambuf.hpp>
#include <boost/asio/write.hpp>

#include "toolpose/can/time_format.hpp"
#include "toolpose/machine/mtconnect.hpp"
#include "toolpose/machine/pose_json.hpp"
#include "toolpose/machine/pose_pipeline.hpp"
#include "toolpose/service/cli.hpp"
#include "toolpose/service/log_limit.hpp"
#include "toolpose/service/prometheus.hpp"
#include "toolpose/service/resolve.hpp"

namespace toolpose::service {

namespace net = boost::asio;
using tcp = net::ip::tcp;
using Clock = std::chrono::steady_clock;

namespace {

constexpr const char* kUnavailable = "UNAVAILABLE";

}  // namespace

// One agent's connection: what it was last sent, what waits to be written.
struct Agent : std::enable_shared_from_this<Agent> {
  Agent(tcp::socket s, ShdrServer::Impl& server_, std::size_t max_line)
      : socket(std::move(s)), server(server_), in(max_line) {}

  void start();
  void read();
  void send(std::string line);
  void write();
  void close() {
    boost::system::error_code ignored;
    socket.shutdown(tcp::socket::shutdown_both, ignored);
    socket.close(ignored);
    closed = true;
  }

  tcp::socket socket;
  ShdrServer::Impl& server;
  net::streambuf in;
  std::deque<std::string> out;
  std::size_t pending = 0;
  bool writing = false;
  bool closed = false;
  std::vector<std::string> sent;  // per key; empty: the snapshot is still to come
  Clock::time_point last_heard = Clock::now();
  Clock::time_point last_written = Clock::now();
  std::string peer;
};

struct ShdrServer::Impl : std::enable_shared_from_this<ShdrServer::Impl> {
  Impl(net::io_context& io_, const machine::MachineSetup& setup_, Telemetry& t, ApiConfig c,
       ShdrOptions o)
      : io(io_),
        setup(setup_),
        telemetry(t),
        view(setup_, t, c.stale_ms, c.euler_order),
        options(o),
        acceptor(io_),
        accept_retry(io_),
        tick(io_),
        rate_timer(io_) {
    layout = machine::drive_layout_of(setup);
    keys = machine::mtconnect_keys(*setup.machine, layout.get());
    values.assign(keys.keys.size(), kUnavailable);
  }

  void accept() {
    acceptor.async_accept(
        [self = shared_from_this()](boost::system::error_code ec, tcp::socket socket) {
          if (self->stopping) return;
          if (ec) {
            // Out of descriptors (EMFILE, ENFILE) or memory: try again after a back-off (10 ms,
            // doubling to 1 s), not at once — an immediate retry fails the same way and spins.
            if (self->accept_backoff == std::chrono::milliseconds(0)) {
              spdlog::warn("SHDR: accept failed: {}; retrying with a back-off", ec.message());
            }
            self->accept_backoff = std::min<std::chrono::milliseconds>(
                std::chrono::milliseconds(1000),
                std::max<std::chrono::milliseconds>(std::chrono::milliseconds(10),
                                                    2 * self->accept_backoff));
            self->counters.accept_errors.fetch_add(1, std::memory_order_relaxed);
            self->accept_retry.expires_after(self->accept_backoff);
            self->accept_retry.async_wait([self](boost::system::error_code e) {
              if (!e && !self->stopping) self->accept();
            });
            return;
          }
          self->accept_backoff = std::chrono::milliseconds(0);
          boost::system::error_code pe;
          const auto remote = socket.remote_endpoint(pe);
          const std::string peer =
              pe ? "?" : remote.address().to_string() + ":" + std::to_string(remote.port());
          self->count_agents();
          if (self->counters.agents.load() >= self->options.max_agents) {
            warn_limited("shdr-refused", "SHDR: agent {} refused: {} agents are connected already",
                         peer, self->options.max_agents);
            self->counters.refused.fetch_add(1, std::memory_order_relaxed);
            boost::system::error_code ignored;
            socket.close(ignored);
          } else {
            auto agent =
                std::make_shared<Agent>(std::move(socket), *self, self->options.max_input_line);
            agent->peer = peer;
            self->agents.remove_if([](const auto& a) { return a->closed; });
            self->agents.push_back(agent);
            self->count_agents();
            info_limited("shdr-connected", "SHDR: agent {} connected", agent->peer);
            agent->start();
          }
          self->accept();
        });
  }

  // Every second: values that time alone changes (an axis going stale, the source stopping),
  // and agents that have gone silent.
  void arm_tick() {
    tick.expires_after(std::chrono::seconds(1));
    tick.async_wait([self = shared_from_this()](boost::system::error_code ec) {
      if (ec || self->stopping) return;
      self->update();
      self->check_agents();
      self->arm_tick();
    });
  }

  void on_poses() {
    telemetry.poses_taken(listener);
    if (stopping) return;
    if (options.rate_hz == 0) {
      update();
      return;
    }
    const auto now = Clock::now();
    if (now >= next_due) {
      update();
      next_due = now + period_of(options.rate_hz);
    } else if (!rate_armed) {
      rate_armed = true;
      rate_timer.expires_at(next_due);
      rate_timer.async_wait([self = shared_from_this()](boost::system::error_code ec) {
        self->rate_armed = false;
        if (!ec && !self->stopping) self->on_poses();
      });
    }
  }

  // The values now; each agent is sent what changed for it.
  void update() {
    const Freshness fresh = view.freshness();
    const auto bounds = telemetry.history_bounds();
    bool new_pose = false;
    if (!bounds.empty && bounds.last_sequence != loaded_sequence &&
        view.load(bounds.last_sequence)) {
      loaded_sequence = bounds.last_sequence;
      new_pose = true;
    }
    const bool source_up = fresh.source == can::SourceState::up;
    bool all_fresh = loaded_sequence != 0 && source_up;
    std::vector<bool> stale(fresh.axes.size());
    for (std::size_t i = 0; i < fresh.axes.size(); ++i) {
      stale[i] = !source_up || fresh.axes[i] != AxisFreshness::fresh;
      all_fresh = all_fresh && !stale[i];
    }
    if (loaded_sequence == 0) {
      values.assign(keys.keys.size(), kUnavailable);
    } else {
      const machine::LivePoseInfo& info = view.info();
      machine::mtconnect_values(keys, view.pose(), stale, layout.get(), info.drives, values,
                                info.tool_number);
      if (!all_fresh) {  // the tool's place is only known while every axis is
        for (std::size_t k = 0; k < keys.keys.size(); ++k) {
          if (keys.tool_place_key[k]) values[k] = kUnavailable;
        }
      }
    }
    values[0] = all_fresh ? "AVAILABLE" : kUnavailable;  // avail is the first key
    time = can::iso_time(new_pose ? view.info().time_ns : fresh.now_ns);
    if (new_pose && view.info().time_ns == can::kNoTimestamp) {
      time = can::iso_time(fresh.now_ns);  // a capture without times: the source's clock
    }
    for (auto& a : agents) send_changes(*a);
  }

  void send_changes(Agent& a) {
    if (a.closed) return;
    const bool snapshot = a.sent.empty();
    std::string line = time;
    bool any = false;
    for (std::size_t k = 0; k < keys.keys.size(); ++k) {
      if (!snapshot && a.sent[k] == values[k]) continue;
      const std::string item = "|" + keys.keys[k] + "|" + machine::shdr_value(values[k]);
      if (any && line.size() + item.size() > options.max_line_bytes) {
        a.send(line + "\n");
        line = time;
      }
      line += item;
      any = true;
    }
    if (any) a.send(line + "\n");
    a.sent = values;
  }

  void check_agents() {
    const auto now = Clock::now();
    for (auto& a : agents) {
      if (a->closed) continue;
      if (now - a->last_heard > options.silence_limit &&
          now - a->last_written > options.silence_limit) {
        drop(*a,
             "neither read nor pinged for " + std::to_string(options.silence_limit.count()) + " s");
      }
    }
    agents.remove_if([](const auto& a) { return a->closed; });
    counters.agents.store(agents.size());
  }

  void drop(Agent& a, const std::string& why) {
    if (a.closed) return;
    warn_limited("shdr-dropped", "SHDR: agent {} dropped: {}", a.peer, why);
    counters.dropped.fetch_add(1, std::memory_order_relaxed);
    a.close();
    count_agents();
  }

  void count_agents() {
    std::size_t open = 0;
    for (const auto& x : agents) open += x->closed ? 0 : 1;
    counters.agents.store(open);
  }

  net::io_context& io;
  machine::MachineSetup setup;
  Telemetry& telemetry;
  PoseView view;  // renders and judges for this adapter, on the io_context's thread
  // docs/interface.md, "MTConnect" and "Limits"; shared with the pose listener.
  struct Counters {
    std::atomic<std::uint64_t> agents{0};
    std::atomic<std::uint64_t> dropped{0};
    std::atomic<std::uint64_t> refused{0};        ///< beyond the 16 agents served
    std::atomic<std::uint64_t> accept_errors{0};  ///< failed accepts (retried after a back-off)
    std::atomic<std::uint64_t> lines{0};
  } counters;
  std::string listen_address;  // HOST:PORT once listening
  ShdrOptions options;
  tcp::acceptor acceptor;
  net::steady_timer accept_retry;
  std::chrono::milliseconds accept_backoff{0};
  net::steady_timer tick;
  net::steady_timer rate_timer;
  bool rate_armed = false;
  Clock::time_point next_due{};
  std::shared_ptr<const machine::DriveLayout> layout;
  machine::MtconnectKeys keys;
  std::vector<std::string> values;
  std::string time;
  std::uint64_t loaded_sequence = 0;
  std::list<std::shared_ptr<Agent>> agents;
  std::size_t listener = 0;
  bool stopping = false;
};

void Agent::start() {
  server.send_changes(*this);  // the snapshot
  read();
}

void Agent::read() {
  net::async_read_until(
      socket, in, '\n', [self = shared_from_this()](boost::system::error_code ec, std::size_t n) {
        if (self->closed) return;
        if (ec == net::error::not_found) {  // the buffer is full and holds no line end
          self->server.drop(*self, "sent a line longer than " +
                                       std::to_string(self->server.options.max_input_line) +
                                       " bytes");
          return;
        }
        if (ec) {
          spdlog::info("SHDR: agent {} disconnected", self->peer);
          self->close();
          self->server.count_agents();
          return;
        }
        std::string line(net::buffers_begin(self->in.data()),
                         net::buffers_begin(self->in.data()) + static_cast<std::ptrdiff_t>(n));
        self->in.consume(n);
        self->last_heard = Clock::now();
        if (line.rfind("* PING", 0) == 0) self->send("* PONG 10000\n");
        self->read();
      });
}

void Agent::send(std::string line) {
  if (closed) return;
  pending += line.size();
  if (pending > server.options.max_pending_bytes) {
    server.drop(*this,
                "more than " + std::to_string(server.options.max_pending_bytes) + " bytes unread");
    return;
  }
  server.counters.lines.fetch_add(1, std::memory_order_relaxed);
  out.push_back(std::move(line));
  if (!writing) write();
}

void Agent::write() {
  writing = true;
  net::async_write(socket, net::buffer(out.front()),
                   [self = shared_from_this()](boost::system::error_code ec, std::size_t) {
                     self->writing = false;
                     if (self->closed) return;
                     if (ec) {
                       self->close();
                       return;
                     }
                     self->last_written = Clock::now();
                     self->pending -= self->out.front().size();
                     self->out.pop_front();
                     if (!self->out.empty()) self->write();
                   });
}

void add_shdr_options(CLI::App& app, ShdrArgs& args) {
  auto* shdr = app.add_option("--shdr", args.address,
                              "Serve MTConnect agents SHDR on [HOST:]PORT (HOST 127.0.0.1 unless "
                              "given; 7878 is the customary port)");
  cli::add_sink_rate(app, "--shdr-rate-hz", args.rate_hz, "SHDR value updates", shdr);
}

std::unique_ptr<Sink> make_shdr_sink(const ShdrArgs& args, SinkContext& context) {
  if (args.address.empty()) return nullptr;
  // [HOST:]PORT: an address or a host name, 127.0.0.1 when only the port is given.
  std::string host = "127.0.0.1";
  unsigned short port = 0;
  const bool port_only = args.address.find(':') == std::string::npos;
  if (!(port_only ? split_host_port("127.0.0.1:" + args.address, host, port)
                  : split_host_port(args.address, host, port))) {
    throw SinkError("--shdr: expected [HOST:]PORT, got '" + args.address + "'", 2);
  }
  const auto endpoint = resolve(context.io, host, port);
  if (!endpoint) throw SinkError("--shdr: cannot resolve '" + host + "'", 2);
  ShdrOptions options;
  options.rate_hz = args.rate_hz;
  auto shdr = std::make_unique<ShdrServer>(context.io, context.setup, context.telemetry,
                                           context.api_config, options);
  try {
    shdr->listen(*endpoint);
  } catch (const boost::system::system_error& e) {
    throw SinkError("cannot listen for SHDR on " + args.address + ": " + e.code().message(), 1);
  }
  return shdr;
}

ShdrServer::ShdrServer(net::io_context& io, const machine::MachineSetup& setup,
                       Telemetry& telemetry, ApiConfig api_config, ShdrOptions options)
    : impl_(std::make_shared<Impl>(io, setup, telemetry, std::move(api_config), options)) {
  std::weak_ptr<Impl> weak = impl_;
  impl_->listener = telemetry.add_pose_listener([weak, &io] {
    net::post(io, [weak] {
      if (auto impl = weak.lock()) impl->on_poses();
    });
  });
}

ShdrServer::~ShdrServer() = default;

void ShdrServer::listen(const tcp::endpoint& endpoint) {
  Impl& s = *impl_;
  s.acceptor.open(endpoint.protocol());
  s.acceptor.set_option(net::socket_base::reuse_address(true));
  s.acceptor.bind(endpoint);
  s.acceptor.listen();
  const tcp::endpoint at = s.acceptor.local_endpoint();
  s.listen_address =
      (at.address().is_v6() ? "[" + at.address().to_string() + "]" : at.address().to_string()) +
      ":" + std::to_string(at.port());
  spdlog::info("SHDR: MTConnect agents on {}", s.listen_address);
  s.update();
  s.accept();
  s.arm_tick();
}

tcp::endpoint ShdrServer::local_endpoint() const {
  return impl_->acceptor.local_endpoint();
}

bool ShdrServer::append_health(std::string& out) const {
  out += ",\"shdr\":{\"listen\":";
  machine::append_string(out, impl_->listen_address);
  out += ",\"agents\":" + std::to_string(impl_->counters.agents.load()) + "}";
  return true;
}

void ShdrServer::append_metrics(std::string& out) const {
  const Impl::Counters& c = impl_->counters;
  prometheus::gauge(out, "toolpose_shdr_agents", "MTConnect agents connected to the SHDR adapter.",
                    static_cast<double>(c.agents.load()));
  prometheus::counter(out, "toolpose_shdr_agents_dropped_total",
                      "Agents dropped: silent for 20 s, too far behind, or a line over 4096 bytes.",
                      c.dropped.load());
  prometheus::counter(out, "toolpose_shdr_agents_refused_total",
                      "Agents refused: 16 were connected already.", c.refused.load());
  prometheus::counter(out, "toolpose_shdr_accept_errors_total",
                      "Accepts that failed (out of descriptors), retried after a back-off.",
                      c.accept_errors.load());
  prometheus::counter(out, "toolpose_shdr_lines_total", "SHDR lines sent (PONGs included).",
                      c.lines.load());
}

void ShdrServer::shutdown() {
  net::post(impl_->io, [impl = impl_] {
    impl->stopping = true;
    boost::system::error_code ignored;
    impl->acceptor.close(ignored);
    impl->accept_retry.cancel();
    impl->tick.cancel();
    impl->rate_timer.cancel();
    for (auto& a : impl->agents) a->close();
    impl->agents.clear();
  });
}

// The registry's entry (the list in service/CMakeLists.txt).
std::unique_ptr<SinkKind> sink_kind_shdr() {
  return std::make_unique<BasicSinkKind<ShdrArgs>>("shdr", add_shdr_options, make_shdr_sink);
}

}  // namespace toolpose::service
