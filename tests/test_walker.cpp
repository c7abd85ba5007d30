#include <btBulletDynamicsCommon.h>
#include <gtest/gtest.h>

#include <cmath>

#include "episode.hpp"
#include "test_support.hpp"
#include "walker.hpp"

namespace evowalk {
namespace {

constexpr double kDt = 1.0 / 240.0;
// Degrees a joint may pass its limit: a joint that reaches its stop at speed overshoots for a
// step before the stop's constraint catches it. Measured worst cases are about 4.3 (random
// genomes) and 8.6 (corners of the gene ranges, with the walker falling over).
constexpr double kRandomTolerance = 6.0;
constexpr double kExtremeTolerance = 10.0;

using testing::random_genomes;

EvalSettings settings_for(ControllerKind kind, double max_time) {
  EvalSettings s = default_settings();
  s.controller.kind = kind;
  s.genes = gene_spec(s.controller, s.walker);
  s.sim.max_time = max_time;
  return s;
}

// Tracks the worst excursion of any joint past its limits, independently of the metric.
class LimitWatcher final : public StepObserver {
 public:
  explicit LimitWatcher(const WalkerSpec& spec) : spec_(spec) {}
  void on_step(const StepView& view) override {
    for (int j = 0; j < kJoints; ++j) {
      const auto [lo, hi] = spec_.joint_limits_rad(j);
      const double a = view.angles[static_cast<std::size_t>(j)];
      worst = std::max(worst, std::max(a - hi, lo - a) * 180 / M_PI);
    }
  }
  double worst = 0;

