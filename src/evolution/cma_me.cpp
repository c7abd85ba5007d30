#include "cma_me.hpp"

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <limits>
#include <numeric>
#include <optional>
#include <string>
#include <vector>

#include "algorithm.hpp"
#include "check.hpp"
#include "cmaes.hpp"
#include "elite_archive.hpp"
#include "error.hpp"
#include "ga.hpp"
#include "random.hpp"
#include "text.hpp"

namespace evowalk {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInfinity = std::numeric_limits<double>::infinity();

// pyribs' CMA-ES stopping tests (its check_stop).
constexpr double kMaxCondition = 1e14;
constexpr double kMinArea = 1e-11;
constexpr double kMinRankingRange = 1e-12;

// What a generation's sample did to the archive as it was before the generation.
struct Judgement {
  int status = 0;             // 2: a new cell, 1: beat the cell's threshold, 0: neither
  double value = -kInfinity;  // what the emitter ranks by after status (CMA-ME) or alone (CMA-MAE)
};

// The settings both plug-ins share; CMA-ME is CMA-MAE with learning rate 1 and no minimum
// threshold, but ranks, selects and restarts as Fontaine et al. (2020) do.
struct EmitterSettings {
  const char* kind;
  int emitters;
  double sigma0;
  bool annealing;  // CMA-MAE: thresholds apart from the elites
  RankOne rank_one;
  double learning_rate = 1;
  double threshold_min = -kInfinity;
};

class CmaMe final : public Algorithm {
 public:
  CmaMe(const AlgorithmContext& c, const EmitterSettings& settings, const MapElitesConfig& archive)
      : genes_(c.genes),
        settings_(settings),
        start_(archive.start),
        population_(c.island_settings.population),
        batch_(population_ / settings.emitters),
        seed_(c.seed),
        island_(c.island),
        archive_(c, archive) {
    EVOWALK_CHECK(batch_ >= 2 && batch_ * settings_.emitters == population_);
    for (int e = 0; e < settings_.emitters; ++e) {
      emitters_.emplace_back(genes_.size(), es_config(), initial_mean(e));
    }
    restarts_.assign(settings_.emitters, 0);
    if (settings_.annealing) thresholds_.assign(archive_.cells(), kNaN);
  }

  Population initial() override { return draw(0); }

  void tell(const Population& evaluated, std::span<const Evaluation> results,
            std::int64_t generation) override {
    EVOWALK_CHECK(evaluated.size() == population_ && std::ssize(results) == population_);
    // Each individual's genotype as its emitter drew it (repaired into the box: injected), or an
    // immigrant's encoded; its cell, -1 for none.
    std::vector<Eigen::VectorXd> genotypes(population_);
    std::vector<bool> injected(population_);
    std::vector<std::ptrdiff_t> cells(population_, -1);
    std::vector<std::vector<double>> descriptors(population_);
    std::vector<Genome> genomes(population_);
    for (int p = 0; p < population_; ++p) {
      genomes[p] = evaluated.genome(p);
      if (evaluated.origin[p] == Origin::kMigrant) {
        genotypes[p] = encode_genome(genomes[p], genes_);
        injected[p] = true;
      } else {
        genotypes[p] = emitters_[p / batch_].sample(seed_, island_, generation, p);
        injected[p] = repair_into_unit_box(genotypes[p]);
      }
      descriptors[p].resize(archive_.descriptor_count());
      if (std::isfinite(evaluated.fitness[p]) &&
          archive_.descriptors(genomes[p], results[p], descriptors[p])) {
        cells[p] = archive_.cell_of(descriptors[p].data());
      }
    }
    const std::vector<Judgement> judged = judge(evaluated.fitness, cells);
    if (settings_.annealing) anneal(evaluated.fitness, cells, judged);
    for (int p = 0; p < population_; ++p) {
      if (cells[p] < 0) continue;
      archive_.offer(cells[p], evaluated.fitness[p], generation, p, descriptors[p], genomes[p]);
    }
    for (int e = 0; e < settings_.emitters; ++e) {
      update_emitter(e, genotypes, injected, judged, generation);
    }
  }

