// Regions of state space: where training initial conditions are drawn and
// what counts as "escaped" while training data are generated (Sec. VI A).
#pragma once

#include <span>
#include <string>
#include <vector>

#include "ngrc/core/random.hpp"

namespace ngrc {

/// A region of R^n given either as a simple polygon in state components 0 and
/// 1 (the other components, if any, in a box) or as an axis-aligned box.
class Region {
 public:
  struct Vertex {
    double x;
    double y;
  };

  /// An axis-aligned box [lower_k, upper_k] in every component.
  static Region box(std::vector<double> lower, std::vector<double> upper);
  /// A simple polygon (vertices in order, not closed) in state components
  /// (0, 1). Further components, if any, lie in the box [rest_lower_k,
  /// rest_upper_k] (a prism), e.g. the double scroll's band |V1 - V2| <= 1 in
  /// (V1, V2) with I in a range.
  static Region polygon(std::vector<Vertex> vertices, std::vector<double> rest_lower = {},
                        std::vector<double> rest_upper = {});

  [[nodiscard]] int dimension() const { return static_cast<int>(lower_.size()); }
  [[nodiscard]] bool is_polygon() const { return !vertices_.empty(); }
  [[nodiscard]] const std::vector<Vertex>& vertices() const { return vertices_; }
  [[nodiscard]] const std::vector<double>& lower() const { return lower_; }
  [[nodiscard]] const std::vector<double>& upper() const { return upper_; }

  /// Point-in-region test (even-odd rule for polygons; points on an edge may
  /// fall either way).
  [[nodiscard]] bool contains(std::span<const double> x) const;
  /// A point drawn uniformly from the region (rejection from the bounding
  /// box for a polygon).
  void sample(Rng& rng, std::span<double> out) const;

 private:
  // Edge k joins vertex k (a) to vertex k - 1 (b, cyclically), with the
  // inverse slope (b.x - a.x) / (b.y - a.y) (inf or NaN for a horizontal
  // edge, which no ray straddles): what contains() reads of it.
  struct Edge {
    double ax;
    double ay;
    double by;
    double inverse_slope;
  };
  std::vector<Vertex> vertices_;
  std::vector<Edge> edges_;
  std::vector<double> lower_;
  std::vector<double> upper_;
};

}  // namespace ngrc
