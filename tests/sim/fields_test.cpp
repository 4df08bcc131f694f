// One field list per struct (piezotune/model/fields.hpp): every struct's VisitFields lists
// each of its members, and what is derived from the lists (the MPI fingerprint of a
// batch, equality, the lanes' grouping) sees a change in any one field.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "piezotune/sim/batch.hpp"
#include "piezotune/sim/lanes.hpp"

namespace piezotune {
namespace {

// The number of members of an aggregate: the most initialisers T{...} takes.
struct AnyMember {
  template <class T>
  operator T&() const&& noexcept {  // NOLINT: named only in unevaluated contexts
    std::abort();
  }
};
template <class T, class... A>
concept BraceInitializable = requires {
  T{std::declval<A>()...};
};
template <class T, class... A>
constexpr std::size_t MemberCount() {
  if constexpr (BraceInitializable<T, A..., AnyMember>)
    return MemberCount<T, A..., AnyMember>();
  else
    return sizeof...(A);
}

template <class T>
std::size_t VisitedCount() {
  std::size_t n = 0;
  T value{};
  VisitFields([&](const char*, const auto&) { ++n; }, value);
  return n;
}

// A field added to a struct but not to its VisitFields fails here.
TEST(FieldsTest, EveryMemberIsListed) {
  EXPECT_EQ(VisitedCount<Scenario>(), MemberCount<Scenario>());
  EXPECT_EQ(VisitedCount<PlantParameters>(), MemberCount<PlantParameters>());
  EXPECT_EQ(VisitedCount<CreepElement>(), MemberCount<CreepElement>());
  EXPECT_EQ(VisitedCount<MeasurementModel>(), MemberCount<MeasurementModel>());
  EXPECT_EQ(VisitedCount<GainSet>(), MemberCount<GainSet>());
  EXPECT_EQ(VisitedCount<Variant>(), MemberCount<Variant>());
  EXPECT_EQ(VisitedCount<Signal>(), MemberCount<Signal>());
  // VoltageRange has constructors (not an aggregate): its two ends, by hand.
  EXPECT_EQ(VisitedCount<VoltageRange>(), 2u);
  EXPECT_EQ(sizeof(VoltageRange), 2 * sizeof(double));
}

// Changes leaf number `target` (depth first, in VisitFields order) of a struct; counts leaves.
struct ChangeLeaf {
  int target = -1;
  int index = 0;
  std::string name;
  std::string path;

  template <class T>
  void operator()(const char* field, T& value) {
    const std::string outer = path;
    path += std::string(path.empty() ? "" : ".") + field;
    Leaf(value);
    path = outer;
  }
  bool Hit() {
    if (index++ != target) return false;
    name = path;
    return true;
  }
  void Leaf(double& v) {
    if (Hit()) v = v == 1.5 ? 2.5 : 1.5;
  }
  template <class T>
  requires std::is_integral_v<T>
  void Leaf(T& v) {
    if (Hit()) v = static_cast<T>(v == 1 ? 2 : 1);
  }
  void Leaf(bool& v) {
    if (Hit()) v = !v;
  }
  template <class T>
  requires std::is_enum_v<T>
  void Leaf(T& v) {
    if (Hit()) v = static_cast<T>(static_cast<int>(v) ^ 1);
  }
  void Leaf(std::string& v) {
    if (Hit()) v += "x";
  }
  void Leaf(std::shared_ptr<const CubicSpline>& v) {
    if (Hit())
      v = v ? nullptr
            : std::make_shared<const CubicSpline>(std::vector{0.0, 1.0}, std::vector{0.0, 1.0});
  }
  template <class T>
  void Leaf(std::optional<T>& v) {
    if (Hit()) v = v ? std::nullopt : std::optional<T>(T{});
  }
  template <class T>
  void Leaf(std::vector<T>& v) {
    if (Hit()) v.push_back(T{});
  }
  template <HasFields T>
  void Leaf(T& v) {
    VisitFields(*this, v);
  }
};

Scenario Base() {
  Scenario s;
  s.reference = ParseSignal("sine:amplitude=50e-6,frequency=10", "reference");
  s.gains = {2e3, 9e5, 3e3, 3e3, 0.3};
  s.measurement = {50e-9, 20e-9, 0};
  return s;
}

bool PerLane(const std::string& path) {
  for (const char* field : kPerLaneScenarioFields)
    if (path == field || path.rfind(std::string(field) + ".", 0) == 0) return true;
  return false;
}

// A fingerprint that misses a field fails here: two scenarios that differ in that field only.
TEST(FieldsTest, FingerprintEqualityAndLaneGroupSeeEveryField) {
  const Scenario base = Base();
  ASSERT_TRUE(SameLaneGroup(base, base));
  int leaves = 0;
  for (int k = 0;; ++k) {
    Scenario changed = base;
    ChangeLeaf change;
    change.target = k;
    change.Leaf(changed);
    if (change.name.empty()) break;
    ++leaves;
    EXPECT_NE(ScenarioFingerprint(changed), ScenarioFingerprint(base)) << change.name;
    EXPECT_FALSE(FieldsEqual(changed, base)) << change.name;
    // A lane group shares every field but the per-lane ones (when both still run in lanes).
    if (Laneable(changed) && change.name.find("creep") == std::string::npos) {
      EXPECT_EQ(SameLaneGroup(changed, base), PerLane(change.name)) << change.name;
    }
  }
  // Every member is at least one leaf (a struct's members are leaves of their own).
  EXPECT_GE(leaves, static_cast<int>(MemberCount<Scenario>()));
}

}  // namespace
}  // namespace piezotune
