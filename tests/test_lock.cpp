// The writer lock of a run directory: one holder at a time, named to whoever is refused, released
// by the kernel however the holder ends, and queried without disturbing it.
#include "lock.hpp"

#include <fcntl.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "test_support.hpp"

namespace {

using evowalk::DirectoryLock;
using evowalk::lock_holder;
using evowalk::LockHolder;
using evowalk::testing::error_of;
using evowalk::testing::ScratchDir;
namespace fs = std::filesystem;

std::string this_host() {
  char host[256] = {};
  gethostname(host, sizeof host - 1);
  return host;
}

// A child process that takes the lock of `dir`, tells the parent through a pipe, and waits to be
// killed. Returns its PID once it holds the lock.
pid_t holder_process(const std::string& dir) {
  int ready[2];
  EXPECT_EQ(pipe(ready), 0);
  const pid_t pid = fork();
  if (pid == 0) {
    close(ready[0]);
    std::optional<DirectoryLock> lock = DirectoryLock::try_acquire(dir, nullptr);
    const char ok = lock ? 'y' : 'n';
    if (write(ready[1], &ok, 1) != 1) _exit(2);
    while (true) pause();
  }
  close(ready[1]);
  char ok = 0;
  EXPECT_EQ(read(ready[0], &ok, 1), 1);
  close(ready[0]);
  EXPECT_EQ(ok, 'y');
  return pid;
}

void kill_and_reap(pid_t pid) {
  kill(pid, SIGKILL);
  waitpid(pid, nullptr, 0);
}

TEST(DirectoryLock, ASecondLockIsRefusedAndToldWhoHoldsIt) {
  ScratchDir dir;
  const std::string d = dir.path("");
  std::optional<DirectoryLock> first = DirectoryLock::try_acquire(d, nullptr);
  ASSERT_TRUE(first);
  // Open-file-description locks conflict within one process too.
  LockHolder holder;
  EXPECT_FALSE(DirectoryLock::try_acquire(d, &holder));
  EXPECT_EQ(holder.pid, static_cast<long>(getpid()));
  EXPECT_EQ(holder.host, this_host());
  EXPECT_EQ(holder.since.size(), 20u);  // 2026-12-15T16:00:00Z
  EXPECT_CONTAINS(holder.text(), "PID " + std::to_string(getpid()) + " on host " + this_host());
  const std::optional<LockHolder> seen = lock_holder(d);
  ASSERT_TRUE(seen);
  EXPECT_EQ(seen->pid, holder.pid);
  EXPECT_FALSE(seen->unconfirmed);
}

TEST(DirectoryLock, ReleaseRemovesTheFileAndFreesTheDirectory) {
  ScratchDir dir;
  const std::string d = dir.path("");
  {
    std::optional<DirectoryLock> lock = DirectoryLock::try_acquire(d, nullptr);
    ASSERT_TRUE(lock);
    EXPECT_TRUE(fs::exists(dir.path(evowalk::kLockFileName)));
    // A moved-from guard releases nothing; the moved-to one holds the lock.
    DirectoryLock moved = std::move(*lock);
    lock.reset();
    EXPECT_TRUE(lock_holder(d));
  }
  EXPECT_FALSE(fs::exists(dir.path(evowalk::kLockFileName)));
  EXPECT_FALSE(lock_holder(d));
  EXPECT_TRUE(DirectoryLock::try_acquire(d, nullptr));
}

// kill -9 of the holder: its lock file stays, but locks nothing; the next writer takes it.
TEST(DirectoryLock, AKilledHolderLeavesAFileThatLocksNothing) {
  ScratchDir dir;
  const std::string d = dir.path("");
  const pid_t child = holder_process(d);
  LockHolder holder;
  EXPECT_FALSE(DirectoryLock::try_acquire(d, &holder));
  EXPECT_EQ(holder.pid, static_cast<long>(child));
  ASSERT_TRUE(lock_holder(d));
  EXPECT_EQ(lock_holder(d)->pid, static_cast<long>(child));
  kill_and_reap(child);
  EXPECT_TRUE(fs::exists(dir.path(evowalk::kLockFileName)));
  EXPECT_FALSE(lock_holder(d));
  std::optional<DirectoryLock> next = DirectoryLock::try_acquire(d, nullptr);
  ASSERT_TRUE(next);
  EXPECT_EQ(lock_holder(d)->pid, static_cast<long>(getpid()));
}

// Asking who holds the lock (as `info` and the analysis do, over and over) never frees it.
TEST(DirectoryLock, QueryingNeverDisturbsTheHolder) {
  ScratchDir dir;
  const std::string d = dir.path("");
  const pid_t child = holder_process(d);
  for (int k = 0; k < 200; ++k) {
    const std::optional<LockHolder> seen = lock_holder(d);
    ASSERT_TRUE(seen);
    ASSERT_EQ(seen->pid, static_cast<long>(child));
  }
  EXPECT_FALSE(DirectoryLock::try_acquire(d, nullptr));
  kill_and_reap(child);
}

// Processes taking and releasing the lock as fast as they can: never two inside at once. A
// releasing holder removes the file before letting go, so a process that opened the old file
// must not believe it holds the lock of the new one.
TEST(DirectoryLock, RacingProcessesNeverHoldItTogether) {
  ScratchDir dir;
  const std::string d = dir.path("");
  const std::string inside = dir.path("inside");
  std::vector<pid_t> children;
  for (int c = 0; c < 4; ++c) {
    const pid_t pid = fork();
    if (pid == 0) {
      int entered = 0;
      for (int k = 0; k < 300 || entered == 0; ++k) {
        std::optional<DirectoryLock> lock = DirectoryLock::try_acquire(d, nullptr);
        if (!lock) continue;
        ++entered;
        // O_EXCL: fails if another process is inside.
        const int fd = open(inside.c_str(), O_CREAT | O_EXCL | O_WRONLY, 0644);
        if (fd < 0) _exit(3);
        close(fd);
        unlink(inside.c_str());
      }
      _exit(0);
    }
    children.push_back(pid);
  }
  for (pid_t pid : children) {
    int status = 0;
    waitpid(pid, &status, 0);
    EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << "two holders at once";
  }
  EXPECT_FALSE(fs::exists(dir.path(evowalk::kLockFileName)));
}

TEST(DirectoryLock, ADirectoryThatCannotHoldTheFileIsBadInput) {
  ScratchDir dir;
  const std::string file = dir.file("plain", "a file, not a directory");
  EXPECT_CONTAINS(error_of([&] { DirectoryLock::try_acquire(file, nullptr); }),
                  file + "/run.lock: cannot create the lock file (Not a directory)");
}

}  // namespace

