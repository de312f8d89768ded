#include "ngrc/core/batch_closed_loop.hpp"

#include <fmt/format.h>
#include <algorithm>
#include <bit>
#include <cmath>
#include <limits>
#include <optional>
#include <type_traits>
#include <utility>

#include "ngrc/core/error.hpp"
#include "ngrc/core/expression.hpp"
#include "ngrc/core/plants/henon.hpp"
#include "ngrc/core/random.hpp"

namespace ngrc {

namespace {

// The paper's shape, one step of every lane (see run_block). The arrays are
// parameters, each __restrict, so that GCC vectorises the loop without
// run-time alias checks: reached through a struct of pointers they needed 27,
// more than it versions a loop for (--param
// vect-max-version-for-alias-checks=10), and the loop stayed scalar.
template <bool Increment>
void paper_lanes(std::size_t n, const double* __restrict xs, const double* __restrict ys,
                 const double* __restrict yo, const double* __restrict w0,
                 const double* __restrict w1, const double* __restrict w2,
                 const double* __restrict w3, const double* __restrict w4,
                 const double* __restrict w5, const double* __restrict kk,
                 const double* __restrict pi, const double* __restrict yd,
                 const double* __restrict ydn, double* __restrict n0, double* __restrict n1,
                 double c, double a, double b, double g) noexcept {
  for (std::size_t l = 0; l < n; ++l) {
    const double xi = xs[l];
    const double yi = ys[l];
    // Model::predict_free's two accumulators over c, x, y, x^2, x*y, y^2.
    double even = 0.0;
    double odd = 0.0;
    even += w0[l] * c;
    odd += w1[l] * xi;
    even += w2[l] * yi;
    odd += w3[l] * (xi * xi);
    even += w4[l] * (xi * yi);
    odd += w5[l] * (yi * yi);
    const double f = even + odd;
    // Controller::compute, SISO.
    const double ke = kk[l] * (yo[l] - yd[l]);
    const double u = Increment ? pi[l] * (ydn[l] - yo[l] - f + ke) : pi[l] * (ydn[l] - f + ke);
    // HenonMap::step with one control.
    n0[l] = 1.0 - a * xi * xi + yi + g * u;
    n1[l] = b * xi + 0.0;
  }
}

}  // namespace

struct BatchClosedLoop::Impl {
  std::unique_ptr<Plant> plant;
  FeatureSpec spec;
  std::optional<PlantCompatibility> compatibility;  // of spec on plant, read once
  std::vector<Expression> terms;
  std::vector<int> mono_index, mono_offset;  // as FeatureBuilder
  int steps = 0;
  double bound = 0.0;  // min(divergence_bound, DBL_MAX): |v| <= bound is "finite and in bounds"
  ControlMetrics metrics;
  bool henon = false;  // the SoA Henon step applies
  double a = 0.0, b = 0.0, g = 0.0;
  std::vector<DesiredTrajectory> targets;
  // The trajectories, slot-major in flat arrays (no allocation per slot):
  // slot s has W_X (d_out x n_x, row-major) at slot_w[s * sw], K (d_out x d_out,
  // row-major) at slot_gain[s * sg], W_u^+ (d_u x d_out, row-major) at
  // slot_pinv[s * sp], x0 and sigma_d (d_s each; zeros: no noise) at s * d_s.
  std::size_t sw = 0, sg = 0, sp = 0, sx = 0;
  std::vector<double> slot_w, slot_gain, slot_pinv, slot_x0, slot_sigma;
  std::vector<std::uint64_t> slot_seed;
  std::vector<int> slot_target;
  std::vector<unsigned char> slot_filled;

