// The model (Eq. 14-15): W = [W_u | W_X], F_hat = W_X O_X, Y_hat = F_hat + W_u u,
// saved as versioned JSON.
#include "ngrc/core/model.hpp"

#include <gtest/gtest.h>
#include <unistd.h>
#include <Eigen/Core>
#include <array>
#include <bit>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <limits>
#include <nlohmann/json.hpp>
#include <string>

#include "ngrc/core/error.hpp"
#include "ngrc/core/plants/henon.hpp"
#include "ngrc/core/train.hpp"
#include "test_helpers.hpp"

namespace {

namespace fs = std::filesystem;
using ngrc::FeatureSpec;
using ngrc::InputError;
using ngrc::Model;

const std::vector<std::string> kNames{"u", "c", "x", "y", "x^2", "x*y", "y^2"};

Model henon_model() {
  Eigen::RowVectorXd w(7);
  w << 1.0, 1.0, 0.0, 1.0, -1.4, 0.0, 0.0;
  ngrc::TrainingInfo info;
  info.plant.name = "henon";
  info.seed = 42;
  info.train_points = 10;
  info.test_rmse = 1e-16;
  info.plant.parameters = {{"a", 1.4}, {"b", 0.3}, {"g", 1.0}};
  return Model(FeatureSpec{}, w, kNames, info);
}

// A scratch directory removed at the end of each test.
class ModelFiles : public testing::Test {
 protected:
  fs::path write(const std::string& name, const std::string& text) {
    return scratch_.write(name, text);
  }
  ScratchDir scratch_{"model_test"};
  const fs::path& dir_ = scratch_.path();
  // Expects Model::load(path) to throw an InputError whose message starts
  // with the file name and contains `fragment`.
  void expect_load_error(const fs::path& p, const std::string& fragment) {
    try {
      (void)Model::load(p);
      ADD_FAILURE() << "expected InputError for " << p;
    } catch (const InputError& e) {
      const std::string what = e.what();
      EXPECT_NE(what.find(p.string()), std::string::npos) << what;
      EXPECT_NE(what.find(fragment), std::string::npos) << what;
    }
  }
  std::string good_text() const { return henon_model().to_json().dump(2); }
  nlohmann::json good_json() const { return henon_model().to_json(); }
};

// ---- construction errors -----------------------------------------------------------

TEST(ModelErrors, WeightsMustMatchTheSpecAndBeFinite) {
  EXPECT_THROW(Model(FeatureSpec{}, Eigen::MatrixXd::Zero(1, 6), kNames, {}), InputError);
  EXPECT_THROW(Model(FeatureSpec{}, Eigen::MatrixXd::Zero(2, 7), kNames, {}), InputError);
  Eigen::MatrixXd w = Eigen::MatrixXd::Zero(1, 7);
  w(0, 3) = std::nan("");
  EXPECT_THROW(Model(FeatureSpec{}, w, kNames, {}), InputError);
  EXPECT_THROW(Model(FeatureSpec{}, Eigen::MatrixXd::Zero(1, 7), {"u", "c"}, {}), InputError);
  FeatureSpec bad;
  bad.skip = 0;
  EXPECT_THROW(Model(bad, Eigen::MatrixXd::Zero(1, 7), kNames, {}), InputError);
}

// set_training: the same model as one constructed with the new weights and
// info (every field, as the file records it), and on bad weights the
// constructor's error with the model left as it was.
TEST(Model, SetTrainingEqualsAFreshModelAndRefusesWhatTheConstructorRefuses) {
  Model model = henon_model();
  Eigen::MatrixXd w(1, 7);
  w << 0.5, 1.0, 0.25, 1.0, -1.2, 0.125, -0.5;
  ngrc::TrainingInfo info;
  info.plant.name = "lozi";
  info.plant.parameters = {{"a", 1.7}};
  info.seed = 7;
  info.noise_sigma = {1e-3, 0.0};
  info.alpha = 1e-6;
  info.alpha_mode = "auto";
  info.test_nrmse = 0.25;
  model.set_training(w, info);
  const Model fresh(FeatureSpec{}, w, kNames, info);
  EXPECT_EQ(model.to_json().dump(), fresh.to_json().dump());

  const std::string before = model.to_json().dump();
  Eigen::MatrixXd nan = w;
  nan(0, 2) = std::nan("");
  for (const Eigen::MatrixXd& bad : {Eigen::MatrixXd(Eigen::MatrixXd::Zero(1, 6)),
                                     Eigen::MatrixXd(Eigen::MatrixXd::Zero(2, 7)), nan}) {
    std::string want;
    try {
      (void)Model(FeatureSpec{}, bad, kNames, info);
    } catch (const InputError& e) {
      want = e.what();
    }
    ASSERT_FALSE(want.empty());
    try {
      model.set_training(bad, ngrc::TrainingInfo{});
      ADD_FAILURE() << "accepted " << bad.rows() << " x " << bad.cols();
    } catch (const InputError& e) {
      EXPECT_EQ(std::string(e.what()), want);
    }
    EXPECT_EQ(model.to_json().dump(), before);
  }
}

// ---- the split and the predictions --------------------------------------------------

TEST(Model, SplitsWIntoControlAndStateBlocks) {
  const Model m = henon_model();
  EXPECT_EQ(m.control_weights(), Eigen::MatrixXd::Ones(1, 1));
  Eigen::RowVectorXd wx(6);
  wx << 1.0, 0.0, 1.0, -1.4, 0.0, 0.0;
  EXPECT_EQ(m.state_weights(), Eigen::MatrixXd(wx));
}

TEST(Model, PredictsTheHenonMap) {
  const Model m = henon_model();
  const double x = 0.3;
  const double y = -0.1;
  const std::array<double, 6> o_x{1.0, x, y, x * x, x * y, y * y};
  std::array<double, 1> f{};
  m.predict_free(o_x, f);
  EXPECT_DOUBLE_EQ(f[0], 1.0 - 1.4 * x * x + y);
  const std::array<double, 1> u{0.05};
  m.predict(o_x, u, f);
  EXPECT_DOUBLE_EQ(f[0], 1.0 - 1.4 * x * x + y + 0.05);
}

TEST(Model, PerturbedAddsGaussianErrorOnceAndReproducibly) {
  const Model m = henon_model();
  ngrc::Rng r0(1);
  EXPECT_THROW((void)m.perturbed(-1.0, r0, true), InputError);
  EXPECT_THROW((void)m.perturbed(std::nan(""), r0, true), InputError);
  EXPECT_EQ(m.perturbed(0.0, r0, true).weights(), m.weights());
  ngrc::Rng a(5);
  ngrc::Rng b(5);
  const Model pa = m.perturbed(0.01, a, true);
  const Model pb = m.perturbed(0.01, b, true);
  EXPECT_EQ(pa.weights(), pb.weights());
  EXPECT_NE(pa.weights(), m.weights());
  EXPECT_LT((pa.weights() - m.weights()).cwiseAbs().maxCoeff(), 0.1);  // 10 sigma
  ngrc::Rng c(5);
  const Model keep_u = m.perturbed(0.01, c, false);
  EXPECT_EQ(keep_u.control_weights(), m.control_weights());
  EXPECT_NE(keep_u.state_weights(), m.state_weights());
}

TEST(Model, PerturbAddsOneDrawPerWeightRowByRow) {
  // Sec. VI C: W + dW, dW_jk = sigma z with z from the stream, row by row,
  // W_u's entries skipped when they are kept. The reference draws by hand;
  // two outputs, so that the order of rows and columns matters.
  FeatureSpec two_outputs;
  two_outputs.outputs = {0, 1};
  Eigen::MatrixXd w2(2, 7);
  w2 << 1.0, 1.0, 0.0, 1.0, -1.4, 0.0, 0.0, 0.0, 0.0, 0.3, 0.0, 0.0, 0.0, 0.0;
  const Model m(two_outputs, w2, kNames, {});
  for (const bool with_u : {true, false}) {
    ngrc::Rng reference(11);
    Model::RowMatrix expected = m.weights();
    for (Eigen::Index r = 0; r < expected.rows(); ++r) {
      for (Eigen::Index c = 0; c < expected.cols(); ++c) {
        if (c >= m.spec().control_dim || with_u) expected(r, c) += 0.05 * reference.normal();
      }
    }
    ngrc::Rng a(11);
    ngrc::Rng b(11);
    const Model copy = m.perturbed(0.05, a, with_u);
    Model in_place = m;
    in_place.perturb(0.05, b, with_u);
    EXPECT_EQ(in_place.weights(), expected);
    EXPECT_EQ(copy.weights(), expected);
    EXPECT_EQ(in_place.weights()(1, 0) == m.weights()(1, 0), !with_u);
    const std::uint64_t after = a.next();  // exactly one draw per perturbed weight
    EXPECT_EQ(after, reference.next());
    EXPECT_EQ(b.next(), after);
    EXPECT_EQ(in_place.feature_names(), m.feature_names());
    EXPECT_EQ(in_place.spec(), m.spec());
  }
  // A step past the doubles is refused and leaves the weights as they were,
  // in place and as a copy.
  // (sigma = DBL_MAX: any draw with |z| > 1 overflows, here the first.)
  Model huge = m;
  constexpr double kMax = std::numeric_limits<double>::max();
  ngrc::Rng r(3);
  ngrc::Rng probe = r;
  ASSERT_GT(std::abs(probe.normal()), 1.0);
  expect_input_error([&] { huge.perturb(kMax, r, true); }, "makes a weight non-finite");
  EXPECT_EQ(huge.weights(), m.weights());
  EXPECT_THROW((void)m.perturbed(kMax, r, true), InputError);
  expect_input_error([&] { huge.perturb(-1.0, r, true); }, "sigma must be finite and >= 0");
  // Large but representable steps are taken.
  Model large = m;
  large.perturb(1e290, r, true);
  EXPECT_TRUE(large.weights().allFinite());
  EXPECT_GT(large.weights().cwiseAbs().maxCoeff(), 1e280);
}

// ---- compatibility ----------------------------------------------------------------------

TEST(ModelCompatibility, MismatchesAreInputErrorsNamingBoth) {
  const Model m = henon_model();
  const ngrc::HenonMap henon({}, false);
  EXPECT_NO_THROW(m.check_compatible(henon));
  const auto mimo = ngrc::make_plant("henon-mimo");
  try {
    m.check_compatible(*mimo);
    ADD_FAILURE();
  } catch (const InputError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("control_dim 1"), std::string::npos) << what;
    EXPECT_NE(what.find("'henon-mimo'"), std::string::npos) << what;
  }
  // Same dimensions, recorded plant differs.
  FeatureSpec spec2;
  spec2.control_dim = 2;
  ngrc::TrainingInfo info;
  info.plant.name = "henon";
  const Model m2(spec2, Eigen::MatrixXd::Zero(1, 8), spec2.feature_names({"x", "y"}), info);
  try {
    m2.check_compatible(*mimo);
    ADD_FAILURE();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("trained on plant 'henon', not 'henon-mimo'"),
              std::string::npos)
        << e.what();
  }
  // Feature names that do not come from the plant's state names.
  const Model renamed(FeatureSpec{}, Eigen::MatrixXd::Zero(1, 7),
                      {"u", "c", "p", "q", "p^2", "p*q", "q^2"}, {});
  EXPECT_THROW(renamed.check_compatible(henon), InputError);
}

