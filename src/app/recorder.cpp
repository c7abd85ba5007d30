#include "recorder.hpp"

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "text.hpp"

namespace evowalk {
namespace {

// Resident memory of this process now, in MB (0 where /proc is not available).
double resident_mb() {
  long pages = 0;
  long resident = 0;
  if (FILE* f = std::fopen("/proc/self/statm", "r")) {
    if (std::fscanf(f, "%ld %ld", &pages, &resident) != 2) resident = 0;
    std::fclose(f);
  }
  return static_cast<double>(resident) * static_cast<double>(sysconf(_SC_PAGESIZE)) / 1048576.0;
}

std::string clock_text(double seconds) {
  if (!std::isfinite(seconds) || seconds < 0) return "--:--:--";
  const auto s = static_cast<long long>(seconds + 0.5);
  char buf[32];
  std::snprintf(buf, sizeof buf, "%02lld:%02lld:%02lld", s / 3600, s / 60 % 60, s % 60);
  return buf;
}

}  // namespace

void ProgressRecorder::generation(const GenerationReport& report) {
  const auto g = static_cast<int>(report.record.generation);
  const double remaining = report.elapsed / (g + 1 - report.first) * (report.generations - g - 1);
  const std::size_t migrated = report.record.migrations.size();
  std::fprintf(stderr,
               "gen %d [%d/%d]  best %.4f  best so far %.4f  mean %.4f  invalid %d  "
               "%.1f evals/s  elapsed %s  remaining <= %s  rss %.0f MB%s\n",
               g, g + 1, report.generations, report.record.best_fitness, report.best_so_far,
               report.mean, report.invalid,
               static_cast<double>(report.cost.mine) / std::max(report.cost.evaluation, 1e-9),
               clock_text(report.elapsed).c_str(), clock_text(remaining).c_str(), resident_mb(),
               migrated == 0 ? "" : cat("  migrated ", migrated).c_str());
}

}  // namespace evowalk
