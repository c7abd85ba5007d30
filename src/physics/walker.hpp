#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <vector>

#include "damage.hpp"
#include "names.hpp"
#include "terrain.hpp"

// Bullet is the physics library's own: its headers are included by the physics sources alone
// (and by tests that look inside a world), so no other part of evowalk can depend on it.
class btBroadphaseInterface;
class btCollisionDispatcher;
class btCollisionShape;
class btDefaultCollisionConfiguration;
class btDiscreteDynamicsWorld;
class btHingeConstraint;
class btRigidBody;
class btSequentialImpulseConstraintSolver;

namespace evowalk {

class GridContacts;

// The Bullet evowalk was built with, as its version number (such as 325 for 3.25), and whether
// it computes in double precision (it must: evowalk's results are those of double precision).
int bullet_version();
bool bullet_double_precision();

inline constexpr int kLegs = 4;
inline constexpr int kJoints = 2 * kLegs;  // joint 2*leg is the shoulder, 2*leg+1 the elbow
inline constexpr int kBodies = 1 + 2 * kLegs;

// Legs in the order the genome's leg-order genes name them (0-based).
inline constexpr std::array<const char*, kLegs> kLegNames = {"front_left", "front_right",
                                                             "hind_left", "hind_right"};

// Geometry, masses, joint limits and contact of the quadruped: the `[walker]` table.
// Lengths in m, masses in kg, angles in degrees, torque in N m. The walker faces +x, y is up,
// z points to its right. A joint angle of 0 is a straight leg hanging down; a positive
// shoulder angle swings the leg backward, a negative one forward.
struct WalkerSpec {
  std::array<double, 3> body_size{1.0, 0.2, 0.5};  // full extents along x, y, z
  double body_mass = 4.0;
  double head_radius = 0.08;
  double head_length = 0.12;  // length of the capsule's cylinder, along x
  double head_mass = 0.3;
  double upper_leg_length = 0.4;
  double upper_leg_width = 0.08;
  double upper_leg_mass = 0.5;
  double lower_leg_length = 0.4;
  double lower_leg_width = 0.06;
  double lower_leg_mass = 0.3;
  std::array<double, 3> leg_attach{0.4, 0.0, 0.3};  // front-right shoulder from the body centre
  std::array<double, 2> shoulder_limits{-75.0, 75.0};
  std::array<double, 2> elbow_limits{-120.0, 10.0};
  double torque_limit = 40.0;
  double ground_friction = 1.0;
  double leg_friction = 1.0;
  double body_friction = 0.5;

  double total_mass() const {
    return body_mass + head_mass + kLegs * (upper_leg_mass + lower_leg_mass);
  }
  // Lower and upper limit of joint j in radians.
  std::array<double, 2> joint_limits_rad(int joint) const;
};

// One box or capsule of a body, in the body's frame, for rendering a trajectory.
struct Primitive {
  enum class Kind { kBox = 0, kCapsuleX = 1 };
  Kind kind;
  int body;
  std::array<double, 3> offset;  // centre in the body frame
  std::array<double, 3> size;    // box: half extents; capsule: radius, half cylinder length, 0
};

// Name of body b: "body", then "<leg>_upper" and "<leg>_lower" for each leg.
const char* body_name(int body);
// Name of joint j: "<leg>_shoulder" or "<leg>_elbow".
const char* joint_name(int joint);

// The primitives that make up the walker's bodies, in body order, as `damage` leaves them.
std::vector<Primitive> walker_primitives(const WalkerSpec& spec, const DamageConfig& damage = {});

// The length and mass of leg `leg`'s lower segment as `damage` leaves them.
struct LowerSegment {
  double length;
  double mass;
};
LowerSegment lower_segment(const WalkerSpec& spec, const DamageConfig& damage, int leg);

// Spring-damper command for one joint: torque toward `target` (rad).
struct JointDrive {
  double target;
  double spring;  // N m / rad
  double damper;  // N m s / rad
};

// Bullet's constraint solver: sequential impulse (projected Gauss-Seidel, the default) or NNCG
// (each sweep followed by a conjugate-direction step). Bullet 3.24's NNCG steps along velocity
// changes, not impulses, so the walker's light legs make it diverge at 2 iterations or more.
enum class SolverKind : std::int8_t { kSequentialImpulse = 0, kNncg = 1 };

inline constexpr std::array<Named<SolverKind>, 2> kSolverKindNames = {{
    {SolverKind::kSequentialImpulse, "sequential_impulse"},
    {SolverKind::kNncg, "nncg"},
}};

// The order the solver sweeps the rows in; a randomized one comes from the solver's own
// generator, seeded alike in every world, so an episode replays bit for bit.
enum class RowOrder : std::int8_t { kFixed = 0, kRandomized = 1 };

inline constexpr std::array<Named<RowOrder>, 2> kRowOrderNames = {{
    {RowOrder::kFixed, "fixed"},
    {RowOrder::kRandomized, "randomized"},
}};

// How Bullet's constraint solver runs ([sim]); the defaults are Bullet's own, so old logs replay.
struct SolverSettings {
  SolverKind kind = SolverKind::kSequentialImpulse;
  int iterations = 10;
  double sor = 1.0;             // over-relaxation of the contact and friction rows only
  double warm_starting = 0.85;  // share of a contact's last impulse its solve starts from
  RowOrder row_order = RowOrder::kFixed;
};
// Over-relaxation converges for factors in (0, 2), and neither end solves or settles.
inline constexpr std::array<double, 2> kSorRange = {0.1, 1.9};
inline constexpr std::array<double, 2> kWarmStartingRange = {0.0, 1.0};

// NNCG keeps each row's conjugate direction at the row's place in the order: no shuffle with it.
constexpr bool solver_takes_order(SolverKind kind, RowOrder order) {
  return kind == SolverKind::kSequentialImpulse || order == RowOrder::kFixed;
}

class DriveConstraint;

// How the joints are driven: by evowalk's spring-damper drives, or (for the raw-stepping
// baseline of `evowalk bench`) by Bullet's own hinge motors.
enum class DriveMode { kSpringDamper, kBulletMotor };

// A fresh, self-contained Bullet world holding one walker on the ground: the plane y = 0, or
// `terrain` (which must outlive the world; its heights are read, never written, so many worlds
// on many threads may share one). It owns every Bullet object it uses; nothing mutable is shared
// with other worlds, so each thread may own one. The walker is built as `damage` leaves it: a
// shorter lower segment (short, or a stump where it is missing) keeps the elbow where it was,
// and the walker starts as a whole one would, its shorter leg clear of the ground; a locked joint
// has its hinge's limits closed on the angle and no drive torque; a weak one a lower torque
// limit. Its constraint solver runs as `solver` says.
class WalkerWorld {
 public:
  explicit WalkerWorld(const WalkerSpec& spec, const SolverSettings& solver = {},
                       DriveMode mode = DriveMode::kSpringDamper, const Terrain* terrain = nullptr,
                       const DamageConfig& damage = {});
  ~WalkerWorld();
  WalkerWorld(const WalkerWorld&) = delete;
  WalkerWorld& operator=(const WalkerWorld&) = delete;