// ---- save / load ------------------------------------------------------------------------

TEST_F(ModelFiles, SaveLoadRoundTripsEverything) {
  const Model m = henon_model();
  const fs::path p = dir_ / "model.json";
  m.save(p);
  const Model l = Model::load(p);
  EXPECT_EQ(l.spec(), m.spec());
  EXPECT_EQ(l.weights(), m.weights());
  EXPECT_EQ(l.feature_names(), m.feature_names());
  EXPECT_EQ(l.info().plant.name, "henon");
  EXPECT_EQ(l.info().seed, 42U);
  EXPECT_EQ(l.info().train_points, 10);
  EXPECT_EQ(l.info().test_rmse, 1e-16);
  EXPECT_EQ(l.info().plant, m.info().plant);
  // Nothing but the model is left in the directory (no temporary files).
  int files = 0;
  for ([[maybe_unused]] const auto& e : fs::directory_iterator(dir_)) ++files;
  EXPECT_EQ(files, 1);
  const auto j = nlohmann::json::parse(std::ifstream(p));
  EXPECT_EQ(j["format"], "ngrc-model");
  EXPECT_EQ(j["version"], 2);
  EXPECT_EQ(j["feature_names"], kNames);
}

TEST_F(ModelFiles, WeightsSurviveTheRoundTripBitForBit) {
  // Trained weights carry rounding noise in the last bits; they must reload
  // exactly (shortest round-trip decimal representation).
  const ngrc::HenonMap plant({}, false);
  const auto r = ngrc::train_model(plant, {});
  ASSERT_TRUE(r.ok());
  const fs::path p = dir_ / "trained.json";
  r.model->save(p);
  EXPECT_EQ(Model::load(p).weights(), r.model->weights());
}

