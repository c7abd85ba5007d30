// Eigen never runs threads here (EIGEN_DONT_PARALLELIZE, set for the whole library by the
// build), so that results cannot depend on the thread count.
#include "cmaes.hpp"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <limits>
#include <numeric>
#include <string>

#include "algorithm.hpp"
#include "check.hpp"
#include "error.hpp"
#include "random.hpp"
#include "text.hpp"

namespace evowalk {
namespace {

// Eigenvalues of C below this fraction of the largest are raised to it: smaller ones are rounding
// noise of the decomposition (and may be zero or negative), and 1e14 is the largest condition
// number of C that pycma lets a run reach by default.
constexpr double kMinEigenvalueRatio = 1e-14;

// A logged covariance with an eigenvalue below -sqrt(eps) times its largest is not positive
// definite: the rounding of an update or a decomposition stays many orders of magnitude below.
constexpr double kNegativeEigenvalueRatio = 1.5e-8;

// The strategy parameters of the tutorial's Table 1 for n genes and the mu best of
// config.lambda samples recombined with weights log(base) - log(i), with the sep-CMA-ES learning
// rates if config.separable.
struct Parameters {
  std::vector<double> weights;  // recombination weights of the mu best, positive, sum 1
  double mu_eff;                // variance effective selection mass 1 / sum w_i^2
  double c_sigma;               // learning rate of p_sigma
  double d_sigma;               // damping of the step-size update
  double c_c;                   // learning rate of p_c
  double c_1;                   // rank-one learning rate of C
  double c_mu;                  // rank-mu learning rate of C
  double chi_n;                 // E||N(0, I)||
  double max_injected_length;   // Mahalanobis length an injected step is clipped to
};

Parameters parameters(int n, const CmaesConfig& config, int mu, double base) {
  const double dim = n;
  Parameters p;
  p.weights.resize(mu);
  const double log_half = std::log(base);
  for (int i = 0; i < mu; ++i) {
    p.weights[i] = log_half - std::log(i + 1.0);
  }
  const double sum = std::accumulate(p.weights.begin(), p.weights.end(), 0.0);
  double sum_squares = 0.0;
  for (double& w : p.weights) {
    w /= sum;
    sum_squares += w * w;
  }
  p.mu_eff = 1.0 / sum_squares;
  p.c_sigma = (p.mu_eff + 2.0) / (dim + p.mu_eff + 5.0);
  p.d_sigma =
      1.0 + 2.0 * std::max(0.0, std::sqrt((p.mu_eff - 1.0) / (dim + 1.0)) - 1.0) + p.c_sigma;
  p.c_c = (4.0 + p.mu_eff / dim) / (dim + 4.0 + 2.0 * p.mu_eff / dim);
  constexpr double kAlphaCov = 2.0;
  p.c_1 = kAlphaCov / ((dim + 1.3) * (dim + 1.3) + p.mu_eff);
  double c_mu = kAlphaCov * (p.mu_eff - 2.0 + 1.0 / p.mu_eff) /
                ((dim + 2.0) * (dim + 2.0) + kAlphaCov * p.mu_eff / 2.0);
  if (config.separable) {
    // Ros & Hansen (2008): a diagonal C has n instead of n^2 / 2 free parameters and is learned
    // (n + 2) / 3 times faster.
    const double speedup = (dim + 2.0) / 3.0;
    p.c_1 *= speedup;
    c_mu *= speedup;
  }
  p.c_mu = std::min(1.0 - p.c_1, c_mu);
  p.chi_n = std::sqrt(dim) * (1.0 - 1.0 / (4.0 * dim) + 1.0 / (21.0 * dim * dim));
  p.max_injected_length = std::sqrt(dim) + 2.0 * dim / (dim + 2.0);
  return p;
}

// The value a fitness is ranked by: NaN ranks below every other.
double rank_key(double fitness) {
  return std::isnan(fitness) ? -std::numeric_limits<double>::infinity() : fitness;
}

}  // namespace

int cmaes_default_lambda(int n) {
  EVOWALK_CHECK(n >= 1);
  return 4 + static_cast<int>(std::floor(3.0 * std::log(n)));
}

bool repair_into_unit_box(Eigen::VectorXd& y) {
  bool repaired = false;
  for (Eigen::Index k = 0; k < y.size(); ++k) {
    EVOWALK_CHECK(std::isfinite(y(k)));
    const double inside = std::clamp(y(k), 0.0, 1.0);
    repaired |= inside != y(k);
    y(k) = inside;
  }
  return repaired;
}

Cmaes::Cmaes(int n, const CmaesConfig& config, const Eigen::VectorXd& mean)
    : config_(config), mean_(mean), sigma_(config.sigma0) {
  EVOWALK_CHECK(n >= 1);
  EVOWALK_CHECK(config.lambda >= 2);
  EVOWALK_CHECK(std::isfinite(config.sigma0) && config.sigma0 > 0.0);
  EVOWALK_CHECK(mean.size() == n && mean.allFinite());
  if (config.separable) {
    c_ = Eigen::MatrixXd::Ones(n, 1);
  } else {
    c_ = Eigen::MatrixXd::Identity(n, n);
  }
  p_c_ = Eigen::VectorXd::Zero(n);
  p_sigma_ = Eigen::VectorXd::Zero(n);
  EVOWALK_CHECK(decompose());
}

Cmaes Cmaes::from_state(int n, const CmaesConfig& config, std::span<const double> state) {
  EVOWALK_CHECK(n >= 1);
  EVOWALK_CHECK(std::ssize(state) == state_size(n, config));
  std::size_t at = 0;
  const auto next = [&] { return state[at++]; };
  // Built on a placeholder mean: the logged one is checked below, with everything else.
  Cmaes cmaes(n, config, Eigen::VectorXd::Zero(n));
  for (int i = 0; i < n; ++i) cmaes.mean_(i) = next();
  cmaes.sigma_ = next();
  for (int i = 0; i < n; ++i) cmaes.p_sigma_(i) = next();
  for (int i = 0; i < n; ++i) cmaes.p_c_(i) = next();
  if (config.separable) {
    for (int i = 0; i < n; ++i) cmaes.c_(i, 0) = next();
  } else {
    for (int j = 0; j < n; ++j) {
      for (int i = 0; i <= j; ++i) cmaes.c_(i, j) = cmaes.c_(j, i) = next();
    }
  }
  const double updates = next();
  const auto refuse = [](const std::string& damage) {
    throw InputError(cat("not a CMA-ES state: ", damage));
  };
  if (!cmaes.mean_.allFinite()) refuse("its mean is not finite");
  if (!(std::isfinite(cmaes.sigma_) && cmaes.sigma_ > 0.0)) {
    refuse(cat("its step size is ", cmaes.sigma_, ", not a positive number"));
  }
  if (!(cmaes.p_c_.allFinite() && cmaes.p_sigma_.allFinite())) {
    refuse("its evolution paths are not finite");
  }
  if (!cmaes.c_.allFinite()) refuse("its covariance is not finite");
  if (!(updates >= 0.0 && updates <= 0x1.0p53 && updates == std::floor(updates))) {
    refuse(cat("its update count is ", updates, ", not a count"));
  }
  const Eigen::VectorXd variances =
      config.separable ? Eigen::VectorXd(cmaes.c_.col(0)) : Eigen::VectorXd(cmaes.c_.diagonal());
  if (!(variances.array() > 0).all()) refuse("its covariance has a variance that is not positive");
  Eigen::VectorXd eigenvalues;
  if (!cmaes.decompose(&eigenvalues)) refuse("its covariance cannot be decomposed");
  // An update adds positive semi-definite terms to a positive multiple of C, so C stays positive
  // definite; an eigenvalue below -sqrt(eps) times the largest is not rounding.
  if (eigenvalues.minCoeff() < -kNegativeEigenvalueRatio * eigenvalues.maxCoeff()) {
    refuse(cat("its covariance is not positive definite (eigenvalues from ", eigenvalues.minCoeff(),
               " to ", eigenvalues.maxCoeff(), ")"));
  }
  cmaes.updates_ = static_cast<std::int64_t>(updates);
  return cmaes;
}

Eigen::VectorXd Cmaes::sample(std::uint64_t seed, std::uint64_t island, std::uint64_t generation,
                              std::uint64_t individual) const {
  const int n = dimension();
  RandomStream stream(seed, island, generation, individual, Purpose::kSample);
  Eigen::VectorXd scaled(n);  // D z
  for (int i = 0; i < n; ++i) scaled(i) = d_(i) * stream.normal();
  if (config_.separable) return mean_ + sigma_ * scaled;
  const Eigen::VectorXd step = b_ * scaled;
  return mean_ + sigma_ * step;
}

void Cmaes::update(const std::vector<Eigen::VectorXd>& genotypes,
                   const std::vector<double>& fitness, const std::vector<bool>& injected) {
  const int lambda = config_.lambda;
  EVOWALK_CHECK(std::ssize(fitness) == lambda);
  // The mu fittest first; stable, so ties keep the order of their indices.
  std::vector<int> order(lambda);
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(),
                   [&](int a, int b) { return rank_key(fitness[a]) > rank_key(fitness[b]); });
  const int mu = lambda / 2;
  recombine(genotypes, order, injected, mu, (lambda + 1.0) / 2.0);
}

