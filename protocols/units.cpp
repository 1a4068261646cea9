#include "units.h"

#include <array>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <vector>

namespace dem {

namespace {

struct Unit {
  std::string_view symbol;
  double to_si;  // SI value of one of this unit
};

// The first unit of each list is the one values are written back in.
const std::vector<Unit>& unitsOf(Dimension d) {
  static const std::vector<Unit> none{};
  static const std::vector<Unit> fraction{{"%", 1e-2}};
  static const std::vector<Unit> length{{"mm", 1e-3}, {"m", 1.0}, {"cm", 1e-2}, {"um", 1e-6}, {"µm", 1e-6}};
  static const std::vector<Unit> stress{{"kPa", 1e3}, {"Pa", 1.0}, {"MPa", 1e6}, {"GPa", 1e9}};
  static const std::vector<Unit> density{{"kg/m^3", 1.0}, {"kg/m3", 1.0}, {"g/cm^3", 1e3}, {"g/cm3", 1e3}};
  static const std::vector<Unit> time{{"s", 1.0},   {"ms", 1e-3},  {"us", 1e-6},
                                      {"µs", 1e-6}, {"min", 60.0}, {"h", 3600.0}};
  static const std::vector<Unit> frequency{{"Hz", 1.0}, {"kHz", 1e3}};
  static const std::vector<Unit> stiffness{{"N/m", 1.0}, {"kN/m", 1e3}, {"MN/m", 1e6}};
  static const std::vector<Unit> strain_rate{
      {"1/s", 1.0}, {"%/s", 1e-2}, {"1/min", 1.0 / 60.0}, {"%/min", 1e-2 / 60.0}};
  switch (d) {
    case Dimension::Dimensionless:
      return none;
    case Dimension::Fraction:
      return fraction;
    case Dimension::Length:
      return length;
    case Dimension::Stress:
      return stress;
    case Dimension::Density:
      return density;
    case Dimension::Time:
      return time;
    case Dimension::Frequency:
      return frequency;
    case Dimension::Stiffness:
      return stiffness;
    case Dimension::StrainRate:
      return strain_rate;
  }
  return none;
}

std::string_view trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t')) s.remove_suffix(1);
  return s;
}

// Which dimension a unit belongs to, to say "kPa is a stress" in messages.
const char* dimensionName(Dimension d) {
  switch (d) {
    case Dimension::Dimensionless:
      return "a plain number";
    case Dimension::Fraction:
      return "a fraction";
    case Dimension::Length:
      return "a length";
    case Dimension::Stress:
      return "a stress";
    case Dimension::Density:
      return "a density";
    case Dimension::Time:
      return "a time";
    case Dimension::Frequency:
      return "a frequency";
    case Dimension::Stiffness:
      return "a stiffness";
    case Dimension::StrainRate:
      return "a strain rate";
  }
  return "a value";
}

std::string shortest(double v) {
  // The shortest decimal that reads back as the same double.
  std::array<char, 64> buf{};
  const auto r = std::to_chars(buf.data(), buf.data() + buf.size(), v);
  return std::string(buf.data(), r.ptr);
}

}  // namespace

std::string_view siUnit(Dimension d) {
  switch (d) {
    case Dimension::Dimensionless:
    case Dimension::Fraction:
      return "-";
    case Dimension::Length:
      return "m";
    case Dimension::Stress:
      return "Pa";
    case Dimension::Density:
      return "kg/m^3";
    case Dimension::Time:
      return "s";
    case Dimension::Frequency:
      return "Hz";
    case Dimension::Stiffness:
      return "N/m";
    case Dimension::StrainRate:
      return "1/s";
  }
  return "-";
}

std::string acceptedUnits(Dimension d) {
  if (d == Dimension::Dimensionless) return "no unit (a plain number)";
  std::string out;
  if (d == Dimension::Fraction) out = "no unit (a plain number) or ";
  bool first = true;
  for (const Unit& u : unitsOf(d)) {
    if (!first) out += ", ";
    out += u.symbol;
    first = false;
  }
  return out;
}