TEST_F(ModelFiles, SavingIntoAMissingDirectoryFailsCleanly) {
  try {
    henon_model().save(dir_ / "no" / "such" / "model.json");
    ADD_FAILURE();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("does not exist"), std::string::npos) << e.what();
  }
}

TEST_F(ModelFiles, UnreadableFilesNameThePath) {
  expect_load_error(dir_ / "missing.json", "no such file");
  expect_load_error(dir_, "is a directory");
}

TEST_F(ModelFiles, TruncatedAndMalformedJsonNameFileAndLine) {
  const std::string text = good_text();
  // Cut the file in the middle of the weights.
  const auto cut = text.find("\"weights\"");
  ASSERT_NE(cut, std::string::npos);
  const std::string truncated = text.substr(0, cut + 20);
  const auto lines = 1 + std::count(truncated.begin(), truncated.end(), '\n');
  const fs::path t = write("truncated.json", truncated);
  expect_load_error(t, t.string() + ":" + std::to_string(lines) + ": malformed JSON");
  expect_load_error(t, "truncated");
  // A syntax error on line 3.
  const fs::path s =
      write("syntax.json", "{\n  \"format\": \"ngrc-model\",\n  \"version\": 1,,\n}");
  expect_load_error(s, s.string() + ":3: malformed JSON (syntax error)");
  expect_load_error(write("empty.json", ""), "malformed JSON");
  expect_load_error(write("array.json", "[1, 2]"), "must hold a JSON object");
}

