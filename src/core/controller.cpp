#include "ngrc/core/controller.hpp"

#include <fmt/format.h>
#include <Eigen/SVD>
#include <sstream>

#include "ngrc/core/error.hpp"
#include "ngrc/core/io.hpp"

namespace ngrc {

Controller::Controller(const Model& model, Eigen::MatrixXd gain, ControllerOptions options)
    : model_(&model), k_(std::move(gain)) {
  const int d_out = model.spec().output_dim();
  if (k_.rows() != d_out || k_.cols() != d_out) {
    throw InputError(fmt::format("gain K must be {0} x {0} for {0} output(s), got {1} x {2}", d_out,
                                 k_.rows(), k_.cols()));
  }
  if (!k_.allFinite()) throw InputError("gain K must be finite");
  const Eigen::MatrixXd wu = model.control_weights();
  const Eigen::JacobiSVD<Eigen::MatrixXd> svd(wu, Eigen::ComputeFullU | Eigen::ComputeFullV);
  const Eigen::VectorXd& s = svd.singularValues();
  const double smax = s(0);
  const double smin = s(s.size() - 1);
  condition_ = smin > 0.0 ? smax / smin : std::numeric_limits<double>::infinity();
  if (!(smin >= options.min_singular_value) || !(condition_ <= options.max_condition)) {
    std::ostringstream w;
    w << wu.format(
        Eigen::IOFormat(Eigen::FullPrecision, Eigen::DontAlignCols, ", ", "; ", "", "", "[", "]"));
    throw InputError(fmt::format(
        "the learned control weights W_u = {} are too small to act through (smallest singular "
        "value {:.3g}, condition number {:.3g}; need >= {:.3g} and <= {:.3g})",
        w.str(), smin, condition_, options.min_singular_value, options.max_condition));
  }
  // W_u^+ = V S^{-1} U^T, safe now that S is bounded away from zero.
  const Eigen::Index r = s.size();
  pinv_ = svd.matrixV().leftCols(r) * s.cwiseInverse().asDiagonal() *
          svd.matrixU().leftCols(r).transpose();
  f_hat_.assign(static_cast<std::size_t>(d_out), 0.0);
  residual_.assign(static_cast<std::size_t>(d_out), 0.0);
}

void Controller::compute(std::span<const double> state_features, std::span<const double> y,
                         std::span<const double> y_des, std::span<const double> y_des_next,
                         std::span<double> u) noexcept {
  model_->predict_free(state_features, f_hat_);
  const Eigen::Index d_out = k_.rows();
  if (d_out == 1 && pinv_.rows() == 1) {  // the paper's single-input, single-output case
    u[0] = pinv_(0, 0) * (y_des_next[0] - f_hat_[0] + k_(0, 0) * (y[0] - y_des[0]));
    return;
  }
  for (Eigen::Index r = 0; r < d_out; ++r) {
    double ke = 0.0;
    for (Eigen::Index c = 0; c < d_out; ++c) {
      ke += k_(r, c) * (y[static_cast<std::size_t>(c)] - y_des[static_cast<std::size_t>(c)]);
    }
    residual_[static_cast<std::size_t>(r)] =
        y_des_next[static_cast<std::size_t>(r)] - f_hat_[static_cast<std::size_t>(r)] + ke;
  }
  for (Eigen::Index k = 0; k < pinv_.rows(); ++k) {
    double acc = 0.0;
    for (Eigen::Index r = 0; r < d_out; ++r) {
      acc += pinv_(k, r) * residual_[static_cast<std::size_t>(r)];
    }
    u[static_cast<std::size_t>(k)] = acc;
  }
}

Eigen::MatrixXd parse_gain(std::string_view text, int output_dim, std::string_view what) {
  std::vector<std::vector<double>> rows;
  std::size_t start = 0;
  while (true) {
    const std::size_t end = text.find(';', start);
    const std::string_view row_text =
        text.substr(start, end == std::string_view::npos ? text.npos : end - start);
    std::vector<double> row;
    std::size_t p = 0;
    while (true) {
      const std::size_t comma = row_text.find(',', p);
      row.push_back(parse_finite_double(
          row_text.substr(p, comma == std::string_view::npos ? row_text.npos : comma - p), what));
      if (comma == std::string_view::npos) break;
      p = comma + 1;
    }
    rows.push_back(std::move(row));
    if (end == std::string_view::npos) break;
    start = end + 1;
  }
  if (rows.size() == 1 && rows[0].size() == 1) {
    return rows[0][0] * Eigen::MatrixXd::Identity(output_dim, output_dim);
  }
  const auto n = static_cast<int>(rows.size());
  for (const auto& row : rows) {
    if (static_cast<int>(row.size()) != n) {
      throw InputError(
          fmt::format("{}: '{}' is not a square matrix (rows separated by ';')", what, text));
    }
  }
  if (n != output_dim) {
    throw InputError(fmt::format("{}: '{}' is {} x {}, but there are {} output(s)", what, text, n,
                                 n, output_dim));
  }
  Eigen::MatrixXd k(n, n);
  for (int r = 0; r < n; ++r) {
    for (int c = 0; c < n; ++c)
      k(r, c) = rows[static_cast<std::size_t>(r)][static_cast<std::size_t>(c)];
  }
  return k;
}

}  // namespace ngrc
