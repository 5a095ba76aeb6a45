#include "form2fit/data/dataset.h"

namespace form2fit::data {

std::string SplitName(Split split) {
  switch (split) {
    case Split::kTrain: return "train";
    case Split::kValid: return "valid";
    case Split::kTest: return "test";
  }
  return "train";
}

Split SplitOf(int sequence_id) {
  const int d = ((sequence_id % 10) + 10) % 10;
  return d == 8 ? Split::kValid : d == 9 ? Split::kTest : Split::kTrain;
}

}  // namespace form2fit::data
