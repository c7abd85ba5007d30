#include <map>
#include <set>
#include <string>

#include "job.hpp"
#include "registry.hpp"
#include "text.hpp"

// How a job differs from the job of a log, key by key, through the field tables.
namespace evowalk {

namespace {

// The tables of the algorithms (`[cmaes]`, ...) that no island of `a` or `b` reads: what they
// say changes no run. [ga] is never one: it holds the island-level settings too.
std::set<std::string> unread_tables(const Job& a, const Job& b) {
  std::set<std::string> unread;
  for_each_algorithm([&]<typename P, int>() {
    if constexpr (!std::is_same_v<P, GaPlugin>) {
      bool read = false;
      for (const Job* job : {&a, &b}) {
        for (int i = 0; i < job->islands.count; ++i) {
          read = read || algorithm_reads(job->algorithm.of_island(i), algorithm_kind<P>());
        }
      }
      if (!read) unread.insert(P::kName);
    }
  });
  return unread;
}

// The keys of `a` and `b` that differ, sorted into JobDifference's three kinds; a key of a table
// in `unread` is neutral.
JobDifference difference(const std::map<std::string, std::string>& a,
                         const std::map<std::string, std::string>& b,
                         const std::set<std::string>& unread) {
  std::set<std::string> keys;
  for (const auto& [key, value] : a) {
    const auto it = b.find(key);
    if (it == b.end() || it->second != value) keys.insert(key);
  }
  for (const auto& [key, value] : b) {
    if (a.count(key) == 0) keys.insert(key);
  }
  JobDifference d;
  for (const auto& key : keys) {
    if (key == "run.output" || key == "parallel.threads" || key == "parallel.writer_rank" ||
        unread.count(key.substr(0, key.find('.'))) > 0) {
      d.neutral.push_back(key);
    } else if (key == "run.generations" || key == "run.fitness_threshold" ||
               key == "run.evaluations") {
      d.extent.push_back(key);
    } else {
      d.other.push_back(key);
    }
  }
  return d;
}

}  // namespace

JobDifference compare_jobs(const Job& logged, const Job& wanted) {
  return difference(job_keys(logged), job_keys(wanted), unread_tables(logged, wanted));
}

JobDifference compare_jobs(const std::string& logged, const Job& wanted) {
  JobDifference d = compare_jobs(parse_job(logged, "the log's job"), wanted);
  // The texts may differ where no key does (a comment, the order): treat that as another key.
  if (d.none() && logged != resolved_toml(wanted)) {
    d.other.push_back("(none by key; the texts differ)");
  }
  return d;
}

JobDifference compare_jobs(const std::string& logged, const std::string& wanted) {
  JobDifference d = compare_jobs(parse_job(logged, "the log's job"), parse_job(wanted, "the job"));
  if (d.none() && logged != wanted) d.other.push_back("(none by key; the texts differ)");
  return d;
}

std::string key_list(const std::vector<std::string>& keys) {
  std::string out;
  for (const auto& key : keys) out += cat(out.empty() ? "" : ", ", key);
  return out;
}

}  // namespace evowalk
