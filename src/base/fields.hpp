#pragma once

#include <array>
#include <cstddef>
#include <string_view>
#include <vector>

#include "names.hpp"

// Field tables: how a settings struct names its keys in job files. Each settings struct of a
// job has, beside it in its own header, a function
//
//   void fields(const Config& c, auto&& visit);
//
// that calls visit(key, member, spec...) once per key, in the order the key is read and
// resolved: the spec is the range lo, hi of a number, an integer or each number of an array;
// the choices of an enum; or nothing, for a boolean, a string or an array read by hand. A range
// may depend on the keys before it in `c`, the table as read so far. The job reader, the
// resolved job and the job comparison all walk these tables (src/io/), so a key is written down
// once. Nothing here knows TOML.
namespace evowalk {

// Keys added after the first logs were written are resolved only where one of them differs
// from its default, or where every key is asked for, so that old jobs keep their bits.
inline constexpr bool kAddedLater = true;

// A key of a table; a name alone is a key there from the first logs on.
struct Key {
  Key(const char* key_name, bool later = false) : name(key_name), added_later(later) {}
  const char* name;
  bool added_later;
};

// An enum value and its name in job files.
template <typename E>
struct Choice {
  E value;
  std::string_view name;
};
// The values an enum key may take, in the order error messages list them.
template <typename E>
using Choices = std::vector<Choice<E>>;

// The choices of an enum from its table of names (names.hpp), in table order.
template <typename E, std::size_t N>
Choices<E> choices(const std::array<Named<E>, N>& names) {
  Choices<E> out;
  for (const Named<E>& entry : names) out.push_back({entry.value, entry.name});
  return out;
}

// A settings struct without keys (an algorithm that reads only the island-level settings).
struct NoConfig {
  bool operator==(const NoConfig&) const = default;
};
inline void fields(const NoConfig&, auto&&) {}

}  // namespace evowalk
