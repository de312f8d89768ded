// Henon (1976) with the paper's control gains (Eq. 16-17); see henon.hpp.
#include "ngrc/core/plants/henon.hpp"

namespace ngrc {

PlantInfo HenonMap::describe(bool two) {
  PlantInfo i{
      .name = two ? "henon-mimo" : "henon",
      .summary = two ? "x' = 1 - a x^2 + y + g u1,  y' = b x + h u2"
                     : "x' = 1 - a x^2 + y + g u,  y' = b x",
      .reference = "Henon, Commun. Math. Phys. 50, 69 (1976); the paper, Eq. 16-17",
      .states = {"x", "y"},
      .controls = two ? std::vector<std::string>{"u1", "u2"} : std::vector<std::string>{"u"},
      .control_note = two ? "u1 on x (gain g), u2 on y (gain h)" : "u on x (gain g)",
      .parameters = {{"a", 1.4, "quadratic coefficient"},
                     {"b", 0.3, "contraction coefficient"},
                     {"g", 1.0, "gain of u_1 on x"}},
      .region = henon_trapping_region()};
  if (two) i.parameters.push_back({"h", 1.0, "gain of u_2 on y"});
  // c, x, y, x^2, x y, y^2 contain x' (and y', linear). With one control
  // y_i = b x_{i-1}, so two taps of x alone represent x' too (not with u2 on y).
  i.conformance.exact = {plant_features(i, {0}), plant_features(i, {0, 1})};
  if (!two) {
    FeatureSpec partial = plant_features(i, {0});
    partial.observed = {0};
    partial.taps = 2;
    i.conformance.exact.push_back(partial);
  }
  return i;
}

HenonMap::HenonMap(const ParameterMap& m, bool two, int)
    : PlantBase(describe(two), m), two_controls_(two) {}
HenonMap::HenonMap(Parameters p, bool two)
    : HenonMap(two ? ParameterMap{{"a", p.a}, {"b", p.b}, {"g", p.g}, {"h", p.h}}
                   : ParameterMap{{"a", p.a}, {"b", p.b}, {"g", p.g}},
               two, 0) {}
std::unique_ptr<Plant> HenonMap::make_mimo(const ParameterMap& m) {
  return std::unique_ptr<Plant>(new HenonMap(m, true, 0));
}
HenonMap::Parameters HenonMap::values() const {
  return {parameter(0), parameter(1), parameter(2), two_controls_ ? parameter(3) : 1.0};
}

void HenonMap::step(std::span<const double> x, std::span<const double> u,
                    std::span<double> next) const noexcept {
  const double xi = x[0];
  const double yi = x[1];
  next[0] = 1.0 - parameter(0) * xi * xi + yi + parameter(2) * u[0];
  next[1] = parameter(1) * xi + (two_controls_ ? parameter(3) * u[1] : 0.0);
}

void HenonMap::jacobian(std::span<const double> x, std::span<const double> /*u*/,
                        std::span<double> d_state, std::span<double> d_control) const {
  // Column-major: d_state = [[-2 a x, 1], [b, 0]].
  d_state[0] = -2.0 * parameter(0) * x[0];
  d_state[1] = parameter(1);
  d_state[2] = 1.0;
  d_state[3] = 0.0;
  d_control[0] = parameter(2);
  d_control[1] = 0.0;
  if (two_controls_) {
    d_control[2] = 0.0;
    d_control[3] = parameter(3);
  }
}

Region henon_trapping_region() {
  return Region::polygon({{-1.33, 0.42}, {1.32, 0.133}, {1.245, -0.14}, {-1.06, -0.5}});
}

}  // namespace ngrc

NGRC_BUILTIN_PLANTS(henon) {
  ngrc::register_plant<ngrc::HenonMap>();
  ngrc::register_plant(ngrc::HenonMap::describe(true), &ngrc::HenonMap::make_mimo);
}
