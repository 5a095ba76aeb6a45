#pragma once
/// Seeded randomness. Every stochastic function takes an Rng& explicitly; there is no global state.

#include <cstdint>
#include <random>

namespace form2fit {

using Rng = std::mt19937_64;

/// A generator for sub-task `index` of a run seeded with `seed` (shards, trials, workers): the
/// same (seed, index) always gives the same stream, independent of how work is split.
Rng MakeRng(uint64_t seed, uint64_t index = 0);

/// Uniform real in [lo, hi).
double Uniform(Rng& rng, double lo, double hi);
/// Uniform integer in [lo, hi] (inclusive).
int UniformInt(Rng& rng, int lo, int hi);
/// Normal with mean 0 and the given standard deviation.
double Gaussian(Rng& rng, double stddev);

}  // namespace form2fit
