// Per-core speed of evowalk's walker against the same walker in MuJoCo, measured side by side.
//
// The MuJoCo model is built from evowalk's own Bullet world, so the two match by construction:
// - Bodies: the body (its box and head capsule, one body as in Bullet) and eight leg segments,
//   each with the mass, centre of mass and principal inertia Bullet gives it (the body's inertia
//   is Bullet's, head capsule approximated as Bullet approximates it), placed where Bullet
//   places them at the start.
// - Joints: the eight hinges at the same pivots, about the same axis (-z), with the same limits.
//   The body hangs on a free joint: 6 + 8 degrees of freedom, where Bullet has 9 bodies of 6
//   held together by 8 hinge constraints.
// - Contacts: the same boxes and capsule against the plane y = 0, gravity along -y; the walker's
//   own parts never touch each other (as in Bullet, where legs touch only the ground). MuJoCo
//   takes the larger friction of a pair, Bullet the product, so each geom gets the product and
//   the plane the smallest of them.
// - Drives: one actuator per joint, its spring k, damper c and target set from evowalk's
//   controller every step, from the same genome. MuJoCo runs it two ways (see Damping): Euler with
//   the damper as joint damping (MuJoCo's fastest; the torque limit bounds the spring alone), and
//   the implicit integrator with force k (target - q) - c qdot bounded as a whole by the torque
//   limit, which is evowalk's drive law (Bullet's drive row is implicit in spring and damper).
// - Solver: MuJoCo's defaults (Newton, pyramidal cones, up to 100 iterations, tolerance 1e-8),
//   the job's timestep (1/240 s).
//
// Each measurement runs GENOMES episodes of STEPS steps (the seed's default genome, then random
// ones, as a generation 0 would hold) in each of three loops, interleaved so that a drifting
// machine load hits all alike:
// - evowalk's evaluation: evaluate() as a run calls it (a fresh world, controller, drives,
//   stepping, metrics, termination checks);
// - MuJoCo, Euler: mj_resetData, then the controller, the actuators' parameters and mj_step;
// - MuJoCo, implicit: the same.
// Rates are medians over the repeats; ratios are medians of each repeat's paired ratios. The
// report also says how the walkers moved (mean distance, the share that fell), the contacts per
// step (Bullet's contact points, MuJoCo's contacts) and MuJoCo's constraint rows and warnings, so
// a model that fell through the floor or went unstable would show.
//
// Built by CMake as evowalk-peer-mujoco where Debian's libmujoco-dev is installed (a benchmark
// dependency only), and as evowalk-peer-mujoco-float against Bullet in single precision:
//   cmake --build --preset release --target evowalk-peer-mujoco evowalk-peer-mujoco-float
//   build/release/evowalk-peer-mujoco [--job JOB.toml] [--set KEY=VALUE]... [--json]
//       [--iterations N] [--solver S] [--sor X] [--warm-starting X] [--row-order O]
// The solver's options are the [sim] keys of the same names, applied over the job's.
// jobs/studies/mujoco_peer.py runs it over Bullet's solver settings and both precisions.

#include <btBulletDynamicsCommon.h>
#include <mujoco/mujoco.h>

#include <fmt/format.h>
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <array>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <memory>
#include <numbers>
#include <stdexcept>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "episode.hpp"
#include "error.hpp"
#ifndef EVOWALK_PEER_FLOAT
#include "job.hpp"
#endif
#include "random.hpp"
#include "walker.hpp"

namespace {

using evowalk::kBodies;
using evowalk::kJoints;
using evowalk::kLegs;

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 == 1 ? v[n / 2] : (v[n / 2 - 1] + v[n / 2]) / 2;
}

