#include "transport.hpp"

#include <mpi.h>
#include <sched.h>

#include <cstdio>
#include <cstdlib>
#include <numeric>
#include <stdexcept>
#include <vector>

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

unsigned any_bits_on(MPI_Comm comm, unsigned bits) {
  unsigned global = 0;
  MPI_Allreduce(&bits, &global, 1, MPI_UNSIGNED, MPI_BOR, comm);
  return global;
}

std::unique_ptr<Transport> split_on(MPI_Comm comm, int color, int on_node, int node_size);

// The count lives in a one-rank RMA window on rank 0; next() is one atomic MPI_Fetch_and_op in
// a passive-target epoch, so rank 0 need not take part where the window is in shared memory (one
// node) or the network does atomics itself. Elsewhere (TCP) a call waits for rank 0's next MPI
// call: a generation of rank 0's own point, or the whole point when rank 0's group is rank 0
// alone (ranks_per_run = 1: its run makes no call that progresses the window).
class MpiCounter final : public SharedCounter {
 public:
  explicit MpiCounter(MPI_Comm comm) {
    int rank = 0;
    MPI_Comm_rank(comm, &rank);
    const MPI_Aint bytes = rank == 0 ? sizeof(std::int64_t) : 0;
    MPI_Win_allocate(bytes, sizeof(std::int64_t), MPI_INFO_NULL, comm, &base_, &window_);
    if (rank == 0) {
      const std::int64_t zero = 0;
      MPI_Win_lock(MPI_LOCK_EXCLUSIVE, 0, 0, window_);
      MPI_Put(&zero, 1, MPI_INT64_T, 0, 0, 1, MPI_INT64_T, window_);
      MPI_Win_unlock(0, window_);
    }
    MPI_Barrier(comm);  // nobody counts before it is zero
  }
  void close() override {
    if (window_ != MPI_WIN_NULL) MPI_Win_free(&window_);
  }
  MpiCounter(const MpiCounter&) = delete;
  MpiCounter& operator=(const MpiCounter&) = delete;

  std::int64_t next() override {
    const std::int64_t one = 1;
    std::int64_t value = 0;
    MPI_Win_lock(MPI_LOCK_SHARED, 0, 0, window_);
    MPI_Fetch_and_op(&one, &value, MPI_INT64_T, 0, 0, MPI_SUM, window_);
    MPI_Win_unlock(0, window_);
    return value;
  }

 private:
  std::int64_t* base_ = nullptr;
  MPI_Win window_ = MPI_WIN_NULL;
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
  unsigned any_bits(unsigned bits) override { return any_bits_on(comm_, bits); }
  void barrier() override { MPI_Barrier(comm_); }
  std::unique_ptr<Transport> split(int color) override {
    return split_on(comm_, color, on_node_, node_size_);
  }
  std::unique_ptr<SharedCounter> counter() override { return std::make_unique<MpiCounter>(comm_); }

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

unsigned MpiTransport::any_bits(unsigned bits) { return any_bits_on(MPI_COMM_WORLD, bits); }

void MpiTransport::barrier() { MPI_Barrier(MPI_COMM_WORLD); }

std::unique_ptr<Transport> MpiTransport::split(int color) {
  return split_on(MPI_COMM_WORLD, color, on_node_, node_size_);
}

std::unique_ptr<SharedCounter> MpiTransport::counter() {
  return std::make_unique<MpiCounter>(MPI_COMM_WORLD);
}

void MpiTransport::abort(int code) {
  MPI_Abort(MPI_COMM_WORLD, code);
  std::abort();
}

}  // namespace evowalk
