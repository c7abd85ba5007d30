#include "owners.hpp"

#include <chrono>
#include <cstdint>
#include <cstring>
#include <type_traits>

#include "check.hpp"

namespace evowalk {
namespace {

template <typename T>
void put(std::vector<unsigned char>& out, const T* values, std::size_t count) {
  static_assert(std::is_trivially_copyable_v<T>);
  const auto* bytes = reinterpret_cast<const unsigned char*>(values);
  out.insert(out.end(), bytes, bytes + count * sizeof(T));
}

template <typename T>
void put(std::vector<unsigned char>& out, const T& value) {
  put(out, &value, 1);
}

// A genome row as (island, individual, genes...).
void put_row(std::vector<unsigned char>& out, const Population::GenomeMatrix& genomes,
             std::int32_t island, std::int32_t row) {
  put(out, island);
  put(out, row);
  put(out, genomes.row(row).data(), static_cast<std::size_t>(genomes.cols()));
}

// Reads plain values from a byte buffer in the order they were put.
class Reader {
 public:
  Reader(const unsigned char* data, std::size_t size) : data_(data), size_(size) {}
  template <typename T>
  T get() {
    T value;
    get(&value, 1);
    return value;
  }
  template <typename T>
  void get(T* values, std::size_t count) {
    static_assert(std::is_trivially_copyable_v<T>);
    if (count == 0) return;  // an empty buffer's data() may be null, which memcpy may not take
    EVOWALK_CHECK(offset_ + count * sizeof(T) <= size_);
    std::memcpy(values, data_ + offset_, count * sizeof(T));
    offset_ += count * sizeof(T);
  }
  bool done() const { return offset_ == size_; }

 private:
  const unsigned char* data_;
  std::size_t size_;
  std::size_t offset_ = 0;
};

// Takes in the (island, individual, genes...) rows that remain of `in`.
void read_rows(Reader& in, std::vector<Population>& islands) {
  while (!in.done()) {
    const auto island = in.get<std::int32_t>();
    const auto row = in.get<std::int32_t>();
    Population& pop = islands.at(static_cast<std::size_t>(island));
    EVOWALK_CHECK(row >= 0 && row < pop.size());
    in.get(pop.genomes.row(row).data(), static_cast<std::size_t>(pop.genomes.cols()));
  }
}

double seconds_since(std::chrono::steady_clock::time_point since) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - since).count();
}

}  // namespace

bool IslandExchange::owns(std::size_t island) const { return owns_island(transport_, island); }

void IslandExchange::wait_for_all() {
  const auto start = std::chrono::steady_clock::now();
  transport_.barrier();
  cost_.wait += seconds_since(start);
  ++cost_.collectives;
}

void IslandExchange::exchange() {
  const auto ranks = static_cast<std::size_t>(transport_.size());
  to_.resize(ranks);
  send_.clear();
  send_counts_.assign(ranks, 0);
  for (std::size_t r = 0; r < ranks; ++r) {
    send_.insert(send_.end(), to_[r].begin(), to_[r].end());
    send_counts_[r] = static_cast<int>(to_[r].size());
    to_[r].clear();
  }
  wait_for_all();
  const auto start = std::chrono::steady_clock::now();
  transport_.alltoall(send_, send_counts_, received_, received_counts_);
  cost_.transfer += seconds_since(start);
  ++cost_.collectives;
  const auto own = static_cast<std::size_t>(transport_.rank());
  cost_.bytes_in += static_cast<std::int64_t>(received_.size()) - received_counts_[own];
  cost_.bytes_out += static_cast<std::int64_t>(send_.size()) - send_counts_[own];
}

void IslandExchange::take_rows(std::vector<Population>& islands) {
  const auto start = std::chrono::steady_clock::now();
  Reader in(received_.data(), received_.size());
  read_rows(in, islands);
  cost_.unpack += seconds_since(start);
}

void IslandExchange::share_origins(std::vector<Population>& islands) {
  if (transport_.size() == 1) return;
  send_.clear();
  for (std::size_t i = 0; i < islands.size(); ++i) {
    if (!owns(i)) continue;
    const Population& pop = islands[i];
    put(send_, static_cast<std::int32_t>(i));
    put(send_, static_cast<std::int32_t>(pop.size()));
    put(send_, pop.origin.data(), pop.origin.size());
    put(send_, pop.parents.data(), pop.parents.size());
    put(send_, pop.fitness.data(), static_cast<std::size_t>(pop.fitness.size()));
  }
  wait_for_all();
  const auto start = std::chrono::steady_clock::now();
  const std::vector<unsigned char> all = transport_.allgather(send_);
  cost_.transfer += seconds_since(start);
  ++cost_.collectives;
  cost_.bytes_in += static_cast<std::int64_t>(all.size() - send_.size());
  cost_.bytes_out += static_cast<std::int64_t>(send_.size()) * (transport_.size() - 1);
  const auto unpacking = std::chrono::steady_clock::now();
  Reader in(all.data(), all.size());
  while (!in.done()) {
    const auto island = static_cast<std::size_t>(in.get<std::int32_t>());
    const auto size = in.get<std::int32_t>();
    Population& pop = islands.at(island);
    EVOWALK_CHECK(size == pop.size());
    // This rank's own islands come back as they went: reading them again changes nothing.
    in.get(pop.origin.data(), pop.origin.size());
    in.get(pop.parents.data(), pop.parents.size());
    in.get(pop.fitness.data(), static_cast<std::size_t>(pop.fitness.size()));
  }
  cost_.unpack += seconds_since(unpacking);
}

