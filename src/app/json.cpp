#include "json.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <map>

#include "metrics.hpp"

namespace evowalk {

namespace {

// A budget of evaluations, null for none.
nlohmann::ordered_json budget_json(std::int64_t budget) {
  return budget > 0 ? nlohmann::ordered_json(budget) : nlohmann::ordered_json();
}

// The limit that ended a run, if it is `complete` (reached_limit), null for any other.
nlohmann::ordered_json ended_by_json(bool complete, const RunConfig& run, double best,
                                     std::int64_t spent, std::int64_t generations) {
  const char* limit = reached_limit(run, best, spent, generations);
  if (!complete || *limit == '\0') return nullptr;
  return limit;
}

}  // namespace

nlohmann::ordered_json result_json(const EvalResult& r) {
  nlohmann::ordered_json json = {{"fitness", json_number(r.fitness)},
                                 {"valid", r.valid},
                                 {"termination", termination_name(r.termination)}};
  for (const Metric& m : kMetrics) {
    if (m.real != nullptr) json[m.name] = json_number(r.*m.real);
    if (m.count != nullptr) json[m.name] = r.*m.count;
    if (m.legs != nullptr) {
      nlohmann::ordered_json& legs = json[m.name] = nlohmann::ordered_json::array();
      for (double v : r.*m.legs) legs.push_back(json_number(v));
    }
  }
  return json;
}

std::string to_json(const EvalResult& r) { return result_json(r).dump(); }

nlohmann::ordered_json bench_json(const BenchReport& r) {
  nlohmann::ordered_json json = {
      {"steps", r.steps},
      {"threads", r.threads},
      {"raw_steps_per_s", json_number(r.raw_steps_per_s)},
      {"eval_steps_per_s", json_number(r.eval_steps_per_s)},
      {"eval_over_raw", json_number(r.eval_over_raw)},
      {"construction_us", json_number(r.construction_us)},
      {"construction_share", json_number(r.construction_share)},
      {"batch_1_thread", json_number(r.batch_1_thread)},
      {"batch_n_threads", json_number(r.batch_n_threads)},
      {"efficiency", json_number(r.efficiency)},
  };
  if (r.scenario) {
    json["terrain"] = r.terrain;
    json["scenario_step_cost"] = json_number(r.scenario_step_cost);
  }
  if (r.versus_sine) {
    json["controller"] = r.controller;
    json["controller_step_cost"] = json_number(r.controller_step_cost);
  }
  return json;
}

nlohmann::ordered_json run_summary_json(const Job& job, const RunSummary& s) {
  const RunTimings& t = s.timings;
  const double ran = static_cast<double>(std::max<std::int64_t>(s.generations_run, 1));
  const double wall = std::max(s.wall_seconds, 1e-9);
  auto ms = [&](double seconds) { return json_number(1000 * seconds / ran); };
  return {
      {"kind", "run"},
      {"path", s.path},
      {"status", run_status_name(s.status)},
      {"already_complete", s.already_complete},
      {"generations", s.generations},
      {"generations_run", s.generations_run},
      {"evaluations", s.evaluations},
      {"evaluations_before", s.evaluations_before},
      {"evaluation_budget", budget_json(job.run.evaluations)},
      {"evaluations_spent", s.evaluations + s.evaluations_before},
      {"ended_by", ended_by_json(s.status == RunStatus::kComplete, job.run, s.best_fitness,
                                 s.evaluations + s.evaluations_before, s.generations)},
      {"best_fitness", json_number(s.best_fitness)},
      {"threshold_reached", s.best_fitness >= job.run.fitness_threshold},
      {"wall_seconds", json_number(s.wall_seconds)},
      {"steps", t.steps},
      {"steps_per_second", json_number(static_cast<double>(t.steps) / wall)},
      {"per_generation_ms",
       {{"evaluation", ms(t.evaluation)},
        {"waiting", ms(t.waiting)},
        {"gather", ms(t.gather)},
        {"migration", ms(t.migration)},
        {"write", ms(t.write)},
        {"writer", ms(t.writer)},
        {"breeding", ms(t.breeding)},
        {"sharing", ms(t.sharing)},
        {"sharing_wait", ms(t.sharing_wait)},
        {"sharing_transfer", ms(t.sharing_transfer)},
        {"sharing_unpack", ms(t.sharing_unpack)},
        {"stop_check", ms(t.stop_check)}}},
      {"write_final_ms", json_number(1000 * t.write_final)},
      {"rank0_evaluations", t.evaluated},
      {"writer_rank_from", s.writer_rank_from},
      {"given_up_generation", s.given_up_generation},
      {"gathered_bytes", t.gathered_bytes},
      {"shared_bytes", t.shared_bytes},
      {"shared_bytes_out", t.shared_bytes_out},
      {"collectives", t.collectives},
      {"communication_fraction",
       json_number((t.migration + t.gather + t.sharing + t.write + t.write_final) / wall)},
      {"overhead_fraction", json_number(1 - t.evaluation / wall)},
      {"peak_memory_mb", json_number(static_cast<double>(s.peak_rss_kb) / 1024)},
  };
}

nlohmann::ordered_json sweep_summary_json(const SweepSummary& s, int ranks, int ranks_per_run) {
  return {
      {"kind", "sweep"},
      {"path", s.dir},
      {"points", s.points},
      {"complete", s.complete},
      {"stopped", s.stopped},
      {"failed", s.failed},
      {"elsewhere", s.elsewhere},
      {"left", s.points - s.complete - s.stopped - s.failed - s.elsewhere},
      {"wall_seconds", json_number(s.wall_seconds)},
      {"point_seconds", json_number(s.point_seconds)},
      {"ranks", ranks},
      {"ranks_per_run", ranks_per_run},
      {"queue",
       {{"shared", s.shared_queue},
        {"takes", s.queue_takes},
        {"mean_seconds", json_number(s.queue_takes > 0 ? s.queue_seconds / s.queue_takes : 0)},
        {"max_seconds", json_number(s.queue_max_seconds)}}},
  };
}

nlohmann::ordered_json run_info_json(const std::string& path, const RunInfo& info,
                                     const std::string& status, const std::string& writer) {
  const RunConfig limits = run_limits(info.job_text);
  return {
      {"kind", "run"},
      {"path", path},
      {"status", status},
      {"writer", writer},
      {"generations", info.generations},
      {"best_fitness", json_number(info.best_fitness)},
      {"evaluations", info.evaluations},
      {"evaluation_budget", budget_json(limits.evaluations)},
      {"ended_by", ended_by_json(status == "complete", limits, info.best_fitness, info.evaluations,
                                 info.generations)},
      {"wall_seconds", json_number(info.wall_seconds)},
      {"islands", info.islands},
      {"population", info.population},
      {"genes", info.genes},
      {"genome_policy", info.genome_policy},
      {"state_policy", info.state_policy},
      {"scenarios", info.scenarios},
      {"seed", info.seed},
      {"evowalk_version", info.evowalk_version},
      {"git_commit", info.git_commit},
  };
}

nlohmann::ordered_json sweep_info_json(const std::string& dir, const StoredSweep& sweep) {
  nlohmann::ordered_json points = nlohmann::ordered_json::array();
  std::map<std::string, int> totals;
  for (int k = 0; k < std::ssize(sweep.points); ++k) {
    const SweepPoint& point = sweep.points[k];
    const PointState& s = sweep.states[k];
    ++totals[s.status];
    points.push_back({
        {"index", point.index},
        {"dir", point.dir},
        {"status", s.status},
        {"generations", s.generations},
        {"planned_generations", point.job.run.generations},
        {"evaluation_budget", budget_json(point.job.run.evaluations)},
        {"best_fitness", s.best_fitness ? json_number(*s.best_fitness) : nlohmann::ordered_json()},
        {"evaluations", s.evaluations},
        {"wall_seconds", json_number(s.wall_seconds)},
        {"error", s.error},
    });
  }
  return {{"kind", "sweep"},
          {"path", dir},
          {"name", sweep.job.run.name},
          {"points", std::move(points)},
          {"totals", totals}};
}

nlohmann::ordered_json memory_json(const MemoryEstimate& estimate) {
  // Whole bytes; the estimate of an absurd job may pass what an int64 holds.
  const auto bytes = [](double b) { return std::llround(std::min(b, 0x1.0p62)); };
  nlohmann::ordered_json terms = nlohmann::ordered_json::object();
  for (const MemoryTerm& term : estimate.terms) terms[term.name] = bytes(term.bytes);
  return {{"bytes", bytes(estimate.total())},
          {"largest", estimate.largest().name},
          {"ranks", estimate.ranks},
          {"threads", estimate.threads},
          {"terms", std::move(terms)}};
}

}  // namespace evowalk
