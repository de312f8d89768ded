// A consumer of ngrc::core alone: learn the Henon map from 10 points and
// steer it from the fixed point P_U1 to P_U2 with K = 0.9 (the paper's Fig. 4).
//
// Exits 0 only if the relative error |x_i - x_U2| / |x_U2| first drops below
// 1 % at iteration 48, the paper's number. Why 48: a model that represents
// the map exactly (10 clean points, alpha = 0) makes the tracking error obey
// e_{i+1} = K e_i (Eq. 10), so e_i = K^i e_0 with e_0 = x_U1 - x_U2 = 1.7627
// and |x_U2| = 1.1314, and the first i with 0.9^i 1.7627 / 1.1314 < 0.01 is
//
//     i > ln(0.01 * 1.1314 / 1.7627) / ln(0.9) = 47.92,   i.e. i = 48.
//
// The program computes that count from the fixed points it finds and
// compares both the formula and the simulation with 48.
#include <cmath>
#include <cstdio>
#include <ngrc/ngrc.hpp>
#include <span>

int main() {
  const auto plant = ngrc::make_plant("henon");  // a = 1.4, b = 0.3, g = 1

  // M_train = 10, u ~ N(0, 0.1^2), no noise, alpha = 0; features u, c, x, y,
  // x^2, x*y, y^2 (the defaults are the paper's).
  ngrc::TrainOptions options;
  options.seed = 7;
  const ngrc::TrainResult trained = ngrc::train_model(*plant, options);
  if (!trained.ok()) {
    std::fprintf(stderr, "consumer: training failed: %s\n", trained.brief_report().c_str());
    return 1;
  }
  const ngrc::Model& model = *trained.model;
  std::printf("consumer: %s\n", trained.brief_report().c_str());

  // Start at P_U1, target x_des = x_U2 (the model's only output is x).
  const Eigen::VectorXd x_u1 = ngrc::find_orbit(*plant, 1, 1).points.row(0).transpose();
  const Eigen::VectorXd x_u2 = ngrc::find_orbit(*plant, 1, 2).points.row(0).transpose();
  const ngrc::DesiredTrajectory target(Eigen::MatrixXd::Constant(1, 1, x_u2(0)), "x_U2");

  constexpr double kGain = 0.9;
  ngrc::Controller controller(model, Eigen::MatrixXd::Constant(1, 1, kGain));
  ngrc::ClosedLoopOptions loop;
  loop.steps = 150;
  const ngrc::ClosedLoopResult run = ngrc::run_closed_loop(
      *plant, model, controller, target, std::span<const double>(x_u1.data(), x_u1.size()), loop);
  if (run.status != ngrc::RunStatus::ok) {
    std::fprintf(stderr, "consumer: the closed loop diverged\n");
    return 1;
  }

  // The first iteration i >= 1 with relative error below 1 %, simulated and
  // from Eq. 10.
  constexpr double kThreshold = 0.01;
  int simulated = -1;
  for (std::size_t i = 1; i < run.relative_error.size(); ++i) {
    if (run.relative_error[i] < kThreshold) {
      simulated = static_cast<int>(i);
      break;
    }
  }
  const double e0 = std::abs(x_u1(0) - x_u2(0));
  const int predicted = static_cast<int>(std::floor(std::log(kThreshold * std::abs(x_u2(0)) / e0) /
                                                    std::log(kGain))) +
                        1;
  std::printf(
      "consumer: e_0 = %.4f, |x_U2| = %.4f; relative error < 1%% first at iteration %d "
      "(Eq. 10: %d, paper: 48)\n",
      e0, std::abs(x_u2(0)), simulated, predicted);
  return simulated == 48 && predicted == 48 ? 0 : 1;
}
