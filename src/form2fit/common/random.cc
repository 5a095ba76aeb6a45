#include "form2fit/common/random.h"

namespace form2fit {

Rng MakeRng(uint64_t seed, uint64_t index) {
  // splitmix64 of (seed, index) so that neighbouring indices give unrelated streams.
  uint64_t z = seed * 0x9E3779B97F4A7C15ULL + index + 0x632BE59BD9B4E019ULL;
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
  z ^= z >> 31;
  std::seed_seq seq{static_cast<uint32_t>(z), static_cast<uint32_t>(z >> 32)};
  return Rng(seq);
}

double Uniform(Rng& rng, double lo, double hi) {
  return std::uniform_real_distribution<double>(lo, hi)(rng);
}

int UniformInt(Rng& rng, int lo, int hi) { return std::uniform_int_distribution<int>(lo, hi)(rng); }

double Gaussian(Rng& rng, double stddev) {
  return stddev > 0 ? std::normal_distribution<double>(0.0, stddev)(rng) : 0.0;
}

}  // namespace form2fit
