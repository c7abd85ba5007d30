#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <string_view>
#include <vector>

#include "names.hpp"

namespace evowalk {

enum class TerrainKind : std::int8_t { kFlat = 0, kRough = 1, kSlope = 2, kSteps = 3 };

inline constexpr std::array<Named<TerrainKind>, 4> kTerrainKindNames = {{
    {TerrainKind::kFlat, "flat"},
    {TerrainKind::kRough, "rough"},
    {TerrainKind::kSlope, "slope"},
    {TerrainKind::kSteps, "steps"},
}};
// "flat", "rough", "slope" or "steps".
const char* terrain_kind_name(TerrainKind kind);
// The kind called `name`, or nullopt.
std::optional<TerrainKind> parse_terrain_kind(std::string_view name);

// How the walker's segments collide with a height grid: by Bullet's heightfield, a convex-triangle
// test against each triangle under a segment's bounds (the first choice, and the default), or by
// evowalk's own contacts of each corner and end with the triangle under it (ground_contact.hpp).
enum class TerrainCollision : std::int8_t { kTriangles = 0, kVertices = 1 };

inline constexpr std::array<Named<TerrainCollision>, 2> kTerrainCollisionNames = {{
    {TerrainCollision::kTriangles, "triangles"},
    {TerrainCollision::kVertices, "vertices"},
}};

// The `[terrain]` table. Lengths in m, angles in degrees. The walker starts at x = 0 facing +x
// on flat ground; every kind leaves the ground flat (y = 0) for x < start, then:
// - rough: smooth value noise of `octaves` octaves, the first of `wavelength` and peak height
//   `amplitude`, each further octave of half the wavelength and half the height, faded in over
//   one wavelength;
// - slope: a plane rising at `angle` (negative: falling);
// - steps: slabs `step_height` high and `step_depth` long across the whole width, one every
//   `step_spacing`, the first at x = start.
// Any kind may scatter `obstacles` boxes (`obstacle_size` square, `obstacle_height` high) over
// x in [start, length], z in [-width / 2, width / 2]. `collision` says how a grid (rough and
// sloped ground) meets the walker.
struct TerrainConfig {
  TerrainKind kind = TerrainKind::kFlat;
  double length = 60.0;      // along +x from the start
  double width = 8.0;        // along z, centred on the start
  double start = 1.5;        // flat ground ahead of the start
  double resolution = 0.25;  // grid spacing of rough and sloped ground
  double amplitude = 0.05;
  double wavelength = 2.0;
  int octaves = 2;
  double angle = 5.0;
  double step_height = 0.05;
  double step_depth = 0.5;
  double step_spacing = 1.5;
  int obstacles = 0;
  double obstacle_size = 0.2;
  double obstacle_height = 0.05;
  TerrainCollision collision = TerrainCollision::kTriangles;

  // Whether the ground is the plane y = 0 and nothing else (the default).
  bool plain() const { return kind == TerrainKind::kFlat && obstacles == 0; }
};

// A static box of the terrain (a step or an obstacle), axis-aligned.
struct TerrainBox {
  std::array<double, 3> centre;
  std::array<double, 3> half;  // half extents along x, y, z
};

// The ground of one scenario: a height grid (empty for plane ground at y = 0) and boxes on it.
// A pure function of its config and seed, shared read-only by every world built on it.
struct Terrain {
  int nx = 0;  // grid points along x
  int nz = 0;  // grid points along z
  double cell = 0;
  double x0 = 0, z0 = 0;        // position of grid point (0, 0)
  std::vector<double> heights;  // nz rows of nx points: heights[iz * nx + ix]
  double min_height = 0, max_height = 0;
  std::vector<TerrainBox> boxes;
  TerrainCollision collision = TerrainCollision::kTriangles;  // of the grid with the walker

  bool has_grid() const { return !heights.empty(); }
  // Ground height at (x, z) of the grid, bilinear between grid points (0 off the grid or without
  // one), boxes not included.
  double grid_height(double x, double z) const;
};

// Builds the terrain of `config` for one terrain seed.
Terrain make_terrain(const TerrainConfig& config, std::uint64_t seed);

}  // namespace evowalk