TEST_F(ModelFiles, WrongFormatVersionOrKeys) {
  auto j = good_json();
  j["version"] = 3;
  expect_load_error(write("v3.json", j.dump()), "unsupported model version 3");
  j = good_json();
  j["version"] = "1";
  expect_load_error(write("vs.json", j.dump()), "unsupported model version");
  j = good_json();
  j["format"] = "something-else";
  expect_load_error(write("fmt.json", j.dump()), "key 'format' must be \"ngrc-model\"");
  j = good_json();
  j.erase("weights");
  expect_load_error(write("noweights.json", j.dump()), "missing key 'weights'");
  j = good_json();
  j["extra"] = true;
  expect_load_error(write("extra.json", j.dump()), "unknown key 'extra'");
  j = good_json();
  j["feature_names"] = 3;
  expect_load_error(write("names.json", j.dump()), "'feature_names' must be an array of strings");
  j = good_json();
  j["training"] = 5;
  expect_load_error(write("training.json", j.dump()), "key 'training' must be an object");
  j = good_json();
  j["training"]["seed"] = "abc";
  expect_load_error(write("seed.json", j.dump()),
                    "key 'training.seed' must be an integer, got \"abc\"");
  j = good_json();
  j["features"]["taps"] = 2.5;
  expect_load_error(write("taps.json", j.dump()), "features.taps");
}

TEST_F(ModelFiles, WrongShapes) {
  auto j = good_json();
  j["weights"] = nlohmann::json::array();
  expect_load_error(write("rows.json", j.dump()), "key 'weights' must be an array of 1 rows");
  j = good_json();
  j["weights"][0].erase(6);
  expect_load_error(write("cols.json", j.dump()), "weights row 0 must hold 7 numbers");
  j = good_json();
  j["weights"][0][2] = "zero";
  expect_load_error(write("nan.json", j.dump()),
                    "key 'weights[0][2]' must be a number, got \"zero\"");
  j = good_json();
  j["feature_names"].erase(0);
  expect_load_error(write("names6.json", j.dump()), "6 feature names for 7 features");
  // A spec for another plant shape: the weights no longer fit it.
  j = good_json();
  j["features"]["orders"] = {2, 3};
  expect_load_error(write("orders.json", j.dump()), "weights row 0 must hold 11 numbers");
  // The weights as text: nlohmann writes 1e400 as a parse error, and "NaN"
  // is not JSON, so non-finite weights cannot be smuggled in.
  std::string text = good_text();
  const auto pos = text.find("-1.4");
  ASSERT_NE(pos, std::string::npos);
  text.replace(pos, 4, "NaN");
  expect_load_error(write("nantext.json", text), "malformed JSON");
}

// ---- hostile model files (issue 6) ------------------------------------------------

// Regression: a value nested 100 000 deep overflowed the stack (exit 139)
// while the error message printed it.
TEST_F(ModelFiles, DeepNestingIsRefusedWithAShortMessage) {
  const int depth = 100000;
  std::string deep = std::string(depth, '[') + std::string(depth, ']');
  std::string text = good_text();
  text.insert(text.rfind('}'), ", \"deep\": " + deep);
  const fs::path p = write("deep.json", text);
  try {
    (void)Model::load(p);
    ADD_FAILURE();
  } catch (const InputError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("nested deeper than 64 levels"), std::string::npos) << what.substr(0, 300);
    EXPECT_LT(what.size(), 300U);
  }
  // 64 levels are fine for the parser (and then refused as an unknown key).
  text = good_text();
  text.insert(text.rfind('}'), ", \"deep\": " + std::string(63, '[') + std::string(63, ']'));
  expect_load_error(write("deep63.json", text), "unknown key 'deep'");
}

TEST_F(ModelFiles, MessagesNeverDumpAWholeValue) {
  auto j = good_json();
  j["format"] = std::string(100000, 'f');
  const fs::path p = write("long.json", j.dump());
  try {
    (void)Model::load(p);
    ADD_FAILURE();
  } catch (const InputError& e) {
    EXPECT_LT(std::string(e.what()).size(), 300U);
    EXPECT_NE(std::string(e.what()).find("fff..."), std::string::npos) << e.what();
  }
  j = good_json();
  j["weights"][0][1] = nlohmann::json::array({std::vector<double>(50000, 1.0)});
  try {
    (void)Model::load(write("array.json", j.dump()));
    ADD_FAILURE();
  } catch (const InputError& e) {
    EXPECT_LT(std::string(e.what()).size(), 300U);
    EXPECT_NE(std::string(e.what()).find("weights[0][1]' must be a number, got an array"),
              std::string::npos)
        << e.what();
  }
}

