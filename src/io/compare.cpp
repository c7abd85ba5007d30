#include <set>
#include <string>

#include "job.hpp"
#include "text.hpp"

// How a job differs from the job of a log, key by key, through the field tables.
namespace evowalk {

JobDifference compare_jobs(const std::string& logged, const std::string& wanted) {
  const auto a = job_keys(parse_job(logged, "the log's job"));
  const auto b = job_keys(parse_job(wanted, "the job"));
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
    if (key == "run.output" || key == "parallel.threads" || key == "parallel.writer_rank") {
      d.neutral.push_back(key);
    } else if (key == "run.generations" || key == "run.fitness_threshold" ||
               key == "run.evaluations") {
      d.extent.push_back(key);
    } else {
      d.other.push_back(key);
    }
  }
  // The texts may differ where no key does (a comment, the order): treat that as another key.
  if (keys.empty() && logged != wanted) d.other.push_back("(none by key; the texts differ)");
  return d;
}

std::string key_list(const std::vector<std::string>& keys) {
  std::string out;
  for (const auto& key : keys) out += cat(out.empty() ? "" : ", ", key);
  return out;
}

}  // namespace evowalk
