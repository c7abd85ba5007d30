#include "walker.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

#include <BulletDynamics/ConstraintSolver/btNNCGConstraintSolver.h>
#include <btBulletDynamicsCommon.h>

#include "check.hpp"
#include "ground_contact.hpp"

namespace evowalk {
namespace {

constexpr double kDegToRad = std::numbers::pi / 180.0;

// Collision groups: legs touch only the ground, so they can never jam against the body or
// each other; the body (and its head) touches only the ground too.
constexpr int kGroundGroup = 1;
constexpr int kBodyGroup = 2;
constexpr int kLegGroup = 4;

// Hinge axis in every body frame. A right-handed rotation about -z swings a hanging leg toward -x,
// i.e. backward. Bullet's hinge angle runs the other way round the axis, so it is negated.
const btVector3 kHingeAxis(0, 0, -1);

// Sign of leg l's shoulder along x (front legs +) and z (right legs +).
double leg_sign_x(int leg) { return leg < 2 ? 1.0 : -1.0; }
double leg_sign_z(int leg) { return leg % 2 == 1 ? 1.0 : -1.0; }

btVector3 box_inertia(double mass, const btVector3& half) {
  const double x2 = 4 * half.x() * half.x();
  const double y2 = 4 * half.y() * half.y();
  const double z2 = 4 * half.z() * half.z();
  return btVector3(mass / 12 * (y2 + z2), mass / 12 * (x2 + z2), mass / 12 * (x2 + y2));
}

// Offset along x from the body box's centre to the centre of mass of box plus head.
double body_com_offset(const WalkerSpec& s) {
  const double head_x = s.body_size[0] / 2 + s.head_length / 2;
  return s.head_mass * head_x / (s.body_mass + s.head_mass);
}

}  // namespace

// One constraint row about a hinge's axis that makes the joint an implicit spring-damper,
// solved by Bullet together with every other joint and contact, its torque bounded by the limit.
//
// The implicit law is torque = k (target - angle_end) - c velocity_end. With D = k dt + c and the
// inertia I the joint moves, it gives the end-of-step velocity v + (v* - v) / (1 + I / (D dt)),
// where v* = k (target - angle) / D. The row asks for exactly that velocity; a velocity between
// the current one and v* can never pump energy in, whatever the gains. The velocity asked for
// never carries the joint past its limits within the step, so the drive brakes a joint before
// its limit instead of ramming it.
class DriveConstraint final : public btTypedConstraint {
 public:
  DriveConstraint(btRigidBody& a, btRigidBody& b, double torque_limit, std::array<double, 2> limits)
      : btTypedConstraint(MAX_CONSTRAINT_TYPE, a, b),
        torque_limit_(torque_limit),
        limits_(limits) {}

  // Drive for the coming step; `inertia` is the joint's effective inertia about its axis.
  void set(const JointDrive& drive, double angle, double inertia, double dt) {
    angle_ = angle;
    inertia_ = inertia;
    gain_ = drive.spring * dt + drive.damper;
    target_velocity_ = gain_ > 0 ? drive.spring * (drive.target - angle) / gain_ : 0;
    max_impulse_ = gain_ > 0 ? torque_limit_ * dt : 0;
    dt_ = dt;
  }

  void buildJacobian() override {}
  void getInfo1(btConstraintInfo1* info) override {
    info->m_numConstraintRows = 1;
    info->nub = 0;
  }
  void getInfo2(btConstraintInfo2* info) override {
    const btVector3 axis = m_rbA.getCenterOfMassTransform().getBasis() * kHingeAxis;
    // Rows measure axis . (w_a J1 + w_b J2): with J1 = -axis, J2 = axis that is the joint velocity
    // in evowalk's sign convention, and a positive impulse turns the child along +axis.
    for (int i = 0; i < 3; ++i) {
      info->m_J1angularAxis[i] = -axis[i];
      info->m_J2angularAxis[i] = axis[i];
    }
    const double velocity = axis.dot(m_rbB.getAngularVelocity() - m_rbA.getAngularVelocity());
    const double softness = gain_ > 0 ? inertia_ / (gain_ * dt_) : 0;
    const double wanted = velocity + (target_velocity_ - velocity) / (1 + softness);
    info->m_constraintError[0] = std::clamp(wanted, std::min(0.0, (limits_[0] - angle_) / dt_),
                                            std::max(0.0, (limits_[1] - angle_) / dt_));
    info->m_lowerLimit[0] = -max_impulse_;
    info->m_upperLimit[0] = max_impulse_;
  }
  void setParam(int, btScalar, int) override {}
  btScalar getParam(int, int) const override { return 0; }

