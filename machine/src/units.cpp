#include "toolpose/machine/units.hpp"

#include <numbers>
#include <utility>

namespace toolpose::machine {

std::optional<Unit> length_or_angle_unit(std::string_view unit) {
  // Lower case, without blanks; µ (micro sign) and μ (Greek mu) as u, ° as deg.
  std::string u;
  for (std::size_t i = 0; i < unit.size(); ++i) {
    const char c = unit[i];
    if (c == ' ' || c == '\t') continue;
    if (unit.substr(i).starts_with("\xC2\xB5") || unit.substr(i).starts_with("\xCE\xBC")) {
      u += 'u';
      ++i;
    } else if (unit.substr(i).starts_with("\xC2\xB0")) {
      u += "deg";
      ++i;
    } else {
      u += (c >= 'A' && c <= 'Z') ? static_cast<char>(c - 'A' + 'a') : c;
    }
  }
  constexpr double kDegPerRad = 180 / std::numbers::pi;
  static const std::pair<std::string_view, Unit> kUnits[] = {
      {"mm", {Quantity::length, 1}},
      {"millimeter", {Quantity::length, 1}},
      {"millimetre", {Quantity::length, 1}},
      {"um", {Quantity::length, 1e-3}},
      {"micron", {Quantity::length, 1e-3}},
      {"micrometer", {Quantity::length, 1e-3}},
      {"nm", {Quantity::length, 1e-6}},
      {"cm", {Quantity::length, 10}},
      {"dm", {Quantity::length, 100}},
      {"m", {Quantity::length, 1000}},
      {"meter", {Quantity::length, 1000}},
      {"metre", {Quantity::length, 1000}},
      {"in", {Quantity::length, 25.4}},
      {"inch", {Quantity::length, 25.4}},
      {"inches", {Quantity::length, 25.4}},
      {"mil", {Quantity::length, 0.0254}},
      {"deg", {Quantity::angle, 1}},
      {"degree", {Quantity::angle, 1}},
      {"degrees", {Quantity::angle, 1}},
      {"mdeg", {Quantity::angle, 1e-3}},
      {"rad", {Quantity::angle, kDegPerRad}},
      {"mrad", {Quantity::angle, kDegPerRad / 1000}},
      {"urad", {Quantity::angle, kDegPerRad / 1e6}},
      {"rev", {Quantity::angle, 360}},
      {"revolution", {Quantity::angle, 360}},
      {"turn", {Quantity::angle, 360}},
      {"grad", {Quantity::angle, 0.9}},
      {"gon", {Quantity::angle, 0.9}},
      {"arcmin", {Quantity::angle, 1.0 / 60}},
      {"arcsec", {Quantity::angle, 1.0 / 3600}},
  };
  for (const auto& [name, value] : kUnits) {
    if (u == name) return value;
  }
  return std::nullopt;
}

std::optional<Unit> rate_unit(std::string_view unit) {
  std::string u;
  for (char c : unit) {
    if (c == ' ' || c == '\t') continue;
    u += (c >= 'A' && c <= 'Z') ? static_cast<char>(c - 'A' + 'a') : c;
  }
  if (u == "rpm" || u == "1/min" || u == "rev/min") return Unit{Quantity::angle, 6};
  if (u == "rps" || u == "1/s") return Unit{Quantity::angle, 360};
  const auto slash = u.rfind('/');
  if (slash == std::string::npos) return std::nullopt;
  const std::string_view per = std::string_view(u).substr(slash + 1);
  double seconds = 0;
  if (per == "s" || per == "sec" || per == "second") seconds = 1;
  if (per == "min") seconds = 60;
  if (per == "h") seconds = 3600;
  const auto base = length_or_angle_unit(std::string_view(unit).substr(0, unit.rfind('/')));
  if (seconds == 0 || !base) return std::nullopt;
  return Unit{base->quantity, base->to_interface / seconds};
}

}  // namespace toolpose::machine
