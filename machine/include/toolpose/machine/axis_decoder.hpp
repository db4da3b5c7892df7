#pragma once
/// From CAN frames to axis values: a machine's `axes` mappings resolved against its DBC.

#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "toolpose/can/dbc.hpp"
#include "toolpose/can/frame.hpp"
#include "toolpose/machine/machine.hpp"

namespace toolpose::machine {

/// One decoded axis value from a frame: joint value = scale · signal + offset.
struct AxisSample {
  int axis = 0;  ///< index into Machine::values
  double value = 0;
  bool out_of_range = false;  ///< the signal value lies outside its DBC range
  bool rate = false;  ///< a velocity signal's value: the axis's rate (mm/s, deg/s), not its value
  bool tool = false;  ///< the active tool number (axis −1; docs/interface.md, "Tools")
  /// The value of the signal that picks the channel's reference (axis −1; docs/interface.md,
  /// "Channels and buses").
  bool reference = false;
};

/// What a frame was, for the counts that must add up: decoded + unmapped + decode_error = frames.
enum class FrameClass {
  decoded,       ///< carried at least one mapped signal
  unmapped,      ///< no mapped signal: other ids, error frames, remote frames, mux not selected
  decode_error,  ///< a mapped message, but the frame is shorter than its signals need
};

/// The largest number of axis samples one frame can give (one per mapped signal of a message).
inline constexpr std::size_t kMaxSamplesPerFrame = 16;

class AxisDecoder {
 public:
  /// Resolves every movable joint value of `m` to a DBC signal (or, for a CANopen axis, to its
  /// node's object in the TPDO message that maps it: `db` is then can::pdo_database of the bus).
  /// Throws machine::InputFileError
  /// naming the machine file and `axes.NAME` when a value has no mapping, the signal is unknown
  /// (the message lists the closest names), a bare signal name is ambiguous, two joints are
  /// bound to one signal, or the signal's unit is another length or angle unit than the joint's
  /// and no `scale` is given (the message names the scale that converts; docs/interface.md,
  /// "Units"). `db` must outlive the decoder.
  AxisDecoder(const Machine& m, const can::Database& db);

  /// What loads but is suspect: a joint bound to a signal whose unit is neither a length nor an
  /// angle (`%`, `rpm`, `A`, ...). `axes.NAME: ...`, without the file name.
  const std::vector<std::string>& warnings() const { return warnings_; }

  /// The signal each movable joint value is bound to (by value index), for whoever needs to
  /// know the layout (the API, the simulator): the one resolution of the machine's axes.
  struct Bound {
    const can::Message* message;
    const can::Signal* signal;
    double scale;
    double offset;
  };
  const std::vector<Bound>& bound() const { return bound_; }
  /// Each value's velocity signal (by value index; message null when it has none): a DBC
  /// axis's `velocity_signal`, a CANopen axis's 0x606C or `velocity_object` (docs/interface.md,
  /// "Velocity and feed"). Its samples come with AxisSample::rate set.
  const std::vector<Bound>& velocity_bound() const { return velocity_bound_; }
  /// The signal of the active tool number (message null when the machine's tool does not come
  /// from CAN). Its samples come with AxisSample::tool set.
  const Bound& tool_bound() const { return tool_bound_; }
  /// The signal that picks the first channel's reference (message null when its reference is
  /// fixed). Its samples come with AxisSample::reference set.
  const Bound& reference_bound() const { return reference_bound_; }

  /// Classifies `frame` and writes its axis samples to `out`; returns how many in `count`.
  /// Allocates nothing.
  FrameClass decode(const can::CanFrame& frame, std::span<AxisSample, kMaxSamplesPerFrame> out,
                    std::size_t& count) const;

  /// The (id, extended) pairs that carry axes, for kernel receive filters.
  struct MappedId {
    std::uint32_t id;
    bool extended;
  };
  std::vector<MappedId> mapped_ids() const;

  std::size_t axis_count() const { return axis_count_; }

