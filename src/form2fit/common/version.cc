#include "form2fit/common/version.h"

#include <cstdio>
#include <memory>

namespace form2fit {

namespace {

std::string Run(const std::string& command) {
  std::unique_ptr<FILE, int (*)(FILE*)> pipe(popen(command.c_str(), "r"), pclose);
  if (!pipe) return "";
  std::string out;
  char buffer[256];
  while (fgets(buffer, sizeof buffer, pipe.get())) out += buffer;
  while (!out.empty() && (out.back() == '\n' || out.back() == '\r')) out.pop_back();
  return out;
}

}  // namespace

std::string SourceCommit() {
  const std::string git = std::string("git -C '") + FORM2FIT_SOURCE_DIR + "' ";
  const std::string hash = Run(git + "rev-parse --short HEAD 2>/dev/null");
  if (hash.empty()) return "unknown";
  const std::string dirty = Run(git + "status --porcelain --untracked-files=no 2>/dev/null");
  return dirty.empty() ? hash : hash + "+dirty";
}

}  // namespace form2fit
