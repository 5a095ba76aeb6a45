#include "form2fit/common/data_dir.h"

#include <cstdlib>
#include <system_error>

#include <fmt/format.h>

#include "form2fit/common/error.h"
#include "form2fit/common/install_dirs.h"

namespace form2fit {

namespace fs = std::filesystem;

fs::path ProgramPath() {
  std::error_code ec;
  const fs::path p = fs::read_symlink("/proc/self/exe", ec);
  return ec ? fs::path() : p;
}

fs::path DataDir() {
  std::error_code ec;
  if (const char* env = std::getenv("FORM2FIT_DATA"); env && *env) {
    if (!fs::is_directory(env, ec)) throw InputError(fmt::format("FORM2FIT_DATA: {}: no such folder", env));
    return env;
  }
  std::string tried;
  if (const fs::path program = ProgramPath(); !program.empty()) {
    const fs::path bin = program.parent_path();
    for (const fs::path& candidate : {bin.parent_path() / "share" / "form2fit", bin / "share" / "form2fit"}) {
      if (fs::is_directory(candidate, ec)) return candidate;
      tried += candidate.string() + ", ";
    }
  }
  const fs::path configured = FORM2FIT_INSTALL_DATA_DIR;
  if (fs::is_directory(configured, ec)) return configured;
  tried += configured.string();
  throw InputError(fmt::format("form2fit's data folder (kits, models) not found (tried {}); set FORM2FIT_DATA to it", tried));
}

}  // namespace form2fit
