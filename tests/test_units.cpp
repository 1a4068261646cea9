// Quantities as case files write them: every unit to its SI value, the text
// formatQuantity writes reading back to the same bits, and every malformed
// quantity refused with a message that lists the units allowed.
#include <gtest/gtest.h>

#include <bit>
#include <cmath>
#include <cstdint>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include "units.h"

using namespace dem;

namespace {

constexpr Dimension kAllDimensions[] = {Dimension::Dimensionless, Dimension::Fraction,  Dimension::Length,
                                        Dimension::Stress,        Dimension::Density,   Dimension::Time,
                                        Dimension::Frequency,     Dimension::Stiffness, Dimension::StrainRate};

struct UnitCase {
  const char* text;
  Dimension dimension;
  double si;
};

// The message of the UnitError that parsing `text` throws ("" if none).
std::string unitErrorOf(const std::string& text, Dimension d) {
  try {
    parseQuantity(text, d);
  } catch (const UnitError& e) {
    return e.what();
  }
  return "";
}

}  // namespace

TEST(Units, EveryUnitParsesToItsSiValue) {
  const UnitCase cases[] = {
      {"0.25", Dimension::Dimensionless, 0.25},
      {"-3", Dimension::Dimensionless, -3.0},
      {"1e-3", Dimension::Dimensionless, 1e-3},
      {"0.3", Dimension::Fraction, 0.3},
      {"30 %", Dimension::Fraction, 0.3},
      {"0.3%", Dimension::Fraction, 0.003},
      {"2 m", Dimension::Length, 2.0},
      {"2 cm", Dimension::Length, 2e-2},
      {"0.125 mm", Dimension::Length, 0.125e-3},
      {"125 um", Dimension::Length, 125e-6},
      {"125 µm", Dimension::Length, 125e-6},
      {"100 Pa", Dimension::Stress, 100.0},
      {"100 kPa", Dimension::Stress, 100e3},
      {"1.5 MPa", Dimension::Stress, 1.5e6},
      {"2 GPa", Dimension::Stress, 2e9},
      {"2650 kg/m^3", Dimension::Density, 2650.0},
      {"2650 kg/m3", Dimension::Density, 2650.0},
      {"2.65 g/cm^3", Dimension::Density, 2650.0},
      {"2.65 g/cm3", Dimension::Density, 2650.0},
      {"2 s", Dimension::Time, 2.0},
      {"2 ms", Dimension::Time, 2e-3},
      {"2 us", Dimension::Time, 2e-6},
      {"2 µs", Dimension::Time, 2e-6},
      {"10 min", Dimension::Time, 600.0},
      {"1.5 h", Dimension::Time, 5400.0},
      {"2 Hz", Dimension::Frequency, 2.0},
      {"0.5 kHz", Dimension::Frequency, 500.0},
      {"3 N/m", Dimension::Stiffness, 3.0},
      {"3 kN/m", Dimension::Stiffness, 3e3},
      {"3 MN/m", Dimension::Stiffness, 3e6},
      {"0.01 1/s", Dimension::StrainRate, 0.01},
      {"1 %/s", Dimension::StrainRate, 0.01},
      {"6 1/min", Dimension::StrainRate, 0.1},
      {"6 %/min", Dimension::StrainRate, 1e-3},
  };
  for (const UnitCase& c : cases) EXPECT_DOUBLE_EQ(parseQuantity(c.text, c.dimension), c.si) << c.text;
}

TEST(Units, SpacesAroundAndBetweenAreOptional) {
  EXPECT_DOUBLE_EQ(parseQuantity("0.125mm", Dimension::Length), 0.125e-3);
  EXPECT_DOUBLE_EQ(parseQuantity("  100 kPa\t", Dimension::Stress), 100e3);
  EXPECT_DOUBLE_EQ(parseQuantity("1e2 kPa", Dimension::Stress), 100e3);
}

TEST(Units, EveryDimensionListsItsUnitsAndSiUnit) {
  for (Dimension d : kAllDimensions) {
    EXPECT_FALSE(acceptedUnits(d).empty());
    EXPECT_FALSE(siUnit(d).empty());
  }
  EXPECT_EQ(acceptedUnits(Dimension::Length), "mm, m, cm, um, µm");
  EXPECT_EQ(acceptedUnits(Dimension::Stress), "kPa, Pa, MPa, GPa");
  EXPECT_EQ(siUnit(Dimension::Density), "kg/m^3");
  // The SI unit is itself accepted, so a value written in SI reads back.
  for (Dimension d : kAllDimensions) {
    if (d == Dimension::Dimensionless || d == Dimension::Fraction) continue;
    EXPECT_NE(acceptedUnits(d).find(std::string(siUnit(d))), std::string::npos);
  }
}

TEST(Units, FormatWritesTheUnitPeopleRead) {
  EXPECT_EQ(formatQuantity(0.125e-3, Dimension::Length), "0.125 mm");
  EXPECT_EQ(formatQuantity(100e3, Dimension::Stress), "100 kPa");
  EXPECT_EQ(formatQuantity(2e9, Dimension::Stress), "2 GPa");
  EXPECT_EQ(formatQuantity(1.5e6, Dimension::Stress), "1.5 MPa");
  EXPECT_EQ(formatQuantity(500.0, Dimension::Stress), "0.5 kPa");
  EXPECT_EQ(formatQuantity(0.003, Dimension::Fraction), "0.3 %");
  EXPECT_EQ(formatQuantity(2.0, Dimension::Frequency), "2 Hz");
  EXPECT_EQ(formatQuantity(0.475, Dimension::Dimensionless), "0.475");
}

