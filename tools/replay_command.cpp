#include "replay_command.hpp"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <limits>
#include <memory>
#include <optional>
#include <ostream>
#include <vector>

#include <unistd.h>

#include "input.hpp"
#include "options.hpp"
#include "replay_summary.hpp"
#include "toolpose/can/canopen.hpp"
#include "toolpose/can/time_format.hpp"
#include "toolpose/machine/machine_file.hpp"
#include "toolpose/machine/pose_pipeline.hpp"
#include "toolpose/service/cli.hpp"
#include "toolpose/service/historian.hpp"

namespace toolpose::tools {
namespace {

using machine::LivePoseInfo;
using machine::Pose;

// Output is gathered in a large buffer and written in blocks.
class Output {
 public:
  explicit Output(std::ostream& out) : out_(out) { buf_.reserve(kBlock + 4096); }
  ~Output() { flush(); }
  std::string& buffer() { return buf_; }
  void maybe_flush() {
    if (buf_.size() >= kBlock) flush();
  }
  void flush() {
    out_.write(buf_.data(), static_cast<std::streamsize>(buf_.size()));
    buf_.clear();
  }

 private:
  static constexpr std::size_t kBlock = 1 << 20;
  std::ostream& out_;
  std::string buf_;
};

void append_csv_header(std::string& out, const machine::Machine& m, bool velocity) {
  out += "sequence,time,timestamp_ns";
  for (const auto& v : m.values) out += "," + v.name;
  if (m.tools) out += ",tool";  // docs/interface.md, "Tools"
  out += ",x,y,z,qw,qx,qy,qz";
  out += velocity ? ",vx,vy,vz,feed\n" : "\n";
}

void append_csv_row(std::string& out, const machine::Machine& m, const Pose& pose,
                    const LivePoseInfo& info, bool velocity) {
  char time[can::kIsoTimeLength];
  out += std::to_string(info.sequence);
  out += ',';
  if (info.time_ns != can::kNoTimestamp) {  // a frame without time: both fields empty
    out.append(time, can::format_iso_time(info.time_ns, time));
    out += ',';
    out += std::to_string(info.time_ns);
  } else {
    out += ',';
  }
  for (double v : pose.values) {
    out += ',';
    machine::append_number(out, v);
  }
  if (m.tools) {  // empty before the first tool number
    out += ',';
    if (info.tool_number != machine::kNoToolYet) out += std::to_string(info.tool_number);
  }
  const Eigen::Vector3d& p = pose.T_reference_tool.p;
  const double numbers[] = {p.x(),
                            p.y(),
                            p.z(),
                            pose.quaternion.w(),
                            pose.quaternion.x(),
                            pose.quaternion.y(),
                            pose.quaternion.z()};
  for (double v : numbers) {
    out += ',';
    machine::append_number(out, v);
  }
  if (velocity && pose.velocity) {
    const Eigen::Vector3d& v = pose.velocity->linear_mm_s;
    for (double x : {v.x(), v.y(), v.z(), pose.velocity->feed_mm_min}) {
      out += ',';
      machine::append_number(out, x);
    }
  } else if (velocity) {
    out += ",,,,";  // not known yet: empty fields
  }
  out += '\n';
}

}  // namespace

void add_replay_options(CLI::App& cmd, ReplayOptions& o) {
  cmd.add_option("FILE", o.file, "candump log (- for stdin; .gz read transparently)")->required();
  cmd.add_option("--machine", o.machine_path, "Machine file (default: embedded mill-turn-xyc)");
  auto* format =
      cmd.add_option("--format", o.format, "Output: jsonl (a pose per line), csv, or summary")
          ->check(CLI::IsMember({"jsonl", "csv", "summary"}))
          ->capture_default_str();
  auto* postgres = cmd.add_option(
      "--postgres", o.postgres,
      "Store every pose in PostgreSQL as one run (a libpq connection string; no password in it: "
      "a passfile) and print the run's id");
  postgres->excludes(format);
  cmd.add_option("--run-label", o.run_label, "The run's label (default: the file's name)")
      ->needs(postgres);
  cmd.add_flag("--strict", o.strict, "Stop with exit code 1 at the first malformed line");
  add_pose_forming_options(cmd, o.pose_on, o.cycle_timeout_ms);
  cmd.add_option("--euler", o.euler_order, "Euler order of the poses (any of the 12)")
      ->capture_default_str();
  add_frame_options(cmd, o.reference, o.tool);
  cmd.add_option("--channel", o.channel,
                 "The channel whose poses to print (default: the first), or all: every "
                 "channel's, in time order");
  cmd.add_flag("--velocity", o.velocity,
               "csv: append vx,vy,vz (mm/s) and feed (mm/min) — jsonl poses always carry them");
  cmd.add_flag("!--no-progress", o.progress, "No progress bar on stderr");
  service::cli::add_tool_number(cmd, o.tool_number,
                                "The active tool (docs/interface.md, \"Tools\"; default 0, none) "
                                "of a machine whose tool comes from no signal");
}

namespace {

// `replay --postgres` (docs/interface.md, "PostgreSQL"): the run's row, then one COPY a day of
// the recording (a day's partition is made before its rows), the rows sent as they are made so
// that the server works on them meanwhile.
class PostgresCopy {
 public:
  // The string is checked before anything is read (a usage error); false when the database
  // refused the run (said on `err`).
  bool open(const ReplayOptions& o, const machine::Machine& m, std::ostream& err) {
    service::PostgresTarget target;
    try {
      target = service::check_conninfo(o.postgres);
    } catch (const std::invalid_argument& e) {
      throw UsageError(e.what());
    }
    try {
      db_.emplace(target);
      if (db_->migrated_from() > 0) {
        err << "replay: the toolpose schema was migrated from version " << db_->migrated_from()
            << " to " << service::kSchemaVersion << '\n';
      }
      service::RunRow row;
      row.run = service::new_run_id();
      row.machine = m.name;
      row.started = can::iso_time(std::chrono::duration_cast<std::chrono::nanoseconds>(
                                      std::chrono::system_clock::now().time_since_epoch())
                                      .count());
      row.version = o.version;
      row.label =
          !o.run_label.empty() ? o.run_label : std::filesystem::path(o.file).filename().string();
      row.machine_document = machine::machine_to_json(m).dump();
      db_->add_run(row);
      run_ = row.run;
      run_field_ = service::copy_run_field(run_);
    } catch (const service::PostgresError& e) {
      err << "replay: " << e.what() << '\n';
      return false;
    }
    return true;
  }

