// Sparkplug B payloads and the device's metrics (docs/interface.md, "Sparkplug B"): pure
// functions. The protobuf code is protoc-c's, generated from
// service/sparkplug/proto/sparkplug_b.proto.

#include <algorithm>
#include <cmath>
#include <memory>

#include "sparkplug_b.pb-c.h"
#include "toolpose/can/canopen.hpp"
#include "toolpose/can/source.hpp"
#include "toolpose/kinematics/angles.hpp"
#include "toolpose/kinematics/euler.hpp"
#include "toolpose/machine/tools.hpp"
#include "toolpose/service/sparkplug.hpp"

namespace toolpose::service {

namespace {

using PbPayload = Org__Eclipse__Tahu__Protobuf__Payload;
using PbMetric = Org__Eclipse__Tahu__Protobuf__Payload__Metric;
using PbPropertySet = Org__Eclipse__Tahu__Protobuf__Payload__PropertySet;
using PbPropertyValue = Org__Eclipse__Tahu__Protobuf__Payload__PropertyValue;

// protoc-c's messages hold char* where they only read: the strings outlive the encoding.
char* text(const std::string& s) {
  return const_cast<char*>(s.c_str());
}

void set_value(PbMetric& m, const SparkplugValue& v, std::string& string_store) {
  std::visit(
      [&](const auto& x) {
        using T = std::decay_t<decltype(x)>;
        if constexpr (std::is_same_v<T, std::monostate>) {
          m.has_is_null = 1;
          m.is_null = 1;
        } else if constexpr (std::is_same_v<T, double>) {
          m.value_case = ORG__ECLIPSE__TAHU__PROTOBUF__PAYLOAD__METRIC__VALUE_DOUBLE_VALUE;
          m.double_value = x;
        } else if constexpr (std::is_same_v<T, bool>) {
          m.value_case = ORG__ECLIPSE__TAHU__PROTOBUF__PAYLOAD__METRIC__VALUE_BOOLEAN_VALUE;
          m.boolean_value = x ? 1 : 0;
        } else if constexpr (std::is_same_v<T, std::int64_t>) {
          // Int64 travels as its two's complement in long_value (the specification's rule).
          m.value_case = ORG__ECLIPSE__TAHU__PROTOBUF__PAYLOAD__METRIC__VALUE_LONG_VALUE;
          m.long_value = static_cast<std::uint64_t>(x);
        } else if constexpr (std::is_same_v<T, std::uint64_t>) {
          m.value_case = ORG__ECLIPSE__TAHU__PROTOBUF__PAYLOAD__METRIC__VALUE_LONG_VALUE;
          m.long_value = x;
        } else if constexpr (std::is_same_v<T, std::int32_t>) {
          m.value_case = ORG__ECLIPSE__TAHU__PROTOBUF__PAYLOAD__METRIC__VALUE_INT_VALUE;
          m.int_value = static_cast<std::uint32_t>(x);
        } else {
          string_store = x;
          m.value_case = ORG__ECLIPSE__TAHU__PROTOBUF__PAYLOAD__METRIC__VALUE_STRING_VALUE;
          m.string_value = text(string_store);
        }
      },
      v);
}

}  // namespace

std::string encode_sparkplug(const SparkplugPayload& payload) {
  const std::size_t n = payload.metrics.size();
  std::vector<PbMetric> metrics(n);
  std::vector<PbMetric*> metric_ptrs(n);
  std::vector<std::string> strings(n);
  // engUnit properties: one set, one key and one value per metric that has a unit.
  std::vector<PbPropertySet> sets(n);
  std::vector<PbPropertyValue> units(n);
  std::vector<PbPropertyValue*> unit_ptrs(n);
  static const std::string kEngUnit = "engUnit";
  static char* keys[] = {text(kEngUnit)};
  for (std::size_t i = 0; i < n; ++i) {
    const SparkplugMetric& in = payload.metrics[i];
    PbMetric& m = metrics[i];
    org__eclipse__tahu__protobuf__payload__metric__init(&m);
    if (payload.with_names || in.alias == 0) m.name = text(in.name);
    if (in.alias != 0) {
      m.has_alias = 1;
      m.alias = in.alias;
    }
    // The datatype in DDATA too (the specification lets it be left out there): a host that
    // decodes by type before it looks up the alias, as Tahu's own decoder does, needs it.
    m.has_datatype = 1;
    m.datatype = static_cast<std::uint32_t>(in.type);
    if (in.timestamp_ms != 0) {
      m.has_timestamp = 1;
      m.timestamp = in.timestamp_ms;
    }
    if (in.value) set_value(m, *in.value, strings[i]);
    if (payload.with_names && !in.unit.empty()) {
      PbPropertyValue& u = units[i];
      org__eclipse__tahu__protobuf__payload__property_value__init(&u);
      u.has_type = 1;
      u.type = static_cast<std::uint32_t>(SparkplugType::string);
      u.value_case = ORG__ECLIPSE__TAHU__PROTOBUF__PAYLOAD__PROPERTY_VALUE__VALUE_STRING_VALUE;
      u.string_value = text(in.unit);
      unit_ptrs[i] = &u;
      PbPropertySet& set = sets[i];
      org__eclipse__tahu__protobuf__payload__property_set__init(&set);
      set.n_keys = 1;
      set.keys = keys;
      set.n_values = 1;
      set.values = &unit_ptrs[i];
      m.properties = &set;
    }
    metric_ptrs[i] = &m;
  }
  PbPayload p;
  org__eclipse__tahu__protobuf__payload__init(&p);
  p.has_timestamp = 1;
  p.timestamp = payload.timestamp_ms;
  if (payload.seq) {
    p.has_seq = 1;
    p.seq = *payload.seq;
  }
  p.n_metrics = n;
  p.metrics = metric_ptrs.data();
  std::string out(org__eclipse__tahu__protobuf__payload__get_packed_size(&p), '\0');
  org__eclipse__tahu__protobuf__payload__pack(&p, reinterpret_cast<std::uint8_t*>(out.data()));
  return out;
}

std::optional<SparkplugPayload> decode_sparkplug(std::string_view bytes) {
  std::unique_ptr<PbPayload, void (*)(PbPayload*)> p(
      org__eclipse__tahu__protobuf__payload__unpack(
          nullptr, bytes.size(), reinterpret_cast<const std::uint8_t*>(bytes.data())),
      [](PbPayload* q) {
        if (q) org__eclipse__tahu__protobuf__payload__free_unpacked(q, nullptr);
      });
  if (!p) return std::nullopt;
  SparkplugPayload out;
  out.timestamp_ms = p->has_timestamp ? p->timestamp : 0;
  if (p->has_seq) out.seq = p->seq;
  for (std::size_t i = 0; i < p->n_metrics; ++i) {
    const PbMetric& m = *p->metrics[i];
    SparkplugMetric metric;
    if (m.name) metric.name = m.name;
    metric.alias = m.has_alias ? m.alias : 0;
    metric.type = static_cast<SparkplugType>(m.has_datatype ? m.datatype : 0);
    metric.timestamp_ms = m.has_timestamp ? m.timestamp : 0;
    if (m.has_is_null && m.is_null) {
      metric.value = std::monostate{};
    } else {
      switch (m.value_case) {
        case ORG__ECLIPSE__TAHU__PROTOBUF__PAYLOAD__METRIC__VALUE_DOUBLE_VALUE:
          metric.value = m.double_value;
          break;
        case ORG__ECLIPSE__TAHU__PROTOBUF__PAYLOAD__METRIC__VALUE_FLOAT_VALUE:
          metric.value = static_cast<double>(m.float_value);
          break;
        case ORG__ECLIPSE__TAHU__PROTOBUF__PAYLOAD__METRIC__VALUE_BOOLEAN_VALUE:
          metric.value = m.boolean_value != 0;
          break;
        case ORG__ECLIPSE__TAHU__PROTOBUF__PAYLOAD__METRIC__VALUE_LONG_VALUE:
          metric.value = m.long_value;
          break;
        case ORG__ECLIPSE__TAHU__PROTOBUF__PAYLOAD__METRIC__VALUE_INT_VALUE:
          metric.value = static_cast<std::int32_t>(m.int_value);
          break;
        case ORG__ECLIPSE__TAHU__PROTOBUF__PAYLOAD__METRIC__VALUE_STRING_VALUE:
          metric.value = std::string(m.string_value ? m.string_value : "");
          break;
        default:
          break;  // bytes, or none: no value toolposed reads
      }
    }
    out.metrics.push_back(std::move(metric));
  }
  return out;
}

bool asks_rebirth(const SparkplugPayload& command, std::uint64_t rebirth_alias) {
  for (const SparkplugMetric& m : command.metrics) {
    const bool named =
        m.name == "Node Control/Rebirth" || (rebirth_alias != 0 && m.alias == rebirth_alias);
    if (!named || !m.value) continue;
    if (const bool* b = std::get_if<bool>(&*m.value); b && *b) return true;
  }
  return false;
}

std::string sparkplug_id(std::string_view name) {
  std::string out(name);
  for (char& c : out) {
    const bool ok = (c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') ||
                    c == '_' || c == '-';
    if (!ok) c = '_';
  }
  return out.empty() ? "_" : out;
}

std::vector<SparkplugMetric> sparkplug_device_metrics(const machine::Machine& m,
                                                      const machine::DriveLayout* drives) {
  std::vector<SparkplugMetric> out;
  auto add = [&](std::string name, SparkplugType type, std::string unit = "") {
    SparkplugMetric metric;
    metric.name = std::move(name);
    metric.type = type;
    metric.unit = std::move(unit);
    metric.alias = out.size() + 1;
    out.push_back(std::move(metric));
  };
  for (std::size_t i = 0; i < m.values.size(); ++i) {
    if (m.values[i].unit.empty()) continue;  // quaternion components: no axis
    const std::string base = "Axes/" + m.values[i].name;
    add(base + "/Position", SparkplugType::dbl, m.values[i].unit);
    add(base + "/Stale", SparkplugType::boolean);
    if (drives && drives->node_of_value[i] >= 0) add(base + "/DriveState", SparkplugType::string);
  }
  for (const char* c : {"X", "Y", "Z"})
    add(std::string("Tool/Position/") + c, SparkplugType::dbl, "mm");
  for (const char* c : {"A", "B", "C"}) {
    add(std::string("Tool/Orientation/") + c, SparkplugType::dbl, "deg");
  }
  add("Tool/Feed", SparkplugType::dbl, "mm/min");
  add("Pose/Sequence", SparkplugType::uint64);
  add("Pose/Valid", SparkplugType::boolean);
  add("Pose/SkewNs", SparkplugType::int64, "ns");
  add("Source/State", SparkplugType::string);
  if (m.tools) add("Tool/Number", SparkplugType::int32);
  return out;
}

void sparkplug_values(const std::vector<SparkplugMetric>& metrics, const PoseView& view,
                      const Freshness& fresh, bool have_pose, std::vector<SparkplugValue>& out) {
  const machine::Machine& m = view.machine();
  const machine::Pose& pose = view.pose();
  const machine::LivePoseInfo& info = view.info();
  const bool source_up = fresh.source == can::SourceState::up;
  bool all_fresh = have_pose && source_up;
  for (AxisFreshness a : fresh.axes) all_fresh = all_fresh && a == AxisFreshness::fresh;
  const Eigen::Vector3d xyz =
      kinematics::matrix_to_euler(kinematics::EulerOrder::XYZ, pose.T_reference_tool.R);
  out.assign(metrics.size(), std::monostate{});
  std::size_t k = 0;
  for (std::size_t i = 0; i < m.values.size(); ++i) {
    if (m.values[i].unit.empty()) continue;
    const bool stale = !source_up || fresh.axes[i] != AxisFreshness::fresh;
    if (have_pose && !stale) out[k] = pose.values[i] + 0.0;
    out[k + 1] = stale;
    k += 2;
    const machine::DriveLayout* layout = view.drive_layout();
    if (layout && layout->node_of_value[i] >= 0) {
      const auto node = static_cast<std::size_t>(layout->node_of_value[i]);
      if (have_pose && node < info.drives.size() && info.drives[node].has_statusword) {
        out[k] =
            std::string(can::cia402_state_name(can::cia402_state(info.drives[node].statusword)));
      }
      ++k;
    }
  }
  if (all_fresh) {
    for (int c = 0; c < 3; ++c)
      out[k + static_cast<std::size_t>(c)] = pose.T_reference_tool.p[c] + 0.0;
    for (int c = 0; c < 3; ++c) {
      out[k + 3 + static_cast<std::size_t>(c)] = kinematics::rad_to_deg(xyz[c]) + 0.0;
    }
    if (pose.velocity) out[k + 6] = pose.velocity->feed_mm_min + 0.0;
  }
  k += 7;
  if (have_pose) {
    out[k] = info.sequence;
    out[k + 1] = all_fresh && machine::live_pose_valid(m, pose, info);
    out[k + 2] = static_cast<std::int64_t>(info.skew_ns);
  }
  out[k + 3] = std::string(can::to_string(fresh.source));
  if (m.tools && have_pose && info.tool_number != machine::kNoToolYet)
    out[k + 4] = info.tool_number;
}

}  // namespace toolpose::service
