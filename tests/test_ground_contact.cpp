// evowalk's own contacts with a height grid ([terrain] collision = "vertices"): a box resting on
// the grid sits on the surface Bullet's heightfield would give, held by its corners on a slope and
// by the grid point under its face on a spike.
#include <BulletCollision/CollisionShapes/btHeightfieldTerrainShape.h>
#include <btBulletDynamicsCommon.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <memory>

#include "ground_contact.hpp"
#include "terrain.hpp"

namespace evowalk {
namespace {

// A grid of n x n points `cell` apart from (x0, z0) = (-n cell / 2, -n cell / 2), its heights
// given by `height(x, z)`.
Terrain grid_of(int n, double cell, auto height, TerrainCollision collision) {
  Terrain t;
  t.nx = t.nz = n;
  t.cell = cell;
  t.x0 = t.z0 = -n * cell / 2;
  t.collision = collision;
  for (int k = 0; k < n; ++k) {
    for (int i = 0; i < n; ++i) t.heights.push_back(height(t.x0 + i * cell, t.z0 + k * cell));
  }
  t.min_height = *std::min_element(t.heights.begin(), t.heights.end());
  t.max_height = *std::max_element(t.heights.begin(), t.heights.end());
  return t;
}

// A body of 1 kg and `shape` (which must outlive it) in a world of its own over a terrain's
// grid, with the terrain's collision.
class BodyOnGrid {
 public:
  BodyOnGrid(const Terrain& t, btCollisionShape& shape, const btTransform& pose)
      : dispatcher_(&config_),
        contacts_(t),
        world_(&dispatcher_, &broadphase_, &solver_, &config_),
        grid_(grid_shape(t)) {
    if (t.collision == TerrainCollision::kVertices) contacts_.use_in(dispatcher_);
    world_.setGravity(btVector3(0, -9.81, 0));
    btRigidBody::btRigidBodyConstructionInfo ground_info(0, nullptr, grid_.shape.get());
    ground_info.m_startWorldTransform.setOrigin(grid_.position);
    ground_info.m_friction = 1;
    ground_ = std::make_unique<btRigidBody>(ground_info);
    world_.addRigidBody(ground_.get());
    btVector3 inertia;
    shape.calculateLocalInertia(1, inertia);
    btRigidBody::btRigidBodyConstructionInfo box_info(1, nullptr, &shape, inertia);
    box_info.m_startWorldTransform = pose;
    box_info.m_friction = 1;
    body_ = std::make_unique<btRigidBody>(box_info);
    body_->setActivationState(DISABLE_DEACTIVATION);
    world_.addRigidBody(body_.get());
  }
  ~BodyOnGrid() {
    world_.removeRigidBody(body_.get());
    world_.removeRigidBody(ground_.get());
  }

  // The body's centre after `seconds` of 1/240 s steps.
  btVector3 settle(double seconds) {
    for (int step = 0; step < static_cast<int>(seconds * 240); ++step)
      world_.stepSimulation(1.0 / 240, 0);
    return body_->getCenterOfMassPosition();
  }

  // The signed distance of the deepest contact the ground holds with the body where it stands
  // (negative: penetration), or +infinity without one.
  double deepest_contact() {
    world_.performDiscreteCollisionDetection();
    double deepest = INFINITY;
    for (int m = 0; m < dispatcher_.getNumManifolds(); ++m) {
      const btPersistentManifold* manifold = dispatcher_.getManifoldByIndexInternal(m);
      for (int c = 0; c < manifold->getNumContacts(); ++c)
        deepest = std::min(deepest, double{manifold->getContactPoint(c).getDistance()});
    }
    return deepest;
  }

