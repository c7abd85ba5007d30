#pragma once

#include <cstdint>
#include <memory>
#include <vector>

#include "algorithm.hpp"
#include "evaluator.hpp"
#include "island.hpp"
#include "transport.hpp"

// Each island is told and bred by one rank, its owner, so that a run of many islands on many
// ranks breeds each island once rather than once on every rank. Every rank holds every island's
// origin, parents and fitness; an island's genomes are whole on its owner alone, and elsewhere
// only in the rows that rank evaluates (and, on rank 0, the rows the log keeps). What crosses
// between ranks is below; with one rank nothing does.

namespace evowalk {

// What the exchanges of a run cost this rank, summed over its generations.
struct ExchangeCost {
  double wait = 0;               // s, at a barrier before each exchange, for the slowest rank
  double transfer = 0;           // s, in the exchanges' collectives themselves
  double unpack = 0;             // s, taking in what was received
  std::int64_t bytes_in = 0;     // received from the other ranks
  std::int64_t bytes_out = 0;    // sent to the other ranks (each rank's copy of an allgather)
  std::int64_t collectives = 0;  // MPI collectives called, the barriers included
};

// The rank that tells and breeds island `island` of a run on `ranks` ranks.
inline int owner_of(int island, int ranks) { return island % ranks; }

// Whether this rank of `transport` tells and breeds island `island`.
inline bool owns_island(const Transport& transport, std::size_t island) {
  return owner_of(static_cast<int>(island), transport.size()) == transport.rank();
}

// What the ranks of a run send each other of the islands' owners' work (collective calls, in
// the same order on every rank). It keeps its buffers from one generation to the next, so that
// the exchanges of a long run touch no fresh memory once the first generations sized them.
class IslandExchange {
 public:
  explicit IslandExchange(Transport& transport) : transport_(transport) {}

  // After the owners made a generation: every rank gets every island's origin, parents and
  // fitness from its owner.
  void share_origins(std::vector<Population>& islands);

  // Before a generation's evaluation: every rank gets from the owners the genomes of the
  // individuals `deal` gives it.
  void share_genomes(std::vector<Population>& islands, const Deal& deal);

  // Before migrate(): keeps the genomes of the islands this rank owns as they are, which
  // share_migrants sends.
  void keep_owned(const std::vector<Population>& islands);

  // After migrate() (which planned every move from the fitness every rank holds, and copied
  // genomes that may be stale): the owner of each move's target gets the migrant's genome, as
  // keep_owned kept it, from the source's owner.
  void share_migrants(std::vector<Population>& islands, const std::vector<MigrationRecord>& moves);

  // What rank 0 writes of a generation: every island's algorithm state (from its owner) and, in
  // `islands`, the genomes of the rows `kept` stores (all rows when `kept` is empty); on the
  // other ranks the states are empty.
  std::vector<std::vector<double>> gather_for_log(
      std::vector<Population>& islands, const std::vector<std::unique_ptr<Algorithm>>& algorithms,
      const std::vector<bool>& kept);

  // What the exchanges so far cost. The rest of their time (the sharing's, in RunTimings) is
  // packing what crosses.
  const ExchangeCost& cost() const { return cost_; }

 private:
  bool owns(std::size_t island) const;
  // Sends each rank r what to_[r] holds (then cleared) and receives into received_.
  void exchange();
  // Waits for every rank at a barrier, so that what the collective after it takes is its own.
  void wait_for_all();
  // Takes in the (island, individual, genes...) rows of received_.
  void take_rows(std::vector<Population>& islands);

  Transport& transport_;
  std::vector<std::vector<unsigned char>> to_;  // per rank, what this rank sends it
  std::vector<unsigned char> send_, received_;
  std::vector<int> send_counts_, received_counts_;
  std::vector<Population::GenomeMatrix> before_migration_;  // keep_owned's
  ExchangeCost cost_;
};

}  // namespace evowalk
