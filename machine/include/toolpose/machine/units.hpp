#pragma once
/// The units DBC signals are written in, as far as they matter for a joint: lengths and angles,
/// each with its factor to the interface units (mm, deg). Pure functions.

#include <optional>
#include <string>
#include <string_view>

namespace toolpose::machine {

enum class Quantity { length, angle };

struct Unit {
  Quantity quantity;
  double to_interface;  ///< one of this unit in mm (lengths) or deg (angles)
};

/// A length or angle unit as DBC files spell them — `mm`, `um`, `µm`, `cm`, `m`, `in`, `inch`,
/// `deg`, `°`, `rad`, `mrad`, `rev`, `grad`, ... (case-insensitive, blanks ignored) — or nullopt
/// for anything else (`%`, `rpm`, `A`, `inc`) and the empty unit.
std::optional<Unit> length_or_angle_unit(std::string_view unit);

/// A velocity unit — a length or angle unit per `s`, `sec`, `min` or `h` (`mm/s`, `m/min`,
/// `deg/s`, `rad/s`), or `rpm`, `rps`, `1/min` (revolutions) — with its factor to mm/s or deg/s;
/// nullopt for anything else.
std::optional<Unit> rate_unit(std::string_view unit);

}  // namespace toolpose::machine
