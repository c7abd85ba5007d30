#pragma once

#include <fcntl.h>
#include <gtest/gtest.h>
#include <poll.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <bit>
#include <cerrno>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "error.hpp"
#include "genome.hpp"
#include "random.hpp"
#include "runlog.hpp"

namespace evowalk::testing {

// The message of the InputError that f throws; a failure (and a message no check matches) if
// it throws none.
template <typename F>
std::string error_of(F f) {
  try {
    f();
  } catch (const InputError& e) {
    return e.what();
  }
  ADD_FAILURE() << "expected an InputError, none was thrown";
  return "(no InputError was thrown)";
}

// The bits of a double, for bitwise comparisons that also tell NaNs and signed zeros apart.
inline std::uint64_t bits(double v) { return std::bit_cast<std::uint64_t>(v); }
inline std::vector<std::uint64_t> bits(const std::vector<double>& values) {
  std::vector<std::uint64_t> out;
  for (double v : values) out.push_back(bits(v));
  return out;
}

// Pearson's chi-square statistic of observed `counts` against probabilities `p` over `total`.
inline double chi_square(const std::vector<double>& counts, const std::vector<double>& p,
                         double total) {
  double chi2 = 0;
  for (std::size_t i = 0; i < counts.size(); ++i) {
    const double expected = p[i] * total;
    chi2 += (counts[i] - expected) * (counts[i] - expected) / expected;
  }
  return chi2;
}

// n random genomes of `spec`, genome k from the test stream (seed, 0, 0, k).
inline std::vector<Genome> random_genomes(const GeneSpec& spec, int n, std::uint64_t seed) {
  std::vector<Genome> genomes;
  for (int k = 0; k < n; ++k) {
    RandomStream stream(seed, 0, 0, static_cast<std::uint64_t>(k), Purpose::kTest);
    genomes.push_back(random_genome(spec, stream));
  }
  return genomes;
}

// A fresh directory per test, removed afterwards.
class ScratchDir {
 public:
  ScratchDir() {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    path_ = std::filesystem::temp_directory_path() /
            (std::string("evowalk_") + info->test_suite_name() + "_" + info->name() + "_" +
             std::to_string(::getpid()));
    std::filesystem::remove_all(path_);
    std::filesystem::create_directories(path_);
  }
  ~ScratchDir() { std::filesystem::remove_all(path_); }
  ScratchDir(const ScratchDir&) = delete;
  ScratchDir& operator=(const ScratchDir&) = delete;

  // Path of `name` inside the directory.
  std::string path(const std::string& name) const { return (path_ / name).string(); }
  // Writes `text` to `name` and returns its path.
  std::string file(const std::string& name, const std::string& text) const {
    std::ofstream(path_ / name) << text;
    return path(name);
  }

 private:
  std::filesystem::path path_;
};

// Exit code and output (stdout and stderr together) of one command. A command killed at its
// deadline has code kTimedOut and says so at the end of its output.
struct Outcome {
  int code;
  std::string output;
};
inline constexpr int kTimedOut = -2;

// Whether `part` occurs in `text`.
inline bool contains(const std::string& text, const std::string& part) {
  return text.find(part) != std::string::npos;
}

// The contents of a file under /proc, or "" if it cannot be read: the process may end between
// finding it and reading it (the read then fails with ESRCH, which an ifstream would throw).
inline std::string read_proc_file(const std::string& path) {
  std::string contents;
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) return contents;
  char buf[4096];
  ssize_t n;
  while ((n = ::read(fd, buf, sizeof buf)) > 0) contents.append(buf, static_cast<std::size_t>(n));
  ::close(fd);
  return n < 0 ? std::string() : contents;
}

// Every process of session `sid` (whatever its process group: Open MPI puts each rank in a group
// of its own, but they stay in the launcher's session).
inline std::vector<pid_t> session_members(pid_t sid) {
  std::vector<pid_t> members;
  for (const auto& entry : std::filesystem::directory_iterator("/proc")) {
    const std::string name = entry.path().filename().string();
    if (name.find_first_not_of("0123456789") != std::string::npos) continue;
    const std::string stat = read_proc_file((entry.path() / "stat").string());
    // "pid (comm) state ppid pgrp session ...": comm may hold spaces and parentheses.
    const std::size_t close = stat.rfind(')');
    if (close == std::string::npos) continue;
    std::istringstream fields(stat.substr(close + 1));
    std::string state;
    long ppid = 0, pgrp = 0, session = 0;
    fields >> state >> ppid >> pgrp >> session;
    if (session == sid && state != "Z") members.push_back(static_cast<pid_t>(std::stol(name)));
  }
  return members;
}

