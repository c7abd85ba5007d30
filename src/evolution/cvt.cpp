#include "cvt.hpp"

#include <algorithm>
#include <limits>
#include <numeric>

#include "check.hpp"
#include "random.hpp"

namespace evowalk {

std::vector<double> cvt_centres(int cells, std::span<const double> lower,
                                std::span<const double> upper, int samples, int iterations,
                                std::uint64_t seed) {
  const auto d = std::ssize(lower);
  EVOWALK_CHECK(d > 0 && std::ssize(upper) == d && cells >= 1 && samples >= cells);
  std::vector<double> points(static_cast<std::size_t>(samples * d));
  for (int s = 0; s < samples; ++s) {
    RandomStream stream(seed, 0, 0, static_cast<std::uint64_t>(s), Purpose::kCentroids);
    for (std::ptrdiff_t k = 0; k < d; ++k) points[s * d + k] = stream.uniform(lower[k], upper[k]);
  }
  std::vector<double> centres(points.begin(), points.begin() + cells * d);
  std::vector<int> cell_of(static_cast<std::size_t>(samples), -1);
  std::vector<double> sums(centres.size());
  std::vector<int> counts(static_cast<std::size_t>(cells));
  for (int iteration = 0; iteration < iterations; ++iteration) {
    const NearestCentre nearest(centres, static_cast<int>(d));
    bool moved = false;
    for (int s = 0; s < samples; ++s) {
      const int c = nearest(points.data() + s * d);
      moved = moved || c != cell_of[static_cast<std::size_t>(s)];
      cell_of[static_cast<std::size_t>(s)] = c;
    }
    if (!moved) break;
    std::fill(sums.begin(), sums.end(), 0.0);
    std::fill(counts.begin(), counts.end(), 0);
    for (int s = 0; s < samples; ++s) {
      const int c = cell_of[static_cast<std::size_t>(s)];
      ++counts[static_cast<std::size_t>(c)];
      for (std::ptrdiff_t k = 0; k < d; ++k) sums[c * d + k] += points[s * d + k];
    }
    // A centre no point is nearest to stays where it is.
    for (int c = 0; c < cells; ++c) {
      const int n = counts[static_cast<std::size_t>(c)];
      for (std::ptrdiff_t k = 0; n > 0 && k < d; ++k) centres[c * d + k] = sums[c * d + k] / n;
    }
  }
  return centres;
}

NearestCentre::NearestCentre(std::span<const double> centres, int dimensions)
    : centres_(centres), dimensions_(dimensions) {
  EVOWALK_CHECK(dimensions > 0 && std::ssize(centres) % dimensions == 0 && !centres.empty());
  std::vector<int> order(centres.size() / static_cast<std::size_t>(dimensions));
  std::iota(order.begin(), order.end(), 0);
  nodes_.reserve(order.size());
  root_ = build(order, 0, order.size(), 0);
}

// A balanced tree over order[first, last): the median along the axis of widest spread, with the
// centres at or below it on one side and those at or above on the other.
int NearestCentre::build(std::vector<int>& order, std::size_t first, std::size_t last, int depth) {
  if (first == last) return -1;
  int axis = depth % dimensions_;
  double widest = -1;
  for (int k = 0; k < dimensions_; ++k) {
    double low = std::numeric_limits<double>::infinity(), high = -low;
    for (std::size_t j = first; j < last; ++j) {
      const double v = centres_[static_cast<std::size_t>(order[j] * dimensions_ + k)];
      low = std::min(low, v);
      high = std::max(high, v);
    }
    if (high - low > widest) widest = high - low, axis = k;
  }
  const std::size_t mid = first + (last - first) / 2;
  const auto value = [&](int c) {
    return centres_[static_cast<std::size_t>(c * dimensions_ + axis)];
  };
  std::nth_element(order.begin() + static_cast<std::ptrdiff_t>(first),
                   order.begin() + static_cast<std::ptrdiff_t>(mid),
                   order.begin() + static_cast<std::ptrdiff_t>(last), [&](int a, int b) {
                     return value(a) < value(b) || (value(a) == value(b) && a < b);
                   });
  const auto node = static_cast<int>(nodes_.size());
  nodes_.push_back({order[mid], axis});
  const int below = build(order, first, mid, depth + 1);
  const int above = build(order, mid + 1, last, depth + 1);
  nodes_[static_cast<std::size_t>(node)].below = below;
  nodes_[static_cast<std::size_t>(node)].above = above;
  return node;
}

double NearestCentre::distance(int centre, const double* point) const {
  const double* c = centres_.data() + static_cast<std::ptrdiff_t>(centre) * dimensions_;
  double sum = 0;
  for (int k = 0; k < dimensions_; ++k) {
    const double d = point[k] - c[k];
    sum += d * d;
  }
  return sum;
}

// Rounding is monotone, so no centre across the split plane is nearer than the plane itself:
// skipping that side when the plane is farther than the best so far loses nothing, and
// searching it when the plane is as far finds a tie of lower index.
void NearestCentre::search(int node, const double* point, int& best, double& best_distance) const {
  const Node& n = nodes_[static_cast<std::size_t>(node)];
  const double d = distance(n.centre, point);
  if (d < best_distance || (d == best_distance && n.centre < best)) {
    best = n.centre;
    best_distance = d;
  }
  const double gap =
      point[n.axis] - centres_[static_cast<std::size_t>(n.centre * dimensions_ + n.axis)];
  const int near = gap <= 0 ? n.below : n.above, far = gap <= 0 ? n.above : n.below;
  if (near >= 0) search(near, point, best, best_distance);
  if (far >= 0 && gap * gap <= best_distance) search(far, point, best, best_distance);
}

int NearestCentre::operator()(const double* point) const {
  int best = -1;
  double best_distance = std::numeric_limits<double>::infinity();
  search(root_, point, best, best_distance);
  return best;
}

}  // namespace evowalk
