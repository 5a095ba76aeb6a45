#include "form2fit/common/error.h"

namespace form2fit {

void ProblemList::Add(const std::string& field, const std::string& problem) {
  problems_.push_back(fmt::format("{}: {}: {}", context_, field, problem));
}

void ProblemList::ThrowIfAny() const {
  if (problems_.empty()) return;
  std::string all;
  for (size_t i = 0; i < problems_.size(); ++i) {
    if (i) all += "; ";
    all += problems_[i];
  }
  throw InputError(all);
}

void FailInvariant(const char* expr, const char* file, int line, const std::string& msg) {
  throw std::logic_error(fmt::format("internal invariant broken at {}:{}: {} ({})", file, line, msg, expr));
}

}  // namespace form2fit
