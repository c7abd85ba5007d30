#pragma once

#include <BulletCollision/CollisionShapes/btHeightfieldTerrainShape.h>
#include <LinearMath/btVector3.h>

#include <memory>

class btCollisionDispatcher;

namespace evowalk {

struct Terrain;

// Bullet's heightfield of a terrain's grid (which must outlive it: its heights are read in
// place), and where its static body goes for the grid to sit where the terrain says.
struct GridShape {
  std::unique_ptr<btHeightfieldTerrainShape> shape;
  btVector3 position;
};
GridShape grid_shape(const Terrain& terrain);

// evowalk's own contacts between the walker and a terrain's height grid (`[terrain] collision =
// "vertices"`), in place of Bullet's, which runs a convex-triangle test against every triangle
// under each segment's bounding box. The surface is the same: the grid's triangles, each cell cut
// along its diagonal from (i, k + 1) to (i + 1, k) as Bullet's heightfield cuts it. The contacts:
// - each corner of a box, and each end sphere of a capsule, against the plane of the triangle
//   under it;
// - each point where an edge of a box crosses an edge of the grid, seen from above;
// - each grid point under a box that lies inside it, pushed out through the nearest face.
// A box's edges and corners are rounded to its margin, as Bullet's are.
// A few dozen operations a segment and step, against Bullet's tests of tens of triangles.
class GridContacts {
 public:
  // For the grid of `terrain`, which must outlive this object and every dispatcher it joins.
  explicit GridContacts(const Terrain& terrain);
  ~GridContacts();
  GridContacts(const GridContacts&) = delete;
  GridContacts& operator=(const GridContacts&) = delete;

  // Makes `dispatcher` use these contacts for boxes and capsules against height grids; this
  // object must outlive it. Only this dispatcher changes: nothing global is touched.
  void use_in(btCollisionDispatcher& dispatcher);

 private:
  struct Functions;
  std::unique_ptr<Functions> functions_;
};

}  // namespace evowalk
