#include "overrides.hpp"

#include <optional>

#include "error.hpp"
#include "text.hpp"
#include "toml_reader.hpp"

// --set: one assignment on the command line, merged into the parsed job before it is read.
namespace evowalk {
namespace {

// The first '=' of an assignment that is not inside a quoted key part.
std::size_t assignment_equals(std::string_view assignment) {
  char quote = 0;
  for (std::size_t i = 0; i < assignment.size(); ++i) {
    const char c = assignment[i];
    if (quote != 0) {
      if (c == quote) quote = 0;
    } else if (c == '"' || c == '\'') {
      quote = c;
    } else if (c == '=') {
      return i;
    }
  }
  return std::string_view::npos;
}

// Puts the one key path of `from` (a.b.c = value, as parsed) into `into`, replacing what is
// there. Tables the job does not have come over whole, with their place in the assignment.
void merge_assignment(toml::table& into, toml::table&& from, const std::string& prefix,
                      const std::string& source) {
  for (auto&& [part, node] : from) {
    const std::string key = cat(prefix, prefix.empty() ? "" : ".", part.str());
    const auto existing = into.find(part.str());
    toml::table* inner = node.as_table();
    if (existing != into.end() && inner != nullptr && !inner->is_inline()) {
      if (!existing->second.is_table()) {
        throw InputError(cat(source, ": '", printable(key), "' is not a table"));
      }
      merge_assignment(*existing->second.as_table(), std::move(*inner), key, source);
    } else {
      into.insert_or_assign(part, std::move(node));
    }
  }
}

}  // namespace

void apply_override(toml::table& root, const std::string& assignment, std::string_view origin) {
  const std::string source = cat(origin, " ", printable(assignment));
  const std::size_t eq = assignment_equals(assignment);
  if (eq == std::string::npos || assignment.find_first_not_of(" \t") == eq) {
    throw InputError(cat(source,
                         ": expected KEY=VALUE with a dotted key, such as "
                         "ga.mutation_rate=0.1"));
  }
  const std::string key = assignment.substr(0, eq);
  const std::string value = assignment.substr(eq + 1);
  check_shape(assignment, source);
  auto parse = [&](const std::string& text) -> std::optional<toml::table> {
    try {
      return toml::parse(text, source);
    } catch (const toml::parse_error&) {
      return std::nullopt;
    }
  };
  std::optional<toml::table> parsed = parse(cat(key, " = ", value));
  if (!parsed) parsed = parse(cat(key, " = ", toml_string(value)));
  if (!parsed) {
    if (!parse(cat(key, " = 0"))) {
      throw InputError(cat(source, ": '", printable(key),
                           "' is not a key: dotted parts of letters, digits, _ and -, each "
                           "possibly quoted, such as ga.mutation_rate"));
    }
    throw InputError(cat(source, ": the value is neither TOML nor a plain string"));
  }
  merge_assignment(root, std::move(*parsed), "", source);
}

}  // namespace evowalk
