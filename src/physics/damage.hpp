#pragma once

#include <array>
#include <cstdint>

#include "names.hpp"

namespace evowalk {

// What is wrong with the walker: the `[damage]` table. Every scenario's walker has the same
// damage, which is part of the job (so the log holds it, and a replay rebuilds it), but for the
// leg it strikes, which with `leg = "drawn"` each scenario draws (Scenario::damaged_leg, in the
// log's scenario/damaged_leg). Any controller drives a damaged walker as it drives a whole one;
// the episode's metrics (duty factors, speed, height, tilt) say what the damage did.
enum class DamageKind : std::int8_t {
  kNone = 0,
  kMissingLower = 1,  // the leg's lower segment cut off at the elbow, a stump left
  kLocked = 2,        // one joint held at `angle`, its motor dead
  kWeak = 3,          // one joint's motor at `fraction` of the torque limit
  kShort = 4,         // the leg's lower segment `fraction` of its length (and mass)
};

inline constexpr std::array<Named<DamageKind>, 5> kDamageKindNames = {{
    {DamageKind::kNone, "none"},
    {DamageKind::kMissingLower, "missing_lower"},
    {DamageKind::kLocked, "locked"},
    {DamageKind::kWeak, "weak"},
    {DamageKind::kShort, "short"},
}};

// The leg damaged, in the walker's leg order; or each scenario's own, drawn uniformly.
enum class DamagedLeg : std::int8_t {
  kFrontLeft = 0,
  kFrontRight = 1,
  kHindLeft = 2,
  kHindRight = 3,
  kDrawn = 4,
};

inline constexpr std::array<Named<DamagedLeg>, 5> kDamagedLegNames = {{
    {DamagedLeg::kFrontLeft, "front_left"},
    {DamagedLeg::kFrontRight, "front_right"},
    {DamagedLeg::kHindLeft, "hind_left"},
    {DamagedLeg::kHindRight, "hind_right"},
    {DamagedLeg::kDrawn, "drawn"},
}};

// The joint of the leg that a locked or weak damage strikes.
enum class DamagedJoint : std::int8_t { kShoulder = 0, kElbow = 1 };

inline constexpr std::array<Named<DamagedJoint>, 2> kDamagedJointNames = {{
    {DamagedJoint::kShoulder, "shoulder"},
    {DamagedJoint::kElbow, "elbow"},
}};

// A missing lower segment leaves a stump as long as the segment is wide: what carries the leg's
// foot contact and the elbow, as the end of the upper segment would.
struct DamageConfig {
  DamageKind kind = DamageKind::kNone;
  DamagedLeg leg = DamagedLeg::kFrontLeft;
  DamagedJoint joint = DamagedJoint::kElbow;
  double angle = 0.0;     // deg, where a locked joint is held (within the joint's limits)
  double fraction = 0.5;  // of the torque limit (weak), or of the lower segment's length (short)
  bool operator==(const DamageConfig&) const = default;

  // Whether each scenario draws the leg.
  bool drawn() const { return kind != DamageKind::kNone && leg == DamagedLeg::kDrawn; }
  // The damage one scenario's walker has: this, on the scenario's leg if it is drawn (`drawn_leg`,
  // 0 to 3).
  DamageConfig in_scenario(int drawn_leg) const {
    DamageConfig d = *this;
    if (drawn()) d.leg = static_cast<DamagedLeg>(drawn_leg);
    return d;
  }
  int leg_index() const { return static_cast<int>(leg); }
  // The walker's joint index (2 leg + 0 for the shoulder, + 1 for the elbow).
  int joint_index() const { return 2 * leg_index() + static_cast<int>(joint); }
  bool strikes_joint() const { return kind == DamageKind::kLocked || kind == DamageKind::kWeak; }
};

}  // namespace evowalk
