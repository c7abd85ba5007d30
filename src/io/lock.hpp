#pragma once

#include <cstddef>
#include <optional>
#include <string>

// One writer per run: a lock on the run directory that the kernel releases when its holder ends,
// however it ends (kill -9 included), and that others can query without disturbing it.
namespace evowalk {

// The lock file inside a locked directory.
inline constexpr const char* kLockFileName = "run.lock";

// Who holds a directory's lock, as the holder wrote it into the lock file.
struct LockHolder {
  std::string host;
  long pid = 0;
  std::string since;  // UTC, such as "2026-12-15T16:00:00Z"
  // The lock could not be queried (a file system without locks): the holder may be gone.
  bool unconfirmed = false;

  // "PID 123 on host node7 (since 2026-12-15T16:00:00Z)", or a note that the file was unreadable.
  std::string text() const;
};

// The bytes a lock file takes from the start, JSON padded with spaces: room for a failure note
// written in place, which needs no new space on a full disk.
inline constexpr std::size_t kLockFileBytes = 4096;

// An open-file-description lock (fcntl F_OFD_SETLK, whole file) on DIR/run.lock. The file holds
// the holder's host, PID and start time as JSON, and is removed when the lock is released, unless
// a failure was recorded in it.
class DirectoryLock {
 public:
  // Takes the lock of `dir` (which must exist), or returns nullopt with `holder` set to who holds
  // it. Throws InputError naming the file if it cannot be created, or std::runtime_error saying
  // "free some space" if the disk (or the quota) is full. Where the file system has no locks,
  // warns on stderr and returns a guard that locks nothing.
  static std::optional<DirectoryLock> try_acquire(const std::string& dir, LockHolder* holder);

  // Writes `failure` (what ended the writer) into the lock file in place, within the bytes it
  // already holds, and keeps the file when the lock is released: a full disk that kept the log
  // from being marked failed cannot keep this from being told. Never throws.
  void record_failure(const std::string& failure) noexcept;

  DirectoryLock(DirectoryLock&& other) noexcept;
  DirectoryLock& operator=(DirectoryLock&& other) noexcept;
  DirectoryLock(const DirectoryLock&) = delete;
  DirectoryLock& operator=(const DirectoryLock&) = delete;
  // Removes the lock file, then releases the lock.
  ~DirectoryLock();

 private:
  DirectoryLock(int fd, std::string path) : fd_(fd), path_(std::move(path)) {}
  void release() noexcept;
  int fd_ = -1;
  std::string path_;
  bool keep_ = false;  // a failure is recorded in the file
};

// What ended the last writer of `dir`, as it recorded in the lock file it left ("at TIME: WHAT"),
// if no process holds the lock now and one was recorded.
std::optional<std::string> recorded_failure(const std::string& dir);

// The process that holds the lock of `dir` now, or nullopt if none does (no lock file, or one
// left by a writer that was killed). Never disturbs the holder. Where the lock cannot be queried,
// the file's holder is returned, marked unconfirmed.
std::optional<LockHolder> lock_holder(const std::string& dir);

}  // namespace evowalk
