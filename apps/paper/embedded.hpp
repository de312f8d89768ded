// The data files of the paper's application, embedded at build time
// (apps/paper/embed.cmake): figures/*.toml, paper_values.toml, plots/*.gp.
#pragma once

#include <span>
#include <string_view>

namespace ngrc {

struct EmbeddedFile {
  std::string_view path;  ///< relative to apps/paper, e.g. "figures/fig4.toml"
  std::string_view text;  ///< the file's bytes
};

/// Every embedded file, sorted by path.
[[nodiscard]] std::span<const EmbeddedFile> embedded_files();

}  // namespace ngrc
