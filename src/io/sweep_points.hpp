#pragma once

#include <string>
#include <utility>
#include <vector>

#include "job.hpp"

// The points of a sweep job, each a job of its own.
namespace evowalk {

// One point of a sweep: its parameters and its job, which is a single run.
struct SweepPoint {
  int index = 0;    // in the order of the product, the repeat varying fastest
  std::string dir;  // its directory, such as "mutation_rate=0.05,population=30,repeat=2"
  std::vector<std::pair<std::string, std::string>> parameters;  // (key, TOML value text)
  int repeat = 0;
  Job job;
};

// Every point of a sweep job, each one validated like a job of its own; a point that would be
// invalid throws InputError naming the point, the key and what was expected. The points' jobs
// carry no text (the sweep's job has it). Linear in the number of points.
std::vector<SweepPoint> sweep_points(const Job& job);

}  // namespace evowalk
