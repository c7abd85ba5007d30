#pragma once

#include <toml++/toml.h>
#include <string>
#include <string_view>

namespace evowalk {

// Applies "dotted.key=value" to the parsed document. The assignment is read as the TOML line
// `dotted.key = value`, so keys may be quoted ("sweep.\"ga.population\"=[10, 20]") and numbers,
// booleans, arrays and strings keep their type; a value that is not TOML is taken as a string.
// `origin` names where the assignment comes from in error messages ("--set" or a sweep point).
void apply_override(toml::table& root, const std::string& assignment,
                    std::string_view origin = "--set");

}  // namespace evowalk
