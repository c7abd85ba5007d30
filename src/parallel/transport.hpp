#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <utility>
#include <vector>

namespace evowalk {

// A count that any rank may advance at any time, without the others taking part: every call of
// next(), on any rank, returns a number no other call returned, 0, 1, 2, ... in the order the
// calls reached it. For handing out work: a queue of which each caller takes the next item.
class SharedCounter {
 public:
  virtual ~SharedCounter() = default;
  virtual std::int64_t next() = 0;
  // Answers what other ranks asked of the count meanwhile, where that needs this rank's help.
  virtual void progress() {}
  // Ends the counter, on every rank together (collective). One destroyed without it, as by an
  // error on its way out, releases nothing, so that no collective holds the error up.
  virtual void close() {}
};

// How a rank that was asked to stop tells the others while they evaluate, making no collective
// call: so that a stop signal to one rank ends a long generation on every rank within
// milliseconds. Made by every rank together (collective), as is its close().
class StopNotice {
 public:
  virtual ~StopNotice() = default;
  // Tells every other rank; later calls do nothing.
  virtual void announce() = 0;
  // Whether another rank has announced; by the thread that calls MPI alone (it may progress MPI).
  virtual bool heard() = 0;
  // True on every rank if any gave up (collective): `given_up` is this rank's word, and while it
  // waits for the others, a stop `requested` of it is announced, so that they give up too.
  virtual bool agree(bool given_up, const std::function<bool()>& requested) = 0;
  // Ends the notice on every rank together, taking in what was announced. One destroyed
  // without it, as by an error on its way out, releases nothing, so that no collective holds the
  // error up.
  virtual void close() {}
};

// The notice of one process: there is nobody to tell.
class LocalStopNotice final : public StopNotice {
 public:
  void announce() override {}
  bool heard() override { return false; }
  bool agree(bool given_up, const std::function<bool()>&) override { return given_up; }
};

// How the ranks of a run exchange data: over MPI, or not at all for a single process.
class Transport {
 public:
  virtual ~Transport() = default;
  virtual int rank() const = 0;
  virtual int size() const = 0;
  // Ranks of the whole job on this rank's node whose CPUs overlap this rank's (this one
  // included): they share its cores.
  virtual int ranks_on_node() const = 0;
  // Ranks of the whole job on this rank's node, whatever CPUs they are bound to (this one
  // included): they share its memory.
  virtual int ranks_sharing_memory() const = 0;
  // Every rank gives `local`; every rank gets all contributions concatenated in rank order.
  virtual std::vector<unsigned char> allgather(const std::vector<unsigned char>& local) = 0;
  // Every rank gives each rank r the send_counts[r] bytes of `send` that follow those of the
  // ranks before r (its own come back to it), and gets from each rank r what r gave it: `receive`
  // holds them in rank order, receive_counts[r] from rank r. The vectors' storage is reused, so
  // that a caller who keeps them touches no fresh memory when the sizes repeat.
  virtual void alltoall(const std::vector<unsigned char>& send, const std::vector<int>& send_counts,
                        std::vector<unsigned char>& receive, std::vector<int>& receive_counts) = 0;
  // Every rank gets the bitwise or of every rank's `bits`.
  virtual unsigned any_bits(unsigned bits) = 0;
  // True on every rank if `flag` is true on any rank.
  bool any(bool flag) { return any_bits(flag ? 1U : 0U) != 0; }
  virtual void barrier() = 0;
  // Splits the ranks into groups by `color` (collective): the ranks of one color form a transport
  // of their own, ranked in the order of this one.
  virtual std::unique_ptr<Transport> split(int color) = 0;
  // A counter shared by every rank of this transport, held by its rank 0 (collective, as is the
  // counter's close()); on every rank null where the MPI library offers no one-sided
  // communication among them (Debian's Open MPI across nodes without RDMA hardware: its only
  // one-sided component for TCP, pt2pt, is turned off in its openmpi-mca-params.conf).
  virtual std::unique_ptr<SharedCounter> counter() = 0;
  // A stop notice among the ranks of this transport (collective).
  virtual std::unique_ptr<StopNotice> stop_notice() = 0;
};

// A counter of one process.
class LocalCounter final : public SharedCounter {
 public:
  std::int64_t next() override { return count_++; }

 private:
  std::int64_t count_ = 0;
};

// The items a caller takes without a shared count: `first`, first + stride, first + 2 stride...
// (for handing out work in turn when no counter can be shared).
class StridedCounter final : public SharedCounter {
 public:
  StridedCounter(std::int64_t first, std::int64_t stride) : next_(first), stride_(stride) {}
  std::int64_t next() override { return std::exchange(next_, next_ + stride_); }

 private:
  std::int64_t next_, stride_;
};

// One process, no communication.
class SerialTransport final : public Transport {
 public:
  int rank() const override { return 0; }
  int size() const override { return 1; }
  int ranks_on_node() const override { return 1; }
  int ranks_sharing_memory() const override { return 1; }
  std::vector<unsigned char> allgather(const std::vector<unsigned char>& local) override {
    return local;
  }
  void alltoall(const std::vector<unsigned char>& send, const std::vector<int>& send_counts,
                std::vector<unsigned char>& receive, std::vector<int>& receive_counts) override {
    receive.assign(send.begin(), send.end());
    receive_counts = send_counts;
  }
  unsigned any_bits(unsigned bits) override { return bits; }
  void barrier() override {}
  std::unique_ptr<Transport> split(int) override { return std::make_unique<SerialTransport>(); }
  std::unique_ptr<SharedCounter> counter() override { return std::make_unique<LocalCounter>(); }
  std::unique_ptr<StopNotice> stop_notice() override { return std::make_unique<LocalStopNotice>(); }
};

// True if this process was started by an MPI launcher (mpirun, mpiexec, srun --mpi=pmix).
bool launched_by_mpi();

// MPI over MPI_COMM_WORLD: initialised (with the thread level evowalk needs, checked) on
// construction and finalised on destruction. Only main creates it.
class MpiTransport final : public Transport {
 public:
  MpiTransport(int* argc, char*** argv);
  ~MpiTransport() override;
  MpiTransport(const MpiTransport&) = delete;
  MpiTransport& operator=(const MpiTransport&) = delete;
  int rank() const override { return rank_; }
  int size() const override { return size_; }
  int ranks_on_node() const override { return on_node_; }
  int ranks_sharing_memory() const override { return node_size_; }
  std::vector<unsigned char> allgather(const std::vector<unsigned char>& local) override;
  void alltoall(const std::vector<unsigned char>& send, const std::vector<int>& send_counts,
                std::vector<unsigned char>& receive, std::vector<int>& receive_counts) override;
  unsigned any_bits(unsigned bits) override;
  void barrier() override;
  std::unique_ptr<Transport> split(int color) override;
  std::unique_ptr<SharedCounter> counter() override;
  std::unique_ptr<StopNotice> stop_notice() override;
  // Ends every rank of the job at once (for errors that only one rank saw).
  [[noreturn]] static void abort(int code);

 private:
  int rank_ = 0;
  int size_ = 1;
  int on_node_ = 1;
  int node_size_ = 1;
};

}  // namespace evowalk
