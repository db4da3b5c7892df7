#pragma once
/// Sparkplug B 3.0 (docs/interface.md, "Sparkplug B"): toolposed as one edge node with one device,
/// the machine. The pure parts — the device's metrics, their values from a pose, the payloads in
/// and out — are functions the tests and fuzzers call directly; the sink publishes them over the
/// connection the MQTT publisher uses too (libmosquitto, reconnect, TLS, credentials).

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <variant>
#include <vector>

#include "toolpose/machine/pose.hpp"
#include "toolpose/machine/pose_json.hpp"
#include "toolpose/service/pose_view.hpp"
#include "toolpose/service/sink.hpp"

namespace CLI {
class App;
}  // namespace CLI

namespace toolpose::service {

struct MqttArgs;

/// Sparkplug data types (the specification's DataType numbers).
enum class SparkplugType : std::uint32_t {
  int32 = 3,
  int64 = 4,
  uint64 = 8,
  dbl = 10,
  boolean = 11,
  string = 12
};

/// A metric's value: null (std::monostate: stale, unknown, source down) or one of the types.
using SparkplugValue = std::variant<std::monostate, double, bool, std::int64_t, std::uint64_t,
                                    std::int32_t, std::string>;

struct SparkplugMetric {
  std::string name;
  std::uint64_t alias = 0;  ///< 1, 2, ... in the DBIRTH's order; 0 for node metrics (by name)
  SparkplugType type = SparkplugType::dbl;
  std::string unit;                     ///< the `engUnit` property ("" none)
  std::optional<SparkplugValue> value;  ///< absent: no value field (a DDATA leaves it out)
  std::uint64_t timestamp_ms = 0;       ///< 0: none
};

/// One Sparkplug payload (org.eclipse.tahu.protobuf.Payload).
struct SparkplugPayload {
  std::uint64_t timestamp_ms = 0;
  std::optional<std::uint64_t> seq;  ///< absent in NDEATH
  std::vector<SparkplugMetric> metrics;
  bool with_names =
      true;  ///< false: metrics by alias and datatype, without name or properties (DDATA)
};

/// The payload's protobuf bytes.
std::string encode_sparkplug(const SparkplugPayload& payload);
/// The payload of `bytes`; nothing when they are not a Sparkplug B payload.
std::optional<SparkplugPayload> decode_sparkplug(std::string_view bytes);
/// An NCMD or DCMD that sets `Node Control/Rebirth` (by name, or `rebirth_alias` when non-zero)
/// to true.
bool asks_rebirth(const SparkplugPayload& command, std::uint64_t rebirth_alias = 0);

/// A topic id from a name: characters outside [A-Za-z0-9_-] become `_` (empty: `_`).
std::string sparkplug_id(std::string_view name);

/// The device's metrics in DBIRTH order, aliases from 1: per movable joint Axes/<joint>/Position
/// and /Stale (and /DriveState on CANopen axes), Tool/Position/X..Z, Tool/Orientation/A..C,
/// Tool/Feed, Pose/Sequence, Pose/Valid, Pose/SkewNs, Source/State, Tool/Number with tools.
std::vector<SparkplugMetric> sparkplug_device_metrics(const machine::Machine& machine,
                                                      const machine::DriveLayout* drives);

/// What the device's metrics say for the loaded pose of `view` and the freshness now: stale axes
/// and, while any axis is stale or the source is not up, the tool's place and feed are null.
/// `out` has one value per metric of `metrics`.
void sparkplug_values(const std::vector<SparkplugMetric>& metrics, const PoseView& view,
                      const Freshness& freshness, bool have_pose, std::vector<SparkplugValue>& out);

/// The Sparkplug options as given (docs/interface.md, "Sparkplug B").
struct SparkplugArgs {
  std::string url;  ///< --sparkplug; empty: no edge node
  std::string group;
  std::string node;  ///< empty: the host name
  std::string primary_host;
  double rate_hz = 10;
};
void add_sparkplug_options(CLI::App& app, SparkplugArgs& args);

/// The edge node the options ask for, null without --sparkplug; `mqtt` for the credentials and
/// the CA the two connections share. Throws SinkError (exit 2 for a URL, 1 for a password file).
std::unique_ptr<Sink> make_sparkplug_sink(const SparkplugArgs& args, const MqttArgs& mqtt,
                                          SinkContext& context);

}  // namespace toolpose::service
