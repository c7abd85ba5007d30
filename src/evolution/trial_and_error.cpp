#include "trial_and_error.hpp"

#include <algorithm>
#include <limits>

#include "check.hpp"

namespace evowalk {

TrialAndError::TrialAndError(const BehaviourMap& map, const TrialAndErrorSettings& settings)
    : map_(map),
      settings_(settings),
      process_(map.dimensions, settings.gp),
      tried_(static_cast<std::size_t>(map.size()), false),
      best_trial_(-std::numeric_limits<double>::infinity()) {
  EVOWALK_CHECK(std::ssize(map.points) == std::ptrdiff_t{map.size()} * map.dimensions);
  for (int c = 0; c < map.size(); ++c) {
    const GaussianProcess::Prediction p = process_.predict(map.point(c), map.fitness[c]);
    means_.push_back(p.mean);
    sds_.push_back(p.sd);
  }
}

int TrialAndError::next() const {
  int chosen = -1;
  double best = -std::numeric_limits<double>::infinity();
  for (int c = 0; c < map_.size(); ++c) {
    if (tried_[c]) continue;
    const double bound = means_[c] + settings_.kappa * sds_[c];
    if (chosen < 0 || bound > best) chosen = c, best = bound;
  }
  return chosen;
}

void TrialAndError::tell(int cell, double value) {
  EVOWALK_CHECK(cell >= 0 && cell < map_.size());
  tried_[cell] = true;
  ++trials_;
  best_trial_ = std::max(best_trial_, value);
  process_.observe(map_.point(cell), map_.fitness[cell], value);
  for (int c = 0; c < map_.size(); ++c) {
    const GaussianProcess::Prediction p = process_.predict(map_.point(c), map_.fitness[c]);
    means_[c] = p.mean;
    sds_[c] = p.sd;
  }
}

double TrialAndError::best_prediction() const {
  return means_.empty() ? std::numeric_limits<double>::quiet_NaN()
                        : *std::max_element(means_.begin(), means_.end());
}

bool TrialAndError::done() const {
  return trials_ > 0 && best_trial_ >= settings_.alpha * best_prediction();
}

}  // namespace evowalk