double parseQuantity(std::string_view text, Dimension d) {
  const std::string_view s = trim(text);
  double number = 0.0;
  const auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), number);
  if (ec == std::errc::result_out_of_range)
    throw UnitError("'" + std::string(text) + "' is too large or too small for a double; write " + dimensionName(d) +
                    " as a number and a unit (" + acceptedUnits(d) + ")");
  if (ec != std::errc() || end == s.data())
    throw UnitError("'" + std::string(text) + "' does not start with a number; write " + dimensionName(d) +
                    " as a number and a unit (" + acceptedUnits(d) + ")");
  // from_chars reads "inf" and "nan" as numbers.
  if (!std::isfinite(number))
    throw UnitError("'" + std::string(text) + "' is not a finite number; write " + dimensionName(d) +
                    " as a number and a unit (" + acceptedUnits(d) + ")");
  const std::string_view unit = trim(std::string_view(end, static_cast<std::size_t>(s.data() + s.size() - end)));
  if (unit.empty()) {
    if (d == Dimension::Dimensionless || d == Dimension::Fraction) return number;
    throw UnitError("'" + std::string(text) + "' has no unit; " + dimensionName(d) +
                    " needs one of: " + acceptedUnits(d));
  }
  for (const Unit& u : unitsOf(d))
    if (u.symbol == unit) {
      const double si = number * u.to_si;
      if (!std::isfinite(si))
        throw UnitError("'" + std::string(text) + "' is too large: it overflows in " + std::string(siUnit(d)) +
                        " (allowed units: " + acceptedUnits(d) + ")");
      return si;
    }
  // Say which dimension the unit belongs to when it is a known one.
  for (Dimension other : {Dimension::Fraction, Dimension::Length, Dimension::Stress, Dimension::Density,
                          Dimension::Time, Dimension::Frequency, Dimension::Stiffness, Dimension::StrainRate})
    for (const Unit& u : unitsOf(other))
      if (u.symbol == unit)
        throw UnitError("'" + std::string(text) + "' is " + dimensionName(other) + ", but " + dimensionName(d) +
                        " is expected (" + acceptedUnits(d) + ")");
  throw UnitError("'" + std::string(text) + "': unknown unit '" + std::string(unit) + "' for " + dimensionName(d) +
                  " (allowed: " + acceptedUnits(d) + ")");
}

std::string formatQuantity(double value_in_si, Dimension d) {
  if (d == Dimension::Dimensionless) return shortest(value_in_si);
  // One display unit per dimension, the one a geotechnical user reads
  // naturally; stresses step up through kPa, MPa, GPa.
  std::string_view symbol = unitsOf(d).front().symbol;
  double to_si = unitsOf(d).front().to_si;
  if (d == Dimension::Stress) {
    for (const Unit& u : unitsOf(d))
      if (u.to_si >= 1e3 && std::abs(value_in_si) >= u.to_si) symbol = u.symbol, to_si = u.to_si;
  }
  // Division may miss the exact double by an ulp: take a neighbour that reads back.
  // A value too large for the display unit (or not finite) falls through to SI.
  const double shown = value_in_si / to_si;
  for (double candidate : {shown, std::nextafter(shown, 1e300), std::nextafter(shown, -1e300)}) {
    if (!std::isfinite(candidate)) break;
    const std::string text = shortest(candidate) + " " + std::string(symbol);
    try {
      if (parseQuantity(text, d) == value_in_si) return text;
    } catch (const UnitError&) {
      // An ulp above the largest double overflows on the way back: try the next.
    }
  }
  // A fraction's SI form is the plain number ("-" is no unit to parse).
  if (d == Dimension::Fraction) return shortest(value_in_si);
  return shortest(value_in_si) + " " + std::string(siUnit(d));
}

}  // namespace dem
