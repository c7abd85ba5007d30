#pragma once

#include <algorithm>
#include <bit>
#include <cstdint>
#include <span>

namespace evowalk {

// Whether two doubles are the same bits: a NaN equals the same NaN, and 0.0 differs from -0.0.
inline bool same_bits(double a, double b) {
  return std::bit_cast<std::uint64_t>(a) == std::bit_cast<std::uint64_t>(b);
}

// Whether two arrays of doubles have the same length and the same bits, element by element.
inline bool same_bits(std::span<const double> a, std::span<const double> b) {
  return std::equal(a.begin(), a.end(), b.begin(), b.end(),
                    [](double x, double y) { return same_bits(x, y); });
}

}  // namespace evowalk
