#include "ground_contact.hpp"

#include <BulletCollision/BroadphaseCollision/btCollisionAlgorithm.h>
#include <BulletCollision/CollisionDispatch/btCollisionCreateFunc.h>
#include <BulletCollision/CollisionDispatch/btCollisionDispatcher.h>
#include <BulletCollision/CollisionDispatch/btCollisionObjectWrapper.h>
#include <BulletCollision/CollisionDispatch/btManifoldResult.h>
#include <BulletCollision/CollisionShapes/btBoxShape.h>
#include <BulletCollision/CollisionShapes/btCapsuleShape.h>
#include <BulletCollision/NarrowPhaseCollision/btPersistentManifold.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <new>
#include <utility>

#include "check.hpp"
#include "terrain.hpp"

namespace evowalk {
namespace {

// The plane of the grid's triangle under (x, z): its height there and its unit normal (up);
// false off the grid.
bool surface_under(const Terrain& t, double x, double z, double& height, btVector3& normal) {
  const double u = (x - t.x0) / t.cell;
  const double w = (z - t.z0) / t.cell;
  if (!(u >= 0 && w >= 0 && u <= t.nx - 1 && w <= t.nz - 1)) return false;
  const int i = std::min(static_cast<int>(u), t.nx - 2);
  const int k = std::min(static_cast<int>(w), t.nz - 2);
  const auto at = [&](int a, int b) { return t.heights[std::ptrdiff_t{b} * t.nx + a]; };
  const double fu = u - i, fw = w - k;
  const double h00 = at(i, k), h10 = at(i + 1, k), h01 = at(i, k + 1), h11 = at(i + 1, k + 1);
  double along_x = 0, along_z = 0;  // rises over one cell
  if (fu + fw <= 1) {
    height = h00 + fu * (h10 - h00) + fw * (h01 - h00);
    along_x = h10 - h00;
    along_z = h01 - h00;
  } else {
    height = h11 + (1 - fu) * (h01 - h11) + (1 - fw) * (h10 - h11);
    along_x = h11 - h01;
    along_z = h11 - h10;
  }
  normal = btVector3(-along_x / t.cell, 1, -along_z / t.cell).normalized();
  return true;
}

// Contacts of one box or capsule (A) with the grid (B), in a manifold of its own as Bullet's
// convex-plane algorithm keeps one.
class GridContactAlgorithm final : public btCollisionAlgorithm {
 public:
  GridContactAlgorithm(const btCollisionAlgorithmConstructionInfo& ci,
                       const btCollisionObjectWrapper* body0, const btCollisionObjectWrapper* body1,
                       bool swapped, const Terrain& terrain)
      : btCollisionAlgorithm(ci), swapped_(swapped), terrain_(terrain) {
    const btCollisionObject* shape = (swapped ? body1 : body0)->getCollisionObject();
    const btCollisionObject* ground = (swapped ? body0 : body1)->getCollisionObject();
    if (m_dispatcher->needsCollision(shape, ground)) {
      manifold_ = m_dispatcher->getNewManifold(shape, ground);
    }
  }
  ~GridContactAlgorithm() override {
    if (manifold_ != nullptr) m_dispatcher->releaseManifold(manifold_);
  }

