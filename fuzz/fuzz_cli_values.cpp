// Fuzzes the value syntax of the command line:
//  - --target (fixed:N, orbit:P[@J], seq:...), --start (fixed:N or a state)
//    and --gain (a number or a matrix): target_syntax.hpp, for the Henon map
//    (one output) or henon-mimo (two) with the default features;
//  - the CLI's number validator (apps/ngrc/flag_values.hpp, ngrc::cli::Number)
//    for integers, seeds and reals.
//
// Input: byte 0 chooses the parser (byte % 8) and the plant (byte / 8 odd:
// henon-mimo); the rest is the flag's value. Checked on every value that is
// accepted: the result has the shape the flag needs and is finite, a number
// lies in its range and is written in plain decimal (no hex, nan, inf or
// "+-"), and the CLI11 validator agrees with the parser. `file:` targets are
// left out: their content is fuzzed by fuzz_csv, and a fuzzer must not read
// arbitrary paths of the machine it runs on.
#include <Eigen/Core>
#include <cctype>
#include <cmath>
#include <string>

#include "flag_values.hpp"
#include "fuzz_common.hpp"
#include "ngrc/core/plants/henon.hpp"
#include "ngrc/core/train.hpp"
#include "ngrc/experiments/target_syntax.hpp"

namespace {

using ngrc_fuzz::finding;

struct Setup {
  explicit Setup(bool mimo) : plant({}, mimo), spec(ngrc::default_feature_spec(plant)) {}
  ngrc::HenonMap plant;
  ngrc::FeatureSpec spec;
};

const Setup& setup(bool mimo) {
  static const Setup siso(false);
  static const Setup two(true);
  return mimo ? two : siso;
}

// No hex, nan or inf: the only letters a decimal number may hold are e/E.
bool plain_decimal(std::string_view text) {
  for (char c : text) {
    if (std::isalpha(static_cast<unsigned char>(c)) != 0 && c != 'e' && c != 'E') return false;
  }
  return text.find("+-") == std::string_view::npos && text.find("-+") == std::string_view::npos;
}

// The CLI11 validator accepts `text` exactly when the parser does.
void check_validator_agrees(const ngrc::cli::Number& number, std::string_view text, bool accepted) {
  std::string copy(text);
  const bool validator_accepts = number(copy).empty();
  if (validator_accepts != accepted) {
    finding("the CLI11 validator and the parser disagree on '" + std::string(text) + "'");
  }
}

void fuzz_integer(std::string_view text) {
  constexpr long long kMin = -5;
  constexpr long long kMax = 1'000'000;
  const auto number = ngrc::cli::Number::integer(kMin, kMax);
  long long v = 0;
  const bool ok = ngrc_fuzz::accepts([&] { v = number.to_integer(text, "--points"); });
  check_validator_agrees(number, text, ok);
  if (ok && (v < kMin || v > kMax || !plain_decimal(text) || text.find('e') != text.npos ||
             text.find('.') != text.npos)) {
    finding("--points accepted '" + std::string(text) + "' as " + std::to_string(v));
  }
}

void fuzz_unsigned(std::string_view text) {
  const auto number = ngrc::cli::Number::unsigned_integer();
  const bool ok = ngrc_fuzz::accepts([&] { (void)number.to_unsigned(text, "--seed"); });
  check_validator_agrees(number, text, ok);
  if (ok && (text.find('-') != text.npos || !plain_decimal(text))) {
    finding("--seed accepted '" + std::string(text) + "'");
  }
}

void fuzz_real(std::string_view text, ngrc::Limits limits) {
  const auto number = ngrc::cli::Number::real(limits);
  double v = 0.0;
  const bool ok = ngrc_fuzz::accepts([&] { v = number.to_real(text, "--sigma-u"); });
  check_validator_agrees(number, text, ok);
  if (ok && (!std::isfinite(v) || v < limits.min || v > limits.max || !plain_decimal(text))) {
    finding("--sigma-u accepted '" + std::string(text) + "'");
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 1) return 0;
  const int which = data[0] % 8;
  const bool mimo = (data[0] / 8) % 2 == 1;
  const std::string_view text = ngrc_fuzz::as_text(data + 1, size - 1);
  const Setup& s = setup(mimo);
  const int outputs = s.spec.output_dim();

  switch (which) {
    case 0:
      if (text.find("file:") != std::string_view::npos) return 0;
      ngrc_fuzz::accepts([&] {
        const auto target = ngrc::parse_target(text, s.plant, s.spec, "--target");
        if (target.output_dim() != outputs || target.period() < 1 || !target.points().allFinite()) {
          finding("--target gave a trajectory of the wrong shape");
        }
      });
      break;
    case 1:
      ngrc_fuzz::accepts([&] {
        const Eigen::VectorXd x = ngrc::parse_state(text, s.plant, "--start");
        if (x.size() != s.plant.state_dim() || !x.allFinite()) {
          finding("--start gave a state of the wrong shape");
        }
      });
      break;
    case 2:
      ngrc_fuzz::accepts([&] {
        const Eigen::MatrixXd k = ngrc::parse_gain(text, outputs, "--gain");
        if (k.rows() != outputs || k.cols() != outputs || !k.allFinite()) {
          finding("--gain gave a matrix of the wrong shape");
        }
      });
      break;
    case 3: fuzz_integer(text); break;
    case 4: fuzz_unsigned(text); break;
    case 5: fuzz_real(text, ngrc::kNonNegative); break;
    case 6: fuzz_real(text, ngrc::kAny); break;
    default: fuzz_real(text, ngrc::kPositive); break;
  }
  return 0;
}