// parse(format(x)) is x, bit for bit, for values over many decades, zero
// (both signs), negatives and the extremes of a double.
TEST(Units, FormatRoundTripsBitForBit) {
  std::vector<double> values = {0.0,
                                -0.0,
                                1.0,
                                -1.0,
                                0.1,
                                1.0 / 3.0,
                                2.0e-5,
                                0.125e-3,
                                std::numeric_limits<double>::max(),
                                std::numeric_limits<double>::lowest(),
                                std::numeric_limits<double>::min(),
                                std::numeric_limits<double>::denorm_min(),
                                -std::numeric_limits<double>::denorm_min(),
                                std::nextafter(std::numeric_limits<double>::max(), 0.0)};
  std::mt19937_64 rng(20240611);
  std::uniform_real_distribution<double> mantissa(1.0, 10.0), decade(-40.0, 40.0);
  for (int i = 0; i < 4000; ++i) {
    const double v = mantissa(rng) * std::pow(10.0, std::floor(decade(rng)));
    values.push_back(i % 3 == 0 ? -v : v);
  }
  // Any finite bit pattern, the whole exponent range included.
  for (int i = 0; i < 4000; ++i) {
    const double v = std::bit_cast<double>(rng());
    if (std::isfinite(v)) values.push_back(v);
  }
  for (Dimension d : kAllDimensions)
    for (double v : values) {
      const std::string text = formatQuantity(v, d);
      double back = 0.0;
      ASSERT_NO_THROW(back = parseQuantity(text, d)) << text;
      EXPECT_EQ(std::bit_cast<std::uint64_t>(back), std::bit_cast<std::uint64_t>(v))
          << "'" << text << "' (dimension " << static_cast<int>(d) << ")";
    }
}

TEST(Units, FormatNeverThrowsOnNonFinite) {
  for (Dimension d : kAllDimensions) {
    EXPECT_NO_THROW(formatQuantity(std::numeric_limits<double>::infinity(), d));
    EXPECT_NO_THROW(formatQuantity(std::numeric_limits<double>::quiet_NaN(), d));
  }
}

TEST(Units, MissingUnitIsRefusedNamingTheUnits) {
  for (Dimension d : kAllDimensions) {
    if (d == Dimension::Dimensionless || d == Dimension::Fraction) continue;
    const std::string msg = unitErrorOf("100", d);
    EXPECT_NE(msg.find("has no unit"), std::string::npos) << msg;
    EXPECT_NE(msg.find(acceptedUnits(d)), std::string::npos) << msg;
  }
}

TEST(Units, UnknownUnitIsRefusedNamingTheUnits) {
  const std::string msg = unitErrorOf("100 psi", Dimension::Stress);
  EXPECT_NE(msg.find("unknown unit 'psi'"), std::string::npos) << msg;
  EXPECT_NE(msg.find("kPa, Pa, MPa, GPa"), std::string::npos) << msg;
  // Units are case sensitive: "MM" is not a length.
  EXPECT_NE(unitErrorOf("1 MM", Dimension::Length).find("mm, m, cm"), std::string::npos);
  EXPECT_NE(unitErrorOf("1 kpa", Dimension::Stress).find("kPa"), std::string::npos);
}

TEST(Units, UnitOfAnotherDimensionIsRefusedSayingWhichItIs) {
  const std::string msg = unitErrorOf("100 mm", Dimension::Stress);
  EXPECT_NE(msg.find("is a length"), std::string::npos) << msg;
  EXPECT_NE(msg.find("a stress is expected"), std::string::npos) << msg;
  EXPECT_NE(msg.find("kPa, Pa, MPa, GPa"), std::string::npos) << msg;
  EXPECT_NE(unitErrorOf("2 Hz", Dimension::Time).find("is a frequency"), std::string::npos);
  EXPECT_NE(unitErrorOf("5 %", Dimension::Length).find("is a fraction"), std::string::npos);
  // A plain number takes no unit at all.
  EXPECT_NE(unitErrorOf("0.5 mm", Dimension::Dimensionless).find("no unit (a plain number)"), std::string::npos);
}

TEST(Units, TextWithoutANumberIsRefusedNamingTheUnits) {
  for (const char* text : {"", "   ", "kPa", "abc kPa", "+100 kPa", "- 100 kPa", "auto"}) {
    const std::string msg = unitErrorOf(text, Dimension::Stress);
    EXPECT_NE(msg.find("does not start with a number"), std::string::npos) << text << ": " << msg;
    EXPECT_NE(msg.find("kPa, Pa, MPa, GPa"), std::string::npos) << msg;
  }
}

TEST(Units, NonFiniteIsRefusedNamingTheUnits) {
  for (const char* text : {"inf kPa", "-inf kPa", "nan kPa", "infinity kPa", "NaN kPa", "1e999 kPa", "1e308 GPa"}) {
    const std::string msg = unitErrorOf(text, Dimension::Stress);
    ASSERT_FALSE(msg.empty()) << text << " was accepted";
    EXPECT_NE(msg.find("kPa, Pa, MPa, GPa"), std::string::npos) << text << ": " << msg;
  }
  for (const char* text : {"inf", "nan", "1e999"}) {
    const std::string msg = unitErrorOf(text, Dimension::Dimensionless);
    ASSERT_FALSE(msg.empty()) << text << " was accepted";
    EXPECT_NE(msg.find("no unit (a plain number)"), std::string::npos) << text << ": " << msg;
  }
}