 private:
  WalkerSpec spec_;
};

TEST(Walker, PositiveShoulderAngleSwingsTheLegBackward) {
  WalkerSpec spec;
  WalkerWorld world(spec);
  for (int i = 0; i < 240; ++i) {
    for (int j = 0; j < kJoints; ++j) {
      world.set_drive(j, {j == 0 ? 0.5 : 0.0, 500, 20}, kDt);
    }
    world.step(kDt);
  }
  EXPECT_NEAR(world.joint_angle(0), 0.5, 0.05);
  // Front-left upper leg (body 1) now hangs behind its shoulder, which is at body x + attach.
  const btTransform& body = world.body(0).getWorldTransform();
  const btVector3 upper_in_body = body.invXform(world.body(1).getCenterOfMassPosition());
  EXPECT_LT(upper_in_body.x(), spec.leg_attach[0] - 0.05);
}

TEST(Walker, StiffStandingPoseKeepsTheBodyUp) {
  WalkerSpec spec;
  WalkerWorld world(spec);
  double min_height = 1e9;
  double max_tilt = 0;
  for (int i = 0; i < 2400; ++i) {
    for (int j = 0; j < kJoints; ++j) world.set_drive(j, {0.0, 1000, 50}, kDt);
    world.step(kDt);
    min_height = std::min(min_height, world.body(0).getCenterOfMassPosition().y());
    max_tilt = std::max(max_tilt, std::acos(world.body(0).getWorldTransform().getBasis()[1][1]));
  }
  const double standing = spec.upper_leg_length + spec.lower_leg_length - spec.leg_attach[1];
  EXPECT_GT(min_height, 0.95 * standing);
  EXPECT_LT(max_tilt * 180 / M_PI, 2.0);
}

// evowalk's solver defaults are Bullet's own: a world built without them is the world before.
TEST(Walker, TheSolverDefaultsAreBulletsOwn) {
  const btContactSolverInfo bullet;
  const SolverSettings ours;
  EXPECT_EQ(ours.kind, SolverKind::kSequentialImpulse);
  EXPECT_EQ(ours.iterations, bullet.m_numIterations);
  EXPECT_EQ(ours.sor, bullet.m_sor);
  EXPECT_EQ(ours.warm_starting, bullet.m_warmstartingFactor);
  EXPECT_EQ(ours.row_order, RowOrder::kFixed);
  EXPECT_EQ(bullet.m_solverMode & SOLVER_RANDMIZE_ORDER, 0);
  EXPECT_NE(bullet.m_solverMode & SOLVER_USE_WARMSTARTING, 0);
}

// Every choice of the sequential impulse solver stands the walker on its feet, and the feet carry
// its weight as the foot-force sensor reads it: without warm starting too, which still writes the
// contacts' impulses back. NNCG blows up the shipped walker, and stands one 1,000 times heavier.
TEST(Walker, EverySolverStandsTheWalkerAndMeasuresItsFootForces) {
  for (const SolverSettings& solver :
       {SolverSettings{}, SolverSettings{.iterations = 5, .sor = 1.3},
        SolverSettings{.warm_starting = 0}, SolverSettings{.row_order = RowOrder::kRandomized},
        SolverSettings{.kind = SolverKind::kNncg}}) {
    for (const double scale : {1.0, 1000.0}) {
      SCOPED_TRACE(::testing::Message()
                   << name_of(kSolverKindNames, solver.kind) << " " << solver.iterations
                   << " iterations, sor " << solver.sor << ", warm " << solver.warm_starting << ", "
                   << name_of(kRowOrderNames, solver.row_order) << ", walker x" << scale);
      WalkerSpec spec;
      for (double* mass : {&spec.body_mass, &spec.head_mass, &spec.upper_leg_mass,
                           &spec.lower_leg_mass, &spec.torque_limit}) {
        *mass *= scale;
      }
      WalkerWorld world(spec, solver);
      for (int i = 0; i < 480; ++i) {
        for (int j = 0; j < kJoints; ++j) world.set_drive(j, {0.0, 1000 * scale, 50 * scale}, kDt);
        world.step(kDt);
      }
      const double height = world.position(0)[1];
      if (solver.kind == SolverKind::kNncg && scale == 1) {
        EXPECT_FALSE(std::isfinite(height));
        continue;
      }
      const double standing = spec.upper_leg_length + spec.lower_leg_length - spec.leg_attach[1];
      EXPECT_GT(height, 0.95 * standing);
      double carried = 0;
      for (double f : world.foot_forces()) carried += f;
      const double weight = spec.total_mass() * 9.81;
      EXPECT_NEAR(carried, weight, 0.1 * weight);
    }
  }
}

TEST(Walker, LegsCollideOnlyWithTheGround) {
  WalkerWorld world(WalkerSpec{});
  const auto* body = world.body(0).getBroadphaseHandle();
  for (int b = 1; b < kBodies; ++b) {
    const auto* leg = world.body(b).getBroadphaseHandle();
    // Bullet pairs two objects only if each one's group is in the other's mask.
    EXPECT_EQ(leg->m_collisionFilterGroup & body->m_collisionFilterMask, 0) << body_name(b);
    for (int other = 1; other < kBodies; ++other) {
      const auto* o = world.body(other).getBroadphaseHandle();
      EXPECT_EQ(leg->m_collisionFilterGroup & o->m_collisionFilterMask, 0);
    }
  }
}

TEST(Walker, JointsStayWithinLimitsOverRandomEpisodes) {
  for (ControllerKind kind : {ControllerKind::kSeed, ControllerKind::kSine}) {
    EvalSettings s = settings_for(kind, 20);
    s.sim.progress_window = 0;
    for (const Genome& g : random_genomes(s.genes, 24, 11)) {
      LimitWatcher watcher(s.walker);
      const EvalResult r = evaluate(s, g, &watcher);
      EXPECT_LT(watcher.worst, kRandomTolerance) << format_genome(g);
      EXPECT_DOUBLE_EQ(r.max_limit_excess, std::max(0.0, watcher.worst));
    }
  }
}

// 200 random valid genomes of each controller never blow up.
TEST(Walker, NoInvalidResultForRandomGenomes) {
  for (ControllerKind kind : {ControllerKind::kSeed, ControllerKind::kSine}) {
    const EvalSettings s = settings_for(kind, 20);
    const auto genomes = random_genomes(s.genes, 200, 5);
    const auto results = evaluate_batch(s, genomes, 2);
    for (std::size_t k = 0; k < results.size(); ++k) {
      EXPECT_TRUE(results[k].valid) << format_genome(genomes[k]);
      EXPECT_TRUE(std::isfinite(results[k].fitness));
      EXPECT_GT(results[k].min_height, 0.0);
    }
  }
}

// Stiffest springs with weakest dampers, and the other corners of the ranges, stay valid.
TEST(Walker, ExtremeGenesNeverCrash) {
  const EvalSettings s = settings_for(ControllerKind::kSeed, 20);
  std::vector<Genome> corners;
  for (int mask = 0; mask < 16; ++mask) {
    Genome g = seed_default_genome();
    for (int k = 0; k < 10; ++k) {
      const Gene& gene = s.genes.genes[static_cast<std::size_t>(k)];
      // Springs (0, 5) take the bit 0 corner, dampers (1, 6) the bit 1 corner, and so on.
      const int bit = k == 0 || k == 5 ? 0 : k == 1 || k == 6 ? 1 : k == 9 ? 2 : 3;
      g[static_cast<std::size_t>(k)] = (mask >> bit) & 1 ? gene.upper : gene.lower;
    }
    corners.push_back(g);
  }
  for (const auto& r : evaluate_batch(s, corners, 2)) {
    EXPECT_TRUE(r.valid);
    EXPECT_LT(r.max_limit_excess, kExtremeTolerance);
    EXPECT_TRUE(std::isfinite(r.energy));
  }
}

TEST(Walker, BlowUpIsAnInvalidResultNotACrash) {
  EvalSettings s = settings_for(ControllerKind::kSeed, 20);
  // Any motion faster than 1 mm/s counts as an explosion here, so the first swing trips it.
  s.sim.blowup_speed = 1e-3;
  const EvalResult r = evaluate(s, seed_default_genome());
  EXPECT_FALSE(r.valid);
  EXPECT_EQ(r.termination, Termination::kBlowUp);
  EXPECT_EQ(r.fitness, 0.0);
  EXPECT_LT(r.steps, 240);
  // What describes the episode stays finite, so it can be logged and plotted.
  for (double v : {r.mean_height, r.min_height, r.mean_tilt, r.max_tilt, r.energy, r.sim_time}) {
    EXPECT_TRUE(std::isfinite(v));
  }
}

}  // namespace
}  // namespace evowalk