double seconds_since(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

// The names of an enum's table (names.hpp), the choices of an option that takes one.
template <typename Table>
std::vector<std::string> option_choices(const Table& table) {
  const std::vector<std::string_view> names = evowalk::names_of(table);
  return {names.begin(), names.end()};
}

std::string vec3(const std::array<double, 3>& v) {
  return fmt::format("{:.17g} {:.17g} {:.17g}", v[0], v[1], v[2]);
}

std::array<double, 3> minus(const std::array<double, 3>& a, const std::array<double, 3>& b) {
  return {a[0] - b[0], a[1] - b[1], a[2] - b[2]};
}

// The MJCF text of the walker of `spec`, read off a fresh Bullet world of it.
std::string walker_mjcf(const evowalk::WalkerSpec& spec, double timestep) {
  const evowalk::WalkerWorld world(spec);
  const std::vector<evowalk::Primitive> prims = evowalk::walker_primitives(spec);
  const double ground = spec.ground_friction;
  const double smallest = std::min(spec.leg_friction, spec.body_friction) * ground;

  auto inertial = [&](int b) {
    const btRigidBody& body = world.body(b);
    const btVector3& i = body.getLocalInertia();
    return fmt::format(
        R"(<inertial pos="0 0 0" mass="{:.17g}" diaginertia="{:.17g} {:.17g} {:.17g}"/>)",
        1 / body.getInvMass(), i.x(), i.y(), i.z());
  };
  auto geoms = [&](int b, double friction) {
    std::string text;
    for (const evowalk::Primitive& p : prims) {
      if (p.body != b) continue;
      const std::string common =
          fmt::format(R"(contype="1" conaffinity="0" friction="{:.17g} 0.005 0.0001")", friction);
      if (p.kind == evowalk::Primitive::Kind::kBox) {
        text += fmt::format(R"(<geom type="box" pos="{}" size="{}" {}/>)", vec3(p.offset),
                            vec3(p.size), common);
      } else {
        const double half = p.size[1];
        text += fmt::format(
            R"(<geom type="capsule" fromto="{:.17g} {:.17g} {:.17g} {:.17g} {:.17g} {:.17g}" size="{:.17g}" {}/>)",
            p.offset[0] - half, p.offset[1], p.offset[2], p.offset[0] + half, p.offset[1],
            p.offset[2], p.size[0], common);
      }
    }
    return text;
  };

  std::string legs;
  std::string actuators;
  for (int leg = 0; leg < kLegs; ++leg) {
    const int upper = 1 + 2 * leg;
    const int lower = upper + 1;
    const auto [sh_lo, sh_hi] = spec.shoulder_limits;
    const auto [el_lo, el_hi] = spec.elbow_limits;
    legs += fmt::format(
        R"(<body name="{}" pos="{}">{}<joint name="{}" type="hinge" axis="0 0 -1" pos="0 {:.17g} 0" limited="true" range="{:.17g} {:.17g}"/>{})"
        R"(<body name="{}" pos="{}">{}<joint name="{}" type="hinge" axis="0 0 -1" pos="0 {:.17g} 0" limited="true" range="{:.17g} {:.17g}"/>{}</body></body>)",
        evowalk::body_name(upper), vec3(minus(world.position(upper), world.position(0))),
        inertial(upper), evowalk::joint_name(2 * leg), spec.upper_leg_length / 2, sh_lo, sh_hi,
        geoms(upper, spec.leg_friction * ground), evowalk::body_name(lower),
        vec3(minus(world.position(lower), world.position(upper))), inertial(lower),
        evowalk::joint_name(2 * leg + 1), spec.lower_leg_length / 2, el_lo, el_hi,
        geoms(lower, spec.leg_friction * ground));
  }
  for (int j = 0; j < kJoints; ++j) {
    actuators += fmt::format(
        R"(<general joint="{}" gaintype="fixed" gainprm="0" biastype="affine" biasprm="0 0 0" forcelimited="true" forcerange="{:.17g} {:.17g}"/>)",
        evowalk::joint_name(j), -spec.torque_limit, spec.torque_limit);
  }
  return fmt::format(
      R"(<mujoco model="evowalk"><compiler angle="degree" inertiafromgeom="false"/>)"
      R"(<option timestep="{:.17g}" gravity="0 -9.81 0"/>)"
      R"(<worldbody><geom type="plane" size="0 0 1" zaxis="0 1 0" contype="0" conaffinity="1" friction="{:.17g} 0.005 0.0001"/>)"
      R"(<body name="body" pos="{}"><freejoint/>{}{}{}</body></worldbody>)"
      R"(<actuator>{}</actuator></mujoco>)",
      timestep, smallest, vec3(world.position(0)), inertial(0),
      geoms(0, spec.body_friction * ground), legs, actuators);
}

// MuJoCo's warnings, which by default it prints to stdout and appends to MUJOCO_LOG.TXT: the
// count is reported instead (each is also counted in mjData, where the episodes add them up).
int g_mujoco_warnings = 0;
void count_mujoco_warning(const char*) { ++g_mujoco_warnings; }

// A MuJoCo model loaded from MJCF text held in memory.
struct MujocoModel {
  explicit MujocoModel(const std::string& xml) {
    auto vfs = std::make_unique<mjVFS>();
    mj_defaultVFS(vfs.get());
    const char* name = "walker.xml";
    if (mj_makeEmptyFileVFS(vfs.get(), name, static_cast<int>(xml.size())) != 0) {
      throw std::runtime_error("MuJoCo: cannot make the model's file in memory");
    }
    std::memcpy(vfs->filedata[vfs->nfile - 1], xml.data(), xml.size());
    char error[1000] = "";
    model = mj_loadXML(name, vfs.get(), error, sizeof error);
    mj_deleteVFS(vfs.get());
    if (model == nullptr) throw std::runtime_error(fmt::format("MuJoCo: {}", error));
    for (int j = 0; j < kJoints; ++j) {
      const int id = mj_name2id(model, mjOBJ_JOINT, evowalk::joint_name(j));
      qpos[j] = model->jnt_qposadr[id];
      qvel[j] = model->jnt_dofadr[id];
    }
  }
  ~MujocoModel() { mj_deleteModel(model); }
  MujocoModel(const MujocoModel&) = delete;
  MujocoModel& operator=(const MujocoModel&) = delete;

  mjModel* model = nullptr;
  std::array<int, kJoints> qpos{};
  std::array<int, kJoints> qvel{};
};

// How MuJoCo is told about the drives' damping.
enum class Damping {
  // Euler integration with the damper as the joint's damping, which Euler treats implicitly; the
  // torque limit bounds the spring's torque alone. MuJoCo's fastest way to run this drive.
  kJointEuler,
  // The implicit integrator with the damper in the actuator, k (target - q) - c qdot bounded as a
  // whole by the torque limit: the drive law of evowalk, at the cost of the velocity derivatives.
  kActuatorImplicit,
};

// What a set of episodes did: steps/s, and how the walkers moved, to show the engines did
// comparable work (a walker lying on its body has fewer contacts).
struct Motion {
  double rate = 0;                // steps/s
  double distance = 0;            // mean over the episodes, m along +x
  double fallen = 0;              // share of episodes whose body sank below half its start height
  double invalid = 0;             // evowalk: share of episodes that blew up (invalid, fitness 0)
  double contacts = 0;            // contacts per step (Bullet: its contact points)
  double rows = 0;                // MuJoCo: constraint rows per step
  std::vector<double> distances;  // each episode's
  std::vector<bool> falls;        // each episode's: did it fall
  // Physical fidelity, measured in a separate pass that is not timed (see Fidelity).
  double joint_gap_mm = 0;      // per step the widest gap at a hinge's pivot, mean over steps
  double penetration_mm = 0;    // per step the deepest point of the walker below the ground, mean
  double limit_excess_deg = 0;  // the furthest any joint went past its limit
  int warnings = 0;             // MuJoCo: warnings raised (an unstable step resets its state)
};

std::array<double, 3> rotate(const std::array<double, 4>& q, const std::array<double, 3>& v) {
  // q = (x, y, z, w): v + 2 w (u x v) + 2 u x (u x v), u the vector part.
  const std::array<double, 3> u = {q[0], q[1], q[2]};
  const auto cross = [](const std::array<double, 3>& a, const std::array<double, 3>& b) {
    return std::array<double, 3>{a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2],
                                 a[0] * b[1] - a[1] * b[0]};
  };
  const auto t = cross(u, v);
  const auto tt = cross(u, t);
  return {v[0] + 2 * (q[3] * t[0] + tt[0]), v[1] + 2 * (q[3] * t[1] + tt[1]),
          v[2] + 2 * (q[3] * t[2] + tt[2])};
}

