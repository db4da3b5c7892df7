#include "replay_command.hpp"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <ostream>

#include <unistd.h>

#include "input.hpp"
#include "options.hpp"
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

void append_time_or_null(std::string& out, bool has, std::int64_t ns) {
  can::append_json_time(out, has ? ns : can::kNoTimestamp);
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

// The times of the frames that have one: the first and the last.
struct TimeSpan {
  bool have = false;
  std::int64_t first = 0, last = 0;
  void add(std::int64_t t) {
    if (t == can::kNoTimestamp) return;
    if (!have) first = t;
    have = true;
    last = t;
  }
};

// `--format summary`: the counts, the span and the last pose (docs/interface.md, "replay").
void append_summary(std::string& s, const can::LineCounts& lc, machine::PosePipeline& pipeline,
                    const TimeSpan& span) {
  const machine::Machine& m = pipeline.machine();
  const machine::FrameCounters& fc = pipeline.counters();
  s += "{\"lines\":" + std::to_string(lc.lines);
  s += ",\"frames\":" + std::to_string(lc.frames);
  s += ",\"skipped_lines\":" + std::to_string(lc.skipped);
  s += ",\"malformed_lines\":" + std::to_string(lc.malformed);
  s += ",\"decoded_frames\":" + std::to_string(fc.decoded);
  s += ",\"unmapped_frames\":" + std::to_string(fc.unmapped);
  s += ",\"decode_errors\":" + std::to_string(fc.decode_errors);
  s += ",\"poses\":" + std::to_string(fc.poses);
  if (m.tools) {  // docs/interface.md, "Tools"
    s += ",\"tool_changes\":" + std::to_string(fc.tool_changes);
    s += ",\"tool_errors\":" + std::to_string(fc.tool_errors);
  }
  if (m.sync_cob_id) {
    const auto& sc = pipeline.assembler().sync_counts();
    s += ",\"sync_frames\":" + std::to_string(fc.sync_frames);
    s += ",\"periods\":" + std::to_string(sc.periods);
    s += ",\"periods_incomplete\":" + std::to_string(sc.incomplete);
  }
  if (const machine::DriveMonitor* drives = pipeline.drives()) {
    s += ",\"emcy_frames\":" + std::to_string(drives->counters().emcy_frames);
    s += ",\"heartbeat_frames\":" + std::to_string(drives->counters().heartbeat_frames);
    s += ",\"nmt_frames\":" + std::to_string(drives->counters().nmt_frames);
  }
  s += ",\"first_time\":";
  append_time_or_null(s, span.have, span.first);
  s += ",\"last_time\":";
  append_time_or_null(s, span.have, span.last);
  s += ",\"last_pose\":";
  if (const Pose* last = pipeline.last_pose()) {
    machine::append_live_pose_json(s, m, *last, pipeline.last_info());
  } else {
    s += "null";
  }
  s += ",\"decode_errors_by_message\":{";
  bool first = true;
  auto by_name = fc.decode_errors_by_message;
  std::sort(by_name.begin(), by_name.end(), [](const auto& a, const auto& b) {
    return message_label(*a.message) < message_label(*b.message);
  });
  for (const auto& [message, count] : by_name) {
    if (count == 0) continue;
    const std::string name = message_label(*message);
    if (!first) s += ',';
    first = false;
    machine::append_string(s, name);
    s += ':' + std::to_string(count);
  }
  s += "}}\n";
}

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

// The machine with the command's frames, checked against --tool-number.
machine::MachineSetup replay_setup(const ReplayOptions& o, std::ostream& err) {
  if (o.velocity && o.format != "csv") {
    throw UsageError("--velocity: only with --format csv (every pose object carries \"velocity\")");
  }
  machine::MachineSetup setup = machine::load_setup(o.machine_path);
  setup.machine = with_frames(setup.machine, o.reference, o.tool);
  print_warnings(setup.warnings, err);
  if (o.tool_number && setup.machine->tools &&
      setup.machine->tools->active.kind != machine::ActiveToolSource::Kind::option) {
    throw UsageError("--tool-number: machine '" + setup.machine->name +
                     "' takes its active tool from the recording (tools.active)");
  }
  return setup;
}

}  // namespace

Exit run_replay(const ReplayOptions& o, const Io& io) {
  machine::PipelineOptions pipeline_options =
      pipeline_options_from(o.pose_on, o.cycle_timeout_ms, o.euler_order);
  pipeline_options.tool_number = o.tool_number;
  const machine::MachineSetup setup = replay_setup(o, io.err);
  machine::PosePipeline pipeline = make_pipeline(setup, pipeline_options);
  std::optional<PostgresCopy> db;
  if (!o.postgres.empty() && !db.emplace().open(o, *setup.machine, io.err)) return Exit::failure;
  can::CandumpFile file(o.file);
  MalformedReport report(io.err, file.reader().name(), o.strict);
  Output out(io.out);
  const machine::Machine& m = *setup.machine;

  const ProgressBar progress{
      o.progress && isatty(STDERR_FILENO) && file.reader().size() > (64u << 20), file, io.err};
  TimeSpan span;
  enum class Format { jsonl, csv, summary };
  const Format format = o.format == "jsonl" ? Format::jsonl
                        : o.format == "csv" ? Format::csv
                                            : Format::summary;
  auto on_pose = [&](const Pose& pose, const LivePoseInfo& info) {
    if (db) {
      db->add(m, pose, info);
    } else if (format == Format::jsonl) {
      machine::append_live_pose_json(out.buffer(), m, pose, info);
      out.buffer() += '\n';
      out.maybe_flush();
    } else if (format == Format::csv) {
      append_csv_row(out.buffer(), m, pose, info, o.velocity);
      out.maybe_flush();
    }
  };
  // The summary shows only the last pose: every pose is formed and counted, and only that one
  // is computed.
  const bool unsolved = format == Format::summary && !db;
  if (o.format == "csv") append_csv_header(out.buffer(), m, o.velocity);
  try {
    read_frames(
        file, report,
        [&](const can::CanFrame& f) {
          span.add(f.timestamp_ns);
          if (unsolved) {
            pipeline.on_frame(f);
          } else {
            pipeline.on_frame(f, on_pose);
          }
        },
        progress);
  } catch (const StrictError& e) {
    // The poses of the frames before the bad line, the held ones too.
    if (unsolved) {
      pipeline.end_hold();
    } else {
      pipeline.end_hold(on_pose);
    }
    out.flush();
    io.err << e.what() << '\n';
    return Exit::failure;
  } catch (const service::PostgresError& e) {  // a batch the database refused: none of it stored
    io.err << "replay: " << e.what() << '\n';
    return Exit::failure;
  }
  if (unsolved) {
    pipeline.finish();
  } else {
    pipeline.finish(on_pose);
  }
  if (db) return db->finish(file.reader().name(), io.err, out.buffer());
  progress.clear();
  // A run that ends without a pose says which axes it waited for (docs/interface.md).
  if (const std::string unheard = pipeline.unheard_axes(); !unheard.empty() && file.counts().lines)
    io.err << file.reader().name() << ": " << unheard << '\n';
  if (format == Format::summary) append_summary(out.buffer(), file.counts(), pipeline, span);
  return Exit::success;
}

}  // namespace toolpose::tools
