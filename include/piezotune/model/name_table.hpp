#pragma once
// Name tables of the choices spelled in JSON files and on the command line: one
// constexpr array of {name, value} pairs per enum, listed in the order that error
// messages name them. Internal to the library (namespace detail).

#include <cstddef>
#include <optional>
#include <string>
#include <string_view>
#include <utility>

namespace piezotune::detail {

template <typename E, std::size_t N>
using NameTable = std::pair<const char*, E>[N];

template <typename E, std::size_t N>
std::string NameOf(E value, const NameTable<E, N>& table) {
  for (const auto& [name, v] : table)
    if (v == value) return name;
  return "?";
}

template <typename E, std::size_t N>
std::optional<E> FindByName(std::string_view text, const NameTable<E, N>& table) {
  for (const auto& [name, value] : table)
    if (text == name) return value;
  return std::nullopt;
}

// "a, b, c": for "'x' is not one of: a, b, c".
template <typename E, std::size_t N>
std::string NameList(const NameTable<E, N>& table) {
  std::string list;
  for (const auto& entry : table) list += (list.empty() ? "" : ", ") + std::string(entry.first);
  return list;
}

}  // namespace piezotune::detail
