#pragma once
/// Errors used across form2fit (see STYLE.md, "Errors").
///
/// InputError: bad input from a caller, a flag or a file. The message names the file and field where
/// one exists: "kits/fruits.json: objects[2].height_mm: must be > 0, got -1".
/// F2F_CHECK: an always-on check of one of our own invariants (not of user input).

#include <stdexcept>
#include <string>
#include <vector>

#include <fmt/format.h>

namespace form2fit {

/// Bad input from a caller, flag or file; the CLI prints what() as one line and exits non-zero.
class InputError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Bad input that is a file or folder which does not exist (the Python API raises
/// FileNotFoundError for it, ValueError for every other InputError).
class MissingFileError : public InputError {
 public:
  using InputError::InputError;
};

/// A file that could not be written (a full disk, a read-only folder): the message names it and
/// says why ("PATH.tmp: write failed: No space left on device ..."). Long runs leave no
/// half-written file behind and continue with resume once the cause is gone.
class WriteError : public InputError {
 public:
  using InputError::InputError;
};

/// A long run (collection, training) stopped because its caller asked it to (the Python API on
/// Ctrl-C): it stops as a kill would, and a rerun with resume continues.
class Cancelled : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Collects several input problems so that all of them are reported together.
class ProblemList {
 public:
  /// @param context  prefix for every problem, usually the file path.
  explicit ProblemList(std::string context) : context_(std::move(context)) {}
  void Add(const std::string& field, const std::string& problem);
  bool empty() const { return problems_.empty(); }
  /// Throws InputError listing every problem ("ctx: a: ...; ctx: b: ...") if there are any.
  void ThrowIfAny() const;

 private:
  std::string context_;
  std::vector<std::string> problems_;
};

[[noreturn]] void FailInvariant(const char* expr, const char* file, int line, const std::string& msg);

}  // namespace form2fit

/// Always-on invariant check: F2F_CHECK(rows > 0, "heightmap rows").
#define F2F_CHECK(cond, msg)                                         \
  do {                                                               \
    if (!(cond)) ::form2fit::FailInvariant(#cond, __FILE__, __LINE__, (msg)); \
  } while (0)