// Regression: 1e999 came out as raw nlohmann text without file or line.
TEST_F(ModelFiles, AnOutOfRangeNumberNamesFileAndLine) {
  std::string text = good_text();
  const auto pos = text.find("-1.4");
  ASSERT_NE(pos, std::string::npos);
  const auto line = 1 + std::count(text.begin(), text.begin() + static_cast<long>(pos), '\n');
  text.replace(pos, 4, "1e999");
  const fs::path p = write("huge.json", text);
  expect_load_error(p, p.string() + ":" + std::to_string(line) +
                           ": number 1e999 is beyond the range of a double");
  // An underflow to zero is a representable reading and accepted.
  text = good_text();
  text.replace(text.find("-1.4"), 4, "-1e-400");
  const Model m = Model::load(write("tiny.json", text));
  EXPECT_EQ(m.weights()(0, 4), 0.0);
}

// Regression: unknown keys inside "training" were accepted.
TEST_F(ModelFiles, UnknownKeysAreRefusedEverywhere) {
  auto j = good_json();
  j["training"]["bogus"] = 1;
  expect_load_error(write("t.json", j.dump()), "unknown key 'training.bogus'");
  j = good_json();
  j["features"]["bogus"] = 1;
  expect_load_error(write("f.json", j.dump()), "unknown key 'features.bogus'");
}

// Regression: "seed": -1 became 2^64 - 1, 2.5 became 2, duplicates were merged.
TEST_F(ModelFiles, IntegersAreExactAndInRange) {
  auto j = good_json();
  j["training"]["seed"] = -1;
  expect_load_error(write("neg.json", j.dump()),
                    "key 'training.seed' must be in 0..18446744073709551615, got -1");
  j["training"]["seed"] = 2.5;
  expect_load_error(write("frac.json", j.dump()),
                    "key 'training.seed' must be an integer, got 2.5");
  j["training"]["seed"] = 18446744073709551615ULL;
  EXPECT_EQ(Model::load(write("max.json", j.dump())).info().seed, 18446744073709551615ULL);
  j = good_json();
  j["training"]["train_points"] = 2.5;
  expect_load_error(write("tp.json", j.dump()),
                    "key 'training.train_points' must be an integer, got 2.5");
  j = good_json();
  j["training"]["train_points"] = true;
  expect_load_error(write("tpb.json", j.dump()), "must be an integer, got true");
  // Regression: the value was narrowed before the check ("got -2147483648").
  j = good_json();
  j["features"]["taps"] = 2147483648LL;
  expect_load_error(write("taps.json", j.dump()),
                    "key 'features.taps' must be in 1..2147483647, got 2147483648");
  j = good_json();
  j["features"]["observed"] = {0, 4294967296LL};
  expect_load_error(write("obs.json", j.dump()), "got 4294967296");
  j = good_json();
  j["training"]["alpha_mode"] = "sometimes";
  expect_load_error(write("mode.json", j.dump()), "'training.alpha_mode' must be \"fixed\" or");
}

TEST_F(ModelFiles, DuplicateKeysAreRefusedWithTheirLine) {
  const std::string text = good_text();
  std::string dup = text;
  dup.insert(1, "\n  \"format\": \"ngrc-model\",");  // line 2, before the original
  const fs::path p = write("dup.json", dup);
  expect_load_error(p, "duplicate key 'format'");
  // Inside a nested object, also when spelled with an escape.
  auto j = good_json();
  std::string nested = j.dump();
  nested.replace(nested.find("\"seed\""), 6, "\"seed\":1,\"se\\u0065d\"");
  expect_load_error(write("dup2.json", nested), "duplicate key 'seed'");
  // The same key in different objects is fine.
  EXPECT_NO_THROW((void)Model::load(write("ok.json", text)));
}

TEST_F(ModelFiles, InvalidUtf8IsAClearError) {
  auto j = good_json();
  j["training"]["plant"] = "henon";
  std::string text = j.dump(2);
  const auto pos = text.find("\"henon\"");
  const auto line = 1 + std::count(text.begin(), text.begin() + static_cast<long>(pos), '\n');
  text.replace(pos, 7, "\"hen\xff\xfeon\"");
  const fs::path p = write("utf8.json", text);
  expect_load_error(p, p.string() + ":" + std::to_string(line) + ": invalid UTF-8 in a string");
  // Overlong encodings and lone surrogates are not UTF-8 either.
  std::string overlong = j.dump();
  overlong.replace(overlong.find("\"henon\""), 7, "\"\xc0\xaf\"");
  expect_load_error(write("overlong.json", overlong), "invalid UTF-8");
  std::string surrogate = j.dump();
  surrogate.replace(surrogate.find("\"henon\""), 7, "\"\xed\xa0\x80\"");
  expect_load_error(write("surrogate.json", surrogate), "invalid UTF-8");
  // Valid multi-byte text is fine (and refused only as an unknown plant elsewhere).
  std::string fine = j.dump();
  fine.replace(fine.find("\"henon\""), 7, "\"h\xc3\xa9non\"");
  EXPECT_EQ(Model::load(write("fine.json", fine)).info().plant.name, "h\xc3\xa9non");
}

