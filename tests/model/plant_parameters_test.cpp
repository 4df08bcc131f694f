#include "piezotune/model/plant_parameters.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

namespace piezotune {
namespace {

using ::testing::HasSubstr;
using ::testing::ThrowsMessage;

TEST(PlantParametersTest, PaperValuesAreValidAndMatchDesign) {
  const PlantParameters p;
  EXPECT_NO_THROW(p.Validate());
  EXPECT_NEAR(p.natural_frequency(), 15.04e3, 0.01e3);  // rad/s, docs/design.md "Plant"
  EXPECT_NEAR(p.damping_ratio(), 0.0281, 0.0001);
}

TEST(PlantParametersTest, RejectsUnboundedBoucWen) {
  PlantParameters p;
  p.B = 0.04;
  p.C = 0.0411;
  EXPECT_THAT([&] { p.Validate(); },
              ThrowsMessage<std::invalid_argument>(
                  HasSubstr("PlantParameters::B = 0.04. Violated constraint: B > |C|")));
  p.B = 0.0411;  // equality is unbounded too
  EXPECT_THAT([&] { p.Validate(); }, ThrowsMessage<std::invalid_argument>(HasSubstr("B > |C|")));
  p.B = 0.05;
  p.C = -0.06;
  EXPECT_THAT([&] { p.Validate(); }, ThrowsMessage<std::invalid_argument>(HasSubstr("B > |C|")));
}

TEST(PlantParametersTest, RejectsNonPositiveFieldsByName) {
  for (const char* field : {"a", "b", "dp", "U"}) {
    PlantParameters p;
    double* target = std::string(field) == "a"    ? &p.a
                     : std::string(field) == "b"  ? &p.b
                     : std::string(field) == "dp" ? &p.dp
                                                  : nullptr;
    if (!target) p.U = 0.0;
    if (target) *target = 0.0;
    EXPECT_THAT([&] { p.Validate(); }, ThrowsMessage<std::invalid_argument>(HasSubstr(
                                           std::string("PlantParameters::") + field + " = 0")));
  }
  PlantParameters p;
  p.creep = {{-1.0, 1e-7}};
  EXPECT_THAT([&] { p.Validate(); }, ThrowsMessage<std::invalid_argument>(
                                         HasSubstr("PlantParameters::creep[0].tau = -1")));
}

}  // namespace
}  // namespace piezotune
