#pragma once
/// The machine model: a kinematic tree with named joint values in interface units (mm, deg),
/// limits, the reference and tool frames, and the CAN mapping of its axes.

#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "toolpose/can/canopen.hpp"
#include "toolpose/kinematics/dh.hpp"
#include "toolpose/kinematics/tree.hpp"
#include "toolpose/machine/tools.hpp"

namespace toolpose::machine {

struct Limits {
  double lower;
  double upper;
};

/// DH parameters as a machine file writes them: millimetres and degrees (the kinematics take
/// kinematics::DhParams, in radians).
struct DhDegrees {
  double theta_deg = 0;
  double d_mm = 0;
  double a_mm = 0;
  double alpha_deg = 0;
};

/// A joint that follows another (URDF `mimic`; docs/interface.md, "URDF"): its value is
/// multiplier · (the master's value) + offset, in interface units (mm, deg); it takes no value of
/// its own.
struct MimicDescription {
  std::string joint;  ///< the master
  double multiplier = 1;
  double offset = 0;
};

/// A joint as the machine file describes it (units of the file: mm and degrees).
struct JointDescription {
  std::string name;
  kinematics::JointType type = kinematics::JointType::fixed;
  std::string parent;
  std::string child;
  Eigen::Vector3d origin_xyz_mm = Eigen::Vector3d::Zero();
  Eigen::Vector3d origin_rpy_deg = Eigen::Vector3d::Zero();
  Eigen::Vector3d axis = Eigen::Vector3d::UnitX();  ///< normalised
  std::optional<Limits> limits;
  double pitch_mm_per_turn = 0;  ///< screw joints
  /// DH parameters in mm and degrees, when the joint is given by `dh` instead of origin/axis.
  std::optional<kinematics::DhConvention> dh_convention;
  DhDegrees dh;  ///< as the file gives them
  std::optional<MimicDescription> mimic;
};

/// One joint value at the interface: "X" for a 1-DoF joint, "J.angle" for multi-value joints.
struct JointValue {
  std::string name;
  std::string unit;  ///< "mm", "deg" or "" (quaternion components)
  int frame;         ///< the model frame whose joint this value drives
  int q_index;       ///< index into the kinematics configuration vector
  bool angle;        ///< converted deg → rad for the kinematics
  bool wrap;         ///< pure rotation: reduced to [−180, 180] first (exact at quarter turns)
  std::optional<Limits> limits;
};

/// An axis fed from CAN: joint value = scale · signal + offset. The signal is a DBC signal, or
/// on a CANopen bus a node's object (docs/interface.md, "CANopen drives").
struct AxisMapping {
  std::string joint;    ///< a JointValue name
  std::string message;  ///< empty when the file gave only the signal name
  std::string signal;   ///< for a CANopen axis: the object's name, "0x6064"
  unsigned node = 0;    ///< a CANopen node id, 0 for DBC signals
  std::uint16_t object_index = 0;
  std::uint8_t object_sub = 0;
  double scale = 1;
  double offset = 0;
  bool scale_given = false;  ///< the file gave `scale` (then the DBC unit is not checked)
  /// The joint's rate from a velocity signal (docs/interface.md, "Velocity and feed"): rate =
  /// velocity_scale · signal, in mm/s or deg/s. A DBC axis names it (`velocity_signal`, empty:
  /// none); a CANopen axis takes its node's 0x606C (velocity actual value) when a TPDO maps it,
  /// or the `velocity_object` it names, velocity_scale defaulting to its scale (counts/s).
  std::string velocity_message;
  std::string velocity_signal;
  bool velocity_required = false;  ///< named in the file: must resolve
  double velocity_scale = 1;
  bool velocity_scale_given = false;
};

/// A mimic joint resolved into the configuration vector: q[q_index] = multiplier ·
/// q[master_q_index] + offset (rad, mm), the master the end of any chain of mimics.
struct Mimic {
  int q_index;
  int master_q_index;
  double multiplier;
  double offset;
};

/// A channel's reference frame picked by a PLC signal (docs/interface.md, "Channels and buses"):
/// the signal's value names the frame; before its first value the first frame listed holds.
struct ReferenceSelect {
  std::string path;     ///< where the file gives it, "channels[1].reference", for messages
  std::string message;  ///< empty when the file gave only the signal name
  std::string signal;
  struct Choice {
    std::int64_t value;  ///< the signal's value (an integer, as the file's key writes it)
    std::string frame;
    int frame_index;
  };
  std::vector<Choice> frames;  ///< in file order
};

/// One channel of the machine (docs/interface.md, "Channels and buses"): a tool at work, its
/// reference, its tools. A machine file without `channels` has one, `main`, made of its
/// reference_frame, tool_frame and tools.
struct Channel {
  std::string name;
  std::string tool_frame;
  int tool_index = 0;
  std::string reference_frame;  ///< the fixed reference, or the first frame of `reference`
  int reference_index = 0;
  std::optional<ReferenceSelect> reference;
  std::optional<Tools> tools;
  /// The channel's joints: indices into Machine::values of the movable joints on the paths
  /// between its tool frame and each of its reference frames (a mimic joint's master with it),
  /// in value order.
  std::vector<int> values;
};

inline constexpr std::string_view kMainChannel = "main";

struct Machine {
  std::string name;
  std::string reference_frame;
  std::string tool_frame;
  std::vector<JointDescription> joints;  ///< in file order
  kinematics::Model model;
  int reference_index = 0;
  int tool_index = 0;
  std::vector<JointValue> values;  ///< movable joint values, in file order (mimic joints: none)
  std::vector<Mimic> mimics;
  std::string urdf;      ///< the URDF the joints come from, as written (empty: the machine file's)
  std::string dbc;       ///< `can.dbc` as written in the file (empty if none)
  std::string dbc_path;  ///< resolved against the machine file's folder
  std::vector<AxisMapping> axes;  ///< in file order
  /// `can.canopen`: the bus's nodes (TPDOs listed in the file, or to be read from `eds`, whose
  /// path is resolved against the machine file's folder; load_setup reads them).
  std::optional<can::CanopenBus> canopen;
  /// `can.sync_cob_id` of a DBC machine, or the CANopen bus's: the SYNC that opens a sampling
  /// period (docs/interface.md, "Poses formed on SYNC").
  std::optional<std::uint32_t> sync_cob_id;
  /// The file has no `can`: its axes are on the default layout extended to every movable value
  /// (default_layout_dbc; docs/interface.md, "Every machine runs on CAN").
  bool default_layout = false;
  /// `tools`: the tool table, the mount and tip frames, where the active tool comes from
  /// (docs/interface.md, "Tools"). The tip frame's joint (fixed, at the mount) is in `model`,
  /// not in `joints`.
  std::optional<Tools> tools;
  std::string source;  ///< the file it came from, or "<embedded>"
  /// The channels, at least one; the first one's frames and tools are also the machine's
  /// reference_frame, tool_frame and tools above, which every one-channel reader uses.
  std::vector<Channel> channels;
  bool channels_given = false;  ///< the file has `channels` (else one channel `main`)

