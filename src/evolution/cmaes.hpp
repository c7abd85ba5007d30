#pragma once

#include <Eigen/Core>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <span>
#include <vector>

#include "fields.hpp"
#include "genome.hpp"

namespace evowalk {

// The most IPOP restarts a job may ask for: the last search samples 2^6 = 64 times lambda per
// update, and an island logs the unfinished update's samples with its state.
inline constexpr int kMaxCmaesRestarts = 6;

// The settings of a CMA-ES; every other strategy parameter is the default of Hansen, "The CMA
// Evolution Strategy: A Tutorial" (2016), computed from n and lambda.
struct CmaesConfig {
  // Samples per generation (the number of genotypes passed to update); at least 2.
  int lambda = 0;
  // Initial step size in the normalized space, i.e. as a fraction of every gene's range.
  double sigma0 = 0.3;
  // sep-CMA-ES (Ros & Hansen 2008): a diagonal covariance matrix, learned (n+2)/3 times faster,
  // at O(n) per sample and per update instead of O(n^2) and an O(n^3) eigendecomposition.
  bool separable = false;
  // IPOP-CMA-ES (Auger & Hansen 2005): at most this many restarts, each from a fresh uniform
  // mean with lambda doubled, once a search stalls; 0: one search, no restarts.
  int restarts = 0;
  // The rank-one update's rate as pyribs' CMA-ES has it since its 2021 refactor, c_1^2 for the
  // tutorial's c_1 (its rank-one term multiplied by c_1 twice): only to reproduce pyribs'
  // published numbers (CMA-ME's `rank_one = "pyribs"`); no job key of [cmaes].
  bool pyribs_rank_one = false;
  bool operator==(const CmaesConfig&) const = default;
};

// The keys of the `[cmaes]` table (fields.hpp); lambda is the island's population.
void fields(const CmaesConfig&, auto&& visit) {
  visit("sigma0", &CmaesConfig::sigma0, 1e-6, 10);
  visit("separable", &CmaesConfig::separable);
  visit({"restarts", kAddedLater}, &CmaesConfig::restarts, 0, kMaxCmaesRestarts);
}

// The tutorial's default population size for dimension n: 4 + floor(3 ln n).
int cmaes_default_lambda(int n);

// Repairs a sample that left the unit box by clamping each coordinate into [0, 1]; returns
// whether any coordinate changed. The caller evaluates the repaired point and passes it, not the
// sample, to update, marked injected if it was repaired: Hansen ("Injecting External Solutions
// Into CMA-ES", 2011) treats a repaired solution as an injected one, whose step is clipped.
// Clamping keeps the search in the box and finds optima on its boundary, where evolved gaits
// often sit; mirror reflection (tried first) makes the landscape periodic and, with a few genes
// that do not matter, lost whole runs. Aborts if a coordinate is not finite.
bool repair_into_unit_box(Eigen::VectorXd& y);

// Whether a logged mean lies in the unit box, up to the rounding (1e-9) that may carry a
// weighted mean of points of the box past it: what a restored state's mean must satisfy.
inline bool mean_in_unit_box(const Eigen::VectorXd& mean) {
  return (mean.array() >= -1e-9).all() && (mean.array() <= 1 + 1e-9).all();
}

// A (mu/mu_w, lambda)-CMA-ES with the tutorial's defaults: positive recombination weights
// log((lambda+1)/2) - log(i) for the best mu = floor(lambda/2), cumulative step-size adaptation
// with the h_sigma stall rule, rank-one and rank-mu covariance updates. It searches a
// normalized space in which the caller maps each gene's range to [0, 1]; samples may leave the
// unit box (see repair_into_unit_box).
//
// Determinism: the state is mean, sigma, C, p_c, p_sigma and the update count; the
// eigendecomposition C = B D^2 B^T is recomputed from C after every update, so sample and update
// are functions of the state and their arguments alone (no lazy updates, no threads).
class Cmaes {
 public:
  // The initial distribution N(mean, sigma0^2 I) on n >= 1 genes; mean has n finite entries.
  Cmaes(int n, const CmaesConfig& config, const Eigen::VectorXd& mean);

  // The object whose state() is `state`, from the n and config it was made with; it samples and
  // updates bit for bit like the original. Aborts if the vector does not fit n and config;
  // throws InputError if its values cannot be a state (a damaged log).
  static Cmaes from_state(int n, const CmaesConfig& config, std::span<const double> state);

  int dimension() const { return static_cast<int>(mean_.size()); }
  const CmaesConfig& config() const { return config_; }
  const Eigen::VectorXd& mean() const { return mean_; }
  double sigma() const { return sigma_; }
  // The largest standard deviation of C's coordinates, max_i sqrt(C_ii) (times sigma: the
  // sample's spread along its widest gene).
  double largest_deviation() const;
  // Number of update calls so far (the generation counter of the tutorial).
  std::int64_t updates() const { return updates_; }

  // Sample `individual` of a generation: mean + sigma * B * D * z with z ~ N(0, I) the first n
  // normals of RandomStream(seed, island, generation, individual, Purpose::kSample).
  Eigen::VectorXd sample(std::uint64_t seed, std::uint64_t island, std::uint64_t generation,
                         std::uint64_t individual) const;