// SIGKILLs the whole session `sid` until nothing of it is left (a dying launcher may still start
// a process or two).
inline void kill_session(pid_t sid) {
  for (int round = 0; round < 50; ++round) {
    const std::vector<pid_t> members = session_members(sid);
    if (members.empty()) return;
    for (pid_t pid : members) ::kill(pid, SIGKILL);
    ::usleep(20000);
  }
}

// A command started in a session of its own, with stdout and stderr on one pipe. Its destructor
// kills whatever is left of the session, so a test never leaves processes behind (nor a hung
// mpiexec that would keep CTest waiting).
class Process {
 public:
  // Runs `argv` directly (argv[0] is the program), or, with one element, that string through
  // /bin/sh -c.
  explicit Process(const std::vector<std::string>& argv) {
    // Everything the child needs is ready before fork: after it, only async-signal-safe calls.
    const std::vector<std::string> words =
        argv.size() == 1 ? std::vector<std::string>{"/bin/sh", "-c", argv[0]} : argv;
    std::vector<char*> args;
    for (const auto& w : words) args.push_back(const_cast<char*>(w.c_str()));
    args.push_back(nullptr);
    int fds[2];
    int exec_status[2];  // closed by a successful exec (O_CLOEXEC), else it carries errno
    if (::pipe(fds) != 0 || ::pipe2(exec_status, O_CLOEXEC) != 0) {
      throw std::runtime_error("pipe failed");
    }
    pid_ = ::fork();
    if (pid_ < 0) throw std::runtime_error("fork failed");
    if (pid_ == 0) {
      ::setsid();
      ::dup2(fds[1], 1);
      ::dup2(fds[1], 2);
      ::close(fds[0]);
      ::close(fds[1]);
      ::close(exec_status[0]);
      ::execv(args[0], args.data());
      const int error = errno;
      [[maybe_unused]] const ssize_t n = ::write(exec_status[1], &error, sizeof error);
      ::_exit(127);
    }
    ::close(fds[1]);
    ::close(exec_status[1]);
    out_ = fds[0];
    // Returns once the program runs: timings (signals sent so many ms after launch) start here.
    int error = 0;
    const ssize_t failed = ::read(exec_status[0], &error, sizeof error);
    ::close(exec_status[0]);
    start_ = std::chrono::steady_clock::now();
    if (failed > 0)
      throw std::runtime_error("cannot run " + words[0] + ": " + std::strerror(error));
  }
  Process(const Process&) = delete;
  Process& operator=(const Process&) = delete;
  ~Process() {
    kill_session(pid_);
    if (!reaped_) ::waitpid(pid_, nullptr, 0);
    if (out_ >= 0) ::close(out_);
  }

  pid_t pid() const { return pid_; }

  // Seconds since the start.
  double elapsed() const {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  }

  void signal(int sig) const { ::kill(pid_, sig); }

  // Whether the command itself has ended (its output may still be open: see wait()).
  bool exited() {
    if (!reaped_ && ::waitpid(pid_, &status_, WNOHANG) == pid_) reaped_ = true;
    return reaped_;
  }

  // Reads whatever output is there now, without waiting (kept for wait()), so that a command
  // that prints much while a test waits for something else never blocks on a full pipe.
  void drain() {
    while (out_ >= 0 && !eof_) {
      pollfd p{out_, POLLIN, 0};
      if (::poll(&p, 1, 0) <= 0) return;
      char buf[4096];
      const ssize_t n = ::read(out_, buf, sizeof buf);
      if (n <= 0) {
        eof_ = true;
        return;
      }
      output_.append(buf, static_cast<std::size_t>(n));
    }
  }

  // The output read so far.
  const std::string& output() const { return output_; }

  // Reads the output until it holds `text` (true), or until it ends or `timeout` seconds have
  // passed (false). What was read is kept for wait().
  bool wait_for_output(const std::string& text, double timeout) {
    const double end = elapsed() + timeout;
    while (output_.find(text) == std::string::npos) {
      if (!read_some(end)) return false;
    }
    return true;
  }