  void processCollision(const btCollisionObjectWrapper* body0,
                        const btCollisionObjectWrapper* body1, const btDispatcherInfo&,
                        btManifoldResult* out) override {
    if (manifold_ == nullptr) return;
    const btCollisionObjectWrapper* convex = swapped_ ? body1 : body0;
    out->setPersistentManifold(manifold_);
    threshold_ = manifold_->getContactBreakingThreshold() + out->m_closestPointDistanceThreshold;
    const btTransform& pose = convex->getWorldTransform();
    const btCollisionShape* shape = convex->getCollisionShape();
    btVector3 low, high;
    shape->getAabb(pose, low, high);
    ceiling_ = highest_under(low, high) + threshold_;
    if (low.y() > ceiling_) {
      // Clear of the ground: no new contacts; the refresh below drops the old ones.
    } else if (shape->getShapeType() == BOX_SHAPE_PROXYTYPE) {
      // Bullet's box is its inner box grown by the margin: flat faces, edges and corners
      // rounded to the margin's radius. So are these contacts.
      const auto* box = static_cast<const btBoxShape*>(shape);
      const btVector3 inner = box->getHalfExtentsWithoutMargin();
      const double margin = box->getMargin();
      std::array<btVector3, 8> corners;
      for (int c = 0; c < 8; ++c) {
        corners[c] = pose(btVector3((c & 1) != 0 ? inner.x() : -inner.x(),
                                    (c & 2) != 0 ? inner.y() : -inner.y(),
                                    (c & 4) != 0 ? inner.z() : -inner.z()));
        sphere_contact(corners[c], margin, out);
      }
      grid_points_in_box(pose, box->getHalfExtentsWithMargin(), low, high, out);
      // The twelve edges join the corners that differ in one of the three bits.
      for (int c = 0; c < 8; ++c) {
        for (const int bit : {1, 2, 4}) {
          if ((c & bit) == 0) edge_across_grid_edges(corners[c], corners[c | bit], margin, out);
        }
      }
    } else {
      EVOWALK_CHECK(shape->getShapeType() == CAPSULE_SHAPE_PROXYTYPE);
      const auto* capsule = static_cast<const btCapsuleShape*>(shape);
      btVector3 axis(0, 0, 0);
      axis[capsule->getUpAxis()] = capsule->getHalfHeight();
      const double radius = capsule->getRadius();  // its margin: the whole radius
      sphere_contact(pose(axis), radius, out);
      sphere_contact(pose(-axis), radius, out);
    }
    if (manifold_->getNumContacts() > 0) out->refreshContactPoints();
  }

  btScalar calculateTimeOfImpact(btCollisionObject*, btCollisionObject*, const btDispatcherInfo&,
                                 btManifoldResult*) override {
    return 1;
  }

  void getAllContactManifolds(btManifoldArray& manifolds) override {
    if (manifold_ != nullptr) manifolds.push_back(manifold_);
  }

 private:
  // The highest grid point of the cells under the bounds from `low` to `high`.
  double highest_under(const btVector3& low, const btVector3& high) const {
    const Terrain& t = terrain_;
    if (low.y() > t.max_height + threshold_) return t.max_height;
    const auto cell_of = [&](double v, double origin, int n) {
      return std::clamp(static_cast<int>(std::floor((v - origin) / t.cell)), 0, n - 1);
    };
    const int i0 = cell_of(low.x(), t.x0, t.nx), i1 = cell_of(high.x(), t.x0, t.nx - 1) + 1;
    const int k0 = cell_of(low.z(), t.z0, t.nz), k1 = cell_of(high.z(), t.z0, t.nz - 1) + 1;
    double highest = -INFINITY;
    for (int k = k0; k <= k1; ++k) {
      for (int i = i0; i <= i1; ++i)
        highest = std::max(highest, t.heights[std::ptrdiff_t{k} * t.nx + i]);
    }
    return highest;
  }

  // A sphere of `radius` at `centre` (a point: radius 0) against the plane under its centre.
  void sphere_contact(const btVector3& centre, double radius, btManifoldResult* out) const {
    if (centre.y() - radius > ceiling_) return;
    double height = 0;
    btVector3 normal;
    if (!surface_under(terrain_, centre.x(), centre.z(), height, normal)) return;
    const double to_plane = (centre.y() - height) * normal.y();
    const double distance = to_plane - radius;
    if (distance < threshold_) out->addContactPoint(normal, centre - normal * to_plane, distance);
  }

