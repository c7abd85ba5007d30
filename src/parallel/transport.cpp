#include "transport.hpp"

#include <mpi.h>
#include <sched.h>

#include <cstdio>
#include <cstdlib>
#include <functional>
#include <limits>
#include <numeric>
#include <stdexcept>
#include <vector>

#include "check.hpp"

namespace evowalk {

bool launched_by_mpi() {
  for (const char* name : {"OMPI_COMM_WORLD_SIZE", "PMIX_RANK", "PMI_RANK", "PMI_SIZE"}) {
    if (std::getenv(name) != nullptr) return true;
  }
  return false;
}

MpiTransport::MpiTransport(int* argc, char*** argv) {
  // Only the main thread calls MPI; OpenMP threads never do.
  int provided = 0;
  MPI_Init_thread(argc, argv, MPI_THREAD_FUNNELED, &provided);
  MPI_Comm_rank(MPI_COMM_WORLD, &rank_);
  MPI_Comm_size(MPI_COMM_WORLD, &size_);
  // The ranks on this node whose CPUs overlap this rank's share them (all of them when nothing
  // is bound; only the socket's when Open MPI binds ranks to sockets).
  MPI_Comm node = MPI_COMM_NULL;
  MPI_Comm_split_type(MPI_COMM_WORLD, MPI_COMM_TYPE_SHARED, rank_, MPI_INFO_NULL, &node);
  int local = 0;
  MPI_Comm_size(node, &local);
  node_size_ = local;
  cpu_set_t mine;
  CPU_ZERO(&mine);
  sched_getaffinity(0, sizeof mine, &mine);
  std::vector<cpu_set_t> all(local);
  MPI_Allgather(&mine, sizeof mine, MPI_BYTE, all.data(), sizeof mine, MPI_BYTE, node);
  MPI_Comm_free(&node);
  on_node_ = 0;
  for (cpu_set_t& other : all) {
    cpu_set_t both;
    CPU_AND(&both, &mine, &other);
    on_node_ += CPU_COUNT(&both) > 0 ? 1 : 0;
  }
  if (provided < MPI_THREAD_FUNNELED && rank_ == 0) {
    std::fprintf(stderr, "evowalk: warning: MPI gives thread level %d, below FUNNELED\n", provided);
  }
}

MpiTransport::~MpiTransport() { MPI_Finalize(); }

namespace {

std::vector<unsigned char> allgather_on(MPI_Comm comm, const std::vector<unsigned char>& local) {
  int size = 0;
  MPI_Comm_size(comm, &size);
  const int count = static_cast<int>(local.size());
  std::vector<int> counts(size);
  MPI_Allgather(&count, 1, MPI_INT, counts.data(), 1, MPI_INT, comm);
  std::vector<int> offsets(counts.size(), 0);
  std::exclusive_scan(counts.begin(), counts.end(), offsets.begin(), 0);
  std::vector<unsigned char> all(std::accumulate(counts.begin(), counts.end(), 0));
  MPI_Allgatherv(local.data(), count, MPI_BYTE, all.data(), counts.data(), offsets.data(), MPI_BYTE,
                 comm);
  return all;
}

void alltoall_on(MPI_Comm comm, const std::vector<unsigned char>& send,
                 const std::vector<int>& send_counts, std::vector<unsigned char>& receive,
                 std::vector<int>& receive_counts) {
  int size = 0;
  MPI_Comm_size(comm, &size);
  EVOWALK_CHECK(std::ssize(send_counts) == size);
  EVOWALK_CHECK(std::accumulate(send_counts.begin(), send_counts.end(), std::int64_t{0}) ==
                std::ssize(send));
  EVOWALK_CHECK(send.size() <= static_cast<std::size_t>(std::numeric_limits<int>::max()));
  std::vector<int> send_offsets(size), receive_offsets(size);
  std::exclusive_scan(send_counts.begin(), send_counts.end(), send_offsets.begin(), 0);
  receive_counts.resize(size);
  MPI_Alltoall(send_counts.data(), 1, MPI_INT, receive_counts.data(), 1, MPI_INT, comm);
  const std::int64_t total =
      std::accumulate(receive_counts.begin(), receive_counts.end(), std::int64_t{0});
  EVOWALK_CHECK(total <= std::numeric_limits<int>::max());
  std::exclusive_scan(receive_counts.begin(), receive_counts.end(), receive_offsets.begin(), 0);
  receive.resize(static_cast<std::size_t>(total));
  MPI_Alltoallv(send.data(), send_counts.data(), send_offsets.data(), MPI_BYTE, receive.data(),
                receive_counts.data(), receive_offsets.data(), MPI_BYTE, comm);
}

unsigned any_bits_on(MPI_Comm comm, unsigned bits) {
  unsigned global = 0;
  MPI_Allreduce(&bits, &global, 1, MPI_UNSIGNED, MPI_BOR, comm);
  return global;
}

std::unique_ptr<Transport> split_on(MPI_Comm comm, int color, int on_node, int node_size);

// The count lives in a one-rank RMA window on rank 0; next() is one atomic MPI_Fetch_and_op in
// a passive-target epoch, so rank 0 need not take part where the window is in shared memory (one
// node) or the network does atomics itself. Elsewhere (TCP: Open MPI's osc pt2pt) a call waits
// until rank 0 enters MPI, which progress() does: without it, a leader waited for the end of
// rank 0's point when rank 0's group is rank 0 alone (its run makes no MPI call).
class MpiCounter final : public SharedCounter {
 public:
  // The counter on `comm`, or null on every rank if a rank cannot make its window (collective).
  static std::unique_ptr<MpiCounter> make(MPI_Comm comm) {
    auto counter = std::unique_ptr<MpiCounter>(new MpiCounter);
    counter->comm_ = comm;
    int rank = 0;
    MPI_Comm_rank(comm, &rank);
    const MPI_Aint bytes = rank == 0 ? sizeof(std::int64_t) : 0;
    // A window the library cannot make (no one-sided component reaches every rank) is an error
    // to recover from, not the end of the job.
    MPI_Errhandler fatal;
    MPI_Comm_get_errhandler(comm, &fatal);
    MPI_Comm_set_errhandler(comm, MPI_ERRORS_RETURN);
    const int made = MPI_Win_allocate(bytes, sizeof(std::int64_t), MPI_INFO_NULL, comm,
                                      &counter->base_, &counter->window_);
    MPI_Comm_set_errhandler(comm, fatal);
    MPI_Errhandler_free(&fatal);
    int everywhere = made == MPI_SUCCESS ? 1 : 0;
    MPI_Allreduce(MPI_IN_PLACE, &everywhere, 1, MPI_INT, MPI_LAND, comm);
    if (everywhere == 0) {
      if (made == MPI_SUCCESS) MPI_Win_free(&counter->window_);
      return nullptr;
    }
    if (rank == 0) {
      const std::int64_t zero = 0;
      MPI_Win_lock(MPI_LOCK_EXCLUSIVE, 0, 0, counter->window_);
      MPI_Put(&zero, 1, MPI_INT64_T, 0, 0, 1, MPI_INT64_T, counter->window_);
      MPI_Win_unlock(0, counter->window_);
    }
    MPI_Barrier(comm);  // nobody counts before it is zero
    return counter;
  }
  void close() override {
    if (window_ != MPI_WIN_NULL) MPI_Win_free(&window_);
  }
  MpiCounter(const MpiCounter&) = delete;
  MpiCounter& operator=(const MpiCounter&) = delete;