// Watches a Bullet episode: the hinges' pivots as each of their two bodies carries them (in a
// solved step they coincide), and the walker's corners against the ground y = 0.
class Fidelity final : public evowalk::StepObserver {
 public:
  explicit Fidelity(const evowalk::WalkerSpec& spec) : prims_(evowalk::walker_primitives(spec)) {
    const evowalk::WalkerWorld world(spec);
    for (int leg = 0; leg < kLegs; ++leg) {
      const int upper = 1 + 2 * leg;
      const auto& top = world.position(upper);
      pivots_[2 * leg] = {
          0,
          upper,
          minus({top[0], top[1] + spec.upper_leg_length / 2, top[2]}, world.position(0)),
          {0, spec.upper_leg_length / 2, 0}};
      pivots_[2 * leg + 1] = {
          upper, upper + 1, {0, -spec.upper_leg_length / 2, 0}, {0, spec.lower_leg_length / 2, 0}};
    }
  }

  void on_step(const evowalk::StepView& view) override {
    if (view.step == 0) return;
    const auto at = [&](int b, const std::array<double, 3>& local) {
      const auto r = rotate(view.world.orientation(b), local);
      const auto x = view.world.position(b);
      return std::array<double, 3>{x[0] + r[0], x[1] + r[1], x[2] + r[2]};
    };
    double gap = 0;
    for (const Pivot& p : pivots_) {
      const auto d = minus(at(p.parent, p.in_parent), at(p.child, p.in_child));
      gap = std::max(gap, std::sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]));
    }
    double lowest = 0;
    for (const evowalk::Primitive& prim : prims_) {
      if (prim.kind == evowalk::Primitive::Kind::kBox) {
        for (int corner = 0; corner < 8; ++corner) {
          const std::array<double, 3> c = {
              prim.offset[0] + ((corner & 1) ? prim.size[0] : -prim.size[0]),
              prim.offset[1] + ((corner & 2) ? prim.size[1] : -prim.size[1]),
              prim.offset[2] + ((corner & 4) ? prim.size[2] : -prim.size[2])};
          lowest = std::min(lowest, at(prim.body, c)[1]);
        }
      } else {
        for (double end : {-prim.size[1], prim.size[1]}) {
          const std::array<double, 3> c = {prim.offset[0] + end, prim.offset[1], prim.offset[2]};
          lowest = std::min(lowest, at(prim.body, c)[1] - prim.size[0]);
        }
      }
    }
    gap_sum_ += gap;
    depth_sum_ += -lowest;
    contact_sum_ += view.world.contact_points();
    ++steps_;
  }

  double mean_gap() const { return steps_ > 0 ? gap_sum_ / static_cast<double>(steps_) : 0; }
  double mean_depth() const { return steps_ > 0 ? depth_sum_ / static_cast<double>(steps_) : 0; }
  double mean_contacts() const {
    return steps_ > 0 ? contact_sum_ / static_cast<double>(steps_) : 0;
  }

 private:
  struct Pivot {
    int parent;
    int child;
    std::array<double, 3> in_parent;
    std::array<double, 3> in_child;
  };
  std::vector<evowalk::Primitive> prims_;
  std::array<Pivot, kJoints> pivots_{};
  double gap_sum_ = 0;
  double depth_sum_ = 0;
  double contact_sum_ = 0;
  std::int64_t steps_ = 0;
};

