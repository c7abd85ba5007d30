#include "lock.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <nlohmann/json.hpp>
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

// Writes this process's host, PID and start time into the lock file open at `fd`; on failure
// removes the file and throws InputError.
void write_holder(int fd, const std::string& path) {
  const std::string text =
      nlohmann::json{
          {"host", this_host()}, {"pid", static_cast<long>(getpid())}, {"since", utc_now()}}
          .dump() +
      "\n";
  if (ftruncate(fd, 0) != 0 ||
      pwrite(fd, text.data(), text.size(), 0) != static_cast<ssize_t>(text.size())) {
    const int error = errno;
    ::unlink(path.c_str());
    ::close(fd);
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
      throw InputError(cat(path, ": cannot create the lock file (", std::strerror(errno), ")"));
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
    write_holder(fd, path);
    return DirectoryLock(fd, path);
  }
}

DirectoryLock::DirectoryLock(DirectoryLock&& other) noexcept
    : fd_(std::exchange(other.fd_, -1)), path_(std::move(other.path_)) {}

DirectoryLock& DirectoryLock::operator=(DirectoryLock&& other) noexcept {
  if (this != &other) {
    release();
    fd_ = std::exchange(other.fd_, -1);
    path_ = std::move(other.path_);
  }
  return *this;
}

DirectoryLock::~DirectoryLock() { release(); }

void DirectoryLock::release() noexcept {
  if (fd_ < 0) return;
  ::unlink(path_.c_str());
  ::close(fd_);
  fd_ = -1;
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
