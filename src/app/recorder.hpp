#pragma once

#include <condition_variable>
#include <cstdint>
#include <deque>
#include <exception>
#include <mutex>
#include <thread>
#include <utility>

#include "evaluator.hpp"
#include "runlog.hpp"

// What a run reports of each generation, behind one interface: the log (rank 0) and the progress
// line. The run loop calls every recorder in turn with each generation it completes.
namespace evowalk {

struct GenerationReport {
  const GenerationRecord& record;
  const EvaluationCost& cost;
  double best_so_far;         // over the whole run, resumed generations included
  double mean;                // fitness over every island
  int invalid;                // individuals whose physics blew up
  int generations;            // run.generations
  int first;                  // the first generation this process ran
  double elapsed;             // s since this process started the run
  std::int64_t budget;        // run.evaluations (0: none)
  std::int64_t spent;         // evaluations of the run so far, this generation's included
  std::int64_t spent_before;  // of the generations before `first`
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

// Appends every generation to the run log from a thread of its own, so that the log's write of
// generation g overlaps the evaluation of g+1 instead of delaying it. The writer works through
// the generations in order, as the run loop would have, so the log is the same bit for bit; it
// flushes each one whole, so a SWMR reader follows it live and a kill -9 loses only the
// generations not yet flushed, which a resume evaluates again to the same bits. The writer
// holds at most kQueued generations (copies of the records: the one it writes and those
// waiting); a loop faster than its writer waits for it. A failed write (disk full) is rethrown
// by the next call after it.
class LogRecorder final : public Recorder {
 public:
  static constexpr int kQueued = 2;

  explicit LogRecorder(RunLog log);
  ~LogRecorder() override;
  LogRecorder(const LogRecorder&) = delete;
  LogRecorder& operator=(const LogRecorder&) = delete;

  void generation(const GenerationReport& report) override;
  // Waits until every queued generation is written, then writes the status.
  void finish(RunStatus status) override;
  // Writes what is queued (complete generations), then marks the log failed.
  void fail() noexcept override;

  // Seconds the writer thread spent writing generations, hidden behind the run loop's work but
  // for the time the loop waited for it (the run's write time counts that wait).
  double writer_seconds() const;
  // writer_seconds() per generation written so far (0 before the first).
  double mean_write_seconds() const;

 private:
  void write_queued();  // the writer thread
  void stop_writer() noexcept;

  RunLog log_;
  mutable std::mutex mutex_;
  std::condition_variable changed_;
  std::deque<GenerationRecord> queue_;  // generations to write, oldest first
  bool writing_ = false;                // the writer holds one more, being written
  bool closing_ = false;                // nothing more will be queued
  std::exception_ptr error_;            // the write that failed; nothing is written after it
  double writer_seconds_ = 0;
  std::int64_t written_ = 0;
  std::thread writer_;
};

// One line per generation on standard error: fitness, speed, elapsed and remaining time, memory.
class ProgressRecorder final : public Recorder {
 public:
  void generation(const GenerationReport& report) override;
};

}  // namespace evowalk
