// Shared helpers for the test suite.
#pragma once

#include <gtest/gtest.h>

#include <unistd.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <functional>
#include <string>
#include <string_view>

#include <Eigen/Core>
#include "ngrc/core/error.hpp"

/// Element-wise |a - b| <= tol, with a readable failure message.
#define EXPECT_EIGEN_NEAR(a, b, tol)                                                    \
  do {                                                                                  \
    const Eigen::MatrixXd ngrc_a_ = (a);                                                \
    const Eigen::MatrixXd ngrc_b_ = (b);                                                \
    ASSERT_EQ(ngrc_a_.rows(), ngrc_b_.rows());                                          \
    ASSERT_EQ(ngrc_a_.cols(), ngrc_b_.cols());                                          \
    EXPECT_LE((ngrc_a_ - ngrc_b_).cwiseAbs().maxCoeff(), (tol)) << "expected\n"         \
                                                                << ngrc_b_ << "\ngot\n" \
                                                                << ngrc_a_;             \
  } while (0)

/// Expects `f` to throw ngrc::InputError whose message contains `fragment`.
inline void expect_input_error(const std::function<void()>& f, const std::string& fragment) {
  try {
    f();
    ADD_FAILURE() << "expected InputError mentioning " << fragment;
  } catch (const ngrc::InputError& e) {
    EXPECT_NE(std::string(e.what()).find(fragment), std::string::npos) << e.what();
  }
}

/// A scratch folder for one test, removed when it goes out of scope. Its name
/// holds the process id and the test's full name, so the release and the
/// sanitizer suites (and ctest -j) never share one:
///   <TempDir>/ngrc_<prefix>_<pid>_<Suite>_<Test>
class ScratchDir {
 public:
  explicit ScratchDir(std::string_view prefix) {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    std::string name = std::string("ngrc_") + std::string(prefix) + "_" +
                       std::to_string(::getpid()) + "_" + info->test_suite_name() + "_" +
                       info->name();
    std::replace(name.begin(), name.end(), '/', '_');  // parameterised names hold '/'
    path_ = std::filesystem::path(::testing::TempDir()) / name;
    std::filesystem::remove_all(path_);
    std::filesystem::create_directories(path_);
  }
  ~ScratchDir() {
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  ScratchDir(const ScratchDir&) = delete;
  ScratchDir& operator=(const ScratchDir&) = delete;

  [[nodiscard]] const std::filesystem::path& path() const { return path_; }
  /// Writes `text` to the file `name` in the folder and returns its path.
  std::filesystem::path write(const std::string& name, const std::string& text) const {
    const auto p = path_ / name;
    std::ofstream(p, std::ios::binary) << text;
    return p;
  }

 private:
  std::filesystem::path path_;
};