  Population next(const Population& evaluated, std::int64_t generation) override {
    EVOWALK_CHECK(generation >= 1 && evaluated.size() == population_);
    return draw(generation);
  }

  // Per emitter, its Cmaes::state() and its restarts; then CMA-MAE's thresholds; then the archive.
  int state_size() const override {
    return settings_.emitters * emitter_size() + static_cast<int>(thresholds_.size()) +
           static_cast<int>(archive_.values().size());
  }

  std::vector<double> state() const override {
    std::vector<double> out;
    out.reserve(static_cast<std::size_t>(state_size()));
    for (int e = 0; e < settings_.emitters; ++e) {
      const std::vector<double> search = emitters_[e].state();
      out.insert(out.end(), search.begin(), search.end());
      out.push_back(restarts_[e]);
    }
    out.insert(out.end(), thresholds_.begin(), thresholds_.end());
    out.insert(out.end(), archive_.values().begin(), archive_.values().end());
    return out;
  }

  std::vector<StateField> state_layout() const override {
    const int n = genes_.size();
    const int e = settings_.emitters;
    std::vector<StateField> fields = {{"emitter/mean", n, e},
                                      {"emitter/sigma", 1, e},
                                      {"emitter/p_sigma", n, e},
                                      {"emitter/p_c", n, e},
                                      {"emitter/covariance", n * (n + 1) / 2, e},
                                      {"emitter/updates", 1, e},
                                      {"emitter/restarts", 1, e}};
    if (settings_.annealing) fields.push_back({"threshold", static_cast<int>(thresholds_.size())});
    const std::vector<StateField> cells = archive_.layout();
    fields.insert(fields.end(), cells.begin(), cells.end());
    return fields;
  }

  Archive archive() const override { return archive_.shape(); }
  std::vector<double> cell_centres() const override { return archive_.centres(); }

  // Checks what each emitter's state can be after generation `generation` besides what
  // Cmaes::from_state checks (its mean in the unit box, at most one update and one restart per
  // generation), the thresholds (empty, or finite and at least threshold_min) and the archive.
  void restore(std::span<const double> state, std::int64_t generation) override {
    EVOWALK_CHECK(std::ssize(state) == state_size());
    const auto refuse = [&](const std::string& damage) {
      throw InputError(
          cat("not a ", settings_.kind, " state of generation ", generation, ": ", damage));
    };
    std::vector<Cmaes> emitters;
    std::vector<int> restarts;
    const int search_size = emitter_size() - 1;
    for (int e = 0; e < settings_.emitters; ++e) {
      const std::span<const double> slice = state.subspan(e * emitter_size(), emitter_size());
      Cmaes search = Cmaes::from_state(genes_.size(), es_config(), slice.first(search_size));
      if (!mean_in_unit_box(search.mean())) {
        refuse(cat("emitter ", e, "'s mean leaves the unit box"));
      }
      const double r = slice[search_size];
      const double most = static_cast<double>(generation) + 1;
      if (!(r >= 0 && r <= most && r == std::floor(r))) {
        refuse(cat("emitter ", e, " has ", r, " restarts, not a count up to ", most));
      }
      if (static_cast<double>(search.updates()) > most) {
        refuse(cat("emitter ", e, " has ", search.updates(), " updates, more than ", most));
      }
      emitters.push_back(std::move(search));
      restarts.push_back(static_cast<int>(r));
    }
    const auto first_threshold = settings_.emitters * emitter_size();
    const std::span<const double> thresholds = state.subspan(first_threshold, thresholds_.size());
    for (std::size_t c = 0; c < thresholds.size(); ++c) {
      const double t = thresholds[c];
      if (!std::isnan(t) && !(std::isfinite(t) && t >= settings_.threshold_min)) {
        refuse(cat("the threshold of cell ", c, " is ", t, ", below cma_mae.threshold_min ",
                   settings_.threshold_min, " or not finite"));
      }
    }
    archive_.restore(state.subspan(first_threshold + thresholds.size()), generation, population_);
    emitters_ = std::move(emitters);
    restarts_ = std::move(restarts);
    thresholds_.assign(thresholds.begin(), thresholds.end());
  }

