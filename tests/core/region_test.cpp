// Regions (region.hpp) and the Henon trapping region of Henon (1976), Fig. 3:
// the quadrilateral A(-1.33, 0.42), B(1.32, 0.133), C(1.245, -0.14),
// D(-1.06, -0.5), mapped into itself by the Henon map at a = 1.4, b = 0.3.
#include "ngrc/core/region.hpp"

#include <gtest/gtest.h>
#include <array>
#include <cmath>
#include <vector>

#include "ngrc/core/error.hpp"
#include "ngrc/core/plants/henon.hpp"
#include "ngrc/core/random.hpp"

namespace {

using ngrc::InputError;
using ngrc::Region;

bool contains(const Region& r, double x, double y) {
  const std::array<double, 2> p{x, y};
  return r.contains(p);
}

// ---- error paths -----------------------------------------------------------

TEST(RegionErrors, BoxNeedsEqualNonEmptyOrderedBounds) {
  EXPECT_THROW((void)Region::box({}, {}), InputError);
  EXPECT_THROW((void)Region::box({0.0}, {1.0, 2.0}), InputError);
  EXPECT_THROW((void)Region::box({0.0, 1.0}, {1.0, 1.0}), InputError);  // empty in component 1
  EXPECT_THROW((void)Region::box({2.0}, {1.0}), InputError);
  EXPECT_THROW((void)Region::box({std::nan("")}, {1.0}), InputError);
}

TEST(RegionErrors, PolygonNeedsThreeVertices) {
  EXPECT_THROW((void)Region::polygon({}), InputError);
  EXPECT_THROW((void)Region::polygon({{0, 0}, {1, 1}}), InputError);
}

// ---- the Henon trapping region ---------------------------------------------

TEST(HenonTrappingRegion, HasHenonsVerticesAndBoundingBox) {
  const Region r = ngrc::henon_trapping_region();
  ASSERT_TRUE(r.is_polygon());
  ASSERT_EQ(r.vertices().size(), 4U);
  const std::array<Region::Vertex, 4> henon{
      {{-1.33, 0.42}, {1.32, 0.133}, {1.245, -0.14}, {-1.06, -0.5}}};
  for (std::size_t k = 0; k < 4; ++k) {
    EXPECT_EQ(r.vertices()[k].x, henon[k].x);
    EXPECT_EQ(r.vertices()[k].y, henon[k].y);
  }
  EXPECT_EQ(r.dimension(), 2);
  EXPECT_EQ(r.lower(), (std::vector<double>{-1.33, -0.5}));
  EXPECT_EQ(r.upper(), (std::vector<double>{1.32, 0.42}));
}

TEST(HenonTrappingRegion, PointInPolygon) {
  const Region r = ngrc::henon_trapping_region();
  // Paper, Fig. 2 caption: P_U1 lies inside, P_U2 outside; the period-4
  // orbit is on the attractor, inside.
  EXPECT_TRUE(contains(r, 0.63135, 0.18941));
  EXPECT_FALSE(contains(r, -1.13135, -0.33941));
  EXPECT_TRUE(contains(r, 0.638194, -0.21203));
  EXPECT_TRUE(contains(r, 0.217762, 0.191458));
  EXPECT_TRUE(contains(r, 1.12507, 0.0653285));
  EXPECT_TRUE(contains(r, -0.706767, 0.337521));
  // The starts of Sec. VI B: (0, 0) and (-1, 0) are inside.
  EXPECT_TRUE(contains(r, 0.0, 0.0));
  EXPECT_TRUE(contains(r, -1.0, 0.0));
  // The arbitrary targets +-1.5 are outside (paper: "Both of these points are
  // outside of the trapping region").
  EXPECT_FALSE(contains(r, 1.5, 0.0));
  EXPECT_FALSE(contains(r, -1.5, 0.0));
  // Inside the bounding box but outside the quadrilateral: near the corners
  // of the box that the slanted edges cut off.
  EXPECT_FALSE(contains(r, 1.3, 0.4));
  EXPECT_FALSE(contains(r, -1.3, -0.45));
  EXPECT_FALSE(contains(r, 0.0, 1.0));
  EXPECT_FALSE(contains(r, 0.0, -0.6));
  // Just inside / outside edge AB at its midpoint (-0.005, 0.2765); the edge
  // has slope (0.133 - 0.42)/(1.32 + 1.33), so moving along y is enough.
  EXPECT_TRUE(contains(r, -0.005, 0.2765 - 1e-9));
  EXPECT_FALSE(contains(r, -0.005, 0.2765 + 1e-9));
}

TEST(HenonTrappingRegion, IsMappedIntoItselfByTheHenonMap) {
  // Henon (1976): F(R) lies inside R. Check on a grid of points of R.
  const Region r = ngrc::henon_trapping_region();
  const ngrc::HenonMap henon({}, false);
  const std::array<double, 1> u{0.0};
  int inside = 0;
  constexpr int kN = 120;
  for (int i = 0; i <= kN; ++i) {
    for (int j = 0; j <= kN; ++j) {
      const std::array<double, 2> p{-1.33 + 2.65 * i / kN, -0.5 + 0.92 * j / kN};
      if (!r.contains(p)) continue;
      ++inside;
      std::array<double, 2> q{};
      henon.step(p, u, q);
      EXPECT_TRUE(r.contains(q)) << "(" << p[0] << ", " << p[1] << ") -> (" << q[0] << ", " << q[1]
                                 << ")";
    }
  }
  EXPECT_GT(inside, 5000);
}

TEST(HenonTrappingRegion, SamplesUniformlyInside) {
  // Uniform sampling: every point is inside, and the sample mean approaches
  // the polygon's centroid (shoelace formula).
  const Region r = ngrc::henon_trapping_region();
  const auto& v = r.vertices();
  double area2 = 0.0;
  double cx = 0.0;
  double cy = 0.0;
  for (std::size_t i = 0; i < v.size(); ++i) {
    const auto& a = v[i];
    const auto& b = v[(i + 1) % v.size()];
    const double cross = a.x * b.y - b.x * a.y;
    area2 += cross;
    cx += (a.x + b.x) * cross;
    cy += (a.y + b.y) * cross;
  }
  cx /= 3.0 * area2;
  cy /= 3.0 * area2;
  ngrc::Rng rng(11);
  constexpr int kDraws = 40000;
  double mx = 0.0;
  double my = 0.0;
  for (int i = 0; i < kDraws; ++i) {
    std::array<double, 2> p{};
    r.sample(rng, p);
    ASSERT_TRUE(r.contains(p));
    mx += p[0];
    my += p[1];
  }
  // The coordinates spread over ~2.65 and ~0.92: their standard deviations
  // are below 0.8 and 0.3, so 5-sigma bands are 5 * 0.8/sqrt(N) etc.
  EXPECT_NEAR(mx / kDraws, cx, 5.0 * 0.8 / std::sqrt(kDraws));
  EXPECT_NEAR(my / kDraws, cy, 5.0 * 0.3 / std::sqrt(kDraws));
}

// ---- other polygons ------------------------------------------------------------

// A U: the square [0, 3]^2 less the notch [1, 2] x [1, 3], so it is not
// convex and has horizontal edges (y = 0, 1 and 3).
Region u_shape() {
  return Region::polygon({{0, 0}, {3, 0}, {3, 3}, {2, 3}, {2, 1}, {1, 1}, {1, 3}, {0, 3}});
}

TEST(PolygonRegion, NonConvexWithHorizontalEdges) {
  const Region r = u_shape();
  EXPECT_TRUE(contains(r, 0.5, 2.0));   // left arm
  EXPECT_TRUE(contains(r, 2.5, 2.0));   // right arm
  EXPECT_TRUE(contains(r, 1.5, 0.5));   // the base
  EXPECT_FALSE(contains(r, 1.5, 2.0));  // the notch
  EXPECT_FALSE(contains(r, 3.5, 0.5));  // right of the box
  EXPECT_FALSE(contains(r, -0.5, 0.5));
  EXPECT_FALSE(contains(r, 1.5, 3.5));  // above
  // On the level of the notch's floor, y = 1, in the left arm: the ray
  // along +x crosses the edges at x = 1, 2 and 3 (the horizontal edge of the
  // floor does not count), three crossings: inside.
  EXPECT_TRUE(contains(r, 0.5, 1.0));
  // NaN in either coordinate is outside.
  EXPECT_FALSE(contains(r, std::nan(""), 0.5));
  EXPECT_FALSE(contains(r, 0.5, std::nan("")));
}

// The even-odd rule as written in the textbooks: for each edge that
// straddles the ray's y, the x where the ray meets it, one branch each.
// `on_edge` is set when the point lies exactly on a straddling edge whose
// inverse slope dx / dy is not a double: there the rounding of x_cross
// decides, and contains() (which divides by the slope once, when the region
// is made) may round the other way.
bool naive_contains(const std::vector<Region::Vertex>& v, double px, double py, bool& on_edge) {
  bool inside = false;
  on_edge = false;
  for (std::size_t i = 0, j = v.size() - 1; i < v.size(); j = i++) {
    if ((v[i].y > py) != (v[j].y > py)) {
      const double dx = v[j].x - v[i].x;
      const double dy = v[j].y - v[i].y;
      // Exact on the grids below (multiples of 1/64 of moderate size), and
      // the residual of the rounded inverse slope by a fused multiply-add.
      const bool inexact_slope = std::fma(dx / dy, dy, -dx) != 0.0;
      on_edge = on_edge || (inexact_slope && (px - v[i].x) * dy == (py - v[i].y) * dx);
      const double x_cross = v[i].x + (py - v[i].y) * dx / dy;
      if (px < x_cross) inside = !inside;
    }
  }
  return inside;
}

// Region::contains (branch-free, on precomputed edges) gives the textbook
// rule's answer on random polygons of 3 to 12 vertices on a grid of
// quarters, many edges horizontal or vertical, and on points of that grid
// and of the grid shifted by an eighth: y ties with the vertices and exact
// crossings of the edges whose inverse slope is a double (vertical ones,
// slopes 1, 2, 1/2, ...) included. Points exactly on the other edges may fall
// either way (region.hpp) and are only counted.
TEST(PolygonRegion, ContainsIsTheEvenOddRuleOnRandomPolygons) {
  ngrc::Rng rng(20261222);
  const auto quarter = [&] { return std::floor(rng.uniform(-8.0, 8.0)) / 4.0; };
  int inside = 0;
  int points = 0;
  int on_edges = 0;
  for (int poly = 0; poly < 200; ++poly) {
    std::vector<Region::Vertex> v(3 + static_cast<std::size_t>(rng.uniform() * 10.0));
    for (auto& p : v) p = {quarter(), quarter()};
    const Region r = Region::polygon(v);
    for (int k = 0; k < 200; ++k) {
      const double shift = k % 2 == 0 ? 0.0 : 0.125;
      const double px = quarter() + shift;
      const double py = quarter() + shift;
      bool on_edge = false;
      const bool expected = naive_contains(v, px, py, on_edge);
      ++points;
      inside += expected ? 1 : 0;
      if (on_edge) {
        ++on_edges;
        continue;
      }
      ASSERT_EQ(contains(r, px, py), expected)
          << "polygon " << poly << ", point " << px << ", " << py;
    }
  }
  // Both answers were exercised, and the points on edges are few.
  EXPECT_GT(inside, points / 20);
  EXPECT_LT(inside, points - points / 20);
  EXPECT_GT(on_edges, 0);
  EXPECT_LT(on_edges, points / 50);
}

// ---- boxes -------------------------------------------------------------------

TEST(BoxRegion, ContainsIsClosedAndSamplesInside) {
  const Region r = Region::box({-1.0, 0.0, 2.0}, {1.0, 0.5, 3.0});
  EXPECT_FALSE(r.is_polygon());
  EXPECT_EQ(r.dimension(), 3);
  const std::array<double, 3> corner{-1.0, 0.5, 3.0};
  const std::array<double, 3> out{0.0, 0.6, 2.5};
  const std::array<double, 3> nan{std::nan(""), 0.1, 2.5};
  EXPECT_TRUE(r.contains(corner));
  EXPECT_FALSE(r.contains(out));
  EXPECT_FALSE(r.contains(nan));
  ngrc::Rng rng(3);
  for (int i = 0; i < 1000; ++i) {
    std::array<double, 3> p{};
    r.sample(rng, p);
    EXPECT_TRUE(r.contains(p));
  }
}

}  // namespace