 private:
  double torque_limit_;
  std::array<double, 2> limits_;
  double angle_ = 0;
  double inertia_ = 0;
  double gain_ = 0;
  double target_velocity_ = 0;
  double max_impulse_ = 0;
  double dt_ = 1;
};

std::array<double, 2> WalkerSpec::joint_limits_rad(int joint) const {
  const auto& deg = joint % 2 == 0 ? shoulder_limits : elbow_limits;
  return {deg[0] * kDegToRad, deg[1] * kDegToRad};
}

const char* body_name(int body) {
  static constexpr std::array<const char*, kBodies> kNames = {"body",
                                                              "front_left_upper",
                                                              "front_left_lower",
                                                              "front_right_upper",
                                                              "front_right_lower",
                                                              "hind_left_upper",
                                                              "hind_left_lower",
                                                              "hind_right_upper",
                                                              "hind_right_lower"};
  EVOWALK_CHECK(body >= 0 && body < kBodies);
  return kNames[body];
}

const char* joint_name(int joint) {
  static constexpr std::array<const char*, kJoints> kNames = {
      "front_left_shoulder", "front_left_elbow", "front_right_shoulder", "front_right_elbow",
      "hind_left_shoulder",  "hind_left_elbow",  "hind_right_shoulder",  "hind_right_elbow"};
  EVOWALK_CHECK(joint >= 0 && joint < kJoints);
  return kNames[joint];
}

LowerSegment lower_segment(const WalkerSpec& spec, const DamageConfig& damage, int leg) {
  const LowerSegment whole{spec.lower_leg_length, spec.lower_leg_mass};
  if (damage.leg_index() != leg) return whole;
  double scale = 1.0;
  if (damage.kind == DamageKind::kShort) scale = damage.fraction;
  if (damage.kind == DamageKind::kMissingLower) {
    scale = std::min(1.0, spec.lower_leg_width / spec.lower_leg_length);
  }
  return {whole.length * scale, whole.mass * scale};
}

std::vector<Primitive> walker_primitives(const WalkerSpec& s, const DamageConfig& damage) {
  const double c = body_com_offset(s);
  std::vector<Primitive> prims;
  prims.push_back({Primitive::Kind::kBox,
                   0,
                   {-c, 0, 0},
                   {s.body_size[0] / 2, s.body_size[1] / 2, s.body_size[2] / 2}});
  prims.push_back({Primitive::Kind::kCapsuleX,
                   0,
                   {s.body_size[0] / 2 + s.head_length / 2 - c, 0, 0},
                   {s.head_radius, s.head_length / 2, 0}});
  for (int leg = 0; leg < kLegs; ++leg) {
    prims.push_back({Primitive::Kind::kBox,
                     1 + 2 * leg,
                     {0, 0, 0},
                     {s.upper_leg_width / 2, s.upper_leg_length / 2, s.upper_leg_width / 2}});
    const double lower = lower_segment(s, damage, leg).length;
    prims.push_back({Primitive::Kind::kBox,
                     2 + 2 * leg,
                     {0, 0, 0},
                     {s.lower_leg_width / 2, lower / 2, s.lower_leg_width / 2}});
  }
  return prims;
}

WalkerWorld::WalkerWorld(const WalkerSpec& spec, const SolverSettings& solver, DriveMode mode,
                         const Terrain* terrain, const DamageConfig& damage)
    : spec_(spec) {
  EVOWALK_CHECK(solver_takes_order(solver.kind, solver.row_order));
  // Small pools: a walker has a handful of contact pairs, and the default pools of 4096 entries
  // would dominate the cost of building a world for every evaluation.
  btDefaultCollisionConstructionInfo info;
  info.m_defaultMaxPersistentManifoldPoolSize = 64;
  info.m_defaultMaxCollisionAlgorithmPoolSize = 64;
  collision_config_ = std::make_unique<btDefaultCollisionConfiguration>(info);
  dispatcher_ = std::make_unique<btCollisionDispatcher>(collision_config_.get());
  if (terrain != nullptr && terrain->has_grid() &&
      terrain->collision == TerrainCollision::kVertices) {
    grid_contacts_ = std::make_unique<GridContacts>(*terrain);
    grid_contacts_->use_in(*dispatcher_);
  }
  broadphase_ = std::make_unique<btDbvtBroadphase>();
  if (solver.kind == SolverKind::kNncg) {
    solver_ = std::make_unique<btNNCGConstraintSolver>();
  } else {
    solver_ = std::make_unique<btSequentialImpulseConstraintSolver>();
  }
  world_ = std::make_unique<btDiscreteDynamicsWorld>(dispatcher_.get(), broadphase_.get(),
                                                     solver_.get(), collision_config_.get());
  world_->setGravity(btVector3(0, -9.81, 0));
  btContactSolverInfo& solving = world_->getSolverInfo();
  solving.m_numIterations = solver.iterations;
  solving.m_sor = solver.sor;
  // Warm starting stays on at 0 too: it also writes back the impulses that foot_forces reads.
  solving.m_warmstartingFactor = solver.warm_starting;
  if (solver.row_order == RowOrder::kRandomized) solving.m_solverMode |= SOLVER_RANDMIZE_ORDER;

  add_ground(terrain);

  const btVector3 body_half(spec.body_size[0] / 2, spec.body_size[1] / 2, spec.body_size[2] / 2);
  const double c = body_com_offset(spec);
  const double head_x = body_half.x() + spec.head_length / 2;
  auto* body_box = new btBoxShape(body_half);
  auto* head = new btCapsuleShapeX(spec.head_radius, spec.head_length);
  auto* compound = new btCompoundShape(false, 2);
  shapes_.emplace_back(body_box);
  shapes_.emplace_back(head);
  shapes_.emplace_back(compound);
  compound->addChildShape(btTransform(btQuaternion::getIdentity(), btVector3(-c, 0, 0)), body_box);
  compound->addChildShape(btTransform(btQuaternion::getIdentity(), btVector3(head_x - c, 0, 0)),
                          head);
  // Inertia of box and head about the common centre of mass (parallel axes along x).
  btVector3 head_inertia;
  head->calculateLocalInertia(spec.head_mass, head_inertia);
  btVector3 inertia = box_inertia(spec.body_mass, body_half) + head_inertia;
  const double shift = spec.body_mass * c * c + spec.head_mass * (head_x - c) * (head_x - c);
  inertia += btVector3(0, shift, shift);

  const btVector3 upper_half(spec.upper_leg_width / 2, spec.upper_leg_length / 2,
                             spec.upper_leg_width / 2);
  const btVector3 lower_half(spec.lower_leg_width / 2, spec.lower_leg_length / 2,
                             spec.lower_leg_width / 2);
  auto* upper_box = new btBoxShape(upper_half);
  auto* lower_box = new btBoxShape(lower_half);
  shapes_.emplace_back(upper_box);
  shapes_.emplace_back(lower_box);
  // The damaged leg's lower segment, where the damage changes it.
  const LowerSegment damaged_lower = lower_segment(spec, damage, damage.leg_index());
  const btVector3 damaged_half(spec.lower_leg_width / 2, damaged_lower.length / 2,
                               spec.lower_leg_width / 2);
  btBoxShape* damaged_box = lower_box;
  if (damaged_lower.length != spec.lower_leg_length) {
    damaged_box = new btBoxShape(damaged_half);
    shapes_.emplace_back(damaged_box);
  }

  // Start pose: legs straight down, feet just above the ground.
  const double leg_length = spec.upper_leg_length + spec.lower_leg_length;
  const double body_y = leg_length - spec.leg_attach[1] + 0.005;
  const btVector3 body_centre(0, body_y, 0);

  auto make_body = [&](double mass, btCollisionShape* shape, const btVector3& local_inertia,
                       const btVector3& position, double friction, int group) {
    btRigidBody::btRigidBodyConstructionInfo ci(mass, nullptr, shape, local_inertia);
    ci.m_startWorldTransform = btTransform(btQuaternion::getIdentity(), position);
    ci.m_friction = friction;
    auto body = std::make_unique<btRigidBody>(ci);
    body->setActivationState(DISABLE_DEACTIVATION);
    world_->addRigidBody(body.get(), group, kGroundGroup);
    return body;
  };

  bodies_[0] = make_body(spec.body_mass + spec.head_mass, compound, inertia,
                         body_centre + btVector3(c, 0, 0), spec.body_friction, kBodyGroup);
  const auto [sh_lo, sh_hi] = spec.joint_limits_rad(0);
  const auto [el_lo, el_hi] = spec.joint_limits_rad(1);
  for (int leg = 0; leg < kLegs; ++leg) {
    const btVector3 attach(leg_sign_x(leg) * spec.leg_attach[0], spec.leg_attach[1],
                           leg_sign_z(leg) * spec.leg_attach[2]);
    const btVector3 shoulder = body_centre + attach;
    const btVector3 elbow = shoulder - btVector3(0, spec.upper_leg_length, 0);
    const int ui = 1 + 2 * leg;
    const int li = ui + 1;
    bodies_[ui] = make_body(
        spec.upper_leg_mass, upper_box, box_inertia(spec.upper_leg_mass, upper_half),
        shoulder - btVector3(0, spec.upper_leg_length / 2, 0), spec.leg_friction, kLegGroup);
    const bool hurt = leg == damage.leg_index();
    const LowerSegment lower = lower_segment(spec, damage, leg);
    bodies_[li] =
        make_body(lower.mass, hurt ? damaged_box : lower_box,
                  box_inertia(lower.mass, hurt ? damaged_half : lower_half),
                  elbow - btVector3(0, lower.length / 2, 0), spec.leg_friction, kLegGroup);
    auto shoulder_hinge = std::make_unique<btHingeConstraint>(
        *bodies_[0], *bodies_[ui], attach - btVector3(c, 0, 0),
        btVector3(0, spec.upper_leg_length / 2, 0), kHingeAxis, kHingeAxis);
    auto elbow_hinge = std::make_unique<btHingeConstraint>(
        *bodies_[ui], *bodies_[li], btVector3(0, -spec.upper_leg_length / 2, 0),
        btVector3(0, lower.length / 2, 0), kHingeAxis, kHingeAxis);
    shoulder_hinge->setLimit(-sh_hi, -sh_lo);
    elbow_hinge->setLimit(-el_hi, -el_lo);
    // A locked joint: its hinge's limits closed on the angle (Bullet's sign is the opposite).
    double torque_limit[2] = {spec.torque_limit, spec.torque_limit};
    if (hurt && damage.strikes_joint()) {
      const int j = static_cast<int>(damage.joint);
      if (damage.kind == DamageKind::kLocked) {
        const double at = damage.angle * std::numbers::pi / 180.0;
        (j == 0 ? shoulder_hinge : elbow_hinge)->setLimit(-at, -at);
        torque_limit[j] = 0.0;
      } else {
        torque_limit[j] = spec.torque_limit * damage.fraction;
      }
    }
    world_->addConstraint(shoulder_hinge.get(), true);
    world_->addConstraint(elbow_hinge.get(), true);
    if (mode == DriveMode::kSpringDamper) {
      auto shoulder_drive = std::make_unique<DriveConstraint>(
          *bodies_[0], *bodies_[ui], torque_limit[0], std::array{sh_lo, sh_hi});
      auto elbow_drive = std::make_unique<DriveConstraint>(
          *bodies_[ui], *bodies_[li], torque_limit[1], std::array{el_lo, el_hi});
      world_->addConstraint(shoulder_drive.get(), false);
      world_->addConstraint(elbow_drive.get(), false);
      drives_[2 * leg] = std::move(shoulder_drive);
      drives_[2 * leg + 1] = std::move(elbow_drive);
    }
    hinges_[2 * leg] = std::move(shoulder_hinge);
    hinges_[2 * leg + 1] = std::move(elbow_hinge);
  }
  update_joint_angles();
}

int bullet_version() { return btGetVersion(); }

bool bullet_double_precision() { return btIsDoublePrecision(); }

std::array<double, 3> WalkerWorld::position(int b) const {
  const btVector3& p = body(b).getWorldTransform().getOrigin();
  return {p.x(), p.y(), p.z()};
}

std::array<double, 4> WalkerWorld::orientation(int b) const {
  const btQuaternion q = body(b).getWorldTransform().getRotation();
  return {q.x(), q.y(), q.z(), q.w()};
}

WalkerWorld::~WalkerWorld() {
  for (auto& drive : drives_) {
    if (drive) world_->removeConstraint(drive.get());
  }
  for (auto& hinge : hinges_) world_->removeConstraint(hinge.get());
  for (auto& body : bodies_) world_->removeRigidBody(body.get());
  for (auto& ground : ground_) world_->removeRigidBody(ground.get());
}

void WalkerWorld::add_ground(const Terrain* terrain) {
  auto add = [&](btCollisionShape* shape, const btVector3& position) {
    shapes_.emplace_back(shape);
    btRigidBody::btRigidBodyConstructionInfo ci(0, nullptr, shape, btVector3(0, 0, 0));
    ci.m_startWorldTransform = btTransform(btQuaternion::getIdentity(), position);
    ci.m_friction = spec_.ground_friction;
    ground_.push_back(std::make_unique<btRigidBody>(ci));
    world_->addRigidBody(ground_.back().get(), kGroundGroup, kBodyGroup | kLegGroup);
  };
  if (terrain == nullptr || !terrain->has_grid()) {
    add(new btStaticPlaneShape(btVector3(0, 1, 0), 0), btVector3(0, 0, 0));
  } else {
    GridShape grid = grid_shape(*terrain);
    add(grid.shape.release(), grid.position);
  }
  if (terrain == nullptr) return;
  for (const TerrainBox& box : terrain->boxes) {
    add(new btBoxShape(btVector3(box.half[0], box.half[1], box.half[2])),
        btVector3(box.centre[0], box.centre[1], box.centre[2]));
  }
}

void WalkerWorld::step(double dt) {
  world_->stepSimulation(dt, 0);
  last_dt_ = dt;
  update_joint_angles();
}

void WalkerWorld::update_joint_angles() {
  for (int j = 0; j < kJoints; ++j) joint_angles_[j] = -hinges_[j]->getHingeAngle();
}

int WalkerWorld::contact_points() const {
  int points = 0;
  for (int m = 0; m < dispatcher_->getNumManifolds(); ++m) {
    points += dispatcher_->getManifoldByIndexInternal(m)->getNumContacts();
  }
  return points;
}

std::array<bool, kLegs> WalkerWorld::feet_on_ground() const {
  std::array<bool, kLegs> on{};
  for (int m = 0; m < dispatcher_->getNumManifolds(); ++m) {
    const btPersistentManifold* manifold = dispatcher_->getManifoldByIndexInternal(m);
    bool touching = false;
    for (int c = 0; c < manifold->getNumContacts() && !touching; ++c) {
      touching = manifold->getContactPoint(c).getDistance() <= 1e-3;
    }
    if (!touching) continue;
    // Legs touch nothing but the ground, so a lower segment in a touching pair is on it.
    for (int leg = 0; leg < kLegs; ++leg) {
      const btCollisionObject* foot = bodies_[2 + 2 * leg].get();
      if (manifold->getBody0() == foot || manifold->getBody1() == foot) {
        on[leg] = true;
      }
    }
  }
  return on;
}

std::array<double, kLegs> WalkerWorld::foot_forces() const {
  std::array<double, kLegs> force{};
  if (last_dt_ <= 0) return force;
  for (int m = 0; m < dispatcher_->getNumManifolds(); ++m) {
    const btPersistentManifold* manifold = dispatcher_->getManifoldByIndexInternal(m);
    for (int leg = 0; leg < kLegs; ++leg) {
      const btCollisionObject* foot = bodies_[2 + 2 * leg].get();
      if (manifold->getBody0() != foot && manifold->getBody1() != foot) continue;
      for (int c = 0; c < manifold->getNumContacts(); ++c) {
        const btManifoldPoint& point = manifold->getContactPoint(c);
        if (point.getDistance() <= 1e-3) force[leg] += point.getAppliedImpulse() / last_dt_;
      }
    }
  }
  return force;
}

double WalkerWorld::height_above_ground() const {
  const btVector3 from = bodies_[0]->getCenterOfMassPosition();
  const btVector3 to = from - btVector3(0, 1000, 0);
  // The ray is filtered as the body is, and sees the ground alone.
  btCollisionWorld::ClosestRayResultCallback hit(from, to);
  hit.m_collisionFilterGroup = kBodyGroup;
  hit.m_collisionFilterMask = kGroundGroup;
  world_->rayTest(from, to, hit);
  if (!hit.hasHit()) return std::numeric_limits<double>::quiet_NaN();
  return from.y() - hit.m_hitPointWorld.y();
}

double WalkerWorld::joint_velocity(int joint) const {
  const auto& hinge = *hinges_[joint];
  const btVector3 relative =
      hinge.getRigidBodyB().getAngularVelocity() - hinge.getRigidBodyA().getAngularVelocity();
  return relative.dot(hinge.getRigidBodyA().getWorldTransform().getBasis() * kHingeAxis);
}

// Inertia a joint moves about its axis: the segments below it, held rigid, about its pivot.
double WalkerWorld::effective_inertia(int joint) const {
  const auto& hinge = *hinges_[joint];
  const btVector3 axis = hinge.getRigidBodyA().getWorldTransform().getBasis() * kHingeAxis;
  const btVector3 pivot = hinge.getRigidBodyB().getWorldTransform() * hinge.getBFrame().getOrigin();
  const int leg = joint / 2;
  double inertia = 0;
  for (int b = joint % 2 == 0 ? 1 + 2 * leg : 2 + 2 * leg; b <= 2 + 2 * leg; ++b) {
    const btRigidBody& segment = *bodies_[b];
    const btVector3 local_axis = segment.getWorldTransform().getBasis().transpose() * axis;
    const btVector3 arm = (segment.getCenterOfMassPosition() - pivot).cross(axis);
    inertia += local_axis.dot(local_axis * segment.getLocalInertia()) +
               arm.length2() / segment.getInvMass();
  }
  return inertia;
}

void WalkerWorld::set_drive(int joint, const JointDrive& drive, double dt) {
  drives_[joint]->set(drive, joint_angle(joint), effective_inertia(joint), dt);
}

double WalkerWorld::drive_torque(int joint, double dt) const {
  return drives_[joint]->getAppliedImpulse() / dt;
}

void WalkerWorld::set_bullet_motor_target(int joint, double angle, double dt) {
  auto& hinge = *hinges_[joint];
  hinge.enableMotor(true);
  hinge.setMaxMotorImpulse(spec_.torque_limit * dt);
  hinge.setMotorTarget(-angle, dt);
}

}  // namespace evowalk