// Runs the episodes in MuJoCo; with `measure`, also its penetration and limit excess (an untimed
// pass: its rate is not reported).
Motion run_mujoco(MujocoModel& mj, Damping damping, const evowalk::EvalSettings& s,
                  const std::vector<evowalk::Genome>& genomes, int steps, bool measure = false) {
  mjModel* m = mj.model;
  m->opt.integrator = damping == Damping::kJointEuler ? mjINT_EULER : mjINT_IMPLICIT;
  mjData* d = mj_makeData(m);
  evowalk::Senses senses;  // the seed controller reads the clock and the joint angles
  std::array<evowalk::JointDrive, kJoints> drives{};
  const bool in_joint = damping == Damping::kJointEuler;
  Motion motion;
  const auto start = std::chrono::steady_clock::now();
  for (const evowalk::Genome& genome : genomes) {
    mj_resetData(m, d);
    const auto controller = evowalk::make_controller(s.controller, s.walker, genome);
    const double start_x = d->qpos[0];
    const double start_y = d->qpos[1];
    double lowest = start_y;
    for (int step = 0; step < steps; ++step) {
      for (int j = 0; j < kJoints; ++j) senses.angles[j] = d->qpos[mj.qpos[j]];
      senses.time = step * s.sim.timestep;
      controller->update(senses, drives);
      for (int j = 0; j < kJoints; ++j) {
        m->actuator_gainprm[j * mjNGAIN] = drives[j].spring;
        m->actuator_biasprm[j * mjNBIAS + 1] = -drives[j].spring;
        m->actuator_biasprm[j * mjNBIAS + 2] = in_joint ? 0 : -drives[j].damper;
        m->dof_damping[mj.qvel[j]] = in_joint ? drives[j].damper : 0;
        d->ctrl[j] = drives[j].target;
      }
      mj_step(m, d);
      lowest = std::min(lowest, d->qpos[1]);
      motion.contacts += d->ncon;
      motion.rows += d->nefc;
      if (measure) {
        double depth = 0;
        for (int c = 0; c < d->ncon; ++c) depth = std::max(depth, -d->contact[c].dist);
        motion.penetration_mm += depth * 1e3;
        for (int j = 0; j < kJoints; ++j) {
          const int id = m->dof_jntid[mj.qvel[j]];
          const double q = d->qpos[mj.qpos[j]];
          const double excess = std::max(q - m->jnt_range[2 * id + 1], m->jnt_range[2 * id] - q);
          motion.limit_excess_deg =
              std::max(motion.limit_excess_deg, excess * 180 / std::numbers::pi);
        }
      }
    }
    for (const mjWarningStat& warning : d->warning) motion.warnings += warning.number;
    motion.distances.push_back(d->qpos[0] - start_x);
    motion.distance += motion.distances.back();
    motion.falls.push_back(lowest < start_y / 2);
    motion.fallen += motion.falls.back() ? 1 : 0;
  }
  const double total = static_cast<double>(steps) * static_cast<double>(genomes.size());
  motion.rate = total / seconds_since(start);
  motion.distance /= static_cast<double>(genomes.size());
  motion.fallen /= static_cast<double>(genomes.size());
  motion.contacts /= total;
  motion.rows /= total;
  motion.penetration_mm /= total;
  mj_deleteData(d);
  return motion;
}

