#pragma once
/// Which source a result came from, for the JSON summaries of training and evaluation.

#include <string>

namespace form2fit {

/// The git commit of the source tree this binary was built from (short hash, "+dirty" when the
/// tree has uncommitted changes), read at run time; "unknown" outside a git checkout.
std::string SourceCommit();

}  // namespace form2fit