void Cmaes::update_ranked(const std::vector<Eigen::VectorXd>& genotypes, std::span<const int> order,
                          const std::vector<bool>& injected, int parents) {
  EVOWALK_CHECK(parents >= 1 && parents <= config_.lambda);
  EVOWALK_CHECK(std::ssize(order) == config_.lambda);
  recombine(genotypes, order, injected, parents, parents + 0.5);
}

void Cmaes::recombine(const std::vector<Eigen::VectorXd>& genotypes, std::span<const int> order,
                      const std::vector<bool>& injected, int parents, double base) {
  const int n = dimension();
  const Parameters p = parameters(n, config_, parents, base);
  EVOWALK_CHECK(std::ssize(genotypes) == config_.lambda);
  EVOWALK_CHECK(std::ssize(injected) == config_.lambda);
  const auto mu = std::ssize(p.weights);

  // Their steps y = (x - mean) / sigma, in ranking order; injected ones clipped.
  Eigen::MatrixXd y(n, mu);
  for (int k = 0; k < mu; ++k) {
    const int from = order[k];
    EVOWALK_CHECK(genotypes[from].size() == n && genotypes[from].allFinite());
    y.col(k) = (genotypes[from] - mean_) / sigma_;
    if (injected[from]) {
      const Eigen::VectorXd whitened =
          config_.separable ? Eigen::VectorXd(inv_sqrt_c_.col(0).cwiseProduct(y.col(k)))
                            : Eigen::VectorXd(inv_sqrt_c_ * y.col(k));
      const double length = whitened.norm();
      if (length > p.max_injected_length) y.col(k) *= p.max_injected_length / length;
    }
  }
  Eigen::VectorXd y_w = Eigen::VectorXd::Zero(n);
  for (int k = 0; k < mu; ++k) y_w += p.weights[k] * y.col(k);

  // Mean (learning rate c_m = 1).
  mean_ += sigma_ * y_w;

  // Step size by cumulative step-size adaptation.
  const Eigen::VectorXd whitened_w = config_.separable
                                         ? Eigen::VectorXd(inv_sqrt_c_.col(0).cwiseProduct(y_w))
                                         : Eigen::VectorXd(inv_sqrt_c_ * y_w);
  p_sigma_ = (1.0 - p.c_sigma) * p_sigma_ +
             std::sqrt(p.c_sigma * (2.0 - p.c_sigma) * p.mu_eff) * whitened_w;
  ++updates_;
  const double p_sigma_norm = p_sigma_.norm();
  sigma_ *= std::exp(p.c_sigma / p.d_sigma * (p_sigma_norm / p.chi_n - 1.0));

  // h_sigma stalls p_c while p_sigma is long, i.e. while sigma is still increasing fast.
  const double bias =
      std::sqrt(1.0 - std::pow(1.0 - p.c_sigma, 2.0 * static_cast<double>(updates_)));
  const bool h_sigma = p_sigma_norm / bias < (1.4 + 2.0 / (n + 1.0)) * p.chi_n;
  p_c_ = (1.0 - p.c_c) * p_c_ + (h_sigma ? std::sqrt(p.c_c * (2.0 - p.c_c) * p.mu_eff) : 0.0) * y_w;

  // Covariance: rank-one update from p_c, rank-mu update from the selected steps; the weights
  // sum to 1, and a stalled p_c's missing variance is made up by delta. Computed on the upper
  // triangle and mirrored, so C stays exactly symmetric.
  const double delta = h_sigma ? 0.0 : p.c_c * (2.0 - p.c_c);
  const double keep = 1.0 + p.c_1 * delta - p.c_1 - p.c_mu;
  const double c_rank_one = config_.pyribs_rank_one ? p.c_1 * p.c_1 : p.c_1;
  const auto rank_mu = [&](int i, int j) {
    double sum = 0.0;
    for (int k = 0; k < mu; ++k) sum += p.weights[k] * y(i, k) * y(j, k);
    return sum;
  };
  if (config_.separable) {
    for (int i = 0; i < n; ++i) {
      c_(i, 0) = keep * c_(i, 0) + c_rank_one * p_c_(i) * p_c_(i) + p.c_mu * rank_mu(i, i);
    }
  } else {
    for (int j = 0; j < n; ++j) {
      for (int i = 0; i <= j; ++i) {
        c_(i, j) = keep * c_(i, j) + c_rank_one * p_c_(i) * p_c_(j) + p.c_mu * rank_mu(i, j);
        c_(j, i) = c_(i, j);
      }
    }
  }
  // From a valid state an update stays finite; from one restored from a damaged log that
  // from_state could not tell from a valid one, it may not.
  if (!(std::isfinite(sigma_) && sigma_ > 0.0 && c_.allFinite() && mean_.allFinite() &&
        p_c_.allFinite() && p_sigma_.allFinite())) {
    throw InputError(
        "not a CMA-ES state: its next update gives a step size, covariance, mean or path that "
        "is not finite");
  }
  EVOWALK_CHECK(decompose());
}