void IslandExchange::share_genomes(std::vector<Population>& islands, const Deal& deal) {
  const int ranks = transport_.size();
  if (ranks == 1) return;
  to_.resize(static_cast<std::size_t>(ranks));
  std::vector<int> last_sent(static_cast<std::size_t>(ranks), -1);  // per rank: the individual
  for (std::size_t i = 0; i < islands.size(); ++i) {
    if (!owns(i)) continue;
    for (int p = 0; p < islands[i].size(); ++p) {
      const std::int64_t first = deal.first_unit[i][p];
      if (first < 0) continue;
      // Each rank that evaluates one of its scenarios needs it once; its owner has it.
      const int key = static_cast<int>(i) * islands[i].size() + p;
      for (std::ptrdiff_t k = 0; k < deal.scenarios; ++k) {
        const int r = deal.rank_of(first + k);
        if (r == transport_.rank() || last_sent[static_cast<std::size_t>(r)] == key) continue;
        last_sent[static_cast<std::size_t>(r)] = key;
        put_row(to_[static_cast<std::size_t>(r)], islands[i].genomes, static_cast<std::int32_t>(i),
                p);
      }
    }
  }
  exchange();
  take_rows(islands);
}

void IslandExchange::keep_owned(const std::vector<Population>& islands) {
  if (transport_.size() == 1) return;
  before_migration_.resize(islands.size());
  for (std::size_t i = 0; i < islands.size(); ++i) {
    if (owns(i))
      before_migration_[i] = islands[i].genomes;  // same size each time: the storage is reused
  }
}

void IslandExchange::share_migrants(std::vector<Population>& islands,
                                    const std::vector<MigrationRecord>& moves) {
  const int ranks = transport_.size();
  if (ranks == 1) return;
  to_.resize(static_cast<std::size_t>(ranks));
  for (const MigrationRecord& move : moves) {
    if (!owns(static_cast<std::size_t>(move.source_island))) continue;
    const int to = owner_of(static_cast<int>(move.target_island), ranks);
    if (to == transport_.rank()) continue;  // migrate() copied it from a whole island here
    const auto& genomes = before_migration_[static_cast<std::size_t>(move.source_island)];
    std::vector<unsigned char>& message = to_[static_cast<std::size_t>(to)];
    put(message, static_cast<std::int32_t>(move.target_island));
    put(message, static_cast<std::int32_t>(move.target_index));
    put(message, genomes.row(move.source_index).data(), static_cast<std::size_t>(genomes.cols()));
  }
  exchange();
  take_rows(islands);
}

std::vector<std::vector<double>> IslandExchange::gather_for_log(
    std::vector<Population>& islands, const std::vector<std::unique_ptr<Algorithm>>& algorithms,
    const std::vector<bool>& kept) {
  const int ranks = transport_.size();
  const bool writer = transport_.rank() == 0;
  std::vector<std::vector<double>> states(writer ? islands.size() : 0);
  if (ranks == 1) {
    for (std::size_t i = 0; i < islands.size(); ++i) states[i] = algorithms[i]->state();
    return states;
  }
  // To rank 0: each owned island's state as (island, length, values...), then the kept rows.
  to_.resize(static_cast<std::size_t>(ranks));
  std::vector<unsigned char>& message = to_[0];
  for (std::size_t i = 0; i < islands.size(); ++i) {
    if (!owns(i)) continue;
    if (writer) {
      states[i] = algorithms[i]->state();
      continue;  // its rows are here already
    }
    const std::vector<double> state = algorithms[i]->state();
    put(message, static_cast<std::int32_t>(i));
    put(message, static_cast<std::int64_t>(state.size()));
    put(message, state.data(), state.size());
  }
  for (std::size_t i = 0; i < islands.size() && !writer; ++i) {
    if (!owns(i)) continue;
    const int n = islands[i].size();
    for (int p = 0; p < n; ++p) {
      if (kept.empty() || kept[i * static_cast<std::size_t>(n) + static_cast<std::size_t>(p)]) {
        put_row(message, islands[i].genomes, static_cast<std::int32_t>(i), p);
      }
    }
  }
  if (writer) message.clear();
  exchange();
  if (!writer) return states;
  const auto unpacking = std::chrono::steady_clock::now();
  std::size_t offset = 0;
  for (int r = 0; r < ranks; ++r) {
    const auto count = static_cast<std::size_t>(received_counts_[r]);
    Reader in(received_.data() + offset, count);
    offset += count;
    if (r == 0) continue;
    // The states of rank r's islands, r, r + R, ..., in order, then their rows.
    for (auto i = static_cast<std::size_t>(r); i < islands.size();
         i += static_cast<std::size_t>(ranks)) {
      EVOWALK_CHECK(static_cast<std::size_t>(in.get<std::int32_t>()) == i);
      std::vector<double>& state = states[i];
      state.resize(static_cast<std::size_t>(in.get<std::int64_t>()));
      in.get(state.data(), state.size());
    }
    read_rows(in, islands);
  }
  cost_.unpack += seconds_since(unpacking);
  return states;
}

}  // namespace evowalk