  // Reads the output until every process of the session has closed it, then reaps the command
  // and kills anything of its session still running; after `timeout` seconds from the start the
  // session is killed instead and the outcome is kTimedOut.
  Outcome wait(double timeout = 300) {
    bool timed_out = false;
    while (out_ >= 0 && !eof_) {
      if (elapsed() >= timeout) {
        timed_out = true;
        break;
      }
      read_some(timeout);
    }
    std::string output = std::move(output_);
    kill_session(pid_);
    if (!reaped_) ::waitpid(pid_, &status_, 0);
    reaped_ = true;
    const int status = status_;
    ::close(out_);
    out_ = -1;
    if (timed_out) {
      return {kTimedOut, output + cat_seconds("\n[timed out after ", timeout, " s: killed]")};
    }
    return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, output};
  }

 private:
  // Reads what is there within a second (or until `deadline`, in seconds from the start);
  // false once the output has ended or the deadline has passed.
  bool read_some(double deadline) {
    const double left = deadline - elapsed();
    if (eof_ || left <= 0) return false;
    pollfd p{out_, POLLIN, 0};
    if (::poll(&p, 1, static_cast<int>(std::min(left, 1.0) * 1000) + 1) <= 0) return true;
    char buf[4096];
    const ssize_t n = ::read(out_, buf, sizeof buf);
    if (n <= 0) {
      eof_ = true;
      return false;
    }
    output_.append(buf, static_cast<std::size_t>(n));
    return true;
  }

  static std::string cat_seconds(const char* before, double seconds, const char* after) {
    return before + std::to_string(static_cast<int>(seconds)) + after;
  }
  pid_t pid_ = -1;
  int out_ = -1;
  bool eof_ = false;
  std::string output_;  // read so far
  bool reaped_ = false;
  int status_ = 0;  // once reaped
  std::chrono::steady_clock::time_point start_;
};

// The process of MPI rank `rank` among session `sid` (from OMPI_COMM_WORLD_RANK in its
// environment), or -1.
inline pid_t rank_pid(pid_t sid, int rank) {
  const std::string wanted = "OMPI_COMM_WORLD_RANK=" + std::to_string(rank);
  for (pid_t pid : session_members(sid)) {
    const std::string environ = read_proc_file("/proc/" + std::to_string(pid) + "/environ");
    std::size_t start = 0;
    for (std::size_t end; (end = environ.find('\0', start)) != std::string::npos; start = end + 1) {
      if (environ.compare(start, end - start, wanted) == 0) return pid;
    }
  }
  return -1;
}

// Waits until `done` holds, for at most `seconds`; returns whether it does.
template <typename F>
bool wait_until(F done, double seconds) {
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
  while (std::chrono::steady_clock::now() < end) {
    if (done()) return true;
    ::usleep(20000);
  }
  return done();
}

// The line with which `evowalk run` (unless --quiet) says it resumes the log at `path`, which
// holds `generations` complete generations.
inline std::string resumed_line(const std::string& path, std::int64_t generations) {
  return "evowalk: resuming " + path + " after generation " + std::to_string(generations - 1) +
         " (" + std::to_string(generations) + " complete)\n";
}

// Starts `command` through the shell (it should `exec` the program, so that the signal reaches
// the program and not the shell), sends it `sig` once `ready()` holds, and waits for its end.
// Waiting for what the run has logged, never for a time, keeps the outcome the same on a fast
// and on a loaded machine. A failure if `ready()` does not hold within `timeout` seconds (the
// signal is sent all the same).
template <typename F>
Outcome signal_when(const std::string& command, F ready, int sig, double timeout = 120) {
  Process process({command});
  const bool in_time = wait_until(
      [&] {
        process.drain();
        return process.exited() || ready();
      },
      timeout);
  if (process.exited()) {
    ADD_FAILURE() << "ended before it was to be signalled: " << command;
  } else {
    EXPECT_TRUE(in_time) << "not ready after " << timeout << " s: " << command;
    process.signal(sig);
  }
  return process.wait(timeout + 120);
}

// Runs `command` through the shell and waits for it, at most `timeout` seconds.
inline Outcome run_command(const std::string& command, double timeout = 300) {
  return Process({command}).wait(timeout);
}

// The shell command that runs `evowalk ARGS` with `env` before it (variables, or a launcher such
// as mpiexec or timeout).
inline std::string evowalk_command(const std::string& args, const std::string& env = "") {
  return env + " " + std::string(EVOWALK_BINARY) + " " + args;
}

// Runs `evowalk ARGS` through the shell (so ARGS may set variables or redirect) and waits, at
// most `timeout` seconds (then its whole session is killed: the outcome is kTimedOut).
inline Outcome run_evowalk(const std::string& args, const std::string& env = "",
                           double timeout = 300) {
  return run_command(evowalk_command(args, env), timeout);
}

}  // namespace evowalk::testing

#define EXPECT_CONTAINS(text, part) EXPECT_PRED_FORMAT2(::testing::IsSubstring, part, text)