 private:
  enum class Kind : unsigned char { value, rate, tool, reference };
  struct Binding {
    int axis;
    const can::Signal* signal;
    double scale;
    double scale_divisor;  // can::exact_divisor(scale): 123456 · 0.0001 as 12.3456
    double offset;
    Kind kind;  // a position, a velocity signal, the active tool, the reference's selector
  };
  struct Entry {
    std::uint32_t key;  // id | extended << 31
    const can::Message* message;
    std::vector<Binding> bindings;
  };
  std::vector<Entry> entries_;  // sorted by key
  /// For standard ids, the index into entries_ (−1: unmapped): one load instead of a search.
  std::vector<std::int16_t> standard_index_ = std::vector<std::int16_t>(0x800, -1);
  std::size_t axis_count_ = 0;
  std::vector<Bound> bound_;
  std::vector<Bound> velocity_bound_;
  Bound tool_bound_{nullptr, nullptr, 1, 0};
  Bound reference_bound_{nullptr, nullptr, 1, 0};
  std::vector<std::string> warnings_;
  void bind_velocity(const Machine& m, const can::Database& db, const AxisMapping& a, int value);
  void bind_tool(const Machine& m, const can::Database& db, const ActiveToolSource& source);
  void bind_reference(const Machine& m, const can::Database& db, const Channel& channel);
  /// Refuses a signal bound already (to a joint, its velocity, the tool number), naming `what`.
  void check_free(const Machine& m, const std::string& path, const can::Signal* signal,
                  std::string_view what) const;
  void add_binding(const Machine& m, const std::string& path, const can::Message* message,
                   const Binding& binding);
};

/// A machine together with its DBC, as the tools and the service load them.
struct MachineSetup {
  std::shared_ptr<const Machine> machine;
  /// The DBC; for a CANopen machine, its nodes' TPDOs laid out as one (can::pdo_database).
  std::shared_ptr<const can::Database> dbc;
  std::string dbc_name;  ///< the DBC file, "<embedded mill-turn.dbc>", or "<CANopen TPDOs>"
  /// A CANopen machine's bus with every node's TPDOs (read from its EDS/DCF); null otherwise.
  std::shared_ptr<const can::CanopenBus> canopen;
  /// The machine's axes resolved against the DBC (load_setup makes it; null in setups that
  /// tests assemble by hand, where PosePipeline resolves them itself).
  std::shared_ptr<const AxisDecoder> decoder;
  /// For the user, one line each: the decoder's warnings (`FILE: axes.X: ...`) and the count of
  /// the DBC's (`toolpose decode --check` lists those).
  std::vector<std::string> warnings;
  /// A machine with tools: its table and requested tool as the service changes them (load_setup
  /// makes it from the machine's table; null in setups assembled by hand, which use the table).
  std::shared_ptr<ToolBoard> tools;
};

/// The setup of channel `k` of `whole` (docs/interface.md, "Channels and buses"): channel_machine
/// on the same DBC or CANopen bus, its axes resolved, its own tool board. For a machine without
/// `channels` (its one channel `main`), `whole` itself. Throws machine::InputFileError as
/// AxisDecoder does (a channel's reference selector not in the DBC, say).
MachineSetup channel_setup(const MachineSetup& whole, std::size_t k);

/// The ids a source must receive for this machine (kernel receive filters): the axes' messages;
/// for a CANopen machine also every PDO of its nodes, NMT, SYNC, and each node's EMCY and
/// heartbeat; for a DBC machine with a SYNC COB-ID, that too.
std::vector<AxisDecoder::MappedId> receive_ids(const MachineSetup& setup);

/// The setup's resolution of its axes: the one load_setup made, or (for a setup assembled by
/// hand) one made now.
std::shared_ptr<const AxisDecoder> axis_decoder_of(const MachineSetup& setup);

/// The machine of `machine_path` (embedded default when empty) and its DBC: `dbc_override` when
/// given, else the machine's `can.dbc`, else — for the embedded machine — the embedded layout;
/// for a CANopen machine, its nodes' EDS/DCF files are read and the TPDOs laid out. Throws
/// machine::InputFileError, can::DbcError or can::EdsError.
MachineSetup load_setup(const std::string& machine_path, const std::string& dbc_override = {});

}  // namespace toolpose::machine
