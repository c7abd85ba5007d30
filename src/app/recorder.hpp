#pragma once

#include <utility>

#include "evaluator.hpp"
#include "runlog.hpp"

// What a run reports of each generation, behind one interface: the log (rank 0) and the progress
// line. The run loop calls every recorder in turn with each generation it completes.
namespace evowalk {

struct GenerationReport {
  const GenerationRecord& record;
  const EvaluationCost& cost;
  double best_so_far;  // over the whole run, resumed generations included
  double mean;         // fitness over every island
  int invalid;         // individuals whose physics blew up
  int generations;     // run.generations
  int first;           // the first generation this process ran
  double elapsed;      // s since this process started the run
};

class Recorder {
 public:
  virtual ~Recorder() = default;
  // Generation report.record.generation is complete.
  virtual void generation(const GenerationReport& report) = 0;
  // The run ends with `status` (complete or stopped).
  virtual void finish(RunStatus status) { (void)status; }
  // The run ends with an error; never throws.
  virtual void fail() noexcept {}
};

// Appends every generation to the run log and marks how the run ended.
class LogRecorder final : public Recorder {
 public:
  explicit LogRecorder(RunLog log) : log_(std::move(log)) {}
  void generation(const GenerationReport& report) override { log_.append(report.record); }
  void finish(RunStatus status) override { log_.set_status(status); }
  void fail() noexcept override { log_.mark_failed(); }

 private:
  RunLog log_;
};

// One line per generation on standard error: fitness, speed, elapsed and remaining time, memory.
class ProgressRecorder final : public Recorder {
 public:
  void generation(const GenerationReport& report) override;
};

}  // namespace evowalk