  // Each grid point under the box's bounds (`low`, `high`) that lies inside the box: a contact
  // pushing the box off it through the face nearest to it.
  void grid_points_in_box(const btTransform& pose, const btVector3& half, const btVector3& low,
                          const btVector3& high, btManifoldResult* out) const {
    const Terrain& t = terrain_;
    const int i0 = std::max(0, static_cast<int>(std::ceil((low.x() - t.x0) / t.cell)));
    const int i1 = std::min(t.nx - 1, static_cast<int>(std::floor((high.x() - t.x0) / t.cell)));
    const int k0 = std::max(0, static_cast<int>(std::ceil((low.z() - t.z0) / t.cell)));
    const int k1 = std::min(t.nz - 1, static_cast<int>(std::floor((high.z() - t.z0) / t.cell)));
    for (int k = k0; k <= k1; ++k) {
      for (int i = i0; i <= i1; ++i) {
        const btVector3 point(t.x0 + i * t.cell, t.heights[std::ptrdiff_t{k} * t.nx + i],
                              t.z0 + k * t.cell);
        if (point.y() < low.y() || point.y() > high.y()) continue;
        const btVector3 local = pose.invXform(point);
        int face = 0;
        double depth = half[0] - std::abs(local[0]);
        for (int a = 1; a < 3; ++a) {
          const double d = half[a] - std::abs(local[a]);
          if (d < depth) depth = d, face = a;
        }
        if (depth <= 0) continue;
        const btVector3 outward = pose.getBasis().getColumn(face) * (local[face] < 0 ? -1.0 : 1.0);
        out->addContactPoint(-outward, point, -depth);
      }
    }
  }

  // Where the box edge from `p0` to `p1` (rounded to `radius`) crosses an edge of the grid's
  // triangles, seen from above: along a box edge, the ground's height above it changes slope only
  // there, so these points and the corners hold its deepest point. A box edge resting across a
  // ridge touches it only there.
  void edge_across_grid_edges(const btVector3& p0, const btVector3& p1, double radius,
                              btManifoldResult* out) const {
    if (std::min(p0.y(), p1.y()) - radius > ceiling_) return;
    const Terrain& t = terrain_;
    const auto at = [&](int a, int b) { return t.heights[std::ptrdiff_t{b} * t.nx + a]; };
    // Grid coordinates of the ends: u along x, w along z, in cells.
    const double u0 = (p0.x() - t.x0) / t.cell, u1 = (p1.x() - t.x0) / t.cell;
    const double w0 = (p0.z() - t.z0) / t.cell, w1 = (p1.z() - t.z0) / t.cell;
    // The three families of grid edges: u = n (along z), w = n (along x), and the cells'
    // diagonals u + w = n, from (i, k + 1) to (i + 1, k).
    for (int family = 0; family < 3; ++family) {
      const double v0 = family == 0 ? u0 : family == 1 ? w0 : u0 + w0;
      const double v1 = family == 0 ? u1 : family == 1 ? w1 : u1 + w1;
      if (v0 == v1) continue;
      const double first = std::ceil(std::min(v0, v1)), last = std::floor(std::max(v0, v1));
      for (double n = first; n <= last; ++n) {
        const double s = (n - v0) / (v1 - v0);
        const double u = u0 + s * (u1 - u0), w = w0 + s * (w1 - w0);
        if (!(u >= 0 && w >= 0 && u <= t.nx - 1 && w <= t.nz - 1)) continue;
        const int line = static_cast<int>(n);
        const int i = std::min(static_cast<int>(u), t.nx - 2);
        const int k = std::min(static_cast<int>(w), t.nz - 2);
        // The grid edge crossed: its start's height, its rise over its run, and its direction.
        double start = 0, rise = 0, run = 0;
        btVector3 along;
        if (family == 0) {
          start = at(line, k), rise = at(line, k + 1) - start, run = w - k;
          along = btVector3(0, rise, t.cell);
        } else if (family == 1) {
          start = at(i, line), rise = at(i + 1, line) - start, run = u - i;
          along = btVector3(t.cell, rise, 0);
        } else {
          const int col = std::min(i, line - 1), row = line - 1 - col;
          if (row < 0 || row > t.nz - 2) continue;
          start = at(col, row + 1), rise = at(col + 1, row) - start, run = u - col;
          along = btVector3(t.cell, rise, -t.cell);
        }
        const btVector3 point = p0 + s * (p1 - p0);
        const double above = point.y() - (start + run * rise);
        // Normals are kept within 60 degrees of the vertical (below), so this one is clear.
        if (above * 0.5 - radius >= threshold_) continue;
        btVector3 normal = (p1 - p0).cross(along);
        const double length = normal.length();
        // Parallel edges meet along a segment whose ends are corners or grid points.
        if (length < 1e-9 * t.cell * (p1 - p0).length()) continue;
        normal /= length;
        if (normal.y() < 0) normal = -normal;
        // A steep box edge meets the ground first with its lower corner; a normal near the
        // horizontal would only shove it sideways.
        if (normal.y() < 0.5) continue;
        const double to_ground = above * normal.y();
        if (to_ground - radius < threshold_)
          out->addContactPoint(normal, point - normal * to_ground, to_ground - radius);
      }
    }
  }