namespace {

// A failure recorded by the holder survives it: the file keeps its size (the note is written
// over the bytes reserved when the lock was taken), others read the note once the lock is free,
// and the next holder clears it.
TEST(DirectoryLock, ARecordedFailureOutlivesItsHolderUntilTheNextTakesTheLock) {
  ScratchDir dir;
  const std::string file = dir.path(evowalk::kLockFileName);
  {
    std::optional<DirectoryLock> lock = DirectoryLock::try_acquire(dir.path(""), nullptr);
    ASSERT_TRUE(lock);
    EXPECT_EQ(fs::file_size(file), evowalk::kLockFileBytes);
    EXPECT_FALSE(evowalk::recorded_failure(dir.path("")));
    lock->record_failure(std::string("run.h5: cannot log generation 3 (No space left on device)") +
                         std::string(10000, 'x'));
    EXPECT_EQ(fs::file_size(file), evowalk::kLockFileBytes);
    // Not while the writer holds the lock.
    EXPECT_FALSE(evowalk::recorded_failure(dir.path("")));
  }
  ASSERT_TRUE(fs::exists(file));
  EXPECT_FALSE(lock_holder(dir.path("")));
  const std::optional<std::string> failure = evowalk::recorded_failure(dir.path(""));
  ASSERT_TRUE(failure);
  EXPECT_EQ(failure->rfind("at ", 0), 0u) << *failure;
  EXPECT_NE(failure->find(": run.h5: cannot log generation 3 (No space left on device)xxx"),
            std::string::npos)
      << *failure;
  EXPECT_EQ(failure->substr(failure->size() - 3), "...");
  {
    std::optional<DirectoryLock> next = DirectoryLock::try_acquire(dir.path(""), nullptr);
    ASSERT_TRUE(next);
  }
  EXPECT_FALSE(fs::exists(file));
  EXPECT_FALSE(evowalk::recorded_failure(dir.path("")));
}

}  // namespace
