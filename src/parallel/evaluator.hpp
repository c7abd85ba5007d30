#pragma once

#include <cstdint>
#include <functional>
#include <utility>
#include <vector>

#include "episode.hpp"
#include "ga.hpp"
#include "transport.hpp"

namespace evowalk {

// The results of one generation of every island: rows [island][individual].
struct GenerationResults {
  std::vector<std::vector<EvalResult>> results;  // aggregated over the individual's scenarios
  // With several scenarios, every scenario's own result: [island][individual][scenario].
  std::vector<std::vector<std::vector<EvalResult>>> scenarios;
  // A stop gave the generation up part way, on every rank: the results are to be discarded.
  bool given_up = false;
};

// What one generation's evaluation cost on this rank.
struct EvaluationCost {
  double evaluation = 0;            // s, evaluating this rank's share
  double waiting = 0;               // s, waiting for the slowest rank
  double gather = 0;                // s, sharing the results
  std::int64_t units = 0;           // (individual, scenario) episodes, on every rank together
  std::int64_t mine = 0;            // of them, evaluated by this rank
  std::int64_t steps = 0;           // simulated by every rank together
  std::int64_t gathered_bytes = 0;  // received by this rank
  std::int64_t collectives = 0;     // MPI collectives called
};

// Who evaluates what of one generation: unit u (an individual's scenario) goes to rank
// first + u mod dealt.
struct Deal {
  // Per island and individual, the unit of its first scenario (its scenarios are consecutive),
  // or -1 for an elite that keeps its parent's results.
  std::vector<std::vector<std::int64_t>> first_unit;
  std::int64_t units = 0;
  std::ptrdiff_t scenarios = 1;
  int first = 0;
  int dealt = 1;
  int rank_of(std::int64_t unit) const { return first + static_cast<int>(unit % dealt); }
};

// Deals a generation's (individual, scenario) episodes over the ranks and their threads and
// shares the results, so that every rank ends with every result, the same bits whatever the
// number of ranks and threads. Every island's individuals go into one deal: unit u (in island,
// individual, scenario order) goes to rank u mod R, so the islands' different costs are shared
// out instead of one rank waiting for another's island. Rank 0 can be left out of the deal (a
// writer rank): then unit u goes to rank 1 + u mod (R - 1).
class Evaluator {
 public:
  Evaluator(const EvalSettings& settings, bool reevaluate_elites, int threads,
            Transport& transport);

  // Evaluates generation `generation` of `islands` in `scenarios` and sets each individual's
  // fitness; or, once a stop was requested on any rank (set_stop), gives it up within
  // milliseconds on every rank (given_up; fitness then unchanged). An elite (origin kElite) keeps
  // its parent's results from `previous` (the generation before) unless the job asks to evaluate
  // elites again or the scenarios are redrawn every generation; generation 0 has no elites.
  GenerationResults evaluate(std::int64_t generation, std::vector<Population>& islands,
                             const GenerationResults& previous,
                             const std::vector<Scenario>& scenarios, EvaluationCost& cost);

  // Who evaluates what of generation `generation` of `islands` in `scenarios` scenarios (only
  // each individual's origin and parents are read): what evaluate() does.
  Deal deal(std::int64_t generation, const std::vector<Population>& islands,
            std::ptrdiff_t scenarios) const;

  // Lets a stop give a generation up part way: `requested` (cheap, thread-safe) says whether
  // this rank was asked to stop; `notice` tells the other ranks, and tells this one of theirs.
  // Without it every generation is evaluated whole.
  void set_stop(std::function<bool()> requested, StopNotice* notice) {
    stop_requested_ = std::move(requested);
    notice_ = notice;
  }

  // Called every few milliseconds on the calling thread while a generation is evaluated (with a
  // stop set): lets MPI progress what others ask of this rank, such as a sweep's count.
  void set_progress(std::function<void()> progress) { progress_ = std::move(progress); }

  // Whether rank 0 takes its share of the next generations (with one rank it always does). Every
  // rank must be told the same.
  void set_rank0_evaluates(bool evaluates) { rank0_evaluates_ = evaluates; }
  bool rank0_evaluates() const { return rank0_evaluates_; }

 private:
  const EvalSettings& settings_;
  bool reuse_elites_;
  int threads_;
  Transport& transport_;
  bool rank0_evaluates_ = true;
  std::function<bool()> stop_requested_;
  StopNotice* notice_ = nullptr;
  std::function<void()> progress_;
};

}  // namespace evowalk
