#include "evaluator.hpp"

#include <chrono>
#include <cstring>
#include <span>
#include <type_traits>

#include "check.hpp"

namespace evowalk {
namespace {

using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point start) {
  return std::chrono::duration<double>(Clock::now() - start).count();
}

// Sends the results this rank evaluated to every rank and receives theirs: afterwards every
// rank holds every result. Rank r evaluated entries r, r + R, r + 2R, ... of `all` (the same
// length on every rank), in that order; `mine` holds them. Returns the bytes received.
std::int64_t share_results(Transport& transport, const std::vector<EvalResult>& mine,
                           std::vector<EvalResult>& all) {
  static_assert(std::is_trivially_copyable_v<EvalResult>);
  std::vector<unsigned char> local(mine.size() * sizeof(EvalResult));
  if (!mine.empty()) std::memcpy(local.data(), mine.data(), local.size());
  const std::vector<unsigned char> received = transport.allgather(local);
  EVOWALK_CHECK(received.size() == all.size() * sizeof(EvalResult));
  // The contributions arrive in rank order: rank r's j-th result is entry r + j R.
  const int ranks = transport.size();
  std::size_t offset = 0;
  for (int r = 0; r < ranks; ++r) {
    for (std::ptrdiff_t k = r; k < std::ssize(all); k += ranks) {
      std::memcpy(&all[k], received.data() + offset, sizeof(EvalResult));
      offset += sizeof(EvalResult);
    }
  }
  return std::ssize(received) - std::ssize(local);
}

}  // namespace

Evaluator::Evaluator(const EvalSettings& settings, bool reevaluate_elites, int threads,
                     Transport& transport)
    : settings_(settings),
      reuse_elites_(!reevaluate_elites && settings.scenarios.mode != ScenarioMode::kRedrawn),
      threads_(threads),
      transport_(transport) {}

GenerationResults Evaluator::evaluate(std::int64_t generation, std::vector<Population>& islands,
                                      const GenerationResults& previous,
                                      const std::vector<Scenario>& scenarios,
                                      EvaluationCost& cost) {
  const auto k_count = std::ssize(scenarios);
  const int ranks = transport_.size();
  const int rank = transport_.rank();
  GenerationResults out;
  out.results.resize(islands.size());
  out.scenarios.resize(islands.size());

  struct Unit {
    int island, individual;
  };
  std::vector<Unit> units;      // one per (individual, scenario), scenarios consecutive
  std::vector<Genome> genomes;  // this rank's individuals' genomes (reserved: pointers stay)
  std::vector<WorkItem> batch;  // this rank's units
  std::ptrdiff_t individuals = 0;
  for (const Population& pop : islands) individuals += pop.size();
  genomes.reserve(individuals);
  for (int i = 0; i < std::ssize(islands); ++i) {
    const Population& pop = islands[i];
    out.results[i].resize(pop.size());
    if (k_count > 1) out.scenarios[i].resize(pop.size());
    for (int p = 0; p < pop.size(); ++p) {
      if (generation > 0 && reuse_elites_ && pop.origin[p] == Origin::kElite) {
        const std::int64_t parent = pop.parents[p][0];
        out.results[i][p] = previous.results[i][parent];
        if (k_count > 1) out.scenarios[i][p] = previous.scenarios[i][parent];
        continue;
      }
      bool mine = false;
      for (std::ptrdiff_t k = 0; k < k_count; ++k) {
        if (std::ssize(units) % ranks == rank) {
          if (!mine) genomes.push_back(pop.genome(p));
          mine = true;
          batch.push_back({&genomes.back(), &scenarios[k]});
        }
        units.push_back({i, p});
      }
    }
  }

  const auto evaluation_start = Clock::now();
  const std::vector<EvalResult> evaluated = evaluate_batch(settings_, batch, threads_);
  cost.evaluation = seconds_since(evaluation_start);
  std::vector<EvalResult> all(units.size());
  for (std::ptrdiff_t j = 0; j < std::ssize(evaluated); ++j) all[rank + j * ranks] = evaluated[j];
  if (ranks > 1) {
    // The barrier separates waiting for the slowest rank (episodes of uneven cost) from the cost
    // of the gather itself.
    const auto wait_start = Clock::now();
    transport_.barrier();
    cost.waiting = seconds_since(wait_start);
    const auto gather_start = Clock::now();
    cost.gathered_bytes = share_results(transport_, evaluated, all);
    cost.collectives = 3;  // the barrier, the counts, the results
    cost.gather = seconds_since(gather_start);
  }
  for (std::ptrdiff_t u = 0; u < std::ssize(units); u += k_count) {
    const std::span<const EvalResult> cells(all.data() + u, k_count);
    const Unit& unit = units[u];
    out.results[unit.island][unit.individual] = aggregate_results(settings_.scenarios, cells);
    if (k_count > 1) out.scenarios[unit.island][unit.individual].assign(cells.begin(), cells.end());
  }
  for (int i = 0; i < std::ssize(islands); ++i) {
    for (int p = 0; p < islands[i].size(); ++p) islands[i].fitness[p] = out.results[i][p].fitness;
  }
  cost.units = std::ssize(units);
  cost.mine = std::ssize(batch);
  for (const EvalResult& r : all) cost.steps += r.steps;
  return out;
}

}  // namespace evowalk