double Cmaes::largest_deviation() const {
  const Eigen::VectorXd variances =
      config_.separable ? Eigen::VectorXd(c_.col(0)) : Eigen::VectorXd(c_.diagonal());
  return std::sqrt(variances.maxCoeff());
}

std::vector<double> Cmaes::state() const {
  const int n = dimension();
  std::vector<double> out;
  out.reserve(state_size(n, config_));
  for (int i = 0; i < n; ++i) out.push_back(mean_(i));
  out.push_back(sigma_);
  for (int i = 0; i < n; ++i) out.push_back(p_sigma_(i));
  for (int i = 0; i < n; ++i) out.push_back(p_c_(i));
  if (config_.separable) {
    for (int i = 0; i < n; ++i) out.push_back(c_(i, 0));
  } else {
    for (int j = 0; j < n; ++j) {
      for (int i = 0; i <= j; ++i) out.push_back(c_(i, j));
    }
  }
  out.push_back(static_cast<double>(updates_));
  return out;
}

int Cmaes::state_size(int n, const CmaesConfig& config) {
  EVOWALK_CHECK(n >= 1);
  return 3 * n + 2 + (config.separable ? n : n * (n + 1) / 2);
}

bool Cmaes::decompose(Eigen::VectorXd* eigenvalues_out) {
  const int n = dimension();
  Eigen::VectorXd eigenvalues;
  if (config_.separable) {
    eigenvalues = c_.col(0);
  } else {
    const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> solver(c_);
    if (solver.info() != Eigen::Success) return false;
    b_ = solver.eigenvectors();
    eigenvalues = solver.eigenvalues();
  }
  const double largest = eigenvalues.maxCoeff();
  if (!(eigenvalues.allFinite() && largest > 0.0)) return false;
  if (eigenvalues_out != nullptr) *eigenvalues_out = eigenvalues;
  const double smallest = eigenvalues.minCoeff();
  largest_eigenvalue_ = largest;
  condition_ = smallest > 0.0 ? largest / smallest : std::numeric_limits<double>::infinity();
  const double floor = kMinEigenvalueRatio * largest;
  d_.resize(n);
  for (int i = 0; i < n; ++i) d_(i) = std::sqrt(std::max(eigenvalues(i), floor));
  if (config_.separable) {
    inv_sqrt_c_ = d_.cwiseInverse();
    return true;
  }
  // C^{-1/2} = B D^{-1} B^T by explicit sums (no threaded matrix product) over the contiguous
  // columns of B^T, mirrored to be exactly symmetric.
  const Eigen::MatrixXd bt = b_.transpose();
  inv_sqrt_c_.resize(n, n);
  for (int j = 0; j < n; ++j) {
    for (int i = 0; i <= j; ++i) {
      double sum = 0.0;
      for (int k = 0; k < n; ++k) sum += bt(k, i) * bt(k, j) / d_(k);
      inv_sqrt_c_(i, j) = inv_sqrt_c_(j, i) = sum;
    }
  }
  return true;
}