  bool swapped_;
  const Terrain& terrain_;
  btPersistentManifold* manifold_ = nullptr;
  double threshold_ = 0;  // contacts up to this far apart are kept
  double ceiling_ = 0;    // the threshold above the highest grid point under the shape
};

struct CreateGridContacts final : btCollisionAlgorithmCreateFunc {
  CreateGridContacts(const Terrain& t, bool swapped) : terrain(t) { m_swapped = swapped; }

  btCollisionAlgorithm* CreateCollisionAlgorithm(btCollisionAlgorithmConstructionInfo& ci,
                                                 const btCollisionObjectWrapper* body0,
                                                 const btCollisionObjectWrapper* body1) override {
    void* memory = ci.m_dispatcher1->allocateCollisionAlgorithm(sizeof(GridContactAlgorithm));
    return new (memory) GridContactAlgorithm(ci, body0, body1, m_swapped, terrain);
  }

  const Terrain& terrain;
};

}  // namespace

GridShape grid_shape(const Terrain& t) {
  EVOWALK_CHECK(t.has_grid());
  // Bullet centres the grid on its bounding box: the shape's origin sits at the middle of the
  // grid and halfway between its lowest and highest point. A flat grid gets some thickness.
  const double lo = t.min_height - 0.01;
  const double hi = t.max_height + 0.01;
  auto shape =
      std::make_unique<btHeightfieldTerrainShape>(t.nx, t.nz, t.heights.data(), lo, hi, 1, false);
  shape->setLocalScaling(btVector3(t.cell, 1, t.cell));
  return {std::move(shape),
          btVector3(t.x0 + (t.nx - 1) * t.cell / 2, (lo + hi) / 2, t.z0 + (t.nz - 1) * t.cell / 2)};
}

struct GridContacts::Functions {
  CreateGridContacts shape_first, grid_first;
};

GridContacts::GridContacts(const Terrain& terrain)
    : functions_(new Functions{{terrain, false}, {terrain, true}}) {
  EVOWALK_CHECK(terrain.has_grid());
}

GridContacts::~GridContacts() = default;

void GridContacts::use_in(btCollisionDispatcher& dispatcher) {
  for (const int shape : {BOX_SHAPE_PROXYTYPE, CAPSULE_SHAPE_PROXYTYPE}) {
    dispatcher.registerCollisionCreateFunc(shape, TERRAIN_SHAPE_PROXYTYPE,
                                           &functions_->shape_first);
    dispatcher.registerCollisionCreateFunc(TERRAIN_SHAPE_PROXYTYPE, shape, &functions_->grid_first);
  }
}

}  // namespace evowalk
