// The per-core peer benchmark (bench/peer_mujoco.cpp): its MuJoCo walker is evowalk's walker,
// and both engines did comparable work when it reports their speeds.
#include <btBulletDynamicsCommon.h>
#include <gtest/gtest.h>
#include <mujoco/mujoco.h>

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <string>
#include <utility>
#include <vector>

#include "test_support.hpp"
#include "walker.hpp"

namespace evowalk {
namespace {

using testing::run_command;
using testing::ScratchDir;

std::string peer(const std::string& args) { return std::string(EVOWALK_PEER_MUJOCO) + " " + args; }

TEST(PeerMujoco, TheMujocoWalkerHasEvowalksMassesJointsAndGait) {
  ScratchDir dir;
  const std::string mjcf = dir.path("walker.xml");
  const auto out = run_command(peer("--genomes 1 --steps 240 --repeats 1 --json --mjcf " + mjcf +
                                    " 2>" + dir.path("stderr")));
  ASSERT_EQ(out.code, 0) << out.output;
  const auto report = nlohmann::json::parse(out.output);

  // The model file loads in MuJoCo and is, body for body and joint for joint, Bullet's walker.
  char error[1000] = "";
  mjModel* m = mj_loadXML(mjcf.c_str(), nullptr, error, sizeof error);
  ASSERT_NE(m, nullptr) << error;
  mjData* d = mj_makeData(m);
  mj_kinematics(m, d);
  const WalkerSpec spec;
  const WalkerWorld world(spec);
  for (int b = 0; b < kBodies; ++b) {
    const int id = mj_name2id(m, mjOBJ_BODY, body_name(b));
    ASSERT_GE(id, 0) << body_name(b);
    const auto position = world.position(b);
    const btVector3& inertia = world.body(b).getLocalInertia();
    for (int k = 0; k < 3; ++k) {
      EXPECT_NEAR(d->xipos[3 * id + k], position[k], 1e-12) << body_name(b);
      EXPECT_NEAR(m->body_inertia[3 * id + k], inertia[k], 1e-12) << body_name(b);
    }
    EXPECT_NEAR(m->body_mass[id], 1 / world.body(b).getInvMass(), 1e-12) << body_name(b);
  }
  for (int j = 0; j < kJoints; ++j) {
    const int id = mj_name2id(m, mjOBJ_JOINT, joint_name(j));
    ASSERT_GE(id, 0) << joint_name(j);
    const auto limits = spec.joint_limits_rad(j);
    EXPECT_NEAR(m->jnt_range[2 * id], limits[0], 1e-12) << joint_name(j);
    EXPECT_NEAR(m->jnt_range[2 * id + 1], limits[1], 1e-12) << joint_name(j);
    // The pivot: the top of the segment the joint turns, where Bullet's hinge holds it.
    const int segment = 1 + j;
    const double half = (j % 2 == 0 ? spec.upper_leg_length : spec.lower_leg_length) / 2;
    const auto top = world.position(segment);
    EXPECT_NEAR(d->xanchor[3 * id], top[0], 1e-12) << joint_name(j);
    EXPECT_NEAR(d->xanchor[3 * id + 1], top[1] + half, 1e-12) << joint_name(j);
    EXPECT_NEAR(d->xanchor[3 * id + 2], top[2], 1e-12) << joint_name(j);
  }
  // A positive shoulder angle swings the leg backward (-x), as in evowalk.
  const int foot = mj_name2id(m, mjOBJ_BODY, body_name(2));
  const double hanging_x = d->xipos[3 * foot];
  d->qpos[m->jnt_qposadr[mj_name2id(m, mjOBJ_JOINT, joint_name(0))]] = 0.3;
  mj_kinematics(m, d);
  EXPECT_LT(d->xipos[3 * foot], hanging_x - 0.1);
  // Only the ground touches the walker, with Bullet's friction (the product of the two).
  const int ground = 0;
  EXPECT_EQ(m->geom_bodyid[ground], 0);
  for (int g = 1; g < m->ngeom; ++g) {
    const auto touch = [&](int a, int c) {
      return (m->geom_contype[a] & m->geom_conaffinity[c]) ||
             (m->geom_contype[c] & m->geom_conaffinity[a]);
    };
    EXPECT_TRUE(touch(g, ground));
    for (int other = 1; other < m->ngeom; ++other) EXPECT_FALSE(touch(g, other));
    const double own = m->geom_bodyid[g] == mj_name2id(m, mjOBJ_BODY, "body") ? spec.body_friction
                                                                              : spec.leg_friction;
    EXPECT_NEAR(std::max(m->geom_friction[3 * g], m->geom_friction[3 * ground]),
                own * spec.ground_friction, 1e-12);
  }
  mj_deleteData(d);
  mj_deleteModel(m);

  // The seed's default gait for one second: both walkers stand, on their feet, and have moved
  // alike (a mirrored leg or a missing contact would tip one of them over or drive it backward).
  EXPECT_EQ(report["evowalk"]["fallen"], 0.0);
  EXPECT_EQ(report["mujoco_euler"]["fallen"], 0.0);
  EXPECT_EQ(report["mujoco_implicit"]["fallen"], 0.0);
  EXPECT_GE(report["mujoco_euler"]["contacts_per_step"].get<double>(), 3.0);
  const double ours = report["evowalk"]["mean_distance"];
  EXPECT_NEAR(report["mujoco_euler"]["mean_distance"].get<double>(), ours, 0.05);
  EXPECT_NEAR(report["mujoco_implicit"]["mean_distance"].get<double>(), ours, 0.05);
  EXPECT_GT(report["evowalk_steps_per_s"].get<double>(), 0);
  EXPECT_GT(report["mujoco_euler_steps_per_s"].get<double>(), 0);
  EXPECT_TRUE(report["bullet_double_precision"].get<bool>());
  EXPECT_EQ(report["mujoco_warnings"], 0);
  for (const char* engine : {"evowalk", "mujoco_euler", "mujoco_implicit"}) {
    EXPECT_LT(report[engine]["limit_excess_deg"].get<double>(), 10) << engine;
    EXPECT_LT(report[engine]["penetration_mm"].get<double>(), 5) << engine;
  }
  EXPECT_LT(report["evowalk"]["joint_gap_mm"].get<double>(), 5);
  EXPECT_GE(report["evowalk"]["contacts_per_step"].get<double>(), 3.0);
}

// The solver's options are the [sim] keys', applied to evowalk's world and reported; bad values
// are refused naming the option.
TEST(PeerMujoco, AppliesBulletsSolverSettingsAndRefusesBadOnes) {
  const std::string run = "--genomes 3 --steps 240 --repeats 1 --json";
  const auto plain = run_command(peer(run + " 2>/dev/null"));
  ASSERT_EQ(plain.code, 0) << plain.output;
  const auto tuned =
      run_command(peer(run + " --iterations 7 --sor 1.3 --warm-starting 1 --row-order "
                             "randomized 2>/dev/null"));
  ASSERT_EQ(tuned.code, 0) << tuned.output;
  const auto a = nlohmann::json::parse(plain.output), b = nlohmann::json::parse(tuned.output);
  EXPECT_EQ(a["solver"], "sequential_impulse");
  EXPECT_EQ(a["sor"], 1.0);
  EXPECT_EQ(a["warm_starting"], 0.85);
  EXPECT_EQ(a["row_order"], "fixed");
  EXPECT_EQ(b["solver_iterations"], 7);
  EXPECT_EQ(b["sor"], 1.3);
  EXPECT_EQ(b["warm_starting"], 1.0);
  EXPECT_EQ(b["row_order"], "randomized");
  EXPECT_NE(a["evowalk"]["distances"], b["evowalk"]["distances"]);
  EXPECT_EQ(b["evowalk"]["invalid"], 0.0);
  // NNCG blows up the shipped walker (walker.hpp): the report says so.
  const auto nncg = run_command(peer(run + " --solver nncg 2>/dev/null"));
  ASSERT_EQ(nncg.code, 0) << nncg.output;
  EXPECT_EQ(nlohmann::json::parse(nncg.output)["solver"], "nncg");
  EXPECT_EQ(nlohmann::json::parse(nncg.output)["evowalk"]["invalid"], 1.0);

  for (const auto& [option, message] : std::vector<std::pair<std::string, std::string>>{
           {"--sor 2.5", "--sor"},
           {"--warm-starting -1", "--warm-starting"},
           {"--solver pgs", "--solver"},
           {"--row-order shuffled", "--row-order"},
           {"--solver nncg --row-order randomized", "\"randomized\" needs the solver"}}) {
    const auto out = run_command(peer("--steps 10 --repeats 1 " + option + " 2>&1"));
    EXPECT_NE(out.code, 0) << option;
    EXPECT_CONTAINS(out.output, message) << option;
  }
}

TEST(PeerMujoco, RefusesAJobWithAnotherControllerNamingWhy) {
  const auto out = run_command(peer("--set controller.kind=sine --steps 10 --repeats 1 2>&1"));
  EXPECT_EQ(out.code, 2) << out.output;
  EXPECT_CONTAINS(out.output, "seed controller");
}

}  // namespace
}  // namespace evowalk
