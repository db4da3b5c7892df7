#include "toolpose/machine/pose_json.hpp"

#include <charconv>
#include <cmath>
#include <cstring>
#include <initializer_list>
#include <limits>

#include <fmt/format.h>

#include "toolpose/can/frame.hpp"

#include "toolpose/can/time_format.hpp"
#include "toolpose/kinematics/angles.hpp"

namespace toolpose::machine {

namespace kin = toolpose::kinematics;
using namespace std::string_view_literals;

nlohmann::ordered_json json_vector(const Eigen::Vector3d& v) {
  return nlohmann::ordered_json::array(
      {json_number(v.x()), json_number(v.y()), json_number(v.z())});
}

namespace {

// The shortest text that reads back as v, exactly as std::to_chars(first, last, v) writes it
// (the shorter of fixed and scientific, fixed on a tie; the exponent signed, at least two
// digits), from the digits of fmt's Dragonbox, which finds them in about half of libstdc++'s
// time. v is finite and not zero. fmt's `detail::dragonbox::to_decimal` is not fmt's public
// API: the version check keeps it to the fmt releases whose interface is known (Debian 12's is
// 9.1); any other falls back to std::to_chars. tests/machine/pose_test.cpp holds it to
// std::to_chars over millions of doubles.
char* write_shortest(char* p, double v) {
#if FMT_VERSION >= 90000 && FMT_VERSION < 120000
  if (v < 0) {
    *p++ = '-';
    v = -v;
  }
  const auto dec = fmt::detail::dragonbox::to_decimal(v);
  // The significand's digits, two at a time from the end.
  static constexpr char kPairs[] =
      "00010203040506070809101112131415161718192021222324252627282930313233343536373839"
      "40414243444546474849505152535455565758596061626364656667686970717273747576777879"
      "8081828384858687888990919293949596979899";
  char digits[20];
  char* d = digits + 20;
  std::uint64_t sig = dec.significand;
  while (sig >= 100) {
    const std::uint64_t pair = sig % 100;
    sig /= 100;
    d -= 2;
    std::memcpy(d, kPairs + 2 * pair, 2);
  }
  if (sig >= 10) {
    d -= 2;
    std::memcpy(d, kPairs + 2 * sig, 2);
  } else {
    *--d = static_cast<char>('0' + sig);
  }
  const int n = static_cast<int>(digits + 20 - d);  // n digits: v = d × 10^e
  const int e = dec.exponent;
  const int sci_exponent = e + n - 1;
  const int abs_exponent = sci_exponent < 0 ? -sci_exponent : sci_exponent;
  const int sci_length = n + (n > 1 ? 1 : 0) + 2 + (abs_exponent >= 100 ? 3 : 2);  // d.ddde±XX
  const int fixed_length = e >= 0 ? n + e : (-e < n ? n + 1 : 2 + (-e - n) + n);
  if (fixed_length <= sci_length) {
    // A whole number whose shortest digits need zeros after them: to_chars writes its exact
    // digits there instead (as short, and nearer), which only it knows for every size.
    if (e > 0) return std::to_chars(p, p + 32, v).ptr;
    if (e == 0) {
      std::memcpy(p, d, static_cast<std::size_t>(n));
      return p + n;
    }
    const int whole = n + e;  // digits before the point
    if (whole > 0) {
      std::memcpy(p, d, static_cast<std::size_t>(whole));
      p += whole;
      *p++ = '.';
      std::memcpy(p, d + whole, static_cast<std::size_t>(n - whole));
      return p + (n - whole);
    }
    *p++ = '0';
    *p++ = '.';
    std::memset(p, '0', static_cast<std::size_t>(-whole));
    p += -whole;
    std::memcpy(p, d, static_cast<std::size_t>(n));
    return p + n;
  }
  *p++ = d[0];
  if (n > 1) {
    *p++ = '.';
    std::memcpy(p, d + 1, static_cast<std::size_t>(n - 1));
    p += n - 1;
  }
  *p++ = 'e';
  *p++ = sci_exponent < 0 ? '-' : '+';
  if (abs_exponent >= 100) *p++ = static_cast<char>('0' + abs_exponent / 100);
  *p++ = static_cast<char>('0' + abs_exponent / 10 % 10);
  *p++ = static_cast<char>('0' + abs_exponent % 10);
  return p;
#else
  return std::to_chars(p, p + 32, v).ptr;
#endif
}

}  // namespace

void append_number(std::string& out, double v) {
  if (!std::isfinite(v)) {
    out += "null"sv;
    return;
  }
  v += 0.0;  // no negative zero
  // Whole numbers below 100000 in magnitude (0.0, 1.0, -90.0: a third of a
  // pose's numbers) are their digits and ".0": what the shortest round trip gives for them
  // (from 100000 on, "1e+05" is shorter), at a fraction of its cost.
  char buf[40];
  char* end;
  if (std::fabs(v) < 100000 && v == static_cast<double>(static_cast<std::int32_t>(v))) {
    end = std::to_chars(buf, buf + 32, static_cast<std::int32_t>(v)).ptr;
    *end++ = '.';
    *end++ = '0';
  } else {
    end = write_shortest(buf, v);
    if (std::string_view(buf, static_cast<std::size_t>(end - buf)).find_first_of(".e") ==
        std::string_view::npos) {
      *end++ = '.';
      *end++ = '0';
    }
  }
  out.append(buf, static_cast<std::size_t>(end - buf));
}

void append_string(std::string& out, std::string_view s) {
  out += '"';
  for (char c : s) {
    switch (c) {
      case '"':
        out += "\\\""sv;
        break;
      case '\\':
        out += "\\\\"sv;
        break;
      case '\n':
        out += "\\n"sv;
        break;
      case '\r':
        out += "\\r"sv;
        break;
      case '\t':
        out += "\\t"sv;
        break;
      default:
        if (static_cast<unsigned char>(c) < 0x20) {
          static constexpr char kHex[] = "0123456789abcdef";
          out += "\\u00"sv;
          out += kHex[(c >> 4) & 0xF];
          out += kHex[c & 0xF];
        } else {
          out += c;
        }
    }
  }
  out += '"';
}

SampleInfo sample_info(std::int64_t pose_time_ns, std::int64_t sample_time_ns, double stale_ms) {
  SampleInfo s;
  s.time_ns = sample_time_ns;
  if (sample_time_ns == can::kNoTimestamp || pose_time_ns == can::kNoTimestamp) {
    s.age_ms = std::numeric_limits<double>::quiet_NaN();
    s.stale = false;
  } else {
    s.age_ms = static_cast<double>(pose_time_ns - sample_time_ns) / 1e6;
    s.stale = s.age_ms > stale_ms;
  }
  return s;
}

namespace {

void append_numbers(std::string& out, std::initializer_list<double> numbers) {
  out += '[';
  bool first = true;
  for (double v : numbers) {
    if (!first) out += ',';
    first = false;
    append_number(out, v);
  }
  out += ']';
}

void append_vector(std::string& out, const Eigen::Vector3d& v) {
  append_numbers(out, {v.x(), v.y(), v.z()});
}

void append_integer(std::string& out, std::int64_t v) {
  char buf[24];
  const auto [end, ec] = std::to_chars(buf, buf + sizeof buf, v);
  out.append(buf, static_cast<std::size_t>(end - buf));
}

// One of the fixed keys of the pose object (plain ASCII, nothing to escape).
// "0x0637": `digits` upper-case hex digits, written without allocating.
void append_hex(std::string& out, unsigned v, int digits) {
  static constexpr char kHex[] = "0123456789ABCDEF";
  out += "0x"sv;
  for (int k = digits - 1; k >= 0; --k) out += kHex[(v >> (4 * k)) & 0xF];
}

void append_key(std::string& out, std::string_view key) {
  out += '"';
  out += key;
  out += "\":"sv;
}

// A key that comes from a machine file (a joint name): escaped like every string.
void append_name_key(std::string& out, std::string_view name) {
  append_string(out, name);
  out += ':';
}

// "machine" ... "tool_axis", without braces; "channel" after "machine" when `channel`
// (docs/interface.md, "Channels and buses").
void append_geometry(std::string& out, const Machine& m, const Pose& pose, bool channel) {
  const kin::Transform& T = pose.T_reference_tool;
  append_key(out, "machine");
  append_string(out, m.name);
  out += ',';
  if (channel) {
    append_key(out, "channel");
    append_string(out, m.channels.empty() ? kMainChannel : std::string_view(m.channels[0].name));
    out += ',';
  }
  append_key(out, "reference_frame");
  append_string(out, m.model.frame_name(pose.frames.reference));
  out += ',';
  append_key(out, "tool_frame");
  append_string(out, m.model.frame_name(pose.frames.tool));
  out += ',';
  append_key(out, "position");
  append_vector(out, T.p);
  out += ',';
  append_key(out, "rotation_matrix");
  out += '[';
  for (int r = 0; r < 3; ++r) {
    if (r) out += ',';
    append_vector(out, T.R.row(r).transpose());
  }
  out += "],"sv;
  append_key(out, "quaternion");
  const kin::Quaternion& q = pose.quaternion;
  append_numbers(out, {q.w(), q.x(), q.y(), q.z()});
  out += ',';
  append_key(out, "euler");
  out += "{\"order\":\""sv;
  out += kin::to_string(pose.euler_order);
  out += "\",\"angles\":"sv;
  append_vector(out, pose.euler_rad.unaryExpr(&kin::rad_to_deg));
  out += "},"sv;
  append_key(out, "axis_angle");
  out += "{\"axis\":"sv;
  append_vector(out, pose.axis_angle.axis);
  out += ",\"angle\":"sv;
  append_number(out, kin::rad_to_deg(pose.axis_angle.angle_rad));
  out += "},"sv;
  append_key(out, "tool_axis");
  append_vector(out, pose.tool_axis());
}

// ,"velocity":{...} or null.
void append_velocity(std::string& out, const Pose& pose) {
  out += ",\"velocity\":"sv;
  if (!pose.velocity) {
    out += "null"sv;
    return;
  }
  out += "{\"linear\":"sv;
  append_vector(out, pose.velocity->linear_mm_s);
  out += ",\"angular\":"sv;
  append_vector(out, pose.velocity->angular_deg_s);
  out += ",\"feed\":"sv;
  append_number(out, pose.velocity->feed_mm_min);
  out += '}';
}

}  // namespace

std::string fk_pose_json(const Machine& m, const Pose& pose, std::int32_t tool_number) {
  std::string out = "{";
  append_geometry(out, m, pose, m.channels_given);  // fk: a one-channel machine as before
  if (pose.velocity) append_velocity(out, pose);
  out += ",\"joints\":{"sv;
  for (std::size_t i = 0; i < m.values.size(); ++i) {
    if (i) out += ',';
    append_name_key(out, m.values[i].name);
    out += "{\"value\":"sv;
    append_number(out, pose.values[i]);
    out += ",\"unit\":"sv;
    append_string(out, m.values[i].unit);
    out += ",\"within_limits\":"sv;
    out += pose.values_in_limits[i] ? "true"sv : "false"sv;
    out += '}';
  }
  out += '}';
  const bool tool_ok = append_tool_json(out, m, tool_number);
  out += ",\"valid\":"sv;
  out += pose.within_limits && tool_ok ? "true"sv : "false"sv;
  out += '}';
  return out;
}

void append_live_pose_json(std::string& out, const Machine& m, const Pose& pose,
                           const LivePoseInfo& info) {
  out += "{\"sequence\":"sv;
  append_integer(out, static_cast<std::int64_t>(info.sequence));
  out += ",\"time\":"sv;
  can::append_json_time(out, info.time_ns);
  out += ",\"timestamp_ns\":"sv;
  can::append_json_timestamp(out, info.time_ns);
  out += ',';
  append_geometry(out, m, pose, true);
  append_velocity(out, pose);
  out += ",\"skew_ns\":"sv;
  can::append_json_timestamp(out, info.skew_ns);
  out += ",\"joints\":{"sv;
  bool valid = pose.within_limits;
  for (std::size_t i = 0; i < m.values.size(); ++i) {
    const SampleInfo& s = info.samples[i];
    valid = valid && !s.stale;
    if (i) out += ',';
    append_name_key(out, m.values[i].name);
    out += "{\"value\":"sv;
    append_number(out, pose.values[i]);
    out += ",\"unit\":"sv;
    append_string(out, m.values[i].unit);
    out += ",\"time\":"sv;
    can::append_json_time(out, s.time_ns);
    out += ",\"age_ms\":"sv;
    append_number(out, s.age_ms);
    out += ",\"stale\":"sv;
    out += s.stale ? "true"sv : "false"sv;
    out += ",\"within_limits\":"sv;
    out += pose.values_in_limits[i] ? "true"sv : "false"sv;
    if (info.drive_layout && info.drive_layout->node_of_value[i] >= 0) {
      const auto k = static_cast<std::size_t>(info.drive_layout->node_of_value[i]);
      out += ",\"drive\":"sv;
      append_drive_json(out, info.drive_layout->node_ids[k], info.drives[k], info.time_ns);
    }
    out += '}';
  }
  out += '}';
  valid = append_tool_json(out, m, info.tool_number, info.tool_table) && valid;
  valid = valid && !info.reference_unknown;
  out += ",\"valid\":"sv;
  out += valid ? "true"sv : "false"sv;
  out += '}';
}

bool live_pose_valid(const Machine& m, const Pose& pose, const LivePoseInfo& info) {
  bool valid = pose.within_limits && !info.reference_unknown;
  for (std::size_t i = 0; i < m.values.size(); ++i) valid = valid && !info.samples[i].stale;
  if (!m.tools) return valid;
  std::string scratch;  // the tool's rule is append_tool_json's
  return append_tool_json(scratch, m, info.tool_number, info.tool_table) && valid;
}

bool append_tool_json(std::string& out, const Machine& m, std::int32_t number,
                      const ToolTable* table) {
  if (!m.tools) return true;
  out += ",\"tool\":"sv;
  if (number == kNoToolYet) {
    out += "null"sv;
    return false;
  }
  out += "{\"number\":"sv;
  append_integer(out, number);
  const Tool* t = number == 0 ? nullptr : (table ? *table : m.tools->table).find(number);
  if (!t) {  // 0 is "no tool" and is known; any other number the table does not list is not
    out += number == 0 ? ",\"known\":true}"sv : ",\"known\":false}"sv;
    return number == 0;
  }
  out += ",\"pocket\":"sv;
  append_integer(out, t->pocket);
  out += ",\"offset\":"sv;
  append_vector(out, t->offset_mm);
  out += ",\"diameter\":"sv;
  append_number(out, t->diameter_mm ? *t->diameter_mm : std::nan(""));
  out += ",\"comment\":"sv;
  append_string(out, t->comment);
  out += ",\"known\":true}"sv;
  return true;
}

void apply_heartbeat_loss(LivePoseInfo& info) {
  if (!info.drive_layout) return;
  for (std::size_t i = 0; i < info.samples.size(); ++i) {
    const int k = info.drive_layout->node_of_value[i];
    if (k >= 0 && info.drives[static_cast<std::size_t>(k)].heartbeat_lost(
                      info.time_ns, info.drive_layout->heartbeat_timeout_ms)) {
      info.samples[i].stale = true;
    }
  }
}

void append_drive_json(std::string& out, unsigned node, const DriveSample& d, std::int64_t now_ns) {
  out += "{\"node\":"sv;
  append_integer(out, node);
  out += ",\"nmt\":\""sv;
  out += can::nmt_state_name(d.nmt);
  out += "\",\"heartbeat_age_ms\":"sv;
  append_number(out, d.heartbeat_age_ms(now_ns));
  out += ",\"state\":"sv;
  if (d.has_statusword) {
    out += '"';
    out += can::cia402_state_name(can::cia402_state(d.statusword));
    out += "\",\"statusword\":\""sv;
    append_hex(out, d.statusword, 4);
    out += '"';
  } else {
    out += "null,\"statusword\":null"sv;
  }
  out += ",\"emcy\":"sv;
  if (d.emcy_active) {
    out += "{\"code\":\""sv;
    append_hex(out, d.emcy_code, 4);
    out += "\",\"register\":\""sv;
    append_hex(out, d.emcy_register, 2);
    out += "\",\"time\":"sv;
    can::append_json_time(out, d.emcy_time_ns);
    out += '}';
  } else {
    out += "null"sv;
  }
  out += '}';
}

}  // namespace toolpose::machine
