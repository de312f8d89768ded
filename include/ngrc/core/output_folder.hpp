// Results folders written as one unit.
//
// Everything is written into a fresh temporary sibling DIR.tmp-XXXXXX (made
// with mkdtemp, so concurrent runs never share one), which commit() renames to
// DIR. Until then DIR is untouched; a run that fails or is interrupted leaves
// DIR as it was.
//
// A folder written this way carries the marker file `.ngrc-output` (its first
// line "ngrc-output", its second "pid N" of the writing process). Only a
// folder with the marker (or an empty one) is ever replaced, so that a typo in
// --out cannot delete someone's data. A temporary left behind by a killed run
// (its marker's pid no longer alive) is removed by the next run that writes
// beside it.
#pragma once

#include <filesystem>
#include <string>
#include <string_view>

namespace ngrc {

inline constexpr std::string_view kOutputMarker = ".ngrc-output";

class OutputFolder {
 public:
  /// `what` names the flag or key in errors ("--out"). Throws InputError for
  /// an empty path, "." or "..", the working directory or a folder above it,
  /// a symlink, a path that exists and is not a directory, and a non-empty
  /// directory without the marker ("--out 'DIR': exists and was not written by
  /// ngrc (no .ngrc-output); refusing to replace it"). Creates the parent
  /// folders if needed, removes stale temporaries DIR.tmp-* (marker present,
  /// pid dead), then creates the temporary folder with the marker.
  OutputFolder(std::filesystem::path destination, std::string what);
  ~OutputFolder();
  OutputFolder(const OutputFolder&) = delete;
  OutputFolder& operator=(const OutputFolder&) = delete;

  /// The temporary folder to write into (until commit()).
  [[nodiscard]] const std::filesystem::path& path() const { return tmp_; }
  /// The final folder.
  [[nodiscard]] const std::filesystem::path& destination() const { return destination_; }
  /// path() / name.
  [[nodiscard]] std::filesystem::path file(std::string_view name) const;
  [[nodiscard]] bool committed() const { return committed_; }

  /// Moves the results into place: an existing DIR (checked again) is renamed
  /// aside, the temporary renamed to DIR, and the old one deleted. On failure
  /// DIR is restored and InputError thrown. Throws std::logic_error if called
  /// twice.
  void commit();

 private:
  std::filesystem::path destination_;
  std::string what_;
  std::filesystem::path tmp_;
  bool committed_ = false;
};

/// Whether `dir` holds the marker as a regular file.
[[nodiscard]] bool has_output_marker(const std::filesystem::path& dir);

}  // namespace ngrc
