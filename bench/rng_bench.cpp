// The normal generator (random.hpp: Rng::normal, the ziggurat) against
// reference kernels in the same run, per draw:
//  - BM_RngNext: one raw xoshiro256** draw, the floor for anything that
//    consumes 64 random bits.
//  - BM_ZigguratFastPathOnly: steps 1-2 of the ziggurat with every draw
//    accepted (no branch, no rare path): the floor for a one-draw ziggurat.
//  - BM_NormalPolarReference: Marsaglia's polar method on Rng::uniform, the
//    generator Rng::normal replaced (written out here, with its spare).
//  - BM_Normal: Rng::normal.
//  - BM_NormalLanes/B, BM_RngNextLanes/B: one draw each for B independent
//    streams in turn, as BatchClosedLoop draws its per-trajectory noise.
// The draws are summed so that they depend on nothing but the stream.
#include <benchmark/benchmark.h>

#include <cmath>
#include <cstdint>
#include <vector>

#include "ngrc/core/random.hpp"

namespace {

void BM_RngNext(benchmark::State& state) {
  ngrc::Rng rng(1);
  std::uint64_t sum = 0;
  for (auto _ : state) sum += rng.next();
  benchmark::DoNotOptimize(sum);
}
BENCHMARK(BM_RngNext);

void BM_ZigguratFastPathOnly(benchmark::State& state) {
  ngrc::Rng rng(1);
  double sum = 0.0;
  for (auto _ : state) {
    const std::uint64_t b = rng.next();
    const ngrc::ziggurat::Layer& layer = ngrc::ziggurat::kTables.layer[b & 127U];
    sum += ngrc::ziggurat::with_sign(static_cast<double>(b >> 11U) * layer.scale, b);
  }
  benchmark::DoNotOptimize(sum);
}
BENCHMARK(BM_ZigguratFastPathOnly);

// Marsaglia's polar method, as ngrc used it before the ziggurat.
class Polar {
 public:
  explicit Polar(std::uint64_t seed) : rng_(seed) {}
  double operator()() {
    if (has_spare_) {
      has_spare_ = false;
      return spare_;
    }
    double v1 = 0.0;
    double v2 = 0.0;
    double s = 0.0;
    do {
      v1 = 2.0 * rng_.uniform() - 1.0;
      v2 = 2.0 * rng_.uniform() - 1.0;
      s = v1 * v1 + v2 * v2;
    } while (s >= 1.0 || s == 0.0);
    const double factor = std::sqrt(-2.0 * std::log(s) / s);
    spare_ = v2 * factor;
    has_spare_ = true;
    return v1 * factor;
  }

 private:
  ngrc::Rng rng_;
  double spare_ = 0.0;
  bool has_spare_ = false;
};

void BM_NormalPolarReference(benchmark::State& state) {
  Polar polar(1);
  double sum = 0.0;
  for (auto _ : state) sum += polar();
  benchmark::DoNotOptimize(sum);
}
BENCHMARK(BM_NormalPolarReference);

void BM_Normal(benchmark::State& state) {
  ngrc::Rng rng(1);
  double sum = 0.0;
  for (auto _ : state) sum += rng.normal();
  benchmark::DoNotOptimize(sum);
}
BENCHMARK(BM_Normal);

template <bool Normal>
void BM_Lanes(benchmark::State& state) {
  const auto n = static_cast<std::size_t>(state.range(0));
  std::vector<ngrc::Rng> rng;
  for (std::size_t l = 0; l < n; ++l) rng.emplace_back(ngrc::derive_seed(7, {l}));
  std::vector<double> out(n);
  for (auto _ : state) {
    for (std::size_t l = 0; l < n; ++l) {
      if constexpr (Normal) {
        out[l] += rng[l].normal(1e-3);
      } else {
        out[l] += static_cast<double>(rng[l].next() >> 11U);
      }
    }
    benchmark::DoNotOptimize(out.data());
    benchmark::ClobberMemory();
  }
  state.counters["ns/draw"] =
      benchmark::Counter(static_cast<double>(state.iterations()) * static_cast<double>(n),
                         benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
}
BENCHMARK(BM_Lanes<false>)->Name("BM_RngNextLanes")->Arg(256)->Arg(10500);
BENCHMARK(BM_Lanes<true>)->Name("BM_NormalLanes")->Arg(256)->Arg(10500);

}  // namespace
