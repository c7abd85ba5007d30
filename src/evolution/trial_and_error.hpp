#pragma once

#include <span>
#include <vector>

#include "gaussian_process.hpp"

// Intelligent Trial and Error's adaptation step, the map-based Bayesian optimisation of Cully et
// al. (2015): a Gaussian process over the behaviour map, the map's fitness its prior mean; each
// trial goes to the untried cell of highest upper confidence bound, mean + kappa sd; the search
// is done once the best trial reaches alpha times the best prediction over the map.
namespace evowalk {

// A behaviour-performance map as adaptation reads it: every filled cell's elite, its descriptor
// values scaled by the map's ranges into [0, 1], and its fitness.
struct BehaviourMap {
  int dimensions = 0;
  std::vector<double> points;   // cells x dimensions
  std::vector<double> fitness;  // per cell
  int size() const { return static_cast<int>(fitness.size()); }
  std::span<const double> point(int cell) const {
    return {points.data() + static_cast<std::ptrdiff_t>(cell) * dimensions,
            static_cast<std::size_t>(dimensions)};
  }
};

struct TrialAndErrorSettings {
  GpSettings gp;
  double kappa = 0.05;  // the weight of the sd in the upper confidence bound
  double alpha = 0.9;   // done when the best trial reaches alpha x the best prediction
  bool operator==(const TrialAndErrorSettings&) const = default;
};

class TrialAndError {
 public:
  TrialAndError(const BehaviourMap& map, const TrialAndErrorSettings& settings);

  // The cell to try next: of the cells not yet tried, the highest mean + kappa sd (the lowest
  // index of equals); -1 once every cell was tried.
  int next() const;
  // The trial of `cell` measured `value`: the model and its predictions take it in.
  void tell(int cell, double value);
  // Whether the best trial reached alpha x the best mean over the map (never before a trial).
  bool done() const;

  // The model's prediction at every cell of the map, after the trials told so far.
  std::span<const double> means() const { return means_; }
  std::span<const double> sds() const { return sds_; }
  double best_prediction() const;
  double best_trial() const { return best_trial_; }

 private:
  const BehaviourMap& map_;
  TrialAndErrorSettings settings_;
  GaussianProcess process_;
  std::vector<double> means_, sds_;
  std::vector<bool> tried_;
  double best_trial_;
  int trials_ = 0;
};

}  // namespace evowalk
