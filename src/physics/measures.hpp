#pragma once

#include <span>
#include <vector>

#include "episode.hpp"
#include "measure.hpp"

// What a task reports of each evaluation for the search to take behaviour descriptors from: the
// walker's gait measures; a benchmark function has none (its descriptors are genes).
namespace evowalk {

// The measures of the task (walker_measures(), or none for a function task).
std::span<const Measure> task_measures(const TaskConfig& task);

// The walker's gait measures: front_duty, hind_duty, speed, height, tilt.
std::span<const Measure> walker_measures();

// The values of task_measures(task) for `result`, in that order.
std::vector<double> measure_values(const EvalResult& result, const TaskConfig& task);

}  // namespace evowalk
