#include "recorder.hpp"

#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>

#include "run.hpp"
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

LogRecorder::LogRecorder(RunLog log) : log_(std::move(log)) {
  // The writer starts with the stop signals blocked (a thread inherits its creator's mask), so
  // that they always reach the run loop's thread.
  sigset_t before;
  pthread_sigmask(SIG_SETMASK, nullptr, &before);
  block_stop_signals();
  writer_ = std::thread([this] { write_queued(); });
  pthread_sigmask(SIG_SETMASK, &before, nullptr);
}

LogRecorder::~LogRecorder() { stop_writer(); }

void LogRecorder::write_queued() {
  std::unique_lock lock(mutex_);
  for (;;) {
    changed_.wait(lock, [&] { return !queue_.empty() || closing_; });
    if (queue_.empty()) return;
    GenerationRecord record = std::move(queue_.front());
    queue_.pop_front();
    writing_ = true;
    lock.unlock();
    const auto start = std::chrono::steady_clock::now();
    std::exception_ptr error;
    try {
      log_.append(record);
    } catch (...) {
      error = std::current_exception();
    }
    const std::chrono::duration<double> took = std::chrono::steady_clock::now() - start;
    lock.lock();
    writing_ = false;
    writer_seconds_ += took.count();
    ++written_;
    if (error) {
      error_ = error;
      queue_.clear();
      closing_ = true;
    }
    changed_.notify_all();
  }
}

void LogRecorder::generation(const GenerationReport& report) {
  std::unique_lock lock(mutex_);
  changed_.wait(lock, [&] { return error_ || std::ssize(queue_) + (writing_ ? 1 : 0) < kQueued; });
  if (error_) std::rethrow_exception(error_);
  queue_.push_back(report.record);
  changed_.notify_all();
}

void LogRecorder::stop_writer() noexcept {
  {
    const std::lock_guard lock(mutex_);
    closing_ = true;
  }
  changed_.notify_all();
  if (writer_.joinable()) writer_.join();
}

void LogRecorder::finish(RunStatus status) {
  stop_writer();
  if (error_) std::rethrow_exception(error_);
  log_.set_status(status);
}

void LogRecorder::fail() noexcept {
  stop_writer();
  log_.mark_failed();
}

double LogRecorder::writer_seconds() const {
  const std::lock_guard lock(mutex_);
  return writer_seconds_;
}

double LogRecorder::mean_write_seconds() const {
  const std::lock_guard lock(mutex_);
  return written_ == 0 ? 0 : writer_seconds_ / static_cast<double>(written_);
}

void ProgressRecorder::generation(const GenerationReport& report) {
  const auto g = static_cast<int>(report.record.generation);
  double remaining = report.elapsed / (g + 1 - report.first) * (report.generations - g - 1);
  std::string extent = cat(g + 1, "/", report.generations);
  if (report.budget > 0) {
    // The budget ends the run first, at about this rate, unless the generations do.
    const double ran = static_cast<double>(report.spent - report.spent_before);
    const double left =
        static_cast<double>(std::max<std::int64_t>(report.budget - report.spent, 0));
    if (ran > 0) remaining = std::min(remaining, report.elapsed / ran * left);
    extent = cat(report.spent, "/", report.budget, " evals");
  }
  const std::size_t migrated = report.record.migrations.size();
  std::fprintf(stderr,
               "gen %d [%s]  best %.4f  best so far %.4f  mean %.4f  invalid %d  "
               "%.1f evals/s  elapsed %s  remaining <= %s  rss %.0f MB%s\n",
               g, extent.c_str(), report.record.best_fitness, report.best_so_far, report.mean,
               report.invalid,
               static_cast<double>(report.cost.mine) / std::max(report.cost.evaluation, 1e-9),
               clock_text(report.elapsed).c_str(), clock_text(remaining).c_str(), resident_mb(),
               migrated == 0 ? "" : cat("  migrated ", migrated).c_str());
}

}  // namespace evowalk