Genome decode_genotype(const Eigen::VectorXd& genotype, const GeneSpec& spec) {
  EVOWALK_CHECK(genotype.size() == spec.size());
  EVOWALK_CHECK((genotype.array() >= 0).all() && (genotype.array() <= 1).all());
  Genome genome(spec.size());
  for (int k = 0; k < spec.size();) {
    if (const PermutationBlock* block = spec.block_of(k)) {
      EVOWALK_CHECK(block->first == k);
      const Eigen::VectorXd keys = genotype.segment(k, block->size);
      std::vector<int> order(block->size);
      std::iota(order.begin(), order.end(), 0);
      std::stable_sort(order.begin(), order.end(), [&](int a, int b) { return keys(a) < keys(b); });
      for (int r = 0; r < block->size; ++r) genome[k + r] = order[r];
      k += block->size;
      continue;
    }
    const Gene& gene = spec.genes[k];
    genome[k] = gene.lower + genotype(k) * (gene.upper - gene.lower);
    ++k;
  }
  return genome;
}

Eigen::VectorXd encode_genome(const Genome& genome, const GeneSpec& spec) {
  EVOWALK_CHECK(std::ssize(genome) == spec.size());
  Eigen::VectorXd genotype(spec.size());
  for (int k = 0; k < spec.size();) {
    if (const PermutationBlock* block = spec.block_of(k)) {
      for (int r = 0; r < block->size; ++r) {
        const auto at = static_cast<int>(genome[k + r]);
        EVOWALK_CHECK(at >= 0 && at < block->size);
        genotype(k + at) = (r + 0.5) / block->size;
      }
      k += block->size;
      continue;
    }
    const Gene& gene = spec.genes[k];
    const double range = gene.upper - gene.lower;
    genotype(k) = range > 0 ? (genome[k] - gene.lower) / range : 0.5;
    ++k;
  }
  return genotype;
}