TEST_F(ModelFiles, TheRecordedPlantRoundTripsAndMayBeEmpty) {
  Model m = henon_model();
  m.save(dir_ / "henon.json");
  EXPECT_EQ(Model::load(dir_ / "henon.json").info().plant.name, "henon");
  const Model anonymous(FeatureSpec{}, m.weights(), kNames, ngrc::TrainingInfo{});
  anonymous.save(dir_ / "anonymous.json");
  const Model loaded = Model::load(dir_ / "anonymous.json");
  EXPECT_TRUE(loaded.info().plant.name.empty());
  // A file without a training block records no plant either.
  auto j = good_json();
  j.erase("training");
  EXPECT_TRUE(Model::load(write("bare.json", j.dump())).info().plant.name.empty());
  // An infinite condition number is written as null and read back.
  ngrc::TrainingInfo info;
  info.condition_number = INFINITY;
  Model(FeatureSpec{}, m.weights(), kNames, info).save(dir_ / "inf.json");
  EXPECT_EQ(Model::load(dir_ / "inf.json").info().condition_number, INFINITY);
}

// ---- terms, state names, the increment form, equations (issue 7) -------------------

// Henon with delay taps, a user term and the increment form, trained.
Model henon_with_terms() {
  const ngrc::HenonMap plant({}, false);
  ngrc::TrainOptions o;
  o.features = ngrc::default_feature_spec(plant);
  o.features.taps = 2;
  o.features.terms = {"abs(x)", "sin(x*y)"};
  o.features.increment = true;
  o.data.train_points = 40;
  o.alpha = 1e-8;
  const auto r = ngrc::train_model(plant, o);
  if (!r.ok()) throw std::runtime_error(r.brief_report());
  return *r.model;
}

TEST(Model, PredictNextAddsTheCurrentOutputInTheIncrementForm) {
  const Model direct = henon_model();
  FeatureSpec spec = direct.spec();
  spec.increment = true;
  const Model increment(spec, direct.weights(), kNames, {});
  const std::array<double, 6> o_x{1.0, 0.3, -0.1, 0.09, -0.03, 0.01};
  const std::array<double, 1> u{0.05};
  const std::array<double, 1> y{0.3};
  std::array<double, 1> a{};
  std::array<double, 1> b{};
  direct.predict(o_x, u, a);
  direct.predict_next(o_x, u, y, b);
  EXPECT_EQ(b[0], a[0]);  // the direct form ignores Y_i
  increment.predict_next(o_x, u, y, b);
  EXPECT_EQ(b[0], a[0] + 0.3);
}

TEST(Model, AnAutonomousModelHasNoControlBlock) {
  FeatureSpec spec;
  spec.control_dim = 0;
  Eigen::RowVectorXd w(6);
  w << 1.0, 0.0, 1.0, -1.4, 0.0, 0.0;
  const Model m(spec, w, spec.feature_names({"x", "y"}), {});
  EXPECT_EQ(m.control_weights().cols(), 0);
  EXPECT_EQ(m.state_weights(), Eigen::MatrixXd(w));
  const std::array<double, 6> o_x{1.0, 0.3, -0.1, 0.09, -0.03, 0.01};
  std::array<double, 1> out{};
  m.predict(o_x, {}, out);
  EXPECT_DOUBLE_EQ(out[0], 1.0 - 1.4 * 0.09 - 0.1);
  // It fits a plant with controls (it forecasts the plant left alone).
  EXPECT_NO_THROW(m.check_compatible(ngrc::HenonMap({}, false)));
  const Model back = Model::from_json(m.to_json(), "auto.json");
  EXPECT_EQ(back.spec().control_dim, 0);
  EXPECT_EQ(back.weights(), m.weights());
}