  /// Index into `values` by name.
  std::optional<int> find_value(std::string_view value_name) const;
};

/// The configuration vector for the kinematics from values in interface units (one per
/// Machine::values entry, same order). `q` must have model.value_count() entries; values of
/// quaternion joints are passed through unnormalised; mimic joints follow their masters.
void to_configuration(const Machine& m, std::span<const double> values, std::span<double> q);

/// Rates in interface units (mm/s, deg/s; one per Machine::values entry) as rates of the
/// configuration vector (rad/s for angles). NaN (unknown) passes through.
void to_configuration_rates(const Machine& m, std::span<const double> rates,
                            std::span<double> q_rate);

/// The frame `name` of the machine's tree, or std::invalid_argument `unknown frame 'NAME'
/// (frames: base, spindle, ...)`.
int frame_index(const Machine& m, std::string_view name);

/// The tree's leaf frames by name, comma-separated ("caster_fork, camera_link, ...").
std::string leaf_frame_list(const kinematics::Model& model);

/// Throws std::invalid_argument when the machine has no tool frame yet (a URDF with several
/// leaf links, loaded directly), naming the leaves.
void require_frames(const Machine& m);

/// The machine with another default frame pair (docs/interface.md, "Any frame pair"): the pose of
/// `tool` relative to `reference`; an empty name keeps the file's frame. Throws as frame_index,
/// the message prefixed by `--reference: ` or `--tool: `.
Machine with_frames(Machine m, std::string_view reference, std::string_view tool);

/// The channel named `name`, or std::invalid_argument `unknown channel 'NAME' (channels: upper,
/// lower)`.
const Channel& find_channel(const Machine& m, std::string_view name);

/// Channel::values for `channel` of `m` (its frames resolved): the movable joints on the paths
/// from its tool frame to its reference frames, with the masters of the mimic joints among them.
std::vector<int> channel_values(const Machine& m, const Channel& channel);

/// The machine as channel `k` sees it: its frames and tools as the machine's, its joints as the
/// only values (each keeping its place in the configuration vector), the axes and mimics of those
/// joints only, and itself as the one channel. A pose pipeline on it forms the channel's poses
/// (docs/interface.md, "Channels and buses").
Machine channel_machine(const Machine& m, std::size_t k);

/// True when the value lies within its limits (or has none).
bool within_limits(const JointValue& v, double value);

}  // namespace toolpose::machine
