#pragma once
// One field list per struct. Each struct that is hashed, compared or gathered field by
// field has one VisitFields overload beside its definition, listing every field once:
//   VisitFields(f, p...) calls f("name", p.name...) for each field, in declaration order,
// over one or more objects of the struct at once (one: hashing and editing, two: equality).
// What is derived from the lists (FieldsEqual here, the MPI fingerprint of a batch, the
// lanes' grouping) then picks up a new field without another edit.

#include <optional>
#include <type_traits>
#include <vector>

namespace piezotune {

template <typename T>
concept HasFields = requires(const T& t) {
  VisitFields([](const char*, const auto&) {}, t);
};

template <typename T>
struct IsOptional : std::false_type {};
template <typename T>
struct IsOptional<std::optional<T>> : std::true_type {};
template <typename T>
struct IsVector : std::false_type {};
template <typename T, typename A>
struct IsVector<std::vector<T, A>> : std::true_type {};

// The fields' names, in list order (a JSON object's keys, where they are the names).
template <HasFields T>
std::vector<const char*> FieldNames() {
  std::vector<const char*> names;
  const T value{};
  VisitFields([&](const char* name, const auto&) { names.push_back(name); }, value);
  return names;
}

// Field-by-field equality through VisitFields (optionals and vectors element-wise, every
// other field by ==, so a shared pointer by identity).
template <typename T>
bool FieldsEqual(const T& a, const T& b) {
  if constexpr (HasFields<T>) {
    bool equal = true;
    VisitFields(
        [&](const char*, const auto& x, const auto& y) { equal = equal && FieldsEqual(x, y); }, a,
        b);
    return equal;
  } else if constexpr (IsOptional<T>::value) {
    return a.has_value() == b.has_value() && (!a || FieldsEqual(*a, *b));
  } else if constexpr (IsVector<T>::value) {
    if (a.size() != b.size()) return false;
    for (std::size_t i = 0; i < a.size(); ++i)
      if (!FieldsEqual(a[i], b[i])) return false;
    return true;
  } else {
    return a == b;
  }
}

}  // namespace piezotune
