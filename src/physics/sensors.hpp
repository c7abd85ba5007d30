#pragma once

#include <array>
#include <cstdint>
#include <initializer_list>

#include "names.hpp"
#include "walker.hpp"

namespace evowalk {

// What a controller may read of its walker each step.
enum class Sensor : std::int8_t {
  kClock = 0,            // the episode's time, from which phase clocks are derived
  kJointAngles = 1,      // every joint's angle
  kJointVelocities = 2,  // every joint's angular velocity
  kFootContacts = 3,     // whether each foot is on the ground
  kBodyTilt = 4,         // the angle between the body's up axis and the vertical
};
inline constexpr std::array<Named<Sensor>, 5> kSensorNames = {{
    {Sensor::kClock, "clock"},
    {Sensor::kJointAngles, "joint_angles"},
    {Sensor::kJointVelocities, "joint_velocities"},
    {Sensor::kFootContacts, "foot_contacts"},
    {Sensor::kBodyTilt, "body_tilt"},
}};
static_assert(in_value_order(kSensorNames));

// A set of sensors: what a controller declares it reads.
class SensorSet {
 public:
  constexpr SensorSet() = default;
  constexpr SensorSet(std::initializer_list<Sensor> sensors) {
    for (Sensor s : sensors) bits_ |= bit(s);
  }
  constexpr bool has(Sensor s) const { return (bits_ & bit(s)) != 0; }
  constexpr bool operator==(const SensorSet&) const = default;

 private:
  static constexpr std::uint32_t bit(Sensor s) { return std::uint32_t{1} << static_cast<int>(s); }
  std::uint32_t bits_ = 0;
};

// What a controller is given each step: the clock and the joint angles always (the episode keeps
// them anyway), every other sensor only where the controller reads it (zero otherwise).
struct Senses {
  double time = 0;                           // s since the episode began
  std::array<double, kJoints> angles{};      // rad
  std::array<double, kJoints> velocities{};  // rad/s
  std::array<bool, kLegs> feet{};            // foot on the ground
  double tilt = 0;                           // deg between the body's up axis and the vertical
};

// Reads the sensors of `reads` but the clock and the joint angles off `world` into `senses`.
void read_senses(const WalkerWorld& world, SensorSet reads, Senses& senses);

}  // namespace evowalk