  void run_block(std::span<const std::size_t> lanes, std::span<BatchRunSummary> out) const;
};

BatchClosedLoop::BatchClosedLoop(const Plant& plant, const FeatureSpec& spec,
                                 const ClosedLoopOptions& options, const ControlMetrics& metrics)
    : impl_(std::make_unique<Impl>()) {
  options.validate(plant);
  metrics.validate();
  spec.validate();
  if (options.limits.active()) {
    throw InputError("the batched closed loop does not support actuator limits yet");
  }
  if (options.history != HistoryInit::hold) {
    throw InputError("the batched closed loop supports only history = hold");
  }
  if (spec.state_dim != plant.state_dim() || spec.control_dim != plant.control_dim() ||
      spec.control_dim == 0) {
    throw InputError(fmt::format(
        "the features are for {} state(s) and {} control(s), plant '{}' has {} and {}",
        spec.state_dim, spec.control_dim, plant.name(), plant.state_dim(), plant.control_dim()));
  }
  Impl& m = *impl_;
  m.plant = plant.clone();
  m.spec = spec;
  m.compatibility.emplace(plant, spec);
  m.terms = compile_terms(spec, "features: term");
  // The monomial table of FeatureBuilder: index tuples i_1 <= ... <= i_p in
  // lexicographic order, for each order in turn.
  const int n_lin = spec.linear_dim();
  m.mono_offset.push_back(0);
  for (int p : spec.orders) {
    if (n_lin == 0) break;
    std::vector<int> tuple(static_cast<std::size_t>(p), 0);
    for (;;) {
      m.mono_index.insert(m.mono_index.end(), tuple.begin(), tuple.end());
      m.mono_offset.push_back(static_cast<int>(m.mono_index.size()));
      int pos = p - 1;
      while (pos >= 0 && tuple[static_cast<std::size_t>(pos)] == n_lin - 1) --pos;
      if (pos < 0) break;
      const int v = tuple[static_cast<std::size_t>(pos)] + 1;
      for (int q = pos; q < p; ++q) tuple[static_cast<std::size_t>(q)] = v;
    }
  }
  if (static_cast<int>(m.mono_offset.size()) - 1 != spec.nonlinear_dim()) {
    throw std::logic_error("batch closed loop: monomial table does not match the spec");
  }
  m.sw = static_cast<std::size_t>(spec.output_dim()) *
         static_cast<std::size_t>(spec.state_feature_dim());
  m.sg = static_cast<std::size_t>(spec.output_dim()) * static_cast<std::size_t>(spec.output_dim());
  m.sp = static_cast<std::size_t>(spec.control_dim) * static_cast<std::size_t>(spec.output_dim());
  m.sx = static_cast<std::size_t>(spec.state_dim);
  m.steps = options.steps;
  m.bound = std::min(options.divergence_bound, std::numeric_limits<double>::max());
  m.metrics = metrics;
  if (const auto* h = dynamic_cast<const HenonMap*>(&plant);
      h != nullptr && plant.control_dim() == 1) {
    m.henon = true;
    const HenonMap::Parameters p = h->values();
    m.a = p.a;
    m.b = p.b;
    m.g = p.g;
  }
}

BatchClosedLoop::~BatchClosedLoop() = default;
BatchClosedLoop::BatchClosedLoop(BatchClosedLoop&&) noexcept = default;
BatchClosedLoop& BatchClosedLoop::operator=(BatchClosedLoop&&) noexcept = default;

std::size_t BatchClosedLoop::size() const {
  return impl_->slot_filled.size();
}

bool BatchClosedLoop::filled(std::size_t index) const {
  return index < impl_->slot_filled.size() && impl_->slot_filled[index] != 0;
}

void BatchClosedLoop::resize(std::size_t slots) {
  Impl& m = *impl_;
  m.slot_w.resize(slots * m.sw, 0.0);
  m.slot_gain.resize(slots * m.sg, 0.0);
  m.slot_pinv.resize(slots * m.sp, 0.0);
  m.slot_x0.resize(slots * m.sx, 0.0);
  m.slot_sigma.resize(slots * m.sx, 0.0);
  m.slot_seed.resize(slots, 0);
  m.slot_target.resize(slots, 0);
  m.slot_filled.resize(slots, 0);
}

int BatchClosedLoop::add_target(const DesiredTrajectory& target) {
  if (target.output_dim() != impl_->spec.output_dim()) {
    throw InputError(
        fmt::format("the target has {} component(s) per point, the model has {} output(s)",
                    target.output_dim(), impl_->spec.output_dim()));
  }
  impl_->targets.push_back(target);
  return static_cast<int>(impl_->targets.size()) - 1;
}

std::size_t BatchClosedLoop::add(const Controller& controller, int target,
                                 std::span<const double> x0, std::span<const double> process_noise,
                                 std::uint64_t seed) {
  const std::size_t index = size();
  resize(index + 1);
  try {
    set(index, controller, target, x0, process_noise, seed);
  } catch (...) {
    resize(index);
    throw;
  }
  return index;
}

void BatchClosedLoop::set(std::size_t index, const Controller& controller, int target,
                          std::span<const double> x0, std::span<const double> process_noise,
                          std::uint64_t seed) {
  Impl& m = *impl_;
  const FeatureSpec& spec = m.spec;
  if (index >= m.slot_filled.size()) {
    throw InputError(
        fmt::format("no slot {} (resize first; {} slots)", index, m.slot_filled.size()));
  }
  if (!(controller.model().spec() == spec)) {
    throw InputError("the controller was built for a model with other features");
  }
  m.compatibility->check(controller.model());
  if (target < 0 || target >= static_cast<int>(m.targets.size())) {
    throw InputError(fmt::format("no target {} (add_target first)", target));
  }
  const int ds = spec.state_dim;
  if (static_cast<int>(x0.size()) != ds) {
    throw InputError(
        fmt::format("the start state has {} value(s), plant '{}' has state dimension {}", x0.size(),
                    m.plant->name(), ds));
  }
  if (!process_noise.empty() && static_cast<int>(process_noise.size()) != ds) {
    throw InputError(fmt::format("noise needs {} values (one per state component), got {}", ds,
                                 process_noise.size()));
  }
  for (double s : process_noise) {
    if (!std::isfinite(s) || s < 0.0)
      throw InputError(fmt::format("noise sigma must be finite and >= 0, got {}", s));
  }
  const auto& w = controller.model().weights();
  const int du = spec.control_dim;
  const int nx = spec.state_feature_dim();
  const int d_out = spec.output_dim();
  double* wp = m.slot_w.data() + index * m.sw;
  for (int r = 0; r < d_out; ++r) {
    for (int j = 0; j < nx; ++j) *wp++ = w(r, du + j);
  }
  double* gp = m.slot_gain.data() + index * m.sg;
  for (int r = 0; r < d_out; ++r) {
    for (int c = 0; c < d_out; ++c) *gp++ = controller.gain()(r, c);
  }
  double* pp = m.slot_pinv.data() + index * m.sp;
  for (int k = 0; k < du; ++k) {
    for (int r = 0; r < d_out; ++r) *pp++ = controller.control_pseudo_inverse()(k, r);
  }
  std::copy(x0.begin(), x0.end(), m.slot_x0.begin() + static_cast<std::ptrdiff_t>(index * m.sx));
  double* sp = m.slot_sigma.data() + index * m.sx;
  std::fill(sp, sp + m.sx, 0.0);
  std::copy(process_noise.begin(), process_noise.end(), sp);
  m.slot_seed[index] = seed;
  m.slot_target[index] = target;
  m.slot_filled[index] = 1;
}

std::vector<BatchRunSummary> BatchClosedLoop::run(std::size_t block) const {
  if (block == 0) throw InputError("block must be >= 1");
  const Impl& m = *impl_;
  std::vector<std::size_t> lanes;
  for (std::size_t s = 0; s < m.slot_filled.size(); ++s) {
    if (m.slot_filled[s] != 0) lanes.push_back(s);
  }
  std::vector<BatchRunSummary> out(m.slot_filled.size());
  std::vector<BatchRunSummary> part(std::min(block, lanes.size()));
  for (std::size_t first = 0; first < lanes.size(); first += block) {
    const std::size_t nb = std::min(block, lanes.size() - first);
    const auto these = std::span<const std::size_t>(lanes).subspan(first, nb);
    m.run_block(these, std::span(part).first(nb));
    for (std::size_t l = 0; l < nb; ++l) out[these[l]] = part[l];
  }
  return out;
}

void BatchClosedLoop::run_lanes(std::span<const std::size_t> lanes,
                                std::span<BatchRunSummary> out) const {
  const Impl& m = *impl_;
  if (out.size() != lanes.size()) {
    throw InputError(fmt::format("{} lanes but {} summaries", lanes.size(), out.size()));
  }
  for (std::size_t s : lanes) {
    if (s >= m.slot_filled.size() || m.slot_filled[s] == 0) {
      throw InputError(fmt::format("slot {} holds no trajectory", s));
    }
  }
  if (lanes.empty()) return;
  m.run_block(lanes, out);
}

// All arrays are lane-minor: element (row, lane) at row * nb + lane. Every
// lane performs ControlLoop's operations in ControlLoop's order (see the
// header); the loops over lanes are the ones the compiler vectorises.
void BatchClosedLoop::Impl::run_block(std::span<const std::size_t> slot_ids,
                                      std::span<BatchRunSummary> out) const {
  const int ds = spec.state_dim;
  const int du = spec.control_dim;
  const int d_out = spec.output_dim();
  const int nx = spec.state_feature_dim();
  const auto n_obs = spec.observed.size();
  const int taps = spec.taps;
  const int skip = spec.skip;
  const int length = spec.history_length();
  const bool increment = spec.increment;
  const std::size_t n = slot_ids.size();
  auto rows = [n](std::size_t r) { return std::vector<double>(r * n, 0.0); };

  std::vector<double> w = rows(static_cast<std::size_t>(d_out * nx));
  std::vector<double> gain = rows(static_cast<std::size_t>(d_out * d_out));
  std::vector<double> pinv = rows(static_cast<std::size_t>(du * d_out));
  std::vector<double> x = rows(static_cast<std::size_t>(ds));
  std::vector<double> x0 = rows(static_cast<std::size_t>(ds));
  std::vector<double> next = rows(static_cast<std::size_t>(ds));
  std::vector<double> sigma = rows(static_cast<std::size_t>(ds));
  std::vector<double> ring = rows(static_cast<std::size_t>(length) * n_obs);
  std::vector<double> o = rows(static_cast<std::size_t>(nx));
  std::vector<double> f = rows(static_cast<std::size_t>(d_out));
  std::vector<double> res = rows(static_cast<std::size_t>(d_out));
  std::vector<double> ydes = rows(static_cast<std::size_t>(d_out));
  std::vector<double> ydes_next = rows(static_cast<std::size_t>(d_out));
  std::vector<double> u = rows(static_cast<std::size_t>(du));
  std::vector<double> sum(n, 0.0);
  std::vector<int> last(n, steps);  // the last recorded iteration
  std::vector<int> settled(n, -1);
  std::vector<unsigned char> alive(n, 1);
  std::vector<double> bad(n, 0.0);
  std::vector<double> odd(n, 0.0);
  std::size_t dead = 0;
  std::size_t unsettled = n;  // lanes alive and not settled
  // 1.0 for a lane alive and not settled, else 0.0: the settling test's
  // vectorised pass reads it.
  std::vector<double> pending(n, 1.0);
  std::vector<double> verdict(n, 0.0);
  std::vector<unsigned char> noisy(n, 0);
  bool any_noisy = false;  // no lane draws noise: the noise pass is skipped
  bool all_noisy = true;   // every lane draws on every component
  std::vector<Rng> rng;
  rng.reserve(n);
  std::vector<int> tgt(n);
  std::vector<double> xs(static_cast<std::size_t>(ds)), us(static_cast<std::size_t>(du)),
      nexts(static_cast<std::size_t>(ds)), slots(n_obs);
  bool one_target = true;
  for (std::size_t l = 0; l < n; ++l) {
    const std::size_t sl = slot_ids[l];
    for (std::size_t r = 0; r < sw; ++r) w[r * n + l] = slot_w[sl * sw + r];
    for (std::size_t r = 0; r < sg; ++r) gain[r * n + l] = slot_gain[sl * sg + r];
    for (std::size_t r = 0; r < sp; ++r) pinv[r * n + l] = slot_pinv[sl * sp + r];
    for (int k = 0; k < ds; ++k) {
      const auto kk = static_cast<std::size_t>(k);
      x[kk * n + l] = x0[kk * n + l] = slot_x0[sl * sx + kk];
      sigma[kk * n + l] = slot_sigma[sl * sx + kk];
      if (sigma[kk * n + l] != 0.0) {
        noisy[l] = 1;
        any_noisy = true;
      } else {
        all_noisy = false;
      }
    }
    rng.emplace_back(slot_seed[sl]);
    tgt[l] = slot_target[sl];
    one_target = one_target && slot_target[sl] == slot_target[slot_ids[0]];
  }
  const int rmse_begin = metrics.rmse_begin;
  const int rmse_end = metrics.rmse_end;
  const double settle = metrics.settle_threshold;
  // The fused path of the paper's shape (the delay line is not needed: k = 1).
  const bool paper = henon && taps == 1 && spec.constant && spec.orders == std::vector<int>{2} &&
                     terms.empty() && spec.observed == std::vector<int>{0, 1} && d_out == 1 &&
                     du == 1;
  const bool prefilter = settle >= 1e-10 && settle <= 1e10;

  // Y_des at iteration i into `dst` (all lanes).
  auto desired = [&, n](long i, std::vector<double>& dst) {
    if (one_target) {
      const auto row = targets[static_cast<std::size_t>(tgt[0])].at(i);
      for (int q = 0; q < d_out; ++q) {
        double* d = dst.data() + static_cast<std::size_t>(q) * n;
        std::fill(d, d + n, row[static_cast<std::size_t>(q)]);
      }
      return;
    }
    for (std::size_t l = 0; l < n; ++l) {
      const auto row = targets[static_cast<std::size_t>(tgt[l])].at(i);
      for (int q = 0; q < d_out; ++q)
        dst[static_cast<std::size_t>(q) * n + l] = row[static_cast<std::size_t>(q)];
    }
  };
  // The metrics of recorded iteration i (x, ydes hold iteration i).
  auto score = [&, n](int i) {
    if (i >= rmse_begin && i <= rmse_end) {
      for (int q = 0; q < d_out; ++q) {
        const double* y =
            x.data() + static_cast<std::size_t>(spec.outputs[static_cast<std::size_t>(q)]) * n;
        const double* yd = ydes.data() + static_cast<std::size_t>(q) * n;
        for (std::size_t l = 0; l < n; ++l) {
          const double e = y[l] - yd[l];
          sum[l] += e * e;
        }
      }
    }
    if (i < 1 || unsettled == 0) return;
    // Relative error as run_closed_loop: both norms scaled by the largest
    // magnitude.
    auto exact = [&, n](std::size_t l) {
      double scale = 0.0;
      for (int q = 0; q < d_out; ++q) {
        const auto qq = static_cast<std::size_t>(q);
        const double yv = x[static_cast<std::size_t>(spec.outputs[qq]) * n + l];
        const double dv = ydes[qq * n + l];
        scale = std::max({scale, std::abs(yv - dv), std::abs(dv)});
      }
      double err2 = 0.0;
      double ref2 = 0.0;
      for (int q = 0; q < d_out && scale > 0.0; ++q) {
        const auto qq = static_cast<std::size_t>(q);
        const double yv = x[static_cast<std::size_t>(spec.outputs[qq]) * n + l];
        const double dv = ydes[qq * n + l];
        const double e = (yv - dv) / scale;
        const double d = dv / scale;
        err2 += e * e;
        ref2 += d * d;
      }
      return ref2 > 0.0 ? std::sqrt(err2 / ref2) : scale * std::sqrt(err2);
    };
    auto settle_lane = [&](std::size_t l) {
      settled[l] = i;
      pending[l] = 0.0;
      --unsettled;
    };
    if (d_out == 1 && prefilter) {
      // With one output the exact value is |e| / |d| to a few ulps, except
      // where its squares underflow; for |d| in [1e-100, 1e100], |e| <= 1e100
      // and a threshold in [1e-10, 1e10] those cases lie far from the
      // threshold on the same side. So |e| against thr |d| with a 1e-6 margin
      // decides every lane but those near the threshold, which are computed
      // exactly: the same settling iteration, without a division per lane.
      const double* y = x.data() + static_cast<std::size_t>(spec.outputs[0]) * n;
      const double* yd = ydes.data();
      const double* pend = pending.data();
      double* vd = verdict.data();
      const std::size_t lanes = n;
      for (std::size_t l = 0; l < lanes; ++l) {
        const double e = std::abs(y[l] - yd[l]);
        const double ad = std::abs(yd[l]);
        const double t = settle * ad;
        // Selects of doubles, not branches, so that the loop vectorises.
        const double outside = e > t * (1.0 + 1e-6) ? 0.0 : 2.0;
        const double decided = e < t * (1.0 - 1e-6) ? 1.0 : outside;
        const double in_range = ad >= 1e-100 ? (ad <= 1e100 ? (e <= 1e100 ? 1.0 : 0.0) : 0.0) : 0.0;
        const double open = in_range != 0.0 ? decided : 2.0;
        // 1: below, 2: compute exactly, 0: above, or not pending (dead or
        // settled before).
        vd[l] = pend[l] != 0.0 ? open : 0.0;
      }
      // The bits of every verdict, ORed (in a pass of its own: within the
      // loop above GCC makes it a conditional reduction, which it does not
      // vectorise).
      std::uint64_t any_open = 0;
      for (std::size_t l = 0; l < lanes; ++l) any_open |= std::bit_cast<std::uint64_t>(vd[l]);
      if (any_open == 0) return;  // most iterations: no lane to settle
      for (std::size_t l = 0; l < n; ++l) {
        if (verdict[l] == 0.0) continue;
        if (verdict[l] == 1.0 || exact(l) < settle) settle_lane(l);
      }
      return;
    }
    for (std::size_t l = 0; l < n; ++l) {
      if (settled[l] >= 0 || alive[l] == 0) continue;
      if (exact(l) < settle) settle_lane(l);
    }
  };

  int newest = 0;
  for (int i = 0; i < steps; ++i) {
    desired(i, ydes);
    score(i);
    desired(i + 1, ydes_next);
    if (paper) {
      // The paper's shape (Henon, O_X = c, x, y, x^2, x*y, y^2, one output,
      // one control) in one pass: the generic passes below, fused, with the
      // same operations in the same order per lane.
      const double c = spec.constant_value;
      const double* xs = x.data();
      const double* ys = x.data() + n;
      const double* yo = x.data() + static_cast<std::size_t>(spec.outputs[0]) * n;
      const double* w0 = w.data();
      const double* w1 = w0 + n;
      const double* w2 = w1 + n;
      const double* w3 = w2 + n;
      const double* w4 = w3 + n;
      const double* w5 = w4 + n;
      auto* const lanes_step = increment ? &paper_lanes<true> : &paper_lanes<false>;
      lanes_step(n, xs, ys, yo, w0, w1, w2, w3, w4, w5, gain.data(), pinv.data(), ydes.data(),
                 ydes_next.data(), next.data(), next.data() + n, c, a, b, g);
    } else {
      // The delay line: the first measurement fills it (hold), later ones push.
      if (i == 0) {
        for (int slot = 0; slot < length; ++slot) {
          for (std::size_t q = 0; q < n_obs; ++q) {
            const double* src = x.data() + static_cast<std::size_t>(spec.observed[q]) * n;
            std::copy(src, src + n, ring.data() + (static_cast<std::size_t>(slot) * n_obs + q) * n);
          }
        }
        newest = 0;
      } else {
        newest = newest + 1 == length ? 0 : newest + 1;
        for (std::size_t q = 0; q < n_obs; ++q) {
          const double* src = x.data() + static_cast<std::size_t>(spec.observed[q]) * n;
          std::copy(src, src + n, ring.data() + (static_cast<std::size_t>(newest) * n_obs + q) * n);
        }
      }
      // O_X = c (+) lin (+) monomials (+) terms.
      double* op = o.data();
      if (spec.constant) {
        std::fill(op, op + n, spec.constant_value);
        op += n;
      }
      double* lin = op;
      for (int j = 0; j < taps; ++j) {
        int slot = newest - j * skip;
        if (slot < 0) slot += length;
        std::copy(ring.data() + static_cast<std::size_t>(slot) * n_obs * n,
                  ring.data() + (static_cast<std::size_t>(slot) + 1) * n_obs * n, op);
        op += n_obs * n;
      }
      const std::size_t monomials = mono_offset.size() - 1;
      for (std::size_t mo = 0; mo < monomials; ++mo) {
        const int o0 = mono_offset[mo];
        const int o1 = mono_offset[mo + 1];
        const double* a0 =
            lin + static_cast<std::size_t>(mono_index[static_cast<std::size_t>(o0)]) * n;
        for (std::size_t l = 0; l < n; ++l) op[l] = a0[l];
        for (int q = o0 + 1; q < o1; ++q) {
          const double* aq =
              lin + static_cast<std::size_t>(mono_index[static_cast<std::size_t>(q)]) * n;
          for (std::size_t l = 0; l < n; ++l) op[l] *= aq[l];
        }
        op += n;
      }
      for (const Expression& term : terms) {
        for (int j = 0; j < taps; ++j) {
          for (std::size_t l = 0; l < n; ++l) {
            for (std::size_t q = 0; q < n_obs; ++q)
              slots[q] = lin[(static_cast<std::size_t>(j) * n_obs + q) * n + l];
            op[l] = term(slots.data());
          }
          op += n;
        }
      }
      // F_hat = W_X O_X with two accumulators (Model::predict_free): lane by
      // lane the same sums in the same order, the lanes innermost.
      for (int r = 0; r < d_out; ++r) {
        double* fr = f.data() + static_cast<std::size_t>(r) * n;
        const double* wr =
            w.data() + static_cast<std::size_t>(r) * static_cast<std::size_t>(nx) * n;
        std::fill(fr, fr + n, 0.0);
        std::fill(odd.begin(), odd.end(), 0.0);
        double* od = odd.data();
        int j = 0;
        for (; j + 1 < nx; j += 2) {
          const auto jj = static_cast<std::size_t>(j);
          const double* w0 = wr + jj * n;
          const double* w1 = wr + (jj + 1) * n;
          const double* o0 = o.data() + jj * n;
          const double* o1 = o.data() + (jj + 1) * n;
          for (std::size_t l = 0; l < n; ++l) {
            fr[l] += w0[l] * o0[l];
            od[l] += w1[l] * o1[l];
          }
        }
        if (j < nx) {
          const auto jj = static_cast<std::size_t>(j);
          const double* w0 = wr + jj * n;
          const double* o0 = o.data() + jj * n;
          for (std::size_t l = 0; l < n; ++l) fr[l] += w0[l] * o0[l];
        }
        for (std::size_t l = 0; l < n; ++l) fr[l] = fr[l] + od[l];
      }
      // Eq. 8 (Controller::compute).
      if (d_out == 1 && du == 1) {
        const double* y = x.data() + static_cast<std::size_t>(spec.outputs[0]) * n;
        for (std::size_t l = 0; l < n; ++l) {
          const double ke = gain[l] * (y[l] - ydes[l]);
          u[l] = increment ? pinv[l] * (ydes_next[l] - y[l] - f[l] + ke)
                           : pinv[l] * (ydes_next[l] - f[l] + ke);
        }
      } else {
        for (int r = 0; r < d_out; ++r) {
          const auto rr = static_cast<std::size_t>(r);
          for (std::size_t l = 0; l < n; ++l) {
            double ke = 0.0;
            for (int c = 0; c < d_out; ++c) {
              const auto cc = static_cast<std::size_t>(c);
              const double yc = x[static_cast<std::size_t>(spec.outputs[cc]) * n + l];
              ke += gain[(rr * static_cast<std::size_t>(d_out) + cc) * n + l] *
                    (yc - ydes[cc * n + l]);
            }
            const double yr = x[static_cast<std::size_t>(spec.outputs[rr]) * n + l];
            res[rr * n + l] = increment ? ydes_next[rr * n + l] - yr - f[rr * n + l] + ke
                                        : ydes_next[rr * n + l] - f[rr * n + l] + ke;
          }
        }
        for (int k = 0; k < du; ++k) {
          const auto kk = static_cast<std::size_t>(k);
          for (std::size_t l = 0; l < n; ++l) {
            double acc = 0.0;
            for (int r = 0; r < d_out; ++r) {
              const auto rr = static_cast<std::size_t>(r);
              acc += pinv[(kk * static_cast<std::size_t>(d_out) + rr) * n + l] * res[rr * n + l];
            }
            u[kk * n + l] = acc;
          }
        }
      }
      // The plant (HenonMap::step, or Plant::step lane by lane).
      if (henon) {
        const double* x0p = x.data();
        const double* x1p = x.data() + n;
        double* n0 = next.data();
        double* n1 = next.data() + n;
        for (std::size_t l = 0; l < n; ++l) {
          const double xi = x0p[l];
          n0[l] = 1.0 - a * xi * xi + x1p[l] + g * u[l];
          n1[l] = b * xi + 0.0;
        }
      } else {
        for (std::size_t l = 0; l < n; ++l) {
          for (int k = 0; k < ds; ++k)
            xs[static_cast<std::size_t>(k)] = x[static_cast<std::size_t>(k) * n + l];
          for (int k = 0; k < du; ++k)
            us[static_cast<std::size_t>(k)] = u[static_cast<std::size_t>(k) * n + l];
          plant->step(xs, us, nexts);
          for (int k = 0; k < ds; ++k)
            next[static_cast<std::size_t>(k) * n + l] = nexts[static_cast<std::size_t>(k)];
        }
      }
    }
    // Process noise (advance): component by component from each lane's stream
    // (the Henon map's two components written out, the same draws in the
    // same order). Skipped when no lane of the block draws.
    if (any_noisy && henon) {
      double* n0 = next.data();
      double* n1 = next.data() + n;
      const double* sigma0 = sigma.data();
      const double* sigma1 = sigma.data() + n;
      if (all_noisy && dead == 0) {
        // Every lane alive and drawing on both components: no tests.
        for (std::size_t l = 0; l < n; ++l) {
          Rng& stream = rng[l];
          n0[l] += stream.normal(sigma0[l]);
          n1[l] += stream.normal(sigma1[l]);
        }
      } else {
        for (std::size_t l = 0; l < n; ++l) {
          if (noisy[l] == 0 || alive[l] == 0) continue;
          Rng& stream = rng[l];
          if (sigma0[l] != 0.0) n0[l] += stream.normal(sigma0[l]);
          if (sigma1[l] != 0.0) n1[l] += stream.normal(sigma1[l]);
        }
      }
    } else if (any_noisy) {
      for (std::size_t l = 0; l < n; ++l) {
        if (noisy[l] == 0 || alive[l] == 0) continue;
        for (int k = 0; k < ds; ++k) {
          const double s = sigma[static_cast<std::size_t>(k) * n + l];
          if (s != 0.0) next[static_cast<std::size_t>(k) * n + l] += rng[l].normal(s);
        }
      }
    }
    // Divergence: |v| <= bound fails for NaN, inf and beyond the bound. A
    // diverged lane restarts from x0, so that its arithmetic stays finite;
    // its summary is final.
    // Flags as doubles (0 or 1) and an OR over their bits: both vectorise.
    // The first component's pass sets the flags, the others' add to them.
    double* bp = bad.data();
    const std::size_t lanes = n;
    for (int k = 0; k < ds; ++k) {
      const double* v = next.data() + static_cast<std::size_t>(k) * n;
      if (k == 0) {
        for (std::size_t l = 0; l < lanes; ++l) bp[l] = std::abs(v[l]) <= bound ? 0.0 : 1.0;
      } else {
        for (std::size_t l = 0; l < lanes; ++l) bp[l] = std::abs(v[l]) <= bound ? bp[l] : 1.0;
      }
    }
    std::uint64_t any_bad = 0;
    for (std::size_t l = 0; l < n; ++l) any_bad |= std::bit_cast<std::uint64_t>(bp[l]);
    if (any_bad != 0) {
      for (std::size_t l = 0; l < n; ++l) {
        if (bad[l] != 0.0 && alive[l] != 0) {
          alive[l] = 0;
          last[l] = i;
          ++dead;
          if (settled[l] < 0) --unsettled;
          pending[l] = 0.0;
        }
      }
    }
    if (dead > 0) {
      for (std::size_t l = 0; l < n; ++l) {
        if (alive[l] != 0) continue;
        for (int k = 0; k < ds; ++k) {
          next[static_cast<std::size_t>(k) * n + l] = x0[static_cast<std::size_t>(k) * n + l];
        }
      }
    }
    x.swap(next);
  }
  desired(steps, ydes);
  score(steps);

  const double count = static_cast<double>(rmse_end - rmse_begin + 1) * static_cast<double>(d_out);
  for (std::size_t l = 0; l < n; ++l) {
    BatchRunSummary& s = out[l];
    s = BatchRunSummary{};
    if (alive[l] == 0) {
      s.status = RunStatus::diverged;
      s.diverged_at = last[l] + 1;
    }
    if (rmse_end <= last[l]) s.rmse = std::sqrt(sum[l] / count);
    if (settled[l] >= 0) s.settled_at = settled[l];
  }
}

}  // namespace ngrc