  void add(const machine::Machine& m, const Pose& pose, const LivePoseInfo& info) {
    if (info.time_ns == can::kNoTimestamp) {
      ++without_time_;  // not stored, and said
      return;
    }
    const std::int64_t day = info.time_ns / service::kDayNs;
    if (day != copy_day_) {
      end_copy();
      const std::int64_t days[] = {info.time_ns};
      db_->copy_begin(days);
      copy_day_ = day;
    }
    service::append_copy_row(rows_, run_field_, m, pose, info);
    if (rows_.size() >= (256u << 10)) send_rows();
  }

  // The last COPY committed, and what was stored said; the run's id on `out`.
  Exit finish(const std::string& name, std::ostream& err, std::string& out) {
    try {
      end_copy();
    } catch (const service::PostgresError& e) {
      err << "replay: " << e.what() << '\n';
      return Exit::failure;
    }
    if (without_time_ > 0) {
      err << name << ": " << without_time_ << " poses without a time were not stored\n";
    }
    err << name << ": " << stored_ << " poses stored as run " << run_ << '\n';
    out += run_ + '\n';
    return Exit::success;
  }

 private:
  void send_rows() {
    db_->copy_put(rows_);
    rows_.clear();
  }
  void end_copy() {
    if (copy_day_ < 0) return;
    send_rows();
    stored_ += db_->copy_commit();
    const std::int64_t days[] = {copy_day_ * service::kDayNs};
    db_->summarize(days);
    copy_day_ = -1;
  }
  std::optional<service::PostgresWriter> db_;
  std::string run_, run_field_, rows_;
  std::uint64_t stored_ = 0, without_time_ = 0;
  std::int64_t copy_day_ = -1;  // the day of the COPY that is open, -1 when none is
};

// The progress bar on stderr: on a terminal only, for inputs over 64 MiB.
struct ProgressBar {
  bool show;
  const can::CandumpFile& file;
  std::ostream& err;
  void operator()(std::uint64_t done, std::uint64_t total) const {
    if (!show || total == 0) return;
    const int pct =
        static_cast<int>(100.0 * static_cast<double>(done) / static_cast<double>(total));
    err << "\rreplay: " << pct << "% (" << file.counts().lines << " lines)" << std::flush;
  }
  void clear() const {
    if (show) err << "\r\033[K" << std::flush;
  }
};

// The channels --channel names (docs/interface.md, "Channels and buses"), by index: the first
// by default, NAME, or every one (`all`).
std::vector<std::size_t> chosen_channels(const machine::Machine& m, const ReplayOptions& o) {
  std::vector<std::size_t> out;
  if (o.channel == "all") {
    for (std::size_t k = 0; k < std::max<std::size_t>(1, m.channels.size()); ++k) out.push_back(k);
    if (out.size() > 1 && o.format == "csv")
      throw UsageError("--channel all: csv holds one channel's poses (give --channel NAME)");
    if (out.size() > 1 && !o.postgres.empty())
      throw UsageError(
          "--channel all: --postgres stores one channel's poses (give --channel NAME)");
    if (out.size() > 1 && (!o.reference.empty() || !o.tool.empty()))
      throw UsageError("--reference, --tool: for one channel (give --channel NAME)");
    return out;
  }
  if (o.channel.empty() || m.channels.empty()) return {0};
  try {
    const machine::Channel& c = machine::find_channel(m, o.channel);
    return {static_cast<std::size_t>(&c - m.channels.data())};
  } catch (const std::invalid_argument& e) {
    throw UsageError(std::string("--channel: ") + e.what());
  }
}

// The setups of the chosen channels with the command's frames, checked against --tool-number.
std::vector<machine::MachineSetup> replay_setups(const ReplayOptions& o,
                                                 const machine::MachineSetup& whole,
                                                 std::ostream& err) {
  if (o.velocity && o.format != "csv") {
    throw UsageError("--velocity: only with --format csv (every pose object carries \"velocity\")");
  }
  print_warnings(whole.warnings, err);
  std::vector<machine::MachineSetup> out;
  for (std::size_t k : chosen_channels(*whole.machine, o)) {
    machine::MachineSetup setup = machine::channel_setup(whole, k);
    setup.machine = with_frames(setup.machine, o.reference, o.tool);
    if (o.tool_number && setup.machine->tools &&
        setup.machine->tools->active.kind != machine::ActiveToolSource::Kind::option) {
      throw UsageError("--tool-number: machine '" + setup.machine->name +
                       "' takes its active tool from the recording (tools.active)");
    }
    out.push_back(std::move(setup));
  }
  return out;
}

// The poses of several channels in time order (`--channel all`): each channel forms its poses
// in time order, so a pose can go once every channel has formed one at or after its time (or,
// with more than kHeld waiting, when the oldest must). Ties keep the channels' order.
class ChannelMerge {
 public:
  explicit ChannelMerge(std::size_t channels) : newest_(channels, kNone) {}
  template <class Emit>
  void add(std::size_t channel, std::int64_t time_ns, std::string text, Emit&& emit) {
    newest_[channel] = time_ns;
    held_.push_back({time_ns, channel, order_++, std::move(text)});
    std::push_heap(held_.begin(), held_.end(), Later{});
    std::int64_t bound = std::numeric_limits<std::int64_t>::max();
    for (std::int64_t t : newest_) bound = std::min(bound, t);
    while (!held_.empty() && (held_.front().time_ns <= bound || held_.size() > kHeld)) pop(emit);
  }
  template <class Emit>
  void finish(Emit&& emit) {
    while (!held_.empty()) pop(emit);
  }