TEST(ModelCompatibility, RecordedStateNamesAndEquationsMustMatch) {
  FeatureSpec spec;
  spec.state_names = {"p", "q"};
  const Model named(spec, Eigen::MatrixXd::Zero(1, 7), spec.feature_names(), {});
  expect_input_error([&] { named.check_compatible(ngrc::HenonMap({}, false)); },
                     "model was trained on states [p, q], plant 'henon' has [x, y]");
  ngrc::TrainingInfo info;
  info.plant.equations = {"x = 1 - a*x^2 + y + u", "y = b*x"};
  info.plant.parameters = {{"a", 1.4}, {"b", 0.3}};
  const Model from_equations(FeatureSpec{}, Eigen::MatrixXd::Zero(1, 7), kNames, info);
  expect_input_error([&] { from_equations.check_compatible(ngrc::HenonMap({}, false)); },
                     "model was trained on the map [x = 1 - a*x^2 + y + u; y = b*x], not on "
                     "plant 'henon'");
}

TEST(ModelCompatibility, OneReadingOfThePlantChecksModelsOfAnySpec) {
  // Read once for the paper's spec; it then checks models of that spec
  // against the names it built, and models of another spec against theirs.
  const ngrc::HenonMap henon({}, false);
  const ngrc::PlantCompatibility check(henon, FeatureSpec{});
  EXPECT_NO_THROW(check.check(henon_model()));
  const Model renamed(FeatureSpec{}, Eigen::MatrixXd::Zero(1, 7),
                      {"u", "c", "p", "q", "p^2", "p*q", "q^2"}, {});
  expect_input_error([&] { check.check(renamed); },
                     "model feature names [u, c, p, q, p^2, p*q, q^2] do not match the plant's "
                     "[u, c, x, y, x^2, x*y, y^2]");
  FeatureSpec cubic;
  cubic.orders = {3};
  const Model third(cubic, Eigen::MatrixXd::Zero(1, 8), cubic.feature_names({"x", "y"}), {});
  EXPECT_NO_THROW(check.check(third));
  const Model third_misnamed(cubic, Eigen::MatrixXd::Zero(1, 8),
                             {"u", "c", "x", "y", "x^2", "x*y", "y^2", "y^3"}, {});
  expect_input_error([&] { check.check(third_misnamed); },
                     "do not match the plant's [u, c, x, y, x^3, x^2*y, x*y^2, y^3]");
  // A reading for another state dimension builds no names; its dimension
  // test comes first, as in check_compatible.
  FeatureSpec three;
  three.state_dim = 3;
  three.observed = {0, 1, 2};
  const ngrc::PlantCompatibility other(henon, three);
  expect_input_error([&] { other.check(renamed); },
                     "model feature names [u, c, p, q, p^2, p*q, q^2] do not match");
  ngrc::TrainingInfo info;
  info.plant.name = "lozi";
  const Model elsewhere(FeatureSpec{}, Eigen::MatrixXd::Zero(1, 7), kNames, info);
  expect_input_error([&] { check.check(elsewhere); },
                     "model was trained on plant 'lozi', not 'henon'");
}

TEST_F(ModelFiles, TermsStateNamesAndTheIncrementFormRoundTripBitForBit) {
  const Model m = henon_with_terms();
  EXPECT_EQ(m.feature_names().back(), "sin(x*y)[-1]");
  const fs::path p = dir_ / "terms.json";
  m.save(p);
  const auto j = nlohmann::json::parse(std::ifstream(p));
  EXPECT_EQ(j["features"]["terms"], (std::vector<std::string>{"abs(x)", "sin(x*y)"}));
  EXPECT_EQ(j["features"]["state_names"], (std::vector<std::string>{"x", "y"}));
  EXPECT_EQ(j["features"]["increment"], true);
  const Model l = Model::load(p);
  EXPECT_EQ(l.spec(), m.spec());
  EXPECT_EQ(l.weights(), m.weights());
  EXPECT_EQ(l.feature_names(), m.feature_names());
  EXPECT_NO_THROW(l.check_compatible(ngrc::HenonMap({}, false)));
  // The loaded model evaluates its terms: predictions are bit-identical
  // along a trajectory (features built from each model's own spec).
  const ngrc::FeatureBuilder built(m.spec());
  const ngrc::FeatureBuilder loaded(l.spec());
  ngrc::ObservationHistory h(m.spec());
  // Start on the attractor (Henon from the origin, 100 steps in).
  const ngrc::HenonMap plant({}, false);
  std::array<double, 2> x{0.0, 0.0};
  for (int i = 0; i < 100; ++i) {
    std::array<double, 2> next{};
    plant.step(x, std::array<double, 1>{0.0}, next);
    x = next;
  }
  h.fill(x);
  std::vector<double> lin(static_cast<std::size_t>(m.spec().linear_dim()));
  std::vector<double> oa(static_cast<std::size_t>(m.spec().state_feature_dim()));
  std::vector<double> ob(oa.size());
  for (int i = 0; i < 50; ++i) {
    h.linear(lin);
    built.state_features(lin, oa);
    loaded.state_features(lin, ob);
    const std::array<double, 1> u{0.0};
    const std::array<double, 1> y{x[0]};
    std::array<double, 1> pa{};
    std::array<double, 1> pb{};
    m.predict_next(oa, u, y, pa);
    l.predict_next(ob, u, y, pb);
    ASSERT_EQ(std::bit_cast<std::uint64_t>(pa[0]), std::bit_cast<std::uint64_t>(pb[0])) << i;
    std::array<double, 2> next{};
    plant.step(x, u, next);
    // And it is a good model once the delay line holds the true past.
    if (i > 0) EXPECT_NEAR(pa[0], next[0], 1e-6) << i;
    x = next;
    h.push(x);
  }
}

