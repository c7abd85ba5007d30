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
// rank holds every result. The units were dealt to ranks `first` to R - 1, D = R - first of them:
// rank first + d evaluated entries d, d + D, d + 2D, ... of `all` (the same length on every rank),
// in that order; `mine` holds them. Returns the bytes received.
std::int64_t share_results(Transport& transport, int first, const std::vector<EvalResult>& mine,
                           std::vector<EvalResult>& all) {
  static_assert(std::is_trivially_copyable_v<EvalResult>);
  std::vector<unsigned char> local(mine.size() * sizeof(EvalResult));
  if (!mine.empty()) std::memcpy(local.data(), mine.data(), local.size());
  const std::vector<unsigned char> received = transport.allgather(local);
  EVOWALK_CHECK(received.size() == all.size() * sizeof(EvalResult));
  // The contributions arrive in rank order: rank first + d's j-th result is entry d + j D.
  const int dealt = transport.size() - first;
  std::size_t offset = 0;
  for (int d = 0; d < dealt; ++d) {
    for (std::ptrdiff_t k = d; k < std::ssize(all); k += dealt) {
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

Deal Evaluator::deal(std::int64_t generation, const std::vector<Population>& islands,
                     std::ptrdiff_t scenarios) const {
  Deal deal;
  const int ranks = transport_.size();
  // Rank 0 is left out while it only writes.
  deal.first = ranks > 1 && !rank0_evaluates_ ? 1 : 0;
  deal.dealt = ranks - deal.first;
  deal.scenarios = scenarios;
  deal.first_unit.resize(islands.size());
  for (std::size_t i = 0; i < islands.size(); ++i) {
    const Population& pop = islands[i];
    deal.first_unit[i].assign(pop.size(), -1);
    for (int p = 0; p < pop.size(); ++p) {
      if (generation > 0 && reuse_elites_ && pop.origin[p] == Origin::kElite) continue;
      deal.first_unit[i][p] = deal.units;
      deal.units += scenarios;
    }
  }
  return deal;
}

GenerationResults Evaluator::evaluate(std::int64_t generation, std::vector<Population>& islands,
                                      const GenerationResults& previous,
                                      const std::vector<Scenario>& scenarios,
                                      EvaluationCost& cost) {
  const auto k_count = std::ssize(scenarios);
  const int ranks = transport_.size();
  const int rank = transport_.rank();
  const Deal dealing = deal(generation, islands, k_count);
  const int first = dealing.first;
  const int dealt = dealing.dealt;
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
  units.reserve(dealing.units);
  for (int i = 0; i < std::ssize(islands); ++i) {
    const Population& pop = islands[i];
    out.results[i].resize(pop.size());
    if (k_count > 1) out.scenarios[i].resize(pop.size());
    for (int p = 0; p < pop.size(); ++p) {
      const std::int64_t unit = dealing.first_unit[i][p];
      if (unit < 0) {
        const std::int64_t parent = pop.parents[p][0];
        out.results[i][p] = previous.results[i][parent];
        if (k_count > 1) out.scenarios[i][p] = previous.scenarios[i][parent];
        continue;
      }
      bool mine = false;
      for (std::ptrdiff_t k = 0; k < k_count; ++k) {
        if (dealing.rank_of(unit + k) == rank) {
          if (!mine) genomes.push_back(pop.genome(p));
          mine = true;
          batch.push_back({&genomes.back(), &scenarios[k]});
        }
        units.push_back({i, p});
      }
    }
  }

  const auto evaluation_start = Clock::now();
  BatchStop stop;
  if (stop_requested_) {
    stop.requested = stop_requested_;
    // Only this, the calling, thread talks to the other ranks.
    const bool listen = notice_ != nullptr && ranks > 1;
    if (listen || progress_) {
      stop.poll = [this, listen] {
        if (progress_) progress_();
        return listen && notice_->heard();
      };
    }
  }
  const std::vector<EvalResult> evaluated =
      evaluate_batch(settings_, batch, threads_, stop_requested_ ? &stop : nullptr);
  if (stop.given_up && notice_ != nullptr && stop_requested_()) notice_->announce();
  cost.evaluation = seconds_since(evaluation_start);
  // Every rank agrees whether any gave the generation up; the collective also separates waiting
  // for the slowest rank (episodes of uneven cost) from the cost of the gather itself.
  const auto wait_start = Clock::now();
  if (ranks == 1) {
    out.given_up = stop.given_up;
  } else if (notice_ != nullptr) {
    out.given_up = notice_->agree(stop.given_up, stop_requested_);
  } else {
    out.given_up = transport_.any(stop.given_up);
  }
  cost.waiting = seconds_since(wait_start);
  if (out.given_up) {
    cost.collectives = ranks > 1 ? 1 : 0;
    return out;
  }
  std::vector<EvalResult> all(units.size());
  for (std::ptrdiff_t j = 0; j < std::ssize(evaluated); ++j) {
    all[rank - first + j * dealt] = evaluated[j];
  }
  if (ranks > 1) {
    const auto gather_start = Clock::now();
    cost.gathered_bytes = share_results(transport_, first, evaluated, all);
    cost.collectives = 3;  // the agreement, the counts, the results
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