 private:
  btDefaultCollisionConfiguration config_;
  btCollisionDispatcher dispatcher_;
  GridContacts contacts_;
  btDbvtBroadphase broadphase_;
  btSequentialImpulseConstraintSolver solver_;
  btDiscreteDynamicsWorld world_;
  GridShape grid_;
  std::unique_ptr<btRigidBody> ground_;
  std::unique_ptr<btRigidBody> body_;
};

// A box of half extents (0.1, 0.05, 0.1) dropped from just above the ground at (x, y, z), after
// `seconds`: its centre.
btVector3 settled_box(const Terrain& t, double x, double y, double z, double seconds) {
  btBoxShape shape(btVector3(0.1, 0.05, 0.1));
  BodyOnGrid box(t, shape, btTransform(btQuaternion::getIdentity(), btVector3(x, y, z)));
  return box.settle(seconds);
}

TEST(GridContacts, ABoxRestsOnASlopeWhereBulletsHeightfieldPutsIt) {
  // A plane rising 0.1 along x, steep enough to tilt the box, gentle enough to hold it.
  const auto slope = [](double x, double) { return 0.1 * x; };
  for (const TerrainCollision c : {TerrainCollision::kTriangles, TerrainCollision::kVertices}) {
    const Terrain t = grid_of(21, 0.1, slope, c);
    const btVector3 centre = settled_box(t, 0.03, 0.08, 0.02, 2.0);
    // The centre lies half the box's height above the plane, along the plane's normal.
    const double normal_y = 1 / std::sqrt(1 + 0.1 * 0.1);
    const double above = (centre.y() - 0.1 * centre.x()) * normal_y;
    EXPECT_NEAR(above, 0.05, 1e-3) << "collision " << static_cast<int>(c);
  }
}

TEST(GridContacts, ABoxOnASpikeIsHeldByTheGridPointUnderItsFace) {
  // One grid point 0.03 m up at the origin, the rest flat, 0.1 m apart: a box of 0.2 m centred
  // over it has its corners over flat grid points and meets the spike with its bottom face only.
  const auto spike = [](double x, double z) {
    return std::abs(x) < 1e-9 && std::abs(z) < 1e-9 ? 0.03 : 0.0;
  };
  const Terrain t = grid_of(20, 0.1, spike, TerrainCollision::kVertices);
  ASSERT_EQ(t.max_height, 0.03);
  // Held by its corners alone, it would sink onto the flat ground around (centre at 0.05).
  const btVector3 on_spike = settled_box(t, 0, 0.09, 0, 0.5);
  EXPECT_GT(on_spike.y(), 0.05 + 0.02);
}

TEST(GridContacts, ABoxEdgeAcrossARidgeTouchesItAsBulletsTrianglesDo) {
  // A ridge along z at x = 0, 0.1 m high, falling to flat ground 0.25 m to either side; a box
  // turned 45 degrees about x lies on its lower edge (along x) across the ridge, 1 cm into it,
  // between two of the ridge's grid points. Its corners are 3 cm above the slopes and no grid
  // point is inside it: only the crossing of the two edges touches.
  const auto ridge = [](double x, double) { return std::abs(x) < 1e-9 ? 0.1 : 0.0; };
  const double edge_below_centre = 0.05 * std::sqrt(2.0);
  const btTransform pose(btQuaternion(btVector3(1, 0, 0), M_PI / 4),
                         btVector3(0, 0.09 + edge_below_centre, 0.125));
  for (const TerrainCollision c : {TerrainCollision::kTriangles, TerrainCollision::kVertices}) {
    const Terrain t = grid_of(20, 0.25, ridge, c);
    btBoxShape shape(btVector3(0.1, 0.05, 0.05));
    BodyOnGrid box(t, shape, pose);
    // Bullet rounds a box's edges to its margin (5 mm here), which lifts this one by 2 mm.
    const double rounding = 0.005 * (std::sqrt(2.0) - 1);
    EXPECT_NEAR(box.deepest_contact(), -0.01 + rounding, 2e-4)
        << "collision " << static_cast<int>(c);
  }
}

TEST(GridContacts, ACapsuleLyingOnTheGroundTouchesItWithItsRadius) {
  // A capsule along x of radius 0.05, its axis 1 cm lower than its radius above flat ground.
  const auto flat = [](double, double) { return 0.0; };
  for (const TerrainCollision c : {TerrainCollision::kTriangles, TerrainCollision::kVertices}) {
    const Terrain t = grid_of(20, 0.25, flat, c);
    btCapsuleShapeX shape(0.05, 0.2);
    BodyOnGrid capsule(t, shape, btTransform(btQuaternion::getIdentity(), btVector3(0, 0.04, 0)));
    EXPECT_NEAR(capsule.deepest_contact(), -0.01, 1e-6) << "collision " << static_cast<int>(c);
  }
}

}  // namespace
}  // namespace evowalk
