#pragma once

#include <array>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <string_view>

#include "genome.hpp"
#include "names.hpp"
#include "walker.hpp"

namespace evowalk {

enum class ControllerKind { kSeed, kSine };

// The `[controller]` table.
struct ControllerConfig {
  ControllerKind kind = ControllerKind::kSeed;
  // A seed-controller joint has reached its target when within this many degrees of it.
  double reach_tolerance = 5.0;
  // Spring (N m/rad) and damper (N m s/rad) of every joint under the sine controller.
  double sine_spring = 300.0;
  double sine_damper = 10.0;
  // Gene ranges that differ from the defaults, by gene name: [lower, upper].
  std::map<std::string, std::array<double, 2>> ranges;
};

inline constexpr std::array<Named<ControllerKind>, 2> kControllerKindNames = {{
    {ControllerKind::kSeed, "seed"},
    {ControllerKind::kSine, "sine"},
}};
const char* controller_kind_name(ControllerKind kind);
// The kind called `name`, or nullopt.
std::optional<ControllerKind> parse_controller_kind(std::string_view name);

// The genes of a controller kind with their default ranges. `admissible`, if given, receives for
// each gene the widest range a job file may set (joint limits for angles, positive gains).
GeneSpec default_gene_spec(ControllerKind kind, const WalkerSpec& walker,
                           std::vector<std::array<double, 2>>* admissible = nullptr);

// The default gene spec of config.kind with config.ranges applied (already validated).
GeneSpec gene_spec(const ControllerConfig& config, const WalkerSpec& walker);

// Indices of the seed controller's genes, in the seed's order.
namespace seed_gene {
inline constexpr int kShoulderSpring = 0;
inline constexpr int kShoulderDamper = 1;
inline constexpr int kShoulderFront = 2;
inline constexpr int kShoulderBack = 3;
inline constexpr int kShoulderMiddle = 4;
inline constexpr int kElbowSpring = 5;
inline constexpr int kElbowDamper = 6;
inline constexpr int kElbowFront = 7;
inline constexpr int kElbowBack = 8;
inline constexpr int kLegTime = 9;
inline constexpr int kLegOrder = 10;  // genes 10-13
inline constexpr int kCount = 14;
}  // namespace seed_gene

// The seed's test-UI defaults, with the leg order 0,1,2,3.
Genome seed_default_genome();

// Where the active leg of the seed controller is in its stroke.
enum class LegPhase {
  kRest,        // start pose: shoulder middle, elbow straight
  kLift,        // shoulder to the back position, elbow bent: the foot leaves the ground
  kSwing,       // shoulder to the front position, elbow still bent
  kStraighten,  // elbow straightens (only once the shoulder reached the front)
  kPullBack,    // straight leg back to the middle: the stroke that drags the body forward
};

// Turns joint angles into joint drives, once per step.
class Controller {
 public:
  virtual ~Controller() = default;
  // Sets the drive of every joint for the step that starts at time t (s).
  virtual void update(double t, const std::array<double, kJoints>& angles,
                      std::array<JointDrive, kJoints>& drives) = 0;
  // The leg whose turn it is, or -1 for a controller without turns.
  virtual int active_leg() const { return -1; }
  // The stroke phase of a leg (kRest for a controller without phases).
  virtual LegPhase phase(int /*leg*/) const { return LegPhase::kRest; }
};

// Builds the controller of config.kind for a genome already validated against its gene spec.
std::unique_ptr<Controller> make_controller(const ControllerConfig& config, const Genome& genome);

}  // namespace evowalk
