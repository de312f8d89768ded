// Your own plant in one file: the Duffing map (Holmes, Phil. Trans. R. Soc.
// A 292, 419 (1979)) with a control u on y,
//
//     x[i+1] = y[i],    y[i+1] = -b x[i] + a y[i] - y[i]^3 + u[i],
//
// registered at run time, learned from 30 measurements and steered to its
// fixed point x* = y* = sqrt(a - b - 1). F lies in the span of the monomials
// up to order 3, so the learned model is exact and the error obeys
// e[i+1] = K e[i] (Eq. 10). The program checks that and exits non-zero
// otherwise.
//
//   build/release/examples/example_custom_plant
#include <cmath>
#include <cstdio>
#include <ngrc/ngrc.hpp>

class DuffingMap final : public ngrc::PlantBase<DuffingMap> {
 public:
  static ngrc::PlantInfo describe() {
    return {.name = "duffing-map",
            .summary = "x' = y,  y' = -b x + a y - y^3 + u",
            .reference = "Holmes, Phil. Trans. R. Soc. A 292, 419 (1979): a = 2.75, b = 0.2",
            .states = {"x", "y"},
            .controls = {"u"},
            .control_note = "u on y (additive)",
            .parameters = {{"a", 2.75, "linear gain of y"}, {"b", 0.2, "coupling to x"}},
            .region = ngrc::Region::box({-2.0, -2.0}, {2.0, 2.0})};
  }
  explicit DuffingMap(const ngrc::ParameterMap& overrides) : PlantBase(describe(), overrides) {}
  void step(std::span<const double> x, std::span<const double> u,
            std::span<double> next) const noexcept override {
    next[0] = x[1];
    next[1] = -parameter(1) * x[0] + parameter(0) * x[1] - x[1] * x[1] * x[1] + u[0];
  }
};

int main() {
  ngrc::register_plant<DuffingMap>();  // now also reachable as make_plant("duffing-map")
  const auto plant = ngrc::make_plant("duffing-map");

  // Observe x and y, predict and control y, with monomials of orders 2 and 3.
  ngrc::TrainOptions options;
  options.features = ngrc::default_feature_spec(*plant);
  options.features.outputs = {1};
  options.features.orders = {2, 3};
  options.data.train_points = 30;
  options.seed = 7;
  const ngrc::TrainResult trained = ngrc::train_model(*plant, options);
  std::printf("%s\n", trained.brief_report().c_str());
  if (!trained.ok()) return 1;

  const double k = 0.5;
  ngrc::Controller controller(*trained.model, Eigen::MatrixXd::Constant(1, 1, k));
  const auto target = ngrc::DesiredTrajectory::fixed_point(*plant, trained.model->spec(), 1);
  const double start[] = {0.3, -0.4};
  ngrc::ClosedLoopOptions loop;
  loop.steps = 40;
  const auto run = ngrc::run_closed_loop(*plant, *trained.model, controller, target, start, loop);

  // Eq. 10 from iteration 0 on (k = 1: the delay line holds X_0 exactly).
  const double e0 = run.outputs(0, 0) - run.desired(0, 0);
  double worst = 0.0;
  for (Eigen::Index i = 0; i < run.outputs.rows(); ++i) {
    const double predicted = std::pow(k, static_cast<double>(i)) * e0;
    worst = std::max(worst, std::abs(run.outputs(i, 0) - run.desired(i, 0) - predicted));
  }
  std::printf("y* = %.12f, status %s, max |e_i - K^i e_0| = %.2e\n", run.desired(0, 0),
              std::string(ngrc::to_string(run.status)).c_str(), worst);
  return (run.status == ngrc::RunStatus::ok && worst < 1e-11) ? 0 : 1;
}