namespace {

// Iterations without an improvement of a search's best fitness (by more than 1e-12 of its size,
// or of 1) after which IPOP restarts it: the history length of Hansen's TolHistFun.
int stall_limit(int n, int lambda) { return 10 + static_cast<int>(std::ceil(30.0 * n / lambda)); }

// A search has converged once its largest standard deviation sigma sqrt(C_ii) in the unit box
// is below this (TolX).
constexpr double kTolX = 1e-12;

// The largest spread sigma sqrt(C_ii) of a logged search, as a multiple of sigma0: pycma's
// TolUpSigma. In the unit box clamped samples shorten the steps of a wide search, which then
// shrinks: a spread far beyond the box's width is damage.
constexpr double kMaxSpread = 1e20;

// Per genotype of an unfinished update in the state: its n coordinates, fitness and whether it
// was injected.
int pending_slot_size(int n) { return n + 2; }

class CmaesAlgorithm final : public Algorithm {
 public:
  CmaesAlgorithm(const AlgorithmContext& c, const CmaesConfig& config)
      : genes_(c.genes),
        lambda0_(c.island_settings.population),
        config_{lambda0_, config.sigma0, config.separable, config.restarts},
        seed_(c.seed),
        island_(c.island),
        search_(genes_.size(), config_, initial_mean(0, 0)) {}

  Population initial() override { return draw(0); }

