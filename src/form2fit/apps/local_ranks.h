#pragma once
/// `train --nprocs N`: the ranks of a data-parallel run started on this machine without torchrun,
/// with the variables torchrun would set (nn/ranks.h).

namespace form2fit::apps {

/// Runs this process's own command line again as `nprocs` processes, `--nprocs` removed, each
/// with RANK, WORLD_SIZE, LOCAL_RANK, MASTER_ADDR=127.0.0.1 and MASTER_PORT (a free loopback port)
/// set, and waits for them. When one fails (a non-zero exit or a signal), the others are stopped
/// (SIGTERM, SIGKILL after a few seconds); a SIGINT or SIGTERM to this process is passed on to them.
/// @throws InputError naming the first rank that failed and how: "rank 1 of 2 was killed by
/// signal 9; the other ranks were stopped".
void RunLocalRanks(int nprocs);

}  // namespace form2fit::apps