 private:
  CmaesConfig es_config() const {
    return {batch_, settings_.sigma0, false, 0, settings_.rank_one == RankOne::kPyribs};
  }
  int emitter_size() const { return Cmaes::state_size(genes_.size(), es_config()) + 1; }

  // Emitter e's first mean: the box's centre, or uniform in the box.
  Eigen::VectorXd initial_mean(int e) const {
    if (start_ == MapElitesStart::kCentre) return Eigen::VectorXd::Constant(genes_.size(), 0.5);
    RandomStream stream(seed_, island_, 0, e, Purpose::kInitial);
    Eigen::VectorXd mean(genes_.size());
    for (Eigen::Index k = 0; k < mean.size(); ++k) mean(k) = stream.uniform();
    return mean;
  }

  // Every sample's status and value against the archive (CMA-ME) or the thresholds (CMA-MAE) as
  // they were before the generation.
  std::vector<Judgement> judge(const Eigen::VectorXd& fitness,
                               const std::vector<std::ptrdiff_t>& cells) const {
    std::vector<Judgement> judged(population_);
    for (int p = 0; p < population_; ++p) {
      if (cells[p] < 0) continue;
      const double f = fitness[p];
      const double held = settings_.annealing ? thresholds_[cells[p]] : archive_.fitness(cells[p]);
      const bool empty = std::isnan(held);
      const double threshold = empty ? settings_.threshold_min : held;
      Judgement& j = judged[p];
      if (f > threshold) j.status = empty ? 2 : 1;
      // CMA-ME values a new cell by the fitness itself, pyribs' value against a threshold of 0.
      j.value = empty && !settings_.annealing ? f : f - threshold;
    }
    return judged;
  }

  // CMA-MAE's batch update of the thresholds: the k samples that beat cell c's threshold t move
  // it to (1 - a)^k t + (1 - (1 - a)^k) mean(their fitness), summed in index order.
  void anneal(const Eigen::VectorXd& fitness, const std::vector<std::ptrdiff_t>& cells,
              const std::vector<Judgement>& judged) {
    std::vector<std::ptrdiff_t> touched;
    std::vector<int> count(thresholds_.size(), 0);
    std::vector<double> sum(thresholds_.size(), 0.0);
    for (int p = 0; p < population_; ++p) {
      if (judged[p].status == 0) continue;
      if (count[cells[p]]++ == 0) touched.push_back(cells[p]);
      sum[cells[p]] += fitness[p];
    }
    for (std::ptrdiff_t c : touched) {
      const double t = std::isnan(thresholds_[c]) ? settings_.threshold_min : thresholds_[c];
      const double ratio = std::pow(1.0 - settings_.learning_rate, count[c]);
      thresholds_[c] = ratio * t + sum[c] / count[c] * (1.0 - ratio);
    }
  }