// evowalk's evaluation of each genome, as a run calls it, in episodes of `steps` steps.
Motion run_evaluation(const evowalk::EvalSettings& s, const std::vector<evowalk::Genome>& genomes) {
  Motion motion;
  double total = 0;
  const double start_y = evowalk::WalkerWorld(s.walker).position(0)[1];
  const auto start = std::chrono::steady_clock::now();
  for (const evowalk::Genome& genome : genomes) {
    const evowalk::EvalResult r = evowalk::evaluate(s, genome);
    total += static_cast<double>(r.steps);
    motion.distances.push_back(r.distance);
    motion.distance += r.distance;
    motion.falls.push_back(r.min_height < start_y / 2);
    motion.fallen += motion.falls.back() ? 1 : 0;
    motion.invalid += r.valid ? 0 : 1;
  }
  motion.rate = total / seconds_since(start);
  motion.distance /= static_cast<double>(genomes.size());
  motion.fallen /= static_cast<double>(genomes.size());
  motion.invalid /= static_cast<double>(genomes.size());
  return motion;
}

// The episodes of run_evaluation once more, watched by Fidelity (untimed).
void measure_evaluation(const evowalk::EvalSettings& s, const std::vector<evowalk::Genome>& genomes,
                        Motion& motion) {
  double gap = 0;
  double depth = 0;
  double contacts = 0;
  for (const evowalk::Genome& genome : genomes) {
    Fidelity fidelity(s.walker);
    const evowalk::EvalResult r = evowalk::evaluate(s, genome, &fidelity);
    gap += fidelity.mean_gap();
    depth += fidelity.mean_depth();
    contacts += fidelity.mean_contacts();
    motion.limit_excess_deg = std::max(motion.limit_excess_deg, r.max_limit_excess);
  }
  motion.joint_gap_mm = gap / static_cast<double>(genomes.size()) * 1e3;
  motion.penetration_mm = depth / static_cast<double>(genomes.size()) * 1e3;
  motion.contacts = contacts / static_cast<double>(genomes.size());
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"evowalk's walker against the same walker in MuJoCo, steps/s on one core"};
  std::string job_path;
  std::vector<std::string> sets;
  std::string mjcf_path;
  int steps = 1200;
  int genomes_count = 16;
  int repeats = 5;
  int iterations = 0;
  std::string solver, row_order;
  double sor = 0, warm_starting = 0;
  bool json = false;
  app.add_option("--job", job_path, "Job file (TOML) whose walker, sim and controller to use");
  app.add_option("--set", sets, "Override a job key, KEY=VALUE");
  app.add_option("--steps", steps, "Steps per episode")->check(CLI::Range(10, 100000000));
  app.add_option("--genomes", genomes_count,
                 "Episodes per measurement: the seed's default genome, then random ones")
      ->check(CLI::Range(1, 100000));
  app.add_option("--repeats", repeats, "Measurements per figure (median)")
      ->check(CLI::Range(1, 1000));
  app.add_option("--iterations", iterations, "Bullet's solver iterations (default: the job's)")
      ->check(CLI::Range(1, 1000));
  app.add_option("--solver", solver, "Bullet's constraint solver (default: the job's)")
      ->check(CLI::IsMember(option_choices(evowalk::kSolverKindNames)));
  app.add_option("--sor", sor, "Bullet's over-relaxation of contacts (default: the job's)")
      ->check(CLI::Range(evowalk::kSorRange[0], evowalk::kSorRange[1]));
  app.add_option("--warm-starting", warm_starting,
                 "Share of a contact's last impulse Bullet starts from (default: the job's)")
      ->check(CLI::Range(evowalk::kWarmStartingRange[0], evowalk::kWarmStartingRange[1]));
  app.add_option("--row-order", row_order,
                 "The order Bullet's solver sweeps the rows in (default: the job's)")
      ->check(CLI::IsMember(option_choices(evowalk::kRowOrderNames)));
  app.add_option("--mjcf", mjcf_path, "Also write the MuJoCo model (MJCF) to this file");
  app.add_flag("--json", json, "Print the figures as one JSON object");
  CLI11_PARSE(app, argc, argv);
  mju_user_warning = count_mujoco_warning;

  try {
#ifdef EVOWALK_PEER_FLOAT
    if (!job_path.empty() || !sets.empty()) {
      throw evowalk::InputError(
          "the single-precision build runs the default walker: no --job, --set");
    }
    evowalk::EvalSettings s = evowalk::default_settings();
#else
    const evowalk::Job job = job_path.empty() ? evowalk::parse_job("", "(defaults)", sets)
                                              : evowalk::load_job(job_path, sets);
    evowalk::EvalSettings s = job.eval;
#endif
    if (iterations > 0) s.sim.solver_iterations = iterations;
    if (!solver.empty()) s.sim.solver = *evowalk::parse_name(evowalk::kSolverKindNames, solver);
    if (app.count("--sor") > 0) s.sim.sor = sor;
    if (app.count("--warm-starting") > 0) s.sim.warm_starting = warm_starting;
    if (!row_order.empty()) {
      s.sim.row_order = *evowalk::parse_name(evowalk::kRowOrderNames, row_order);
    }
    if (!evowalk::solver_takes_order(s.sim.solver, s.sim.row_order)) {
      throw evowalk::InputError(
          "the row order \"randomized\" needs the solver \"sequential_impulse\": Bullet's NNCG "
          "solver keeps each row's conjugate direction at the row's place in the order");
    }
    if (s.controller.kind != evowalk::ControllerKind::kSeed || s.task.function ||
        !s.terrain.plain() || !s.perturbation.none()) {
      throw evowalk::InputError(
          "the peer benchmark runs the walker on flat ground, unperturbed, with the seed "
          "controller");
    }
    // Episodes of exactly `steps` steps: no target, no progress rule.
    s.sim.max_time = steps * s.sim.timestep;
    s.sim.progress_window = 0;
    s.fitness.target_distance = 1e6;
    std::vector<evowalk::Genome> genomes = {evowalk::seed_default_genome()};
    for (int k = 1; k < genomes_count; ++k) {
      evowalk::RandomStream stream(0, 0, 0, static_cast<std::uint64_t>(k), evowalk::Purpose::kTest);
      genomes.push_back(evowalk::random_genome(s.genes, stream));
    }
    const std::string mjcf = walker_mjcf(s.walker, s.sim.timestep);
    if (!mjcf_path.empty()) {
      std::FILE* out = std::fopen(mjcf_path.c_str(), "w");
      if (out == nullptr || std::fputs(mjcf.c_str(), out) < 0 || std::fclose(out) != 0) {
        throw evowalk::InputError(fmt::format("--mjcf: cannot write {}", mjcf_path));
      }
    }
    MujocoModel mj(mjcf);

    // The three loops alternate, so that a drifting machine load hits all of them alike.
    std::vector<double> ours, euler, implicit, over_euler, over_implicit;
    Motion our_motion, euler_motion, implicit_motion;
    run_evaluation(s, {genomes[0]});  // warm-up
    for (int r = 0; r < repeats; ++r) {
      our_motion = run_evaluation(s, genomes);
      euler_motion = run_mujoco(mj, Damping::kJointEuler, s, genomes, steps);
      implicit_motion = run_mujoco(mj, Damping::kActuatorImplicit, s, genomes, steps);
      ours.push_back(our_motion.rate);
      euler.push_back(euler_motion.rate);
      implicit.push_back(implicit_motion.rate);
      over_euler.push_back(ours.back() / euler.back());
      over_implicit.push_back(ours.back() / implicit.back());
    }
    measure_evaluation(s, genomes, our_motion);
    // MuJoCo's fidelity from one more, untimed, pass of each mode.
    for (auto [damping, motion] : {std::pair{Damping::kJointEuler, &euler_motion},
                                   std::pair{Damping::kActuatorImplicit, &implicit_motion}}) {
      const Motion measured = run_mujoco(mj, damping, s, genomes, steps, true);
      motion->penetration_mm = measured.penetration_mm;
      motion->limit_excess_deg = measured.limit_excess_deg;
      motion->warnings += measured.warnings;
    }
    const char* solver_name = evowalk::name_of(evowalk::kSolverKindNames, s.sim.solver);
    const char* row_order_name = evowalk::name_of(evowalk::kRowOrderNames, s.sim.row_order);
    const auto motion_json = [](const Motion& m) {
      return nlohmann::ordered_json{{"steps_per_s", m.rate},
                                    {"joint_gap_mm", m.joint_gap_mm},
                                    {"penetration_mm", m.penetration_mm},
                                    {"limit_excess_deg", m.limit_excess_deg},
                                    {"mean_distance", m.distance},
                                    {"fallen", m.fallen},
                                    {"invalid", m.invalid},
                                    {"contacts_per_step", m.contacts},
                                    {"rows_per_step", m.rows},
                                    {"warnings", m.warnings},
                                    {"distances", m.distances},
                                    {"falls", m.falls}};
    };
    if (json) {
      nlohmann::ordered_json out = {{"steps", steps},
                                    {"genomes", genomes_count},
                                    {"repeats", repeats},
                                    {"timestep", s.sim.timestep},
                                    {"solver_iterations", s.sim.solver_iterations},
                                    {"solver", solver_name},
                                    {"sor", s.sim.sor},
                                    {"warm_starting", s.sim.warm_starting},
                                    {"row_order", row_order_name},
                                    {"bullet_double_precision", evowalk::bullet_double_precision()},
                                    {"mujoco_version", mj_versionString()},
                                    {"evowalk_steps_per_s", median(ours)},
                                    {"mujoco_euler_steps_per_s", median(euler)},
                                    {"mujoco_implicit_steps_per_s", median(implicit)},
                                    {"evowalk_over_mujoco_euler", median(over_euler)},
                                    {"evowalk_over_mujoco_implicit", median(over_implicit)},
                                    {"mujoco_warnings", g_mujoco_warnings}};
      out["evowalk"] = motion_json(our_motion);
      out["evowalk"].erase("rows_per_step");
      out["evowalk"].erase("warnings");
      out["mujoco_euler"] = motion_json(euler_motion);
      out["mujoco_implicit"] = motion_json(implicit_motion);
      for (const char* engine : {"mujoco_euler", "mujoco_implicit"}) out[engine].erase("invalid");
      std::printf("%s\n", out.dump().c_str());
      return 0;
    }
    fmt::print(
        "the walker on one core: {} episodes of {} steps of {:.6g} s per measurement (the seed's "
        "default genome, then random ones), medians of {}; MuJoCo {}; Bullet's solver {}, sor "
        "{}, warm starting {}, row order {}\n",
        genomes_count, steps, s.sim.timestep, repeats, mj_versionString(), solver_name, s.sim.sor,
        s.sim.warm_starting, row_order_name);
    const std::string ours_label = fmt::format(
        "evowalk, Bullet {}, {} iterations",
        evowalk::bullet_double_precision() ? "double" : "float", s.sim.solver_iterations);
    fmt::print("  {:<42} {:>9} {:>12} {:>7} {:>6} {:>8} {:>8} {:>9} {:>11} {:>8}\n", "", "steps/s",
               "evowalk/it", "walked", "fallen", "contacts", "rows", "joint gap", "penetration",
               "past limit");
    const auto row = [&](const std::string& label, double rate, const std::string& ratio,
                         const Motion& m, bool rows) {
      fmt::print(
          "  {:<42} {:>9.0f} {:>12} {:>7.3f} {:>6.2f} {:>8} {:>8} {:>6.3f} mm {:>8.3f} mm "
          "{:>5.2f} deg\n",
          label, rate, ratio, m.distance, m.fallen, fmt::format("{:.1f}", m.contacts),
          rows ? fmt::format("{:.1f}", m.rows) : "", m.joint_gap_mm, m.penetration_mm,
          m.limit_excess_deg);
    };
    row(ours_label, median(ours), "", our_motion, false);
    row("MuJoCo, Euler, damper in the joint", median(euler),
        fmt::format("{:.3f}", median(over_euler)), euler_motion, true);
    row("MuJoCo, implicit, damper in the actuator", median(implicit),
        fmt::format("{:.3f}", median(over_implicit)), implicit_motion, true);
    fmt::print(
        "(evowalk/it: the median of each repeat's paired ratio; walked: mean distance along +x, m; "
        "fallen: share of episodes whose body sank below half its start height; per step, means "
        "over all steps: contacts (Bullet's contact points), MuJoCo's constraint rows, the widest "
        "gap at a hinge's pivot "
        "(none in MuJoCo's joint coordinates), the deepest point below the ground; past limit: "
        "the furthest any joint went past its limit)\n");
    if (g_mujoco_warnings > 0) {
      fmt::print("MuJoCo raised {} warnings (an unstable step resets its state)\n",
                 g_mujoco_warnings);
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "evowalk-peer-mujoco: error: %s\n", e.what());
    return 2;
  }
  return 0;
}