  // Any MPI call that enters the progress engine serves the others' operations on the window.
  void progress() override {
    int flag = 0;
    MPI_Iprobe(MPI_ANY_SOURCE, MPI_ANY_TAG, comm_, &flag, MPI_STATUS_IGNORE);
  }

  std::int64_t next() override {
    const std::int64_t one = 1;
    std::int64_t value = 0;
    MPI_Win_lock(MPI_LOCK_SHARED, 0, 0, window_);
    MPI_Fetch_and_op(&one, &value, MPI_INT64_T, 0, 0, MPI_SUM, window_);
    MPI_Win_unlock(0, window_);
    return value;
  }

 private:
  MpiCounter() = default;

  MPI_Comm comm_ = MPI_COMM_NULL;
  std::int64_t* base_ = nullptr;
  MPI_Win window_ = MPI_WIN_NULL;
};

// One byte from each announcing rank to every other, on a communicator of the notice's own: each
// rank keeps a receive from any rank posted, which heard() tests. close() agrees on who announced,
// so that every rank takes in exactly the messages sent to it, cancels its receive if none came,
// and waits for its own sends, leaving nothing in flight.
class MpiStopNotice final : public StopNotice {
 public:
  explicit MpiStopNotice(MPI_Comm comm) {
    MPI_Comm_dup(comm, &comm_);
    MPI_Comm_rank(comm_, &rank_);
    MPI_Comm_size(comm_, &size_);
    MPI_Irecv(&received_, 1, MPI_BYTE, MPI_ANY_SOURCE, kTag, comm_, &receive_);
  }
  MpiStopNotice(const MpiStopNotice&) = delete;
  MpiStopNotice& operator=(const MpiStopNotice&) = delete;

