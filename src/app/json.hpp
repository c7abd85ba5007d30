#pragma once

#include <nlohmann/json.hpp>

#include <cmath>

namespace evowalk {

// A number as JSON: null if it is not finite (JSON has no infinities or NaN).
inline nlohmann::ordered_json json_number(double v) {
  return std::isfinite(v) ? nlohmann::ordered_json(v) : nlohmann::ordered_json();
}

}  // namespace evowalk
