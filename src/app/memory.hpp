#pragma once

#include <string>
#include <string_view>
#include <vector>

#include "job.hpp"
#include "sweep_points.hpp"

// What a run needs in memory on one rank, estimated from its job before anything runs, and the
// limit it must fit. Every rank holds every island's population (whole on the islands it owns
// and breeds, in part on the others) and every result, so the estimate hardly shrinks with more
// ranks; rank 0, which also holds the log writer's queue, is the one estimated.
namespace evowalk {

// One part of a rank's memory: what holds it, its size with every copy the run keeps of it at
// once (the current and previous generation, the gather buffers, the record handed to the log
// writer and the two generations it may queue, the writer's buffers), and how a job shrinks it.
struct MemoryTerm {
  std::string name;
  double bytes = 0;
  std::string remedy;  // "set cmaes.separable = true ..."; empty for the program itself
};

struct MemoryEstimate {
  std::vector<MemoryTerm> terms;  // in a fixed order; parts a job does not have are left out
  int ranks = 1;                  // the ranks of the run it was estimated for
  int threads = 1;                // the threads of each of them

  double total() const;
  // The term of the most bytes.
  const MemoryTerm& largest() const;
};

// The memory of one rank of `job` (a single run: a sweep's point) when the run has `ranks`
// ranks of `threads` threads each. Not exact: 1.0 to 1.4 times the peak resident memory of the
// cases of 0.5 to 3.8 GiB that jobs/studies/memory_study.sh measures (docs/results.md, "Memory
// per rank").
MemoryEstimate estimate_memory(const Job& job, int ranks, int threads);

// The threads a rank of `job` runs, as a run decides (parallel.threads, else OMP_NUM_THREADS,
// else this process's cores shared among `ranks_on_node` ranks).
int memory_threads(const Job& job, int ranks_on_node);

// The largest estimate over the points of a sweep job, and which point it is.
struct SweepMemory {
  MemoryEstimate estimate;
  int point = 0;
  std::string dir;  // the point's directory name
};
// For a sweep job: every point (sweep_points), each estimated for a group of `ranks` ranks.
SweepMemory estimate_sweep_memory(const Job& job, int ranks, int ranks_on_node);
SweepMemory estimate_sweep_memory(const std::vector<SweepPoint>& points, int ranks,
                                  int ranks_on_node);

// What one rank may use, and where that comes from.
struct MemoryLimit {
  double bytes = 0;
  std::string source;  // "80% of this machine's 23.3 GiB, 1 rank on the node"
};

// The share of a node's memory its ranks may use together; the rest is left to the system, MPI
// and the page cache.
inline constexpr double kMemoryFraction = 0.8;
// The most one rank may use on any machine, as large as the memory of a whole large cluster node:
// a job above it is a mistake rather than a large run (the full CMA-ES covariance of 100,000
// genes is 80 GB a copy), refused alike wherever it is checked, a login node of 1 TiB included.
inline constexpr double kMemoryCapBytes = 256.0 * (1ULL << 30);
// The environment variable that replaces the limit (machine and cap) by a number of bytes per
// rank: for tests, and for machines whose memory evowalk cannot see.
inline constexpr const char* kMemoryLimitVariable = "EVOWALK_MEMORY_LIMIT_BYTES";

// The limit per rank when `ranks_on_node` ranks share this node's memory: kMemoryFraction of the
// node's physical memory (or of its memory cgroup's limit, if lower) over those ranks, at most
// kMemoryCapBytes; or EVOWALK_MEMORY_LIMIT_BYTES where it is set (InputError if it is not a
// positive number).
MemoryLimit memory_limit(int ranks_on_node);

// Throws InputError unless `estimate` fits `limit`: the message names `what` (the job, or its
// sweep point), the estimate, the limit and its source, the largest term and its remedy.
void check_memory(const MemoryEstimate& estimate, const MemoryLimit& limit, std::string_view what);

// "512 bytes", "1.5 KiB", "12.0 MiB", "1.2 GiB", "3.0 TiB".
std::string format_bytes(double bytes);

// "1.2 GiB estimated (largest: MAP-Elites archives, 800.0 MiB)".
std::string memory_summary(const MemoryEstimate& estimate);

}  // namespace evowalk
