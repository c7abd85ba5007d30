#pragma once

#include <chrono>
#include <cstdint>
#include <vector>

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

// Generation g of `islands`, evaluated (`results`, in `scenarios`, at `cost`), as the log records
// it but for the algorithms' states and the genomes (complete_record): every individual's
// results, origin and parents, each island's best and mean, the migrations into it, and what
// `policy` keeps of each genome. Every rank can make it.
Assembled assemble(std::int64_t g, const std::vector<Population>& islands,
                   const GenerationResults& results, const std::vector<Scenario>& scenarios,
                   std::vector<MigrationRecord> migrations, const EvaluationCost& cost,
                   GenomePolicy policy, int elitism);

// The rows of `record` whose genomes the log writes under `policy`, or empty for every row:
// "keys" writes the stored ones alone, "all" and "elites" (whose latest/ holds them) every one.
std::vector<bool> rows_to_log(const GenerationRecord& record, GenomePolicy policy);

// Completes what assemble() made with each island's algorithm state and the genomes of `rows`
// (rows_to_log's), from `islands`, and the generation's wall time since `generation_start`.
void complete_record(GenerationRecord& record, const std::vector<Population>& islands,
                     std::vector<std::vector<double>> states, const std::vector<bool>& rows,
                     std::chrono::steady_clock::time_point generation_start);

}  // namespace evowalk
