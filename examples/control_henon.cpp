// Learn the Henon map from ten measurements and steer it from the unstable
// fixed point P_U1 to the unstable fixed point P_U2 (the paper's Fig. 4).
//
//   build/release/examples/example_control_henon
//
// With a perfectly learned model the tracking error obeys e[i+1] = K e[i]
// (Eq. 10), so with K = 0.9 the relative error first drops below 1 % at
// iteration 48. The program checks that and exits non-zero otherwise.
#include <cmath>
#include <cstdio>
#include <ngrc/ngrc.hpp>

int main() {
  // 1. The plant: the Henon map with the paper's a = 1.4, b = 0.3, g = 1.
  const auto plant = ngrc::make_plant("henon");

  // 2. Train: M_train = 10 points, u ~ N(0, 0.1^2), no noise, alpha = 0, and
  //    the paper's features u, c, x, y, x^2, x*y, y^2.
  ngrc::TrainOptions options;
  options.seed = 42;
  const ngrc::TrainResult trained = ngrc::train_model(*plant, options);
  if (!trained.ok()) {
    std::fprintf(stderr, "%s\n", trained.brief_report().c_str());
    return 1;
  }
  const ngrc::Model& model = *trained.model;
  std::printf("%s\n", trained.brief_report().c_str());
  for (std::size_t j = 0; j < model.feature_names().size(); ++j) {
    std::printf("  W[%-4s] = %+.15f\n", model.feature_names()[j].c_str(),
                model.weights()(0, static_cast<Eigen::Index>(j)));
  }

  // 3. The controller of Eq. 8 with gain K = 0.9, the target x_des = x_U2,
  //    and the start at P_U1.
  ngrc::Controller controller(model, Eigen::MatrixXd::Constant(1, 1, 0.9));
  const auto target = ngrc::DesiredTrajectory::fixed_point(*plant, model.spec(), 2);
  const Eigen::VectorXd x0 = ngrc::find_orbit(*plant, 1, 1).points.row(0).transpose();

  // 4. Run 150 iterations.
  ngrc::ClosedLoopOptions loop;
  loop.steps = 150;
  const ngrc::ClosedLoopResult run = ngrc::run_closed_loop(*plant, model, controller, target,
                                                           std::span(x0.data(), x0.size()), loop);

  const auto first = run.first_below(0.01);
  std::printf("status %s, relative error < 1%% first at iteration %d (Eq. 10 predicts 48)\n",
              std::string(ngrc::to_string(run.status)).c_str(), first.value_or(-1));
  // Eq. 10: e_i = K^i e_0 for a perfectly learned model.
  const double e0 = run.outputs(0, 0) - run.desired(0, 0);
  double worst = 0.0;
  for (Eigen::Index i = 0; i < run.outputs.rows(); ++i) {
    const double predicted = std::pow(0.9, static_cast<double>(i)) * e0;
    worst = std::max(worst, std::abs(run.outputs(i, 0) - run.desired(i, 0) - predicted));
  }
  std::printf("max |e_i - K^i e_0| = %.2e\n", worst);
  return (run.status == ngrc::RunStatus::ok && first == 48 && worst < 1e-11) ? 0 : 1;
}
