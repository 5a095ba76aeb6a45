#include "form2fit/common/version.h"

#include "form2fit/common/commit_stamp.h"
#include "form2fit/common/install_dirs.h"

namespace form2fit {

std::string BuildCommit() { return FORM2FIT_BUILD_COMMIT; }

std::string Version() { return FORM2FIT_VERSION; }

}  // namespace form2fit
