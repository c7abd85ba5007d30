#pragma once

#include <chrono>
#include <cstdint>
#include <memory>
#include <vector>

#include "algorithm.hpp"
#include "evaluator.hpp"
#include "job.hpp"
#include "runlog.hpp"

namespace evowalk {

// Generation g as the log records it, with the mean fitness and the invalid individuals.
struct Assembled {
  GenerationRecord record;
  double mean = 0;
  int invalid = 0;
};

// Generation g of `islands`, evaluated (`results`, in `scenarios`, at `cost`) and told to their
// `algorithms`, as the log records it: every individual's results, origin and parents, each
// island's best, mean and algorithm state, the migrations into it, and the genomes `policy`
// keeps (every genome for "all" and "elites", whose latest/ holds them; the stored ones alone
// for "keys").
Assembled assemble(std::int64_t g, const std::vector<Population>& islands,
                   const GenerationResults& results, const std::vector<Scenario>& scenarios,
                   const std::vector<std::unique_ptr<Algorithm>>& algorithms,
                   std::vector<MigrationRecord> migrations, const EvaluationCost& cost,
                   std::chrono::steady_clock::time_point generation_start, GenomePolicy policy,
                   int elitism);

}  // namespace evowalk
