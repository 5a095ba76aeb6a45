#pragma once
/// Which source a result came from, for the JSON summaries of training and evaluation.

#include <string>

namespace form2fit {

/// The git commit this binary was built from (short hash, "+dirty" when tracked files differed
/// from it), stamped at build time (cmake/commit_stamp.cmake); "unknown" when built outside a git
/// checkout. It does not read the source tree at run time.
std::string BuildCommit();

/// The release version (CMake's project version), e.g. "0.1.0".
std::string Version();

}  // namespace form2fit
