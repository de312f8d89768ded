// Errors that ngrc reports to its users.
//
// Bad user input (a file, a flag, a configuration key, a value) throws
// ngrc::InputError, whose message names where the value came from and what it
// was. Numerical outcomes such as a diverging plant or a rank-deficient
// training matrix are NOT exceptions: they are statuses in the result structs.
#pragma once

#include <stdexcept>
#include <string>

namespace ngrc {

/// A user-facing input error: the message names the file, line, key or flag
/// and the offending value.
class InputError : public std::invalid_argument {
 public:
  using std::invalid_argument::invalid_argument;
};

}  // namespace ngrc
