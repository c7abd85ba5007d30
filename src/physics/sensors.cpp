#include "sensors.hpp"

#include <btBulletDynamicsCommon.h>

#include <algorithm>
#include <cmath>
#include <numbers>

namespace evowalk {

void read_senses(const WalkerWorld& world, SensorSet reads, Senses& senses) {
  if (reads.has(Sensor::kJointVelocities)) {
    for (int j = 0; j < kJoints; ++j) senses.velocities[j] = world.joint_velocity(j);
  }
  if (reads.has(Sensor::kFootContacts)) senses.feet = world.feet_on_ground();
  if (reads.has(Sensor::kBodyTilt)) {
    // As the episode measures the tilt metric.
    const double up =
        std::clamp<double>(world.body(0).getWorldTransform().getBasis()[1][1], -1.0, 1.0);
    senses.tilt = std::acos(up) * (180.0 / std::numbers::pi);
  }
}

}  // namespace evowalk
