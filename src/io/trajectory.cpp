#include "trajectory.hpp"

#include <algorithm>
#include <cstdio>
#include <stdexcept>

#include "h5.hpp"
#include "text.hpp"

namespace evowalk {

void TrajectoryRecorder::on_step(const StepView& view) {
  if (view.push != std::array<double, 3>{}) {
    push_step_.push_back(view.step - 1);  // the push came before this step: at (step - 1) dt
    push_impulse_.insert(push_impulse_.end(), view.push.begin(), view.push.end());
  }
  if (view.step % every_ != 0) return;
  step_.push_back(view.step);
  time_.push_back(view.time);
  for (int b = 0; b < kBodies; ++b) {
    const std::array<double, 3> p = view.world.position(b);
    const std::array<double, 4> q = view.world.orientation(b);
    position_.insert(position_.end(), p.begin(), p.end());
    orientation_.insert(orientation_.end(), q.begin(), q.end());
  }
  joint_angle_.insert(joint_angle_.end(), view.angles.begin(), view.angles.end());
  joint_torque_.insert(joint_torque_.end(), view.torques.begin(), view.torques.end());
  active_leg_.push_back(view.controller.active_leg());
  measured_.push_back(view.measured);
  seen_.push_back(view.seen);
}

namespace {

// The frequency (Hz) of the phase clock among the sensor values: the genome's `frequency` gene
// where the controller has one, else 1 Hz.
double phase_frequency(const GeneSpec& genes, const Genome& genome) {
  const int k = genes.find("frequency");
  return k >= 0 ? genome[static_cast<std::size_t>(k)] : 1.0;
}

// Whether the controller is given each sensor value (sensor_names() order): the clock and the
// joint angles always, the others where it reads them.
std::vector<std::int8_t> given_values(SensorSet reads) {
  std::vector<std::int8_t> given(kSensorValues, 0);
  for (Sensor s : kPolicyInputs) {
    const bool always = s == Sensor::kClock || s == Sensor::kJointAngles;
    const SensorSlice slice = sensor_slice(s);
    std::fill_n(given.begin() + slice.first, slice.count, always || reads.has(s) ? 1 : 0);
  }
  return given;
}

// The sensor values of every frame, [frame, value].
std::vector<double> values_of(const std::vector<Senses>& frames, double frequency) {
  std::vector<double> values;
  values.reserve(frames.size() * kSensorValues);
  for (const Senses& senses : frames) {
    const auto v = sensor_values(senses, frequency);
    values.insert(values.end(), v.begin(), v.end());
  }
  return values;
}

}  // namespace

void TrajectoryRecorder::write(const std::string& path, const EvalSettings& settings,
                               const std::string& job_text, const Genome& genome,
                               const Scenario& scenario, const std::string& result_json) const {
  // Written beside the target and renamed into place, so a failed write never leaves a torn file.
  const std::string part = path + ".part";
  write_file(part, settings, job_text, genome, scenario, result_json);
  if (std::rename(part.c_str(), path.c_str()) != 0) {
    std::remove(part.c_str());
    throw std::runtime_error(cat(path, ": cannot move the trajectory into place"));
  }
}

void TrajectoryRecorder::write_file(const std::string& path, const EvalSettings& settings,
                                    const std::string& job_text, const Genome& genome,
                                    const Scenario& scenario,
                                    const std::string& result_json) const {
  h5::File file = h5::File::create(path);
  const auto frames = static_cast<hsize_t>(time_.size());
  file.attribute("schema", std::string("evowalk-trajectory"));
  // Version 2 added the scenario, its ground (terrain/) and its pushes (pushes/); 3 the sensors
  // (sensors/).
  file.attribute("schema_version", std::int64_t{3});
  file.attribute("evowalk_version", std::string(EVOWALK_VERSION));
  file.attribute("git_commit", std::string(EVOWALK_GIT_COMMIT));
  file.attribute("controller", std::string(controller_kind_name(settings.controller.kind)));
  file.attribute("timestep", settings.sim.timestep);
  file.attribute("every", every_);
  file.attribute("result", result_json);
  file.write_string("job", job_text);
  file.attribute("scenario", std::int64_t{scenario.index});
  file.attribute("scenario_seed", scenario.seed);
  file.attribute("friction_scale", scenario.friction_scale);
  file.attribute("mass_scale", scenario.mass_scale);
  if (settings.damage.drawn()) file.attribute("damaged_leg", std::int64_t{scenario.damaged_leg});

  std::vector<std::string> gene_names;
  for (const auto& g : settings.genes.genes) gene_names.push_back(g.name);
  file.write_strings("genome/name", gene_names);
  file.write("genome/value", genome, {genome.size()});

  std::vector<std::string> bodies;
  for (int b = 0; b < kBodies; ++b) bodies.emplace_back(body_name(b));
  file.write_strings("bodies/name", bodies);
  std::vector<std::string> joints;
  for (int j = 0; j < kJoints; ++j) joints.emplace_back(joint_name(j));
  file.write_strings("joints/name", joints);

  const auto prims =
      walker_primitives(settings.walker, settings.damage.in_scenario(scenario.damaged_leg));
  std::vector<std::int64_t> prim_body, prim_kind;
  std::vector<double> prim_offset, prim_size;
  for (const auto& p : prims) {
    prim_body.push_back(p.body);
    prim_kind.push_back(static_cast<std::int64_t>(p.kind));
    prim_offset.insert(prim_offset.end(), p.offset.begin(), p.offset.end());
    prim_size.insert(prim_size.end(), p.size.begin(), p.size.end());
  }
  file.write("shapes/body", prim_body, {prims.size()});
  file.write("shapes/kind", prim_kind, {prims.size()});
  file.write("shapes/offset", prim_offset, {prims.size(), 3});
  file.write("shapes/size", prim_size, {prims.size(), 3});

  file.write("step", step_, {frames});
  file.write("time", time_, {frames});
  file.write("position", position_, {frames, kBodies, 3});
  file.write("orientation", orientation_, {frames, kBodies, 4});
  file.write("joint_angle", joint_angle_, {frames, kJoints});
  file.write("joint_torque", joint_torque_, {frames, kJoints});
  file.write("active_leg", active_leg_, {frames});

  const std::vector<std::string> names(sensor_names().begin(), sensor_names().end());
  const double frequency = phase_frequency(settings.genes, genome);
  constexpr auto kValues = static_cast<hsize_t>(kSensorValues);
  file.write_strings("sensors/name", names);
  file.write("sensors/given", given_values(controller_reads(settings.controller)), {kValues});
  file.write("sensors/phase_frequency", std::vector<double>{frequency}, {1});
  file.write("sensors/measured", values_of(measured_, frequency), {frames, kValues});
  file.write("sensors/seen", values_of(seen_, frequency), {frames, kValues});

  // The ground: a height grid (none: the plane y = 0) and boxes, in world coordinates.
  const Terrain flat;
  const Terrain& terrain = scenario.terrain ? *scenario.terrain : flat;
  file.attribute("terrain", std::string(terrain_kind_name(settings.terrain.kind)));
  const auto nz = static_cast<hsize_t>(terrain.nz), nx = static_cast<hsize_t>(terrain.nx);
  file.write("terrain/heights", terrain.heights, {nz, nx});
  file.write("terrain/origin", std::vector<double>{terrain.x0, terrain.z0}, {2});
  file.write("terrain/cell", std::vector<double>{terrain.cell}, {1});
  std::vector<double> centres, halves;
  for (const TerrainBox& box : terrain.boxes) {
    centres.insert(centres.end(), box.centre.begin(), box.centre.end());
    halves.insert(halves.end(), box.half.begin(), box.half.end());
  }
  file.write("terrain/box_centre", centres, {terrain.boxes.size(), 3});
  file.write("terrain/box_half", halves, {terrain.boxes.size(), 3});
  file.write("pushes/step", push_step_, {push_step_.size()});
  file.write("pushes/impulse", push_impulse_, {push_step_.size(), 3});
  file.flush();
}

}  // namespace evowalk
