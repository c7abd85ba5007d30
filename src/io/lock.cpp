#include "lock.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <utility>

#include "error.hpp"
#include "text.hpp"

namespace evowalk {
namespace {

std::string lock_path(const std::string& dir) {
  return (std::filesystem::path(dir) / kLockFileName).string();
}

// An F_OFD_* request for the whole file.
struct flock whole_file(short type) {
  struct flock request {};
  request.l_type = type;
  request.l_whence = SEEK_SET;
  request.l_start = 0;
  request.l_len = 0;
  return request;
}

// Errors that mean the file system offers no locks at all (as opposed to a held lock).
bool no_locks_here(int error) {
  return error == EINVAL || error == ENOLCK || error == ENOSYS || error == EOPNOTSUPP;
}

std::string this_host() {
  char host[256] = {};
  gethostname(host, sizeof host - 1);
  return host;
}

std::string utc_now() {
  char text[32];
  const std::time_t now = std::time(nullptr);
  std::tm utc{};
  gmtime_r(&now, &utc);
  std::strftime(text, sizeof text, "%Y-%m-%dT%H:%M:%SZ", &utc);
  return text;
}

// What the holder wrote into the lock file open at `fd`; fields stay empty if it is unreadable
// (being written at this very moment, or damaged).
LockHolder read_holder(int fd) {
  std::string text;
  char buffer[512];
  ssize_t n = 0;
  off_t offset = 0;
  while ((n = pread(fd, buffer, sizeof buffer, offset)) > 0 && text.size() < 4096) {
    text.append(buffer, n);
    offset += n;
  }
  LockHolder holder;
  const nlohmann::json json = nlohmann::json::parse(text, nullptr, false);
  if (json.is_object()) {
    holder.host = json.value("host", "");
    holder.pid = json.value("pid", 0L);
    holder.since = json.value("since", "");
  }
  return holder;
}

// Whether the inode open at `fd` is still the one at `path` (a releasing holder removes the file
// before it lets go, so a lock taken on the removed file would lock nothing).
bool still_linked(int fd, const std::string& path) {
  struct stat open_file {};
  struct stat named {};
  return fstat(fd, &open_file) == 0 && stat(path.c_str(), &named) == 0 &&
         open_file.st_dev == named.st_dev && open_file.st_ino == named.st_ino;
}

// A full disk or quota, as opposed to a directory the user cannot write.
bool out_of_space(int error) { return error == ENOSPC || error == EDQUOT; }

// `json` as the lock file's text: kLockFileBytes, padded with spaces after a newline.
std::string padded(const nlohmann::json& json) {
  std::string text = json.dump() + "\n";
  text.resize(std::max(text.size(), kLockFileBytes), ' ');
  return text;
}

// Writes this process's host, PID and start time into the lock file open at `fd`; on failure
// removes the file and throws (std::runtime_error for a full disk, InputError otherwise).
void write_holder(int fd, const std::string& path) {
  const std::string text =
      padded({{"host", this_host()}, {"pid", static_cast<long>(getpid())}, {"since", utc_now()}});
  if (ftruncate(fd, 0) != 0 ||
      pwrite(fd, text.data(), text.size(), 0) != static_cast<ssize_t>(text.size())) {
    // A short write sets no errno: it is the disk that is full.
    const int error = errno != 0 ? errno : ENOSPC;
    ::unlink(path.c_str());
    ::close(fd);
    if (out_of_space(error)) {
      throw std::runtime_error(
          cat(path, ": cannot write the lock file (", std::strerror(error), "); free some space"));
    }
    throw InputError(cat(path, ": cannot write the lock file (", std::strerror(error), ")"));
  }
}

}  // namespace

std::string LockHolder::text() const {
  const std::string who = pid <= 0
                              ? std::string("another process (its lock file names no holder yet)")
                              : cat("PID ", pid, " on host ", host.empty() ? "?" : host,
                                    since.empty() ? "" : cat(" (since ", since, ")"));
  return unconfirmed ? cat(who, ", unconfirmed: the file system offers no locks") : who;
}

std::optional<DirectoryLock> DirectoryLock::try_acquire(const std::string& dir,
                                                        LockHolder* holder) {
  const std::string path = lock_path(dir);
  while (true) {
    const int fd = ::open(path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
    if (fd < 0) {
      const int error = errno;
      const std::string what = cat(path, ": cannot create the lock file (", std::strerror(error));
      if (out_of_space(error)) throw std::runtime_error(cat(what, "); free some space"));
      throw InputError(cat(what, ")"));
    }
    struct flock request = whole_file(F_WRLCK);
    if (fcntl(fd, F_OFD_SETLK, &request) < 0) {
      const int error = errno;
      if (!no_locks_here(error)) {
        if (holder != nullptr) *holder = read_holder(fd);
        ::close(fd);
        return std::nullopt;
      }
      std::fprintf(stderr,
                   "evowalk: warning: %s: the file system offers no locks (%s); nothing stops "
                   "a second evowalk from writing this run at the same time\n",
                   path.c_str(), std::strerror(error));
    } else if (!still_linked(fd, path)) {
      ::close(fd);
      continue;
    }
    errno = 0;
    write_holder(fd, path);
    return DirectoryLock(fd, path);
  }
}

DirectoryLock::DirectoryLock(DirectoryLock&& other) noexcept
    : fd_(std::exchange(other.fd_, -1)),
      path_(std::move(other.path_)),
      keep_(std::exchange(other.keep_, false)) {}

DirectoryLock& DirectoryLock::operator=(DirectoryLock&& other) noexcept {
  if (this != &other) {
    release();
    fd_ = std::exchange(other.fd_, -1);
    path_ = std::move(other.path_);
    keep_ = std::exchange(other.keep_, false);
  }
  return *this;
}

DirectoryLock::~DirectoryLock() { release(); }

void DirectoryLock::record_failure(const std::string& failure) noexcept {
  if (fd_ < 0) return;
  try {
    const LockHolder holder = read_holder(fd_);
    nlohmann::json note = {{"host", holder.host},
                           {"pid", holder.pid},
                           {"since", holder.since},
                           {"failed_at", utc_now()},
                           {"failure", failure}};
    // Within the bytes the file holds, so that the write takes no new space.
    std::string text = padded(note);
    for (std::size_t keep = failure.size(); text.size() > kLockFileBytes && keep > 0;) {
      keep = keep > 64 ? keep - 64 : 0;
      note["failure"] = failure.substr(0, keep) + "...";
      text = padded(note);
    }
    keep_ = text.size() == kLockFileBytes &&
            pwrite(fd_, text.data(), text.size(), 0) == static_cast<ssize_t>(text.size()) &&
            fsync(fd_) == 0;
  } catch (...) {
    keep_ = false;
  }
}

void DirectoryLock::release() noexcept {
  if (fd_ < 0) return;
  if (!keep_) ::unlink(path_.c_str());
  ::close(fd_);
  fd_ = -1;
}

std::optional<std::string> recorded_failure(const std::string& dir) {
  const std::string path = lock_path(dir);
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) return std::nullopt;
  struct flock query = whole_file(F_WRLCK);
  std::optional<std::string> failure;
  if (fcntl(fd, F_OFD_GETLK, &query) == 0 && query.l_type == F_UNLCK) {
    std::string text(kLockFileBytes, '\0');
    const ssize_t n = pread(fd, text.data(), text.size(), 0);
    text.resize(n > 0 ? static_cast<std::size_t>(n) : 0);
    const nlohmann::json json = nlohmann::json::parse(text, nullptr, false);
    if (json.is_object() && json.contains("failure") && json["failure"].is_string()) {
      failure = cat("at ", json.value("failed_at", "?"), ": ", json["failure"].get<std::string>());
    }
  }
  ::close(fd);
  return failure;
}

std::optional<LockHolder> lock_holder(const std::string& dir) {
  const std::string path = lock_path(dir);
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) return std::nullopt;
  struct flock query = whole_file(F_WRLCK);
  std::optional<LockHolder> holder;
  if (fcntl(fd, F_OFD_GETLK, &query) != 0) {
    // No locks here: the writer cannot be told from a dead one, so it is taken to be alive.
    holder = read_holder(fd);
    holder->unconfirmed = true;
  } else if (query.l_type != F_UNLCK) {
    holder = read_holder(fd);
  }
  ::close(fd);
  return holder;
}

}  // namespace evowalk