 private:
  static constexpr std::int64_t kNone = std::numeric_limits<std::int64_t>::min();
  static constexpr std::size_t kHeld = 4096;
  struct Held {
    std::int64_t time_ns;
    std::size_t channel;
    std::uint64_t order;
    std::string text;
  };
  struct Later {  // a min-heap by time, then channel, then arrival
    bool operator()(const Held& a, const Held& b) const {
      if (a.time_ns != b.time_ns) return a.time_ns > b.time_ns;
      if (a.channel != b.channel) return a.channel > b.channel;
      return a.order > b.order;
    }
  };
  template <class Emit>
  void pop(Emit& emit) {
    std::pop_heap(held_.begin(), held_.end(), Later{});
    emit(held_.back().text);
    held_.pop_back();
  }
  std::vector<std::int64_t> newest_;
  std::vector<Held> held_;
  std::uint64_t order_ = 0;
};

// Where the chosen channels' poses go (docs/interface.md, "replay"): PostgreSQL, jsonl or csv
// lines, only the last one for the summary (unsolved), or with several channels jsonl merged
// in time order. Feeds every channel each frame and counts what the frame was.
class PoseOutput {
 public:
  PoseOutput(const ReplayOptions& o, std::vector<std::unique_ptr<ChannelRun>>& runs, Output& out,
             std::optional<PostgresCopy>& db)
      : o_(o),
        runs_(runs),
        out_(out),
        db_(db),
        format_(o.format == "jsonl" ? Format::jsonl
                : o.format == "csv" ? Format::csv
                                    : Format::summary),
        unsolved_(format_ == Format::summary && !db),
        merged_(runs.size() > 1 && !unsolved_),
        merge_(runs.size()) {
    if (format_ == Format::csv) append_csv_header(out_.buffer(), machine(0), o.velocity);
  }

