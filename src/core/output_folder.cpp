#include "ngrc/core/output_folder.hpp"

#include <fmt/format.h>
#include <sys/stat.h>
#include <unistd.h>
#include <cerrno>
#include <csignal>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <stdexcept>
#include <vector>

#include "ngrc/core/error.hpp"
#include "ngrc/core/io.hpp"

namespace ngrc {

namespace fs = std::filesystem;

namespace {

constexpr std::string_view kMarkerTitle = "ngrc-output";

bool is_marker_file(const fs::path& dir) {
  std::error_code ec;
  return fs::is_regular_file(fs::symlink_status(dir / kOutputMarker, ec));
}

void write_marker(const fs::path& dir) {
  std::ofstream out(dir / kOutputMarker, std::ios::binary | std::ios::trunc);
  out << kMarkerTitle << "\npid " << getpid() << '\n';
  out.flush();
  if (!out) {
    throw InputError(fmt::format("cannot write '{}'", (dir / kOutputMarker).string()));
  }
}

// The pid recorded in a marker, or 0 if the file is not a marker of ours.
long marker_pid(const fs::path& dir) {
  if (!is_marker_file(dir)) return 0;
  std::ifstream in(dir / kOutputMarker);
  std::string title, pid_key, pid_text;
  std::getline(in, title);
  in >> pid_key >> pid_text;
  if (title != kMarkerTitle || pid_key != "pid") return 0;
  try {
    return static_cast<long>(parse_integer(pid_text, "pid", 1, 1'000'000'000));
  } catch (const InputError&) {
    return 0;
  }
}

bool process_alive(long pid) {
  return ::kill(static_cast<pid_t>(pid), 0) == 0 || errno != ESRCH;
}

// `a` equals `b` or is one of its ancestors (both absolute and normal).
bool is_same_or_ancestor(const fs::path& a, const fs::path& b) {
  auto ia = a.begin();
  auto ib = b.begin();
  for (; ia != a.end(); ++ia, ++ib) {
    if (ia->empty()) continue;  // a trailing separator
    if (ib == b.end() || *ia != *ib) return false;
  }
  return true;
}

// Refuses what must not be replaced; `what` and `shown` name it.
void check_replaceable(const fs::path& dir, const std::string& what, const std::string& shown) {
  std::error_code ec;
  const fs::file_status st = fs::symlink_status(dir, ec);
  if (!fs::exists(st)) return;
  if (fs::is_symlink(st)) {
    throw InputError(
        fmt::format("{} '{}': is a symbolic link; refusing to replace it", what, shown));
  }
  if (!fs::is_directory(st)) {
    throw InputError(fmt::format("{} '{}': exists and is not a directory", what, shown));
  }
  if (!fs::is_empty(dir, ec) && !is_marker_file(dir)) {
    throw InputError(
        fmt::format("{} '{}': exists and was not written by ngrc (no {}); refusing to replace it",
                    what, shown, kOutputMarker));
  }
}

void remove_stale_temporaries(const fs::path& parent, const std::string& name) {
  const std::string prefix = name + ".tmp-";
  std::error_code ec;
  std::vector<fs::path> stale;
  for (fs::directory_iterator it(parent, ec), end; !ec && it != end; it.increment(ec)) {
    const fs::path& p = it->path();
    if (!p.filename().string().starts_with(prefix)) continue;
    std::error_code ignore;
    if (!fs::is_directory(fs::symlink_status(p, ignore))) continue;
    const long pid = marker_pid(p);
    if (pid != 0 && !process_alive(pid)) stale.push_back(p);
  }
  for (const auto& p : stale) fs::remove_all(p, ec);
}

}  // namespace

bool has_output_marker(const fs::path& dir) {
  return is_marker_file(dir);
}

OutputFolder::OutputFolder(fs::path destination, std::string what) : what_(std::move(what)) {
  const std::string shown = destination.string();
  if (destination.empty()) throw InputError(fmt::format("{}: the folder name is empty", what_));
  std::error_code ec;
  fs::path absolute = fs::absolute(destination, ec).lexically_normal();
  if (ec) throw InputError(fmt::format("{} '{}': {}", what_, shown, ec.message()));
  if (absolute.filename().empty()) absolute = absolute.parent_path();  // "DIR/"
  const fs::path cwd = fs::current_path(ec).lexically_normal();
  if (absolute == absolute.root_path() || (!ec && is_same_or_ancestor(absolute, cwd))) {
    throw InputError(fmt::format(
        "{} '{}': is the working directory or a folder above it; refusing to replace it", what_,
        shown));
  }
  // Kept as given (normalised, without a trailing separator) for messages.
  destination_ = destination.lexically_normal();
  if (destination_.filename().empty()) destination_ = destination_.parent_path();
  check_replaceable(destination_, what_, shown);
  const fs::path parent =
      destination_.parent_path().empty() ? fs::path(".") : destination_.parent_path();
  fs::create_directories(parent, ec);
  if (ec) {
    throw InputError(fmt::format("{} '{}': cannot create '{}': {}", what_, shown, parent.string(),
                                 ec.message()));
  }
  const std::string name = destination_.filename().string();
  remove_stale_temporaries(parent, name);
  std::string pattern = (parent / (name + ".tmp-XXXXXX")).string();
  std::vector<char> buffer(pattern.begin(), pattern.end());
  buffer.push_back('\0');
  if (::mkdtemp(buffer.data()) == nullptr) {
    throw InputError(fmt::format("{} '{}': cannot create a temporary folder in '{}': {}", what_,
                                 shown, parent.string(), std::strerror(errno)));
  }
  tmp_ = fs::path(buffer.data());
  try {
    // mkdtemp makes the folder 0700; a results folder gets the permissions
    // any new folder would (0777 less the umask).
    const mode_t mask = ::umask(0);
    ::umask(mask);
    fs::permissions(tmp_, static_cast<fs::perms>(0777 & ~mask), fs::perm_options::replace);
    write_marker(tmp_);
  } catch (...) {
    fs::remove_all(tmp_, ec);
    throw;
  }
}

OutputFolder::~OutputFolder() {
  if (!committed_ && !tmp_.empty()) {
    std::error_code ec;
    fs::remove_all(tmp_, ec);
  }
}

fs::path OutputFolder::file(std::string_view name) const {
  return tmp_ / fs::path(std::string(name));
}

void OutputFolder::commit() {
  if (committed_) throw std::logic_error("OutputFolder::commit called twice");
  const std::string shown = destination_.string();
  // The destination may have appeared while the run was writing.
  check_replaceable(destination_, what_, shown);
  std::error_code ec;
  if (fs::exists(fs::symlink_status(destination_, ec))) {
    // Aside under a mkdtemp name of the temporary pattern: rename() replaces
    // the empty folder, and a kill before the removal leaves a folder that the
    // next run recognises as stale (the old marker's pid).
    const fs::path parent =
        destination_.parent_path().empty() ? fs::path(".") : destination_.parent_path();
    std::string pattern = (parent / (destination_.filename().string() + ".tmp-XXXXXX")).string();
    std::vector<char> buffer(pattern.begin(), pattern.end());
    buffer.push_back('\0');
    if (::mkdtemp(buffer.data()) == nullptr) {
      throw InputError(fmt::format("cannot replace '{}': {}", shown, std::strerror(errno)));
    }
    const fs::path old(buffer.data());
    fs::rename(destination_, old, ec);
    if (ec) {
      std::error_code ignore;
      fs::remove(old, ignore);
      throw InputError(fmt::format("cannot replace '{}': {}", shown, ec.message()));
    }
    fs::rename(tmp_, destination_, ec);
    if (ec) {
      std::error_code ignore;
      fs::rename(old, destination_, ignore);
      throw InputError(fmt::format("cannot move results into '{}': {}", shown, ec.message()));
    }
    committed_ = true;
    fs::remove_all(old, ec);
    return;
  }
  fs::rename(tmp_, destination_, ec);
  if (ec) throw InputError(fmt::format("cannot move results into '{}': {}", shown, ec.message()));
  committed_ = true;
}

}  // namespace ngrc
