#include "measures.hpp"

namespace evowalk {
namespace {

constexpr Measure kGait[] = {
    {"front_duty", "1", 0, 1,
     "mean duty factor of the front legs (fraction of steps on the ground)"},
    {"hind_duty", "1", 0, 1, "mean duty factor of the hind legs"},
    {"speed", "m/s", -0.5, 2.0, "mean forward speed"},
    {"height", "m", 0, 1.0, "mean height of the body's centre of mass"},
    {"tilt", "deg", 0, 180, "mean angle between the body's up axis and the vertical"},
};

}  // namespace

std::span<const Measure> walker_measures() { return kGait; }

std::span<const Measure> task_measures(const TaskConfig& task) {
  if (task.function) return {};
  return walker_measures();
}

std::vector<double> measure_values(const EvalResult& r, const TaskConfig& task) {
  if (task.function) return {};
  return {(r.duty_factor[0] + r.duty_factor[1]) / 2, (r.duty_factor[2] + r.duty_factor[3]) / 2,
          r.speed, r.mean_height, r.mean_tilt};
}

}  // namespace evowalk
