#include "terrain.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

#include "check.hpp"
#include "random.hpp"

namespace evowalk {
namespace {

// Ground behind the start, for walkers that go backward.
constexpr double kBehind = 5.0;

double smoothstep(double t) {
  t = std::clamp(t, 0.0, 1.0);
  return t * t * t * (t * (6 * t - 15) + 10);
}

// One octave of value noise: uniform values in [-1, 1] on a square lattice, blended smoothly.
class ValueNoise {
 public:
  ValueNoise(std::uint64_t seed, int octave, double spacing, double x0, double z0, double x1,
             double z1)
      : spacing_(spacing), x0_(x0), z0_(z0) {
    nx_ = static_cast<int>(std::ceil((x1 - x0) / spacing)) + 2;
    nz_ = static_cast<int>(std::ceil((z1 - z0) / spacing)) + 2;
    values_.resize(std::ptrdiff_t{nx_} * nz_);
    RandomStream random(seed, octave, 0, 0, Purpose::kTerrain);
    for (double& v : values_) v = random.uniform(-1.0, 1.0);
  }

  double at(double x, double z) const {
    const double u = (x - x0_) / spacing_;
    const double w = (z - z0_) / spacing_;
    const int i = std::clamp(static_cast<int>(std::floor(u)), 0, nx_ - 2);
    const int k = std::clamp(static_cast<int>(std::floor(w)), 0, nz_ - 2);
    const double fu = smoothstep(u - i);
    const double fw = smoothstep(w - k);
    const double a = value(i, k) + (value(i + 1, k) - value(i, k)) * fu;
    const double b = value(i, k + 1) + (value(i + 1, k + 1) - value(i, k + 1)) * fu;
    return a + (b - a) * fw;
  }

 private:
  double value(int i, int k) const { return values_[std::ptrdiff_t{k} * nx_ + i]; }

  double spacing_, x0_, z0_;
  int nx_ = 0, nz_ = 0;
  std::vector<double> values_;
};

void fill_grid(Terrain& t, const TerrainConfig& c, std::uint64_t seed) {
  t.cell = c.resolution;
  t.x0 = -kBehind;
  t.z0 = -c.width / 2;
  const double x1 = c.start + c.length;
  t.nx = static_cast<int>(std::ceil((x1 - t.x0) / t.cell)) + 1;
  t.nz = static_cast<int>(std::ceil(c.width / t.cell)) + 1;
  t.heights.assign(std::ptrdiff_t{t.nx} * t.nz, 0.0);

  std::vector<ValueNoise> octaves;
  double weights = 0;
  if (c.kind == TerrainKind::kRough) {
    for (int o = 0; o < c.octaves; ++o) {
      octaves.emplace_back(seed, o, c.wavelength / std::ldexp(1.0, o), t.x0, t.z0, x1 + t.cell,
                           t.z0 + c.width + t.cell);
      weights += std::ldexp(1.0, -o);
    }
  }
  const double rise = std::tan(c.angle * std::numbers::pi / 180.0);
  for (int k = 0; k < t.nz; ++k) {
    const double z = t.z0 + k * t.cell;
    for (int i = 0; i < t.nx; ++i) {
      const double x = t.x0 + i * t.cell;
      double h = 0;
      if (c.kind == TerrainKind::kRough) {
        double sum = 0;
        for (int o = 0; o < c.octaves; ++o) {
          sum += std::ldexp(1.0, -o) * octaves[o].at(x, z);
        }
        h = c.amplitude * smoothstep((x - c.start) / c.wavelength) * sum / weights;
      } else if (c.kind == TerrainKind::kSlope) {
        h = std::max(0.0, x - c.start) * rise;
      }
      t.heights[std::ptrdiff_t{k} * t.nx + i] = h;
    }
  }
  const auto [lo, hi] = std::minmax_element(t.heights.begin(), t.heights.end());
  t.min_height = *lo;
  t.max_height = *hi;
}

}  // namespace

const char* terrain_kind_name(TerrainKind kind) { return name_of(kTerrainKindNames, kind); }

std::optional<TerrainKind> parse_terrain_kind(std::string_view name) {
  return parse_name(kTerrainKindNames, name);
}

double Terrain::grid_height(double x, double z) const {
  if (!has_grid()) return 0;
  const double u = (x - x0) / cell;
  const double w = (z - z0) / cell;
  if (u < 0 || w < 0 || u > nx - 1 || w > nz - 1) return 0;
  const int i = std::min(static_cast<int>(u), nx - 2);
  const int k = std::min(static_cast<int>(w), nz - 2);
  auto at = [&](int a, int b) { return heights[std::ptrdiff_t{b} * nx + a]; };
  const double fu = u - i;
  const double fw = w - k;
  const double a = at(i, k) + (at(i + 1, k) - at(i, k)) * fu;
  const double b = at(i, k + 1) + (at(i + 1, k + 1) - at(i, k + 1)) * fu;
  return a + (b - a) * fw;
}

Terrain make_terrain(const TerrainConfig& c, std::uint64_t seed) {
  Terrain t;
  t.collision = c.collision;
  if (c.kind == TerrainKind::kRough || c.kind == TerrainKind::kSlope) fill_grid(t, c, seed);
  if (c.kind == TerrainKind::kSteps) {
    EVOWALK_CHECK(c.step_spacing > 0);
    for (double x = c.start; x + c.step_depth <= c.start + c.length; x += c.step_spacing) {
      t.boxes.push_back({{x + c.step_depth / 2, c.step_height / 2, 0},
                         {c.step_depth / 2, c.step_height / 2, c.width / 2}});
    }
  }
  RandomStream random(seed, 0, 0, 0, Purpose::kObstacles);
  const double half = c.obstacle_size / 2;
  for (int n = 0; n < c.obstacles; ++n) {
    const double x = random.uniform(c.start + half, c.start + c.length - half);
    const double z = random.uniform(-c.width / 2 + half, c.width / 2 - half);
    // Resting on the lowest ground under it, so no gap opens beneath it on rough ground.
    double base = t.grid_height(x, z);
    for (double dx : {-half, half}) {
      for (double dz : {-half, half}) base = std::min(base, t.grid_height(x + dx, z + dz));
    }
    t.boxes.push_back({{x, base + c.obstacle_height / 2, z}, {half, c.obstacle_height / 2, half}});
  }
  return t;
}

}  // namespace evowalk
