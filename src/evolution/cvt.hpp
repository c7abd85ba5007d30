#pragma once

#include <cstdint>
#include <span>
#include <vector>

// The cells of a centroidal Voronoi tessellation (CVT) of a box, as CVT-MAP-Elites (Vassiliades,
// Chatzilygeroudis and Mouret, "Using centroidal Voronoi tessellations to scale up the
// multidimensional archive of phenotypic elites algorithm", 2018) lays out its archive: a cell
// is the region nearest to one centre, and the centres are k-means (Lloyd's iterations) of
// points drawn uniformly in the box, so that the cells are of about equal volume however many
// dimensions the box has.
namespace evowalk {

// Centres of `cells` cells over the box [lower, upper] (one entry per dimension), row-major
// (cells x dimensions): Lloyd's k-means of `samples` points drawn uniformly in the box from the
// streams (seed, 0, 0, s, kCentroids), started from the first `cells` of them, for `iterations`
// iterations or until no point changes cell. A pure function of its arguments: the same bits on
// every rank and thread.
std::vector<double> cvt_centres(int cells, std::span<const double> lower,
                                std::span<const double> upper, int samples, int iterations,
                                std::uint64_t seed);

// The nearest of a set of centres to a point, by squared Euclidean distance summed over the
// dimensions in order, ties to the lowest index: the answer a scan of every centre gives, found
// through a k-d tree.
class NearestCentre {
 public:
  // `centres` row-major, cells x `dimensions`; kept by reference, so it must outlive this.
  NearestCentre(std::span<const double> centres, int dimensions);

  // The index of the centre nearest to `point` (`dimensions` values).
  int operator()(const double* point) const;

 private:
  struct Node {
    int centre;      // the centre this node splits at
    int axis;        // the dimension it splits
    int below = -1;  // nodes of the centres at or below it along `axis` (-1: none)
    int above = -1;
  };
  int build(std::vector<int>& order, std::size_t first, std::size_t last, int depth);
  void search(int node, const double* point, int& best, double& best_distance) const;
  double distance(int centre, const double* point) const;

  std::span<const double> centres_;
  int dimensions_;
  std::vector<Node> nodes_;
  int root_ = -1;
};

}  // namespace evowalk