  // Generation `generation` as genotypes: its own samples as drawn (repaired ones, and immigrants
  // encoded, enter as injected solutions). The update runs once the search's lambda genotypes
  // are in: every generation without restarts; with restart r, every 2^r generations.
  void tell(const Population& evaluated, std::span<const Evaluation> results,
            std::int64_t generation) override {
    (void)results;
    EVOWALK_CHECK(generation >= 0 && evaluated.size() == lambda0_);
    for (int p = 0; p < lambda0_; ++p) {
      Eigen::VectorXd genotype;
      bool injected = false;
      if (evaluated.origin[p] == Origin::kMigrant) {
        genotype = encode_genome(evaluated.genome(p), genes_);
        injected = true;
      } else {
        genotype = search_.sample(seed_, island_, generation, p);
        injected = repair_into_unit_box(genotype);
      }
      genotypes_.push_back(std::move(genotype));
      fitness_.push_back(evaluated.fitness[p]);
      injected_.push_back(injected);
    }
    if (std::ssize(genotypes_) < search_.config().lambda) return;
    search_.update(genotypes_, fitness_, injected_);
    if (config_.restarts > 0) restart_if_stalled(generation);
    genotypes_.clear();
    fitness_.clear();
    injected_.clear();
  }

  Population next(const Population& evaluated, std::int64_t generation) override {
    EVOWALK_CHECK(generation >= 1 && evaluated.size() == lambda0_);
    return draw(generation);
  }

  Genome regenerate(int p, std::int64_t generation) const override {
    EVOWALK_CHECK(p >= 0 && p < lambda0_ && generation >= 0);
    return individual(generation, p);
  }

  // Without restarts: Cmaes::state(). With them, after it: the restart r, the number of
  // genotypes of the unfinished update, the search's best fitness, the iterations since it
  // improved, then (2^restarts - 1) lambda slots of pending_slot_size for the unfinished update
  // (NaN where unused).
  int state_size() const override {
    int size = Cmaes::state_size(genes_.size(), config_);
    if (config_.restarts > 0) size += 4 + pending_slots() * pending_slot_size(genes_.size());
    return size;
  }

  std::vector<double> state() const override {
    std::vector<double> out = search_.state();
    if (config_.restarts == 0) return out;
    out.push_back(restart_);
    out.push_back(static_cast<double>(genotypes_.size()));
    out.push_back(best_);
    out.push_back(stalled_);
    for (int k = 0; k < pending_slots(); ++k) {
      const bool used = k < std::ssize(genotypes_);
      for (int i = 0; i < genes_.size(); ++i) out.push_back(used ? genotypes_[k](i) : kNaN);
      out.push_back(used ? fitness_[k] : kNaN);
      out.push_back(used ? static_cast<double>(injected_[k]) : kNaN);
    }
    return out;
  }

  // Cmaes::state()'s fields (the covariance as its upper triangle column by column, or as its
  // diagonal for sep-CMA-ES), then IPOP's: the counts, and the unfinished update's slots.
  std::vector<StateField> state_layout() const override {
    const int n = genes_.size();
    std::vector<StateField> fields = {
        {"mean", n},
        {"sigma", 1},
        {"p_sigma", n},
        {"p_c", n},
        config_.separable ? StateField{"covariance_diagonal", n}
                          : StateField{"covariance", n * (n + 1) / 2},
        {"updates", 1},
    };
    if (config_.restarts == 0) return fields;
    const int slots = pending_slots();
    fields.insert(fields.end(), {{"restart", 1},
                                 {"pending", 1},
                                 {"best", 1},
                                 {"stalled", 1},
                                 {"slot/genotype", n, slots},
                                 {"slot/fitness", 1, slots},
                                 {"slot/injected", 1, slots}});
    return fields;
  }