  void frame(const can::CanFrame& f) {
    tally.before(runs_);
    for (std::size_t k = 0; k < runs_.size(); ++k) {
      machine::PosePipeline& p = runs_[k]->pipeline;
      if (unsolved_) {
        p.on_frame(f);
      } else {
        p.on_frame(f,
                   [this, k](const Pose& pose, const LivePoseInfo& info) { put(k, pose, info); });
      }
    }
    tally.after(runs_);
  }

  // End of input, or (`held`) the poses of the frames held at an error.
  void end(bool held) {
    for (std::size_t k = 0; k < runs_.size(); ++k) {
      machine::PosePipeline& p = runs_[k]->pipeline;
      auto put_k = [this, k](const Pose& pose, const LivePoseInfo& info) { put(k, pose, info); };
      if (unsolved_) {
        held ? p.end_hold() : p.finish();
      } else {
        held ? p.end_hold(put_k) : p.finish(put_k);
      }
    }
    merge_.finish([this](const std::string& text) { emit(text); });
  }

  bool summary() const { return format_ == Format::summary; }
  FrameTally tally;

 private:
  enum class Format { jsonl, csv, summary };
  const machine::Machine& machine(std::size_t k) const { return *runs_[k]->setup.machine; }
  void put(std::size_t k, const Pose& pose, const LivePoseInfo& info) {
    if (db_) {
      db_->add(machine(k), pose, info);
    } else if (merged_) {
      std::string text;
      machine::append_live_pose_json(text, machine(k), pose, info);
      text += '\n';
      merge_.add(k, info.time_ns, std::move(text), [this](const std::string& t) { emit(t); });
    } else if (format_ == Format::jsonl) {
      machine::append_live_pose_json(out_.buffer(), machine(k), pose, info);
      out_.buffer() += '\n';
      out_.maybe_flush();
    } else if (format_ == Format::csv) {
      append_csv_row(out_.buffer(), machine(k), pose, info, o_.velocity);
      out_.maybe_flush();
    }
  }
  void emit(const std::string& text) {
    out_.buffer() += text;
    out_.maybe_flush();
  }
  const ReplayOptions& o_;
  std::vector<std::unique_ptr<ChannelRun>>& runs_;
  Output& out_;
  std::optional<PostgresCopy>& db_;
  const Format format_;
  const bool unsolved_;  // the summary shows only the last pose: only that one is computed
  const bool merged_;
  ChannelMerge merge_;
};

// The channels' pipelines (docs/interface.md, "Channels and buses").
std::vector<std::unique_ptr<ChannelRun>> channel_runs(const ReplayOptions& o,
                                                      const machine::MachineSetup& whole,
                                                      std::ostream& err) {
  machine::PipelineOptions options =
      pipeline_options_from(o.pose_on, o.cycle_timeout_ms, o.euler_order);
  options.tool_number = o.tool_number;
  std::vector<std::unique_ptr<ChannelRun>> runs;
  for (machine::MachineSetup& setup : replay_setups(o, whole, err)) {
    machine::PosePipeline pipeline = make_pipeline(setup, options);
    runs.push_back(std::make_unique<ChannelRun>(ChannelRun{std::move(setup), std::move(pipeline)}));
  }
  return runs;
}

// A run that ends without a pose says which axes it waited for (docs/interface.md).
void say_unheard(const std::vector<std::unique_ptr<ChannelRun>>& runs, bool channels,
                 const std::string& name, std::ostream& err) {
  for (const auto& run : runs) {
    const std::string unheard = run->pipeline.unheard_axes();
    if (unheard.empty()) continue;
    err << name << ": "
        << (channels ? "channel " + run->setup.machine->channels[0].name + ": " : "") << unheard
        << '\n';
  }
}

}  // namespace

Exit run_replay(const ReplayOptions& o, const Io& io) {
  const machine::MachineSetup whole = machine::load_setup(o.machine_path);
  std::vector<std::unique_ptr<ChannelRun>> runs = channel_runs(o, whole, io.err);
  std::optional<PostgresCopy> db;
  if (!o.postgres.empty() && !db.emplace().open(o, *runs.front()->setup.machine, io.err))
    return Exit::failure;
  can::CandumpFile file(o.file);
  MalformedReport report(io.err, file.reader().name(), o.strict);
  Output out(io.out);
  PoseOutput poses(o, runs, out, db);
  const ProgressBar progress{
      o.progress && isatty(STDERR_FILENO) && file.reader().size() > (64u << 20), file, io.err};
  TimeSpan span;
  try {
    read_frames(
        file, report,
        [&](const can::CanFrame& f) {
          span.add(f.timestamp_ns);
          poses.frame(f);
        },
        progress);
  } catch (const StrictError& e) {
    poses.end(true);  // the poses of the frames before the bad line, the held ones too
    out.flush();
    io.err << e.what() << '\n';
    return Exit::failure;
  } catch (const service::PostgresError& e) {  // a batch the database refused: none of it stored
    io.err << "replay: " << e.what() << '\n';
    return Exit::failure;
  }
  poses.end(false);
  if (db) return db->finish(file.reader().name(), io.err, out.buffer());
  progress.clear();
  if (file.counts().lines)
    say_unheard(runs, whole.machine->channels_given, file.reader().name(), io.err);
  if (poses.summary()) {
    std::vector<machine::PosePipeline*> pipelines;
    for (const auto& run : runs) pipelines.push_back(&run->pipeline);
    append_summary(out.buffer(), file.counts(), poses.tally, pipelines, span);
  }
  return Exit::success;
}

}  // namespace toolpose::tools
