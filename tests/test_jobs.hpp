#pragma once
// Small jobs that several test files run.

#include <string>

namespace evowalk::testing {

// Three islands of 6 on a ring, migrating every 2 generations, 7 generations of 3 s episodes.
inline const std::string kIslandJob = R"([run]
name = "isl"
seed = 11
generations = 7
fitness_threshold = 2.0

[ga]
population = 6
elitism = 1

[islands]
count = 3
topology = "two_way_ring"
interval = 2
migrants = 1

[sim]
max_time = 3.0
)";

// A sweep of 4 points on 2 islands each, a fraction of a second per point.
inline const std::string kSweep = R"([run]
name = "sw"
seed = 5
generations = 3
fitness_threshold = 2.0

[ga]
population = 6
elitism = 1

[islands]
count = 2
interval = 1

[sim]
max_time = 3.0

[sweep]
ga.mutation_rate = [0.05, 0.3]
repeats = 2
)";

}  // namespace evowalk::testing