  void announce() override {
    if (announced_) return;
    announced_ = true;
    sends_.reserve(static_cast<std::size_t>(size_));
    for (int r = 0; r < size_; ++r) {
      if (r == rank_) continue;
      sends_.push_back(MPI_REQUEST_NULL);
      MPI_Isend(&kByte, 1, MPI_BYTE, r, kTag, comm_, &sends_.back());
    }
  }

  bool heard() override {
    if (!heard_) {
      int done = 0;
      MPI_Test(&receive_, &done, MPI_STATUS_IGNORE);
      heard_ = done != 0;
    }
    if (!sends_.empty()) {
      int done = 0;
      MPI_Testall(static_cast<int>(sends_.size()), sends_.data(), &done, MPI_STATUSES_IGNORE);
    }
    return heard_;
  }

  // A non-blocking reduction, tested in a loop as MPI's own blocking wait polls its progress, so
  // that a stop that comes meanwhile is seen and announced.
  bool agree(bool given_up, const std::function<bool()>& requested) override {
    int mine = given_up ? 1 : 0;
    int any = 0;
    MPI_Request reduction = MPI_REQUEST_NULL;
    MPI_Iallreduce(&mine, &any, 1, MPI_INT, MPI_LOR, comm_, &reduction);
    for (int done = 0; done == 0;) {
      if (!announced_ && requested && requested()) announce();
      MPI_Test(&reduction, &done, MPI_STATUS_IGNORE);
    }
    return any != 0;
  }

  void close() override {
    if (comm_ == MPI_COMM_NULL) return;
    const char mine = announced_ ? 1 : 0;
    std::vector<char> announced(size_);
    MPI_Allgather(&mine, 1, MPI_CHAR, announced.data(), 1, MPI_CHAR, comm_);
    int expected = 0;
    for (int r = 0; r < size_; ++r) expected += r != rank_ && announced[r] != 0 ? 1 : 0;
    if (expected == 0 && !heard_) {
      MPI_Cancel(&receive_);
      MPI_Wait(&receive_, MPI_STATUS_IGNORE);
    } else if (!heard_) {
      MPI_Wait(&receive_, MPI_STATUS_IGNORE);
    }
    for (int k = 1; k < expected; ++k) {
      MPI_Recv(&received_, 1, MPI_BYTE, MPI_ANY_SOURCE, kTag, comm_, MPI_STATUS_IGNORE);
    }
    MPI_Waitall(static_cast<int>(sends_.size()), sends_.data(), MPI_STATUSES_IGNORE);
    MPI_Comm_free(&comm_);
  }

