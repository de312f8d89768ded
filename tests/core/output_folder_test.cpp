// Results folders written as one unit (output_folder.hpp), and the refusal of
// write_file_atomically to replace what is not a regular file (io.hpp).
#include "ngrc/core/output_folder.hpp"

#include <gtest/gtest.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "ngrc/core/error.hpp"
#include "ngrc/core/io.hpp"
#include "test_helpers.hpp"

namespace {

namespace fs = std::filesystem;
using ngrc::OutputFolder;

class OutputFolders : public testing::Test {
 protected:
  static void write(const fs::path& p, const std::string& text) { std::ofstream(p) << text; }
  static std::string read(const fs::path& p) {
    std::ifstream in(p);
    std::stringstream ss;
    ss << in.rdbuf();
    return ss.str();
  }
  std::vector<std::string> entries() const {
    std::vector<std::string> names;
    for (const auto& e : fs::directory_iterator(root_)) names.push_back(e.path().filename());
    std::sort(names.begin(), names.end());
    return names;
  }
  ScratchDir scratch_{"output_folder_test"};
  const fs::path& root_ = scratch_.path();
};

TEST_F(OutputFolders, WritesIntoATemporaryAndCommitsAsOneUnit) {
  const fs::path dest = root_ / "results";
  {
    OutputFolder out(dest, "--out");
    EXPECT_NE(out.path(), dest);
    EXPECT_EQ(out.path().parent_path(), dest.parent_path());
    EXPECT_TRUE(out.path().filename().string().starts_with("results.tmp-"));
    EXPECT_TRUE(ngrc::has_output_marker(out.path()));
    write(out.file("a.csv"), "1\n");
    EXPECT_FALSE(fs::exists(dest)) << "nothing appears before commit";
    out.commit();
    EXPECT_TRUE(out.committed());
    EXPECT_THROW(out.commit(), std::logic_error);
  }
  EXPECT_EQ(read(dest / "a.csv"), "1\n");
  EXPECT_TRUE(ngrc::has_output_marker(dest));
  const std::string marker = read(dest / std::string(ngrc::kOutputMarker));
  EXPECT_EQ(marker, "ngrc-output\npid " + std::to_string(getpid()) + "\n");
  EXPECT_EQ(entries(), std::vector<std::string>{"results"}) << "no temporary left";
}

TEST_F(OutputFolders, TheFolderGetsTheUmasksPermissionsNotMkdtemps0700) {
  const mode_t old_mask = ::umask(022);
  const fs::path dest = root_ / "shared";
  {
    OutputFolder out(dest, "--out");
    out.commit();
  }
  ::umask(old_mask);
  // Regression: results were left readable by their owner only.
  EXPECT_EQ(fs::status(dest).permissions() & fs::perms::all, static_cast<fs::perms>(0755));
}

TEST_F(OutputFolders, ReplacesAFolderItWroteAndRemovesTheOldOne) {
  const fs::path dest = root_ / "r";
  {
    OutputFolder out(dest, "--out");
    write(out.file("old.csv"), "old");
    out.commit();
  }
  {
    OutputFolder out(dest, "--out");
    write(out.file("new.csv"), "new");
    out.commit();
  }
  EXPECT_FALSE(fs::exists(dest / "old.csv"));
  EXPECT_EQ(read(dest / "new.csv"), "new");
  EXPECT_EQ(entries(), std::vector<std::string>{"r"});
}

TEST_F(OutputFolders, WithoutCommitNothingChanges) {
  const fs::path dest = root_ / "r";
  fs::create_directories(dest);
  write(dest / std::string(ngrc::kOutputMarker), "ngrc-output\npid 1\n");
  write(dest / "keep.csv", "keep");
  {
    OutputFolder out(dest, "--out");
    write(out.file("x.csv"), "x");
  }  // e.g. an exception: the destructor removes the temporary
  EXPECT_EQ(read(dest / "keep.csv"), "keep");
  EXPECT_EQ(entries(), std::vector<std::string>{"r"});
}

TEST_F(OutputFolders, AnEmptyFolderMayBeReplaced) {
  const fs::path dest = root_ / "empty";
  fs::create_directories(dest);
  OutputFolder out(dest, "--out");
  out.commit();
  EXPECT_TRUE(ngrc::has_output_marker(dest));
}

// Regression: reproduce --out replaced any folder holding a run.json.
TEST_F(OutputFolders, RefusesFoldersItDidNotWrite) {
  const fs::path dest = root_ / "data";
  fs::create_directories(dest);
  write(dest / "run.json", "{}");
  write(dest / "thesis.tex", "precious");
  expect_input_error([&] { OutputFolder out(dest, "--out"); },
                     "--out '" + dest.string() +
                         "': exists and was not written by ngrc (no .ngrc-output); refusing to "
                         "replace it");
  EXPECT_EQ(read(dest / "thesis.tex"), "precious");
  // A marker that is a folder (or a symlink) does not count.
  fs::create_directories(dest / std::string(ngrc::kOutputMarker));
  expect_input_error([&] { OutputFolder out(dest, "--out"); }, "was not written by ngrc");
  EXPECT_EQ(entries(), std::vector<std::string>{"data"}) << "no temporary was created";
}

TEST_F(OutputFolders, RefusesFilesSymlinksAndTheWorkingDirectory) {
  write(root_ / "file", "x");
  expect_input_error([&] { OutputFolder out(root_ / "file", "--out"); },
                     "'" + (root_ / "file").string() + "': exists and is not a directory");
  fs::create_directories(root_ / "target");
  write(root_ / "target" / std::string(ngrc::kOutputMarker), "ngrc-output\npid 1\n");
  fs::create_directory_symlink(root_ / "target", root_ / "link");
  expect_input_error([&] { OutputFolder out(root_ / "link", "--out"); },
                     "is a symbolic link; refusing to replace it");
  expect_input_error([&] { OutputFolder out(root_ / "link/", "--out"); }, "symbolic link");
  expect_input_error([&] { OutputFolder out("", "--out"); }, "--out: the folder name is empty");
  // Regression: --out ../<cwd> emptied the working directory.
  const fs::path cwd = fs::current_path();
  expect_input_error([&] { OutputFolder out(cwd, "--out"); },
                     "is the working directory or a folder above it");
  expect_input_error([&] { OutputFolder out(".", "--out"); }, "is the working directory");
  expect_input_error([&] { OutputFolder out("..", "--out"); }, "a folder above it");
  expect_input_error([&] { OutputFolder out(cwd / ".." / cwd.filename(), "--out"); },
                     "is the working directory");
  expect_input_error([&] { OutputFolder out("/", "--out"); }, "refusing to replace it");
}

TEST_F(OutputFolders, CreatesMissingParents) {
  const fs::path dest = root_ / "a" / "b" / "c";
  OutputFolder out(dest, "--out");
  out.commit();
  EXPECT_TRUE(fs::is_directory(dest));
}

TEST_F(OutputFolders, RemovesStaleTemporariesOfDeadProcessesOnly) {
  // A pid that is certainly dead: a child that has exited and been reaped.
  const pid_t child = fork();
  if (child == 0) _exit(0);
  ASSERT_GT(child, 0);
  int status = 0;
  waitpid(child, &status, 0);
  const fs::path dest = root_ / "r";
  auto make_temp = [&](const std::string& name, const std::string& marker) {
    fs::create_directories(root_ / name);
    if (!marker.empty()) write(root_ / name / std::string(ngrc::kOutputMarker), marker);
    write(root_ / name / "data.csv", "x");
  };
  make_temp("r.tmp-dead01", "ngrc-output\npid " + std::to_string(child) + "\n");
  make_temp("r.tmp-alive1", "ngrc-output\npid " + std::to_string(getpid()) + "\n");
  make_temp("r.tmp-nomark", "");
  make_temp("r.tmp-other1", "something else\npid " + std::to_string(child) + "\n");
  make_temp("q.tmp-dead02", "ngrc-output\npid " + std::to_string(child) + "\n");
  {
    OutputFolder out(dest, "--out");
    out.commit();
  }
  EXPECT_EQ(entries(), (std::vector<std::string>{"q.tmp-dead02", "r", "r.tmp-alive1",
                                                 "r.tmp-nomark", "r.tmp-other1"}));
}

TEST_F(OutputFolders, ConcurrentFoldersForOneDestinationDoNotCollide) {
  const fs::path dest = root_ / "r";
  OutputFolder a(dest, "--out");
  OutputFolder b(dest, "--out");
  EXPECT_NE(a.path(), b.path());
  write(a.file("a"), "a");
  write(b.file("b"), "b");
  a.commit();
  b.commit();  // replaces a's results, which carry the marker
  EXPECT_TRUE(fs::exists(dest / "b"));
  EXPECT_FALSE(fs::exists(dest / "a"));
}

// ---- write_file_atomically ---------------------------------------------------------------

TEST_F(OutputFolders, AtomicWritesReplaceRegularFilesOnly) {
  const fs::path p = root_ / "model.json";
  ngrc::write_file_atomically(p, [](std::ostream& o) { o << "one"; });
  ngrc::write_file_atomically(p, [](std::ostream& o) { o << "two"; });
  EXPECT_EQ(read(p), "two");
  // Regression: a symlink, a fifo or a device node was replaced by a file.
  write(root_ / "real", "real");
  fs::create_symlink(root_ / "real", root_ / "link");
  expect_input_error(
      [&] { ngrc::write_file_atomically(root_ / "link", [](std::ostream& o) { o << "x"; }); },
      "'" + (root_ / "link").string() + "' exists and is not a regular file");
  EXPECT_TRUE(fs::is_symlink(root_ / "link"));
  EXPECT_EQ(read(root_ / "real"), "real");
  ASSERT_EQ(mkfifo((root_ / "fifo").c_str(), 0600), 0);
  expect_input_error(
      [&] { ngrc::write_file_atomically(root_ / "fifo", [](std::ostream& o) { o << "x"; }); },
      "exists and is not a regular file");
  EXPECT_TRUE(fs::is_fifo(root_ / "fifo"));
  fs::create_directories(root_ / "dir");
  expect_input_error(
      [&] { ngrc::write_file_atomically(root_ / "dir", [](std::ostream& o) { o << "x"; }); },
      "exists and is not a regular file");
  if (fs::exists("/dev/null")) {
    expect_input_error(
        [] { ngrc::write_file_atomically("/dev/null", [](std::ostream& o) { o << "x"; }); },
        "'/dev/null' exists and is not a regular file");
  }
  // Nothing is left beside them.
  EXPECT_EQ(entries(), (std::vector<std::string>{"dir", "fifo", "link", "model.json", "real"}));
}

}  // namespace
