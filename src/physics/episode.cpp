#include "episode.hpp"

#include <omp.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <limits>
#include <mutex>

#include "check.hpp"
#include "metrics.hpp"
#include "problem.hpp"

namespace evowalk {
namespace {

// Folds one scenario's value into the individual's (of n scenarios).
void fold(OverScenarios over, double& into, double value, double n) {
  switch (over) {
    case OverScenarios::kMean:
      into += value / n;
      return;
    case OverScenarios::kMin:
      into = std::min(into, value);
      return;
    case OverScenarios::kMax:
      into = std::max(into, value);
      return;
    case OverScenarios::kSum:
      into += value;
      return;
  }
}

}  // namespace

const char* termination_name(Termination t) { return name_of(kTerminationNames, t); }

EvalSettings default_settings() {
  EvalSettings s;
  s.genes = problem_of(s.task).genes(s);
  return s;
}

const char* fitness_kind_name(FitnessKind kind) { return name_of(kFitnessKindNames, kind); }

std::optional<FitnessKind> parse_fitness_kind(std::string_view name) {
  return parse_name(kFitnessKindNames, name);
}

Scenario scenario_of(const EvalSettings& settings, std::uint64_t run_seed, int k,
                     std::int64_t generation) {
  const std::uint64_t base = settings.scenarios.seed != 0 ? settings.scenarios.seed : run_seed;
  return make_scenario(settings.terrain, settings.perturbation, settings.scenarios, base, k,
                       generation, settings.damage.drawn());
}

std::vector<Scenario> scenario_set(const EvalSettings& settings, std::uint64_t run_seed,
                                   std::int64_t generation) {
  std::vector<Scenario> set;
  for (int k = 0; k < settings.scenarios.count; ++k) {
    set.push_back(scenario_of(settings, run_seed, k, generation));
  }
  return set;
}

EvalResult evaluate(const EvalSettings& settings, const Genome& genome, const Scenario& scenario,
                    StepObserver* observer, Interrupt* interrupt) {
  return problem_of(settings.task).evaluate(settings, genome, scenario, observer, interrupt);
}

EvalResult evaluate(const EvalSettings& settings, const Genome& genome, StepObserver* observer) {
  return evaluate(settings, genome, scenario_of(settings, 0, 0, 0), observer);
}

namespace {

using Clock = std::chrono::steady_clock;

// A batch's stop as one thread of it sees it: every thread asks `requested` and whether another
// thread gave up; the calling thread also polls, at most every kPollSeconds.
class BatchInterrupt final : public Interrupt {
 public:
  BatchInterrupt(BatchStop& stop, std::atomic<bool>& given_up, bool caller)
      : stop_(stop), given_up_(given_up), caller_(caller && stop.poll) {}

  bool requested() override {
    if (given_up_.load(std::memory_order_relaxed)) return true;
    bool give_up = stop_.requested && stop_.requested();
    if (!give_up && caller_ && Clock::now() >= next_poll_) {
      give_up = stop_.poll();
      next_poll_ = Clock::now() + std::chrono::duration_cast<Clock::duration>(
                                      std::chrono::duration<double>(kPollSeconds));
    }
    if (give_up) given_up_.store(true, std::memory_order_relaxed);
    return give_up;
  }

 private:
  BatchStop& stop_;
  std::atomic<bool>& given_up_;
  bool caller_;
  Clock::time_point next_poll_ = Clock::now();
};

}  // namespace

std::vector<EvalResult> evaluate_batch(const EvalSettings& settings,
                                       const std::vector<WorkItem>& items, int threads,
                                       BatchStop* stop) {
  std::vector<EvalResult> results(items.size());
  const auto n = static_cast<std::int64_t>(items.size());
  if (stop == nullptr) {
#pragma omp parallel for schedule(dynamic, 1) num_threads(threads)
    for (std::int64_t k = 0; k < n; ++k) {
      const WorkItem& item = items[k];
      results[k] = evaluate(settings, *item.genome, *item.scenario);
    }
    return results;
  }
  std::atomic<bool> given_up = false;
  // Items done or skipped; the calling thread, out of items, polls until all are, woken by the
  // thread that finishes the last.
  std::atomic<std::int64_t> finished = 0;
  std::mutex mutex;
  std::condition_variable all_finished;
#pragma omp parallel num_threads(threads)
  {
    const bool caller = omp_get_thread_num() == 0;
    BatchInterrupt interrupt(*stop, given_up, caller);
#pragma omp for schedule(dynamic, 1) nowait
    for (std::int64_t k = 0; k < n; ++k) {
      if (!interrupt.requested()) {
        const WorkItem& item = items[k];
        results[k] = evaluate(settings, *item.genome, *item.scenario, nullptr, &interrupt);
      }
      if (finished.fetch_add(1) + 1 == n) {
        const std::lock_guard<std::mutex> lock(mutex);
        all_finished.notify_all();
      }
    }
    if (caller && stop->poll) {
      std::unique_lock<std::mutex> lock(mutex);
      const auto interval = std::chrono::duration<double>(kPollSeconds);
      while (!all_finished.wait_for(lock, interval, [&] { return finished.load() == n; })) {
        lock.unlock();
        interrupt.requested();
        lock.lock();
      }
    }
  }
  stop->given_up = given_up.load();
  return results;
}

std::vector<EvalResult> evaluate_batch(const EvalSettings& settings,
                                       const std::vector<Genome>& genomes, int threads) {
  const Scenario scenario = scenario_of(settings, 0, 0, 0);
  std::vector<WorkItem> items;
  for (const Genome& genome : genomes) items.push_back({&genome, &scenario});
  return evaluate_batch(settings, items, threads);
}

EvalResult aggregate_results(const ScenarioConfig& scenarios, std::span<const EvalResult> results) {
  EVOWALK_CHECK(!results.empty());
  if (results.size() == 1) return results[0];
  const auto n = static_cast<double>(results.size());
  EvalResult a;
  for (const Metric& m : kMetrics) {
    if (m.over != OverScenarios::kMin) continue;
    constexpr double kInf = std::numeric_limits<double>::infinity();
    if (m.real != nullptr) a.*m.real = kInf;
    if (m.legs != nullptr) (a.*m.legs).fill(kInf);
  }
  std::vector<double> fitness;
  std::size_t worst = 0;
  for (std::size_t s = 0; s < results.size(); ++s) {
    const EvalResult& r = results[s];
    fitness.push_back(r.fitness);
    if (r.fitness < results[worst].fitness) worst = s;
    a.valid = a.valid && r.valid;
    for (const Metric& m : kMetrics) {
      if (m.real != nullptr) fold(m.over, a.*m.real, r.*m.real, n);
      if (m.count != nullptr) a.*m.count += r.*m.count;
      if (m.legs != nullptr) {
        std::array<double, kLegs>& into = a.*m.legs;
        for (std::size_t l = 0; l < into.size(); ++l) fold(m.over, into[l], (r.*m.legs)[l], n);
      }
    }
  }
  a.termination = results[worst].termination;
  a.fitness = aggregate(scenarios, fitness);
  return a;
}

}  // namespace evowalk
