#include "ngrc/core/region.hpp"

#include <algorithm>
#include <cassert>

#include "ngrc/core/error.hpp"

namespace ngrc {

Region Region::box(std::vector<double> lower, std::vector<double> upper) {
  if (lower.size() != upper.size() || lower.empty()) {
    throw InputError("region: box bounds must be non-empty and of equal length");
  }
  for (std::size_t k = 0; k < lower.size(); ++k) {
    if (!(lower[k] < upper[k])) {
      throw InputError("region: box lower bound must be below the upper bound in component " +
                       std::to_string(k));
    }
  }
  Region r;
  r.lower_ = std::move(lower);
  r.upper_ = std::move(upper);
  return r;
}

Region Region::polygon(std::vector<Vertex> vertices, std::vector<double> rest_lower,
                       std::vector<double> rest_upper) {
  if (vertices.size() < 3) throw InputError("region: a polygon needs at least 3 vertices");
  if (rest_lower.size() != rest_upper.size()) {
    throw InputError("region: the bounds of the components beyond the polygon differ in length");
  }
  for (std::size_t k = 0; k < rest_lower.size(); ++k) {
    if (!(rest_lower[k] < rest_upper[k])) {
      throw InputError("region: lower bound must be below the upper bound in component " +
                       std::to_string(k + 2));
    }
  }
  Region r;
  r.lower_ = {vertices[0].x, vertices[0].y};
  r.upper_ = r.lower_;
  for (const auto& v : vertices) {
    r.lower_[0] = std::min(r.lower_[0], v.x);
    r.lower_[1] = std::min(r.lower_[1], v.y);
    r.upper_[0] = std::max(r.upper_[0], v.x);
    r.upper_[1] = std::max(r.upper_[1], v.y);
  }
  r.lower_.insert(r.lower_.end(), rest_lower.begin(), rest_lower.end());
  r.upper_.insert(r.upper_.end(), rest_upper.begin(), rest_upper.end());
  r.vertices_ = std::move(vertices);
  const std::size_t n = r.vertices_.size();
  for (std::size_t i = 0, j = n - 1; i < n; j = i++) {
    const Vertex& a = r.vertices_[i];
    const Vertex& b = r.vertices_[j];
    r.edges_.push_back({a.x, a.y, b.y, (b.x - a.x) / (b.y - a.y)});
  }
  return r;
}

bool Region::contains(std::span<const double> x) const {
  assert(static_cast<int>(x.size()) == dimension());
  if (!is_polygon()) {
    for (std::size_t k = 0; k < x.size(); ++k) {
      if (!(x[k] >= lower_[k] && x[k] <= upper_[k])) return false;
    }
    return true;
  }
  for (std::size_t k = 2; k < x.size(); ++k) {
    if (!(x[k] >= lower_[k] && x[k] <= upper_[k])) return false;
  }
  // Even-odd ray casting along +x: the edges that straddle py, crossed
  // where the ray meets them, x_cross = a.x + (py - a.y) (b.x - a.x) /
  // (b.y - a.y), with the inverse slope divided once, when the region is
  // made. Without branches: x_cross is computed for every edge (inf or NaN
  // for one that does not straddle, and then not used), so the test does
  // not depend on predicting which edges straddle the point.
  const double px = x[0];
  const double py = x[1];
  bool inside = false;
  for (const Edge& e : edges_) {
    const bool straddles = (e.ay > py) != (e.by > py);
    const double x_cross = e.ax + (py - e.ay) * e.inverse_slope;
    const bool crossed = px < x_cross;
    inside = inside != (straddles & crossed);
  }
  return inside;
}

void Region::sample(Rng& rng, std::span<double> out) const {
  assert(static_cast<int>(out.size()) == dimension());
  do {
    for (std::size_t k = 0; k < out.size(); ++k) out[k] = rng.uniform(lower_[k], upper_[k]);
  } while (!contains(out));
}

}  // namespace ngrc