 private:
  static constexpr int kTag = 1;
  static constexpr char kByte = 1;
  MPI_Comm comm_ = MPI_COMM_NULL;
  int rank_ = 0;
  int size_ = 1;
  char received_ = 0;
  MPI_Request receive_ = MPI_REQUEST_NULL;
  std::vector<MPI_Request> sends_;
  bool announced_ = false;
  bool heard_ = false;
};

// The ranks of one color after a split, over a communicator of their own.
class MpiGroup final : public Transport {
 public:
  MpiGroup(MPI_Comm comm, int on_node, int node_size)
      : comm_(comm), on_node_(on_node), node_size_(node_size) {
    MPI_Comm_rank(comm_, &rank_);
    MPI_Comm_size(comm_, &size_);
  }
  ~MpiGroup() override { MPI_Comm_free(&comm_); }
  MpiGroup(const MpiGroup&) = delete;
  MpiGroup& operator=(const MpiGroup&) = delete;
  int rank() const override { return rank_; }
  int size() const override { return size_; }
  // The whole job's ranks on this node, not only this group's: all of them share its cores.
  int ranks_on_node() const override { return on_node_; }
  int ranks_sharing_memory() const override { return node_size_; }
  std::vector<unsigned char> allgather(const std::vector<unsigned char>& local) override {
    return allgather_on(comm_, local);
  }
  void alltoall(const std::vector<unsigned char>& send, const std::vector<int>& send_counts,
                std::vector<unsigned char>& receive, std::vector<int>& receive_counts) override {
    alltoall_on(comm_, send, send_counts, receive, receive_counts);
  }
  unsigned any_bits(unsigned bits) override { return any_bits_on(comm_, bits); }
  void barrier() override { MPI_Barrier(comm_); }
  std::unique_ptr<Transport> split(int color) override {
    return split_on(comm_, color, on_node_, node_size_);
  }
  std::unique_ptr<SharedCounter> counter() override { return MpiCounter::make(comm_); }
  std::unique_ptr<StopNotice> stop_notice() override {
    return std::make_unique<MpiStopNotice>(comm_);
  }

 private:
  MPI_Comm comm_;
  int on_node_;
  int node_size_;
  int rank_ = 0;
  int size_ = 1;
};

std::unique_ptr<Transport> split_on(MPI_Comm comm, int color, int on_node, int node_size) {
  int rank = 0;
  MPI_Comm_rank(comm, &rank);
  MPI_Comm group = MPI_COMM_NULL;
  MPI_Comm_split(comm, color, rank, &group);
  return std::make_unique<MpiGroup>(group, on_node, node_size);
}

}  // namespace

std::vector<unsigned char> MpiTransport::allgather(const std::vector<unsigned char>& local) {
  return allgather_on(MPI_COMM_WORLD, local);
}

void MpiTransport::alltoall(const std::vector<unsigned char>& send,
                            const std::vector<int>& send_counts,
                            std::vector<unsigned char>& receive, std::vector<int>& receive_counts) {
  alltoall_on(MPI_COMM_WORLD, send, send_counts, receive, receive_counts);
}

unsigned MpiTransport::any_bits(unsigned bits) { return any_bits_on(MPI_COMM_WORLD, bits); }

void MpiTransport::barrier() { MPI_Barrier(MPI_COMM_WORLD); }

std::unique_ptr<Transport> MpiTransport::split(int color) {
  return split_on(MPI_COMM_WORLD, color, on_node_, node_size_);
}

std::unique_ptr<SharedCounter> MpiTransport::counter() { return MpiCounter::make(MPI_COMM_WORLD); }

std::unique_ptr<StopNotice> MpiTransport::stop_notice() {
  return std::make_unique<MpiStopNotice>(MPI_COMM_WORLD);
}

void MpiTransport::abort(int code) {
  MPI_Abort(MPI_COMM_WORLD, code);
  std::abort();
}

}  // namespace evowalk
