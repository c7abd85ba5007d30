#pragma once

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

// An open-file-description lock (fcntl F_OFD_SETLK, whole file) on DIR/run.lock. The file holds
// the holder's host, PID and start time as JSON, and is removed when the lock is released.
class DirectoryLock {
 public:
  // Takes the lock of `dir` (which must exist), or returns nullopt with `holder` set to who holds
  // it. Throws InputError naming the file if it cannot be created. Where the file system has no
  // locks, warns on stderr and returns a guard that locks nothing.
  static std::optional<DirectoryLock> try_acquire(const std::string& dir, LockHolder* holder);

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
};

// The process that holds the lock of `dir` now, or nullopt if none does (no lock file, or one
// left by a writer that was killed). Never disturbs the holder. Where the lock cannot be queried,
// the file's holder is returned, marked unconfirmed.
std::optional<LockHolder> lock_holder(const std::string& dir);

}  // namespace evowalk