  // Emitter e's update from its batch, ranked; then its restart if its search stops, or (CMA-ME)
  // the archive took none of its samples.
  void update_emitter(int e, const std::vector<Eigen::VectorXd>& genotypes,
                      const std::vector<bool>& injected, const std::vector<Judgement>& judged,
                      std::int64_t generation) {
    const int first = e * batch_;
    std::vector<Eigen::VectorXd> mine(genotypes.begin() + first,
                                      genotypes.begin() + first + batch_);
    const std::vector<bool> mine_injected(injected.begin() + first,
                                          injected.begin() + first + batch_);
    const auto at = [&](int k) { return judged[static_cast<std::size_t>(first + k)]; };
    std::vector<int> order(batch_);
    std::iota(order.begin(), order.end(), 0);
    std::stable_sort(order.begin(), order.end(), [&](int a, int b) {
      if (!settings_.annealing && at(a).status != at(b).status) return at(a).status > at(b).status;
      return at(a).value > at(b).value;
    });
    int added = 0;
    for (int k = 0; k < batch_; ++k) added += at(k).status > 0 ? 1 : 0;
    const int parents = settings_.annealing ? batch_ / 2 : added;
    Cmaes& search = emitters_[e];
    if (parents > 0) search.update_ranked(mine, order, mine_injected, parents);
    const Judgement best = at(order.front());
    const Judgement worst = at(order.back());
    const double status_gap = settings_.annealing ? 0.0 : best.status - worst.status;
    const double range = std::hypot(status_gap, best.value - worst.value);
    const bool stop = search.condition() > kMaxCondition ||
                      search.sigma() * std::sqrt(search.largest_eigenvalue()) < kMinArea ||
                      range < kMinRankingRange || !std::isfinite(best.value);
    if (!(stop || (!settings_.annealing && added == 0))) return;
    const std::vector<std::ptrdiff_t> filled = archive_.filled();
    Eigen::VectorXd mean = initial_mean(e);
    if (!filled.empty()) {
      RandomStream stream(seed_, island_, generation, e, Purpose::kArchive);
      mean = archive_.genotype(draw_elite(filled, stream));
    }
    search = Cmaes(genes_.size(), es_config(), mean);
    ++restarts_[e];
  }

  // Generation g: each emitter's batch of samples, repaired into the box and decoded.
  Population draw(std::int64_t generation) const {
    Population pop = make_population(population_, genes_.size());
    for (int p = 0; p < population_; ++p) {
      Eigen::VectorXd y = emitters_[p / batch_].sample(seed_, island_, generation, p);
      repair_into_unit_box(y);
      pop.set_genome(p, decode_genotype(y, genes_));
      pop.origin[p] = Origin::kOffspring;
    }
    return pop;
  }

  GeneSpec genes_;
  EmitterSettings settings_;
  MapElitesStart start_;
  int population_;
  int batch_;  // samples per emitter
  std::uint64_t seed_, island_;
  EliteArchive archive_;
  std::vector<Cmaes> emitters_;
  std::vector<int> restarts_;
  std::vector<double> thresholds_;  // CMA-MAE's, per cell (NaN: empty); empty for CMA-ME
};

void check_batches(const char* kind, const IslandSettings& island, int emitters) {
  if (island.population % emitters != 0 || island.population / emitters < 2) {
    throw InputError(cat("ga.population (or islands.population): algorithm kind \"", kind,
                         "\" splits it into ", kind, ".emitters = ", emitters,
                         " equal batches of at least 2 samples, so it must be a multiple of ",
                         emitters, " from ", 2 * emitters, ", got ", island.population));
  }
}

}  // namespace

std::unique_ptr<Algorithm> CmaMePlugin::make(const AlgorithmContext& context,
                                             const CmaMeConfig& config,
                                             const MapElitesConfig& archive) {
  return std::make_unique<CmaMe>(
      context, EmitterSettings{kName, config.emitters, config.sigma0, false, config.rank_one},
      archive);
}

void CmaMePlugin::check(const IslandSettings& island, const CmaMeConfig& config) {
  check_batches(kName, island, config.emitters);
}

std::unique_ptr<Algorithm> CmaMaePlugin::make(const AlgorithmContext& context,
                                              const CmaMaeConfig& config,
                                              const MapElitesConfig& archive) {
  return std::make_unique<CmaMe>(
      context,
      EmitterSettings{kName, config.emitters, config.sigma0, true, config.rank_one,
                      config.learning_rate, config.threshold_min},
      archive);
}

void CmaMaePlugin::check(const IslandSettings& island, const CmaMaeConfig& config) {
  check_batches(kName, island, config.emitters);
}

}  // namespace evowalk
