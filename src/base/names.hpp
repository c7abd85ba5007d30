#pragma once

#include <array>
#include <cstddef>
#include <iterator>
#include <optional>
#include <string_view>
#include <type_traits>
#include <utility>
#include <vector>

// Names of enum values, as job files, logs and messages spell them. Each enum has one table of
// {value, name} entries next to it; its name, parse and list functions are these helpers over
// that table. Any range of entries with `value` and `name` members is a table (a registry that
// also holds a factory, say).
namespace evowalk {

template <typename E>
struct Named {
  E value;
  const char* name;
};

// The enum a table names.
template <typename Table>
using NamedEnum = std::remove_cvref_t<decltype(std::begin(std::declval<const Table&>())->value)>;

// The name of `value`; "unknown" for a value the table lacks (only a cast makes one).
template <typename Table>
constexpr const char* name_of(const Table& table, NamedEnum<Table> value) {
  for (const auto& entry : table) {
    if (entry.value == value) return entry.name;
  }
  return "unknown";
}

// The value called `text`, or nullopt.
template <typename Table>
constexpr std::optional<NamedEnum<Table>> parse_name(const Table& table, std::string_view text) {
  for (const auto& entry : table) {
    if (text == entry.name) return entry.value;
  }
  return std::nullopt;
}

// Every name, in table order (for the choices of a job-file key).
template <typename Table>
std::vector<std::string_view> names_of(const Table& table) {
  std::vector<std::string_view> names;
  for (const auto& entry : table) names.emplace_back(entry.name);
  return names;
}

// Every value, in table order.
template <typename E, std::size_t N>
constexpr std::array<E, N> values_of(const std::array<Named<E>, N>& table) {
  std::array<E, N> values{};
  for (std::size_t k = 0; k < N; ++k) values[k] = table[k].value;
  return values;
}

// The {value, name} of every entry of a table whose entries hold more (a registry): the enum's
// name table, for whatever takes one.
template <typename Entry, std::size_t N>
constexpr std::array<Named<std::remove_cvref_t<decltype(Entry::value)>>, N> named_entries(
    const std::array<Entry, N>& table) {
  std::array<Named<std::remove_cvref_t<decltype(Entry::value)>>, N> names{};
  for (std::size_t k = 0; k < N; ++k) names[k] = {table[k].value, table[k].name};
  return names;
}

// True if entry k names the value k, for every k: what a table must be when a log stores the
// values as numbers and lists the names by number.
template <typename Table>
constexpr bool in_value_order(const Table& table) {
  std::size_t k = 0;
  for (const auto& entry : table) {
    if (static_cast<std::size_t>(entry.value) != k++) return false;
  }
  return true;
}

}  // namespace evowalk
