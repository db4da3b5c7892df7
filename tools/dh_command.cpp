#include "dh_command.hpp"

#include <iostream>
#include <iterator>

#include "toolpose/kinematics/angles.hpp"
#include "toolpose/kinematics/dh.hpp"
#include "toolpose/machine/json_reader.hpp"
#include "toolpose/machine/pose_json.hpp"

namespace toolpose::tools {

namespace kin = toolpose::kinematics;
using machine::json_number;
using machine::json_vector;
using nlohmann::ordered_json;

void add_dh_options(CLI::App& cmd, DhOptions& options) {
  cmd.add_option("AXES", options.axes_path,
                 "JSON file {\"axes\": [{\"point\": [..], \"direction\": [..]}, ...], "
                 "\"base_x\": [1, 0, 0]} (- for stdin); base_x defaults to [1, 0, 0]")
      ->required();
}

ordered_json dh_from_axes_text(std::string_view text, const std::string& source_name) {
  const machine::JsonReader r(source_name);
  const nlohmann::ordered_json doc = machine::parse_json_text(text, source_name);
  r.expect_object(doc, "");
  r.only_keys(doc, "", {"axes", "base_x"});
  const nlohmann::ordered_json& axes = r.required(doc, "", "axes");
  if (!axes.is_array() || axes.empty()) r.fail("axes", "expected a non-empty array of axis lines");
  std::vector<kin::AxisLine> lines;
  for (std::size_t i = 0; i < axes.size(); ++i) {
    const std::string path = "axes[" + std::to_string(i) + "]";
    r.expect_object(axes[i], path);
    r.only_keys(axes[i], path, {"point", "direction"});
    kin::AxisLine line{r.vec3(r.required(axes[i], path, "point"), path + ".point"),
                       r.vec3(r.required(axes[i], path, "direction"), path + ".direction")};
    if (line.direction.norm() <= kin::kDhTolerance) r.fail(path + ".direction", "has zero length");
    lines.push_back(line);
  }
  Eigen::Vector3d base_x = Eigen::Vector3d::UnitX();
  if (auto it = doc.find("base_x"); it != doc.end()) base_x = r.vec3(*it, "base_x");
  const Eigen::Vector3d z0 = lines[0].direction.normalized();
  if ((base_x - z0 * z0.dot(base_x)).norm() <= kin::kDhTolerance) {
    r.fail("base_x", "is zero or parallel to axes[0]: frame 0 needs an x axis across it");
  }

  const kin::DhExtraction dh = kin::extract_dh(lines, base_x);
  ordered_json out;
  out["convention"] = "classic";
  ordered_json joints = ordered_json::array();
  for (std::size_t i = 0; i < dh.joints.size(); ++i) {
    const kin::DhParams& p = dh.joints[i];
    joints.push_back({{"theta", json_number(kin::rad_to_deg(p.theta_rad))},
                      {"d", json_number(p.d_mm)},
                      {"a", json_number(p.a_mm)},
                      {"alpha", json_number(kin::rad_to_deg(p.alpha_rad))},
                      {"case", std::string(kin::to_string(dh.cases[i]))}});
  }
  out["joints"] = std::move(joints);
  ordered_json frames = ordered_json::array();
  for (const kin::Transform& T : dh.frames) {
    frames.push_back({{"origin", json_vector(T.p)},
                      {"x", json_vector(T.R.col(0))},
                      {"y", json_vector(T.R.col(1))},
                      {"z", json_vector(T.R.col(2))}});
  }
  out["frames"] = std::move(frames);
  return out;
}

Exit run_dh(const DhOptions& options, const Io& io) {
  std::string text;
  std::string source = options.axes_path;
  if (options.axes_path == "-") {
    text.assign(std::istreambuf_iterator<char>(std::cin), {});
    source = "<stdin>";
  } else {
    text = machine::read_text_file(options.axes_path, "axes file");
  }
  io.out << dh_from_axes_text(text, source).dump() << '\n';
  return Exit::success;
}

}  // namespace toolpose::tools