  // One generation's update from the lambda evaluated genotypes and their fitness, which is
  // maximized (NaN ranks worst; ties go to the lower index). injected[k] marks genotype k as not
  // drawn by sample() from this state (an immigrant, say): by Hansen's injection rule ("Injecting
  // External Solutions Into CMA-ES", 2011) its step y = (x - mean) / sigma is shortened, if
  // need be, to the Mahalanobis length ||C^{-1/2} y|| = sqrt(n) + 2n / (n + 2) before it enters
  // the mean, path and covariance updates, so a far-away solution cannot blow up sigma or C.
  // Throws InputError if sigma, C, the mean or a path stops being finite, which an update of a
  // state restored from a damaged log can make happen.
  void update(const std::vector<Eigen::VectorXd>& genotypes, const std::vector<double>& fitness,
              const std::vector<bool>& injected);

  // The same update from a ranking made elsewhere (CMA-ME's, by what each sample did to an
  // archive): order[k] is the index of the genotype ranked k-th, best first, and the first
  // `parents` of them (1 to lambda) are recombined with weights log(parents + 1/2) - log(i),
  // normalised, the strategy parameters following from their mu_eff (pyribs' "filter" selection
  // recombines as many as the archive took). With parents = lambda / 2 for an even lambda it is
  // update() bit for bit.
  void update_ranked(const std::vector<Eigen::VectorXd>& genotypes, std::span<const int> order,
                     const std::vector<bool>& injected, int parents);

  // C's largest eigenvalue over its smallest as last decomposed (infinite if that is not
  // positive), and its largest, for the stopping tests of pyribs' CMA-ES.
  double condition() const { return condition_; }
  double largest_eigenvalue() const { return largest_eigenvalue_; }

  // The state as one vector: mean (n), sigma, p_sigma (n), p_c (n), C (its diagonal if
  // separable, else its upper triangle column by column: n(n+1)/2) and the update count.
  std::vector<double> state() const;
  // The size of state() for n genes: 3n + 2 + n if config.separable, else 3n + 2 + n(n+1)/2.
  static int state_size(int n, const CmaesConfig& config);

 private:
  // Recomputes b_, d_ and inv_sqrt_c_ from c_ (b_ stays unused if separable), and gives C's
  // eigenvalues as computed; false, leaving d_ and inv_sqrt_c_ as they were, if C cannot be
  // decomposed (no finite, positive largest eigenvalue).
  bool decompose(Eigen::VectorXd* eigenvalues = nullptr);
  // The update of the mean, paths, step size and covariance from the `parents` best genotypes
  // in `order`, with weights log(base) - log(i).
  void recombine(const std::vector<Eigen::VectorXd>& genotypes, std::span<const int> order,
                 const std::vector<bool>& injected, int parents, double base);

  CmaesConfig config_;
  // State.
  Eigen::VectorXd mean_;
  double sigma_;
  Eigen::MatrixXd c_;  // n x n, or n x 1 (the diagonal) if separable
  Eigen::VectorXd p_c_;
  Eigen::VectorXd p_sigma_;
  std::int64_t updates_ = 0;
  // Derived from C: eigenvectors (columns of b_), standard deviations d_ (square roots of the
  // eigenvalues) and C^{-1/2} = B D^{-1} B^T (n x n, or its diagonal if separable).
  Eigen::MatrixXd b_;
  Eigen::VectorXd d_;
  Eigen::MatrixXd inv_sqrt_c_;
  double condition_ = 1, largest_eigenvalue_ = 1;
};

// The genome a genotype of the unit box stands for: each real gene scaled from [0, 1] to its
// range; each permutation block decoded from random keys (Bean 1994): its genes' coordinates are
// keys, and the block holds their indices in order of increasing key (ties by index), so any
// vector of the box decodes to a valid permutation. Aborts outside the box.
Genome decode_genotype(const Eigen::VectorXd& genotype, const GeneSpec& spec);

// A genotype that decodes to `genome`: each real gene mapped linearly from its range onto
// [0, 1]; each permutation block as keys (r + 1/2) / size for the gene at place r of the block.
Eigen::VectorXd encode_genome(const Genome& genome, const GeneSpec& spec);

class Algorithm;
struct AlgorithmContext;

// CMA-ES as an island's algorithm (the registry's "cmaes"). lambda is the island's population; the
// search starts from a mean drawn uniformly in the unit box from stream (seed, island, 0, 0,
// kInitial) with step size cmaes.sigma0. Generation g is samples p = 0..lambda-1 drawn with key
// (seed, island, g, p), repaired into the box and decoded (origin kOffspring, no parents). Each
// update takes the evaluated samples as repaired (injected where repaired) and immigrants
// (origin kMigrant) by encode_genome of their genome, as injected solutions. The state
// (Cmaes::state(), and IPOP's below) is logged every generation.
//
// IPOP (cmaes.restarts = R > 0): after each update, a search whose best fitness has not risen
// for 10 + ceil(30 n / lambda) updates, or whose largest sigma sqrt(C_ii) is below 1e-12, is
// replaced, while fewer than R restarts have happened, by a new one: mean uniform from stream
// (seed, island, g, r, kInitial) for restart r after generation g, sigma0, C = I and lambda
// population 2^r. An island still evaluates its population of walkers per generation, so one
// update of restart r spans 2^r generations, all sampled from the same distribution; the
// genotypes of the unfinished update are part of the logged state.
//
// A generation's samples are a function of the distribution and their keys, so the log may keep
// the state instead of the genomes (`[log] genomes = "keys"`): generation g is made again from
// the state logged with g - 1. Only sep-CMA-ES keeps that state small (O(n) against the full
// covariance's n(n+1)/2) for a genome of thousands of genes.
struct CmaesPlugin {
  static constexpr const char* kName = "cmaes";
  static constexpr bool kRegenerates = true;  // generation g from the state of g - 1
  using Config = CmaesConfig;
  static std::unique_ptr<Algorithm> make(const AlgorithmContext& context,
                                         const CmaesConfig& config);
};

}  // namespace evowalk
