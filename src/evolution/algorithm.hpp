#pragma once

#include <cstdint>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "genome.hpp"
#include "measure.hpp"
#include "population.hpp"

// The seam between the run loop and the search methods. Each island runs one Algorithm, asked
// and told in turn: it makes generation 0; told each evaluated generation (migrants included),
// it absorbs it into its state; asked for the next generation, it makes it from that state and
// the evaluated population. Everything it carries from one generation to the next besides that
// population is its state, which the log stores with every generation (after the tell), so that
// a run resumes bit for bit.
namespace evowalk {

// The search method of an island (`[algorithm] kind`, or one entry of `algorithm.islands`): its
// place in the registry (registry.hpp), which names it.
struct AlgorithmKind {
  int index = 0;  // the first entry, the GA, is the default
  bool operator==(const AlgorithmKind&) const = default;
};

// What an island's algorithm is made from besides its own settings: the problem's genes, the
// names of the measures each evaluation reports (a gait's duty factors, say), the island-level
// settings and the stream key.
struct AlgorithmContext {
  const GeneSpec& genes;
  std::span<const Measure> measures;
  const IslandSettings& island_settings;
  std::uint64_t seed;
  int island;
};

// What a search is told of one evaluated individual besides its genome and fitness: whether the
// evaluation counts (an episode that blew up does not) and its measures, in the order of
// AlgorithmContext::measures.
struct Evaluation {
  bool valid = true;
  std::vector<double> measures;
};

class Algorithm {
 public:
  virtual ~Algorithm() = default;

  // Generation 0: island_settings.population individuals, fitness NaN.
  virtual Population initial() = 0;

  // Absorbs evaluated generation `generation` into the state: `evaluated` as logged (migrants
  // included, origin kMigrant; elites, origin kElite, carry their fitness) and each individual's
  // evaluation over its scenarios. The GA and random search keep nothing.
  virtual void tell(const Population& evaluated, std::span<const Evaluation> evaluations,
                    std::int64_t generation) {
    (void)evaluated, (void)evaluations, (void)generation;
  }

  // Generation `generation` (>= 1) from the state and the evaluated generation before it, which
  // was told (or whose logged state was restored). It leaves the state as it is: the state logged
  // with a generation is a function of the state before it and of what it was told.
  virtual Population next(const Population& evaluated, std::int64_t generation) = 0;

  // Doubles of state the log stores with each generation, a fixed number per algorithm and job
  // (0: none, as for the GA, whose next generation depends on the population alone).
  virtual int state_size() const { return 0; }

  // The state after the last tell: logged with that generation, it is what restore() needs to
  // continue from it.
  virtual std::vector<double> state() const { return {}; }

  // Continues from the state logged with generation `generation` (state_size() values): next()
  // from generation + 1 then gives the bits an uninterrupted run gives. Throws InputError, saying
  // what is wrong, if the values cannot be a state of this algorithm after that generation (a
  // damaged log); the object is then unchanged.
  virtual void restore(std::span<const double> state, std::int64_t generation) {
    (void)state, (void)generation;
  }

  // The fields of state(), in order, which the log names: `count` values called `name`; fields
  // named "record/field" with a `repeat` above 1 make a record, together with the fields beside
  // them of that record, and the record repeats `repeat` times (a cell of an archive). Empty for
  // an algorithm without state; the counts add up to state_size().
  struct StateField {
    std::string name;
    int count = 1;
    int repeat = 1;
  };
  virtual std::vector<StateField> state_layout() const { return {}; }

  // The part of state() that is an archive: its last cells * cell_size values, cells of which a
  // generation changes a few (an elite inserted), so that the log keeps each generation's
  // changed cells (archive/) rather than all of them. An empty cell is all NaN, as every cell of
  // a new archive is. {0, 0}: no archive. The cells' fields are the last of state_layout(), and
  // a filled cell's first three values are its elite's fitness, generation and index on the
  // island (which a resume checks against the log).
  struct Archive {
    int cells = 0;
    int cell_size = 0;
    bool operator==(const Archive&) const = default;
  };
  virtual Archive archive() const { return {}; }

  // The point of descriptor space each cell of the archive stands for, row-major (cells x
  // descriptors): a grid's bin centres, a CVT's centres. Logged once (archive/centre), so that a
  // reader maps descriptors to cells without the code that made them; empty without an archive.
  virtual std::vector<double> cell_centres() const { return {}; }

  // Individual `p` of generation `generation` as initial() (generation 0, on a new object) or
  // next() made it, from the state alone: after restore() of generation - 1's state, as the
  // log's `[log] genomes = "keys"` policy needs to leave out the genomes it can make again. Only
  // an algorithm whose plug-in declares kRegenerates (registry.hpp) answers it, and only for
  // the individuals it made (not a migrant, origin kMigrant, that replaced one).
  virtual Genome regenerate(int p, std::int64_t generation) const;
};

}  // namespace evowalk
