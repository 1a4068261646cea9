// Physical quantities as people write them in case files: a number and a
// unit ("2.0 GPa", "0.125 mm", "0.3 %"), converted to SI for the engine and
// back to a readable unit for messages and resolved cases.
#pragma once

#include <stdexcept>
#include <string>
#include <string_view>

namespace dem {

enum class Dimension {
  Dimensionless,  // a plain number; ratios and coefficients
  Fraction,       // a plain number or a percentage ("0.3 %" is 0.003)
  Length,
  Stress,
  Density,
  Time,
  Frequency,
  Stiffness,
  StrainRate,
};

class UnitError : public std::invalid_argument {
 public:
  using std::invalid_argument::invalid_argument;
};

// The SI unit a dimension is stored in ("m", "Pa", ...; "-" for plain numbers).
std::string_view siUnit(Dimension d);
// Every unit accepted for a dimension, for messages: "m, cm, mm, um".
std::string acceptedUnits(Dimension d);

// Parses "<number> <unit>" (the space is optional) into SI. Throws UnitError
// naming what was wrong (no number, no unit, a unit of another dimension) and
// the units allowed.
double parseQuantity(std::string_view text, Dimension d);

// A value in SI written with the unit people use for it, exact enough to
// parse back to the same double ("2 GPa", "0.125 mm", "100 kPa").
std::string formatQuantity(double value_in_si, Dimension d);

}  // namespace dem