TEST_F(ModelFiles, PlantEquationsAreStoredWhenGiven) {
  ngrc::TrainingInfo info;
  info.plant.equations = {"x = 1 - a*x^2 + y + u", "y = b*x"};
  info.plant.continuous_time = false;
  info.plant.parameters = {{"a", 1.4}, {"b", 0.3}};
  const Model m(FeatureSpec{}, henon_model().weights(), kNames, info);
  const auto j = m.to_json();
  EXPECT_EQ(j["training"]["plant"], "");
  EXPECT_EQ(j["training"]["plant_equations"], info.plant.equations);
  EXPECT_EQ(j["training"]["plant_continuous_time"], false);
  EXPECT_EQ(Model::from_json(j, "eq.json").info().plant, info.plant);
  info.plant.continuous_time = true;
  const Model flow(FeatureSpec{}, henon_model().weights(), kNames, info);
  EXPECT_EQ(Model::from_json(flow.to_json(), "flow.json").info().plant, info.plant);
  // A named plant writes neither key.
  EXPECT_FALSE(good_json()["training"].contains("plant_equations"));
  EXPECT_FALSE(good_json()["training"].contains("plant_continuous_time"));
  auto bad = j;
  bad["training"]["plant_equations"] = "x = y";
  expect_load_error(write("badeq.json", bad.dump()),
                    "key 'training.plant_equations' must be an array of strings");
  bad = j;
  bad["training"]["plant_continuous_time"] = 1;
  expect_load_error(write("badct.json", bad.dump()),
                    "key 'training.plant_continuous_time' must be true or false");
}

// A version-1 file as the previous release wrote it (fuzz/corpus/model/henon.json).
TEST_F(ModelFiles, AVersionOneFileStillLoads) {
  const std::string v1 =
      R"({"feature_names": ["u", "c", "x", "y", "x^2", "x*y", "y^2"], "features": {"constant": )"
      R"(true, "constant_value": 1.0, "control_dim": 1, "observed": [0, 1], "orders": [2], )"
      R"("outputs": [0], "skip": 1, "state_dim": 2, "taps": 1}, "format": "ngrc-model", )"
      R"("training": {"alpha": 0.0, "alpha_mode": "fixed", "condition_number": 413.6096830400451, )"
      R"("noise_sigma": [], "plant": "henon", "plant_parameters": {"a": 1.4, "b": 0.3, "g": 1.0}, )"
      R"("rank": 7, "restarts": 0, "seed": 1, "sigma_u": 0.1, "test_points": 0, "test_rmse": null, )"
      R"("train_points": 10, "train_rmse": 4.605251409813827e-16}, "version": 1, "weights": )"
      R"([[0.9999999999999992, 1.000000000000001, -4.338222011417206e-15, 0.999999999999997, )"
      R"(-1.3999999999999981, 1.397093258924011e-14, -1.1773108421121256e-14]]})";
  const Model m = Model::load(write("v1.json", v1));
  EXPECT_EQ(m.spec(), FeatureSpec{});
  EXPECT_FALSE(m.spec().increment);
  EXPECT_TRUE(m.spec().terms.empty());
  EXPECT_EQ(m.info().plant.name, "henon");
  EXPECT_EQ(m.info().plant.parameters.at("a"), 1.4);
  EXPECT_TRUE(m.info().plant.equations.empty());
  EXPECT_NO_THROW(m.check_compatible(ngrc::HenonMap({}, false)));
  // Saving it writes version 2 with the new keys.
  EXPECT_EQ(m.to_json()["version"], 2);
  EXPECT_EQ(m.to_json()["features"]["terms"], nlohmann::json::array());
}

TEST_F(ModelFiles, ABadTermInAFileNamesTheFileAndTheTerm) {
  auto j = henon_with_terms().to_json();
  j["features"]["terms"][1] = "sin(x*z)";
  expect_load_error(write("z.json", j.dump()),
                    "features: term 'sin(x*z)': unknown name 'z' at position 7 (observed: x, y)");
  j = henon_with_terms().to_json();
  j["features"]["state_names"] = {"x"};
  expect_load_error(write("names.json", j.dump()), "state_names [x] has 1 names");
}

}  // namespace
