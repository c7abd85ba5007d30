#pragma once

#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "episode.hpp"
#include "measure.hpp"
#include "metrics.hpp"

namespace evowalk {

// How a report best shows a problem's fitness.
enum class FitnessDigits : std::int8_t {
  kDecimals,     // the walker's fitness, of order 1
  kSignificant,  // -f of a benchmark function, which tends to 0 at the optimum
};

// What an individual is evaluated on (the job's `[task]`): its genes, the evaluation of a genome
// in a scenario, the metrics its results carry and what may be recorded of it. Problems are
// immutable; one object serves every thread.
class Problem {
 public:
  virtual ~Problem() = default;
  // The problem as messages name it: "the walker", "the function rastrigin".
  virtual std::string describe(const TaskConfig& task) const = 0;
  // The genes of its genomes, with their ranges, from the job's settings.
  virtual GeneSpec genes(const EvalSettings& settings) const = 0;
  // Evaluates a genome (already validated against genes()) in `scenario`; `observer` sees every
  // step of a problem with physics, and `interrupt` may end it early (episode.hpp).
  virtual EvalResult evaluate(const EvalSettings& settings, const Genome& genome,
                              const Scenario& scenario, StepObserver* observer,
                              Interrupt* interrupt) const = 0;
  // The metrics its results carry (of kMetrics); every other metric of its results stays 0.
  virtual std::span<const Metric> metrics() const = 0;
  // Whether it has physics: scenarios that vary it, worlds that take memory, a trajectory that
  // `evaluate --trajectory` may record; a problem without has one scenario.
  virtual bool has_physics() const = 0;
  // The job key that sets its number of genes, with its value ("task.dimension = 10"), or ""
  // where the job sets no such number.
  virtual std::string gene_count_key(const TaskConfig& task) const = 0;
  virtual FitnessDigits fitness_digits() const = 0;
  // What it reports of each evaluation for the search to take behaviour descriptors from (the
  // walker's gait: duty factors, speed, height, tilt; none for a function), and their values for
  // a result, in that order.
  virtual std::span<const Measure> measures() const = 0;
  virtual std::vector<double> measure_values(const EvalResult& result) const = 0;
  // Fills in what an evaluation of `genome` reports but the log does not keep, so that a result
  // read back from a log tells a search what the evaluation told it: a function's measures, a
  // pure function of the genome. The walker's measures are logged metrics: nothing to do.
  virtual void restore_unlogged(const Genome& genome, EvalResult& result) const {
    (void)genome, (void)result;
  }
};

// The problem of `task`: the walker, or the benchmark function it names (kFunctions).
const Problem& problem_of(const TaskConfig& task);

}  // namespace evowalk