  // Checks what a logged state can be after generation `generation` besides what
  // Cmaes::from_state checks: the mean in the unit box, a spread the box allows, update and stall
  // counts that the generation's evaluations can have made, and the unfinished update's slots.
  void restore(std::span<const double> state, std::int64_t generation) override {
    EVOWALK_CHECK(std::ssize(state) == state_size());
    EVOWALK_CHECK(generation >= 0);
    const int base = Cmaes::state_size(genes_.size(), config_);
    if (config_.restarts == 0) {
      Cmaes search = Cmaes::from_state(genes_.size(), config_, state);
      check_search(search, "a CMA-ES");
      if (search.updates() != generation + 1) {
        throw InputError(cat("not a CMA-ES state of generation ", generation,
                             ": its update count is ", search.updates(), ", not ", generation + 1,
                             " (one update per generation)"));
      }
      search_ = std::move(search);
      return;
    }
    const auto refuse = [](const std::string& damage) {
      throw InputError(cat("not an IPOP-CMA-ES state: ", damage));
    };
    const double restart = state[base];
    const double pending = state[base + 1];
    const double best = state[base + 2];
    const double stalled = state[base + 3];
    if (!(restart >= 0 && restart <= config_.restarts && restart == std::floor(restart))) {
      refuse(cat("its restart is ", restart, ", not one of 0 to ", config_.restarts));
    }
    const int r = static_cast<int>(restart);
    const double lambda = lambda_of(r);
    if (!(pending >= 0 && pending < lambda && std::fmod(pending, lambda0_) == 0)) {
      refuse(cat(pending, " genotypes of an unfinished update of ", lambda));
    }
    if (!(stalled >= 0 && stalled <= 0x1.0p53 && stalled == std::floor(stalled))) {
      refuse(cat("its stall count is ", stalled));
    }
    Cmaes search = Cmaes::from_state(genes_.size(), with_lambda(lambda_of(r)), state.first(base));
    check_search(search, "an IPOP-CMA-ES");
    // Generations 0 to `generation` evaluated lambda0 walkers each: every earlier search took at
    // least one update of lambda0 2^s, and this one took its updates and the pending genotypes.
    const std::int64_t walkers = (generation + 1) * lambda0_;
    const std::int64_t earlier = ((std::int64_t{1} << r) - 1) * lambda0_;
    const std::int64_t mine = search.updates() * lambda_of(r) + static_cast<std::int64_t>(pending);
    if (r == 0 ? mine != walkers : mine > walkers - earlier) {
      refuse(cat("restart ", r, " with ", search.updates(), " updates and ", pending,
                 " pending genotypes cannot follow generation ", generation, "'s ", walkers,
                 " evaluations"));
    }
    if (stalled > static_cast<double>(search.updates())) {
      refuse(cat("its stall count ", stalled, " exceeds its ", search.updates(), " updates"));
    }
    const bool fresh = search.updates() == 0;
    if (std::isnan(best) || best == std::numeric_limits<double>::infinity() ||
        fresh != (best == -std::numeric_limits<double>::infinity())) {
      refuse(cat("its best fitness is ", best, " after ", search.updates(), " updates"));
    }
    std::vector<Eigen::VectorXd> genotypes;
    std::vector<double> fitness;
    std::vector<bool> injected;
    int at = base + 4;
    for (int k = 0; k < pending_slots(); ++k) {
      const std::span<const double> slot = state.subspan(at, pending_slot_size(genes_.size()));
      at += pending_slot_size(genes_.size());
      if (k >= pending) {
        if (!std::all_of(slot.begin(), slot.end(), [](double v) { return std::isnan(v); })) {
          refuse(cat("slot ", k, " beyond the ", pending, " pending genotypes is not empty"));
        }
        continue;
      }
      Eigen::VectorXd genotype(genes_.size());
      for (int i = 0; i < genes_.size(); ++i) genotype(i) = slot[i];
      if (!((genotype.array() >= 0).all() && (genotype.array() <= 1).all())) {
        refuse("a pending genotype is outside the unit box");
      }
      const double flag = slot[genes_.size() + 1];
      if (flag != 0 && flag != 1) refuse(cat("a pending genotype's injected flag is ", flag));
      genotypes.push_back(std::move(genotype));
      fitness.push_back(slot[genes_.size()]);
      injected.push_back(flag != 0);
    }
    search_ = std::move(search);
    restart_ = r;
    best_ = best;
    stalled_ = static_cast<int>(stalled);
    genotypes_ = std::move(genotypes);
    fitness_ = std::move(fitness);
    injected_ = std::move(injected);
  }

 private:
  static constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

  int lambda_of(int restart) const { return lambda0_ << restart; }