  // Advances by exactly one fixed step of dt seconds.
  void step(double dt);

  // Joint angle in radians, in the sign convention of WalkerSpec (computed once per step: only
  // stepping moves the joints).
  double joint_angle(int joint) const { return joint_angles_[joint]; }
  // Joint angular velocity in rad/s, same sign convention.
  double joint_velocity(int joint) const;

  // Sets the spring-damper drive of joint j for the coming step of dt seconds. The drive is a
  // constraint row solved together with the joints and contacts: the spring and damper act
  // implicitly (on the state at the end of the step) and the torque is bounded by the torque
  // limit, so no gain makes the drive unstable.
  void set_drive(int joint, const JointDrive& drive, double dt);
  // Torque (N m) the drive of joint j exerted during the last step.
  double drive_torque(int joint, double dt) const;

  // Drives joint j with Bullet's own hinge motor toward a fixed angle (DriveMode::kBulletMotor).
  void set_bullet_motor_target(int joint, double angle, double dt);

  const btRigidBody& body(int b) const { return *bodies_[b]; }
  // The origin of body b's frame, its centre of mass (m), and its orientation (quaternion x, y,
  // z, w), in the world frame.
  std::array<double, 3> position(int b) const;
  std::array<double, 4> orientation(int b) const;
  // Whether each leg's lower segment touches the ground (or a terrain box) after the last step.
  std::array<bool, kLegs> feet_on_ground() const;
  // Contact points Bullet holds between the walker and the ground after the last step.
  int contact_points() const;
  // The normal force (N) the ground exerted on each leg's lower segment during the last step:
  // the normal impulses of its touching contact points over the step's length; 0 off the ground.
  std::array<double, kLegs> foot_forces() const;
  // The height (m) of the body's centre of mass above the ground straight under it (the plane,
  // the height grid or a box), found by a ray cast down; NaN where no ground lies under it.
  double height_above_ground() const;

  // The walker's body, to push it.
  btRigidBody& body_to_push() { return *bodies_[0]; }
  const WalkerSpec& spec() const { return spec_; }

 private:
  double effective_inertia(int joint) const;
  void add_ground(const Terrain* terrain);
  void update_joint_angles();

  WalkerSpec spec_;
  std::unique_ptr<GridContacts> grid_contacts_;  // under terrain.collision = "vertices"
  std::unique_ptr<btDefaultCollisionConfiguration> collision_config_;
  std::unique_ptr<btCollisionDispatcher> dispatcher_;
  std::unique_ptr<btBroadphaseInterface> broadphase_;
  std::unique_ptr<btSequentialImpulseConstraintSolver> solver_;
  std::unique_ptr<btDiscreteDynamicsWorld> world_;
  std::vector<std::unique_ptr<btCollisionShape>> shapes_;
  std::vector<std::unique_ptr<btRigidBody>> ground_;  // the plane or height grid, then boxes
  std::array<std::unique_ptr<btRigidBody>, kBodies> bodies_;
  std::array<std::unique_ptr<btHingeConstraint>, kJoints> hinges_;
  std::array<std::unique_ptr<DriveConstraint>, kJoints> drives_;
  std::array<double, kJoints> joint_angles_{};
  double last_dt_ = 0;  // s, the length of the last step
};

}  // namespace evowalk