  // A search of the unit box: its mean inside (an update's mean is a weighted mean of points of
  // the box, up to rounding) and its spread within kMaxSpread.
  void check_search(const Cmaes& search, const char* what) const {
    const Eigen::VectorXd& mean = search.mean();
    if (!mean_in_unit_box(mean)) {
      throw InputError(cat("not ", what, " state: its mean leaves the unit box (from ",
                           mean.minCoeff(), " to ", mean.maxCoeff(), ")"));
    }
    const double spread = search.sigma() * search.largest_deviation();
    if (!(spread <= kMaxSpread * config_.sigma0)) {
      throw InputError(cat("not ", what, " state: its spread sigma sqrt(max C_ii) is ", spread,
                           ", beyond ", kMaxSpread, " times cmaes.sigma0"));
    }
  }
  int pending_slots() const { return lambda_of(config_.restarts) - lambda0_; }
  CmaesConfig with_lambda(int lambda) const {
    CmaesConfig c = config_;
    c.lambda = lambda;
    return c;
  }

  // A uniform point of the unit box from stream (seed, island, generation, restart, kInitial):
  // (0, 0) for the first search, (the generation it restarts after, r) for restart r >= 1.
  Eigen::VectorXd initial_mean(std::int64_t generation, int restart) const {
    RandomStream stream(seed_, island_, generation, restart, Purpose::kInitial);
    Eigen::VectorXd mean(genes_.size());
    for (Eigen::Index k = 0; k < mean.size(); ++k) mean(k) = stream.uniform();
    return mean;
  }

  // After the update that ended with generation `generation`: a search whose best fitness has
  // not improved for stall_limit iterations, or whose spread fell below kTolX, restarts from a
  // fresh mean with sigma0, C = I and twice the lambda, while restarts remain.
  void restart_if_stalled(std::int64_t generation) {
    double iteration_best = -std::numeric_limits<double>::infinity();
    for (double f : fitness_) {
      if (!std::isnan(f)) iteration_best = std::max(iteration_best, f);
    }
    const bool first = best_ == -std::numeric_limits<double>::infinity();
    if (first ? iteration_best > best_
              : iteration_best > best_ + 1e-12 * std::max(1.0, std::abs(best_))) {
      best_ = iteration_best;
      stalled_ = 0;
    } else {
      ++stalled_;
    }
    const int lambda = search_.config().lambda;
    const bool stalled = stalled_ >= stall_limit(genes_.size(), lambda);
    const bool converged = search_.sigma() * search_.largest_deviation() < kTolX;
    if (restart_ == config_.restarts || !(stalled || converged)) return;
    ++restart_;
    search_ =
        Cmaes(genes_.size(), with_lambda(lambda_of(restart_)), initial_mean(generation, restart_));
    best_ = -std::numeric_limits<double>::infinity();
    stalled_ = 0;
  }

  // Individual p of generation g: sample p of the current distribution, repaired and decoded.
  Genome individual(std::int64_t generation, int p) const {
    Eigen::VectorXd y = search_.sample(seed_, island_, generation, p);
    repair_into_unit_box(y);
    return decode_genotype(y, genes_);
  }

  // Generation g: lambda0 samples of the current distribution.
  Population draw(std::int64_t generation) const {
    Population pop = make_population(lambda0_, genes_.size());
    for (int p = 0; p < lambda0_; ++p) {
      pop.set_genome(p, individual(generation, p));
      pop.origin[p] = Origin::kOffspring;
    }
    return pop;
  }

  GeneSpec genes_;
  int lambda0_;         // walkers per generation (ga.population)
  CmaesConfig config_;  // lambda = lambda0
  std::uint64_t seed_, island_;
  Cmaes search_;  // the current search, of lambda lambda0 2^restart_
  // IPOP (config_.restarts > 0); also the unfinished update's genotypes, which exist only then.
  int restart_ = 0;
  double best_ = -std::numeric_limits<double>::infinity();  // of the current search
  int stalled_ = 0;                                         // its iterations since best_ improved
  std::vector<Eigen::VectorXd> genotypes_;
  std::vector<double> fitness_;
  std::vector<bool> injected_;
};

}  // namespace

std::unique_ptr<Algorithm> CmaesPlugin::make(const AlgorithmContext& context,
                                             const CmaesConfig& config) {
  return std::make_unique<CmaesAlgorithm>(context, config);
}

}  // namespace evowalk
