#pragma once
/// The ranks of a data-parallel training run, as torch.distributed describes them: the variables
/// `torchrun` (and Slurm or Kubernetes launchers that follow it) sets for every process. No
/// libtorch in this header (the CLI includes it); the process group itself is
/// nn/process_group.h.

#include <functional>
#include <string>

namespace form2fit::nn {

/// One process's place in a run. A single process is rank 0 of 1.
struct RankEnv {
  int rank = 0;          ///< RANK: 0 .. world_size - 1; rank 0 alone writes files.
  int world_size = 1;    ///< WORLD_SIZE: processes in the run.
  int local_rank = 0;    ///< LOCAL_RANK: the process's index on its machine (recorded, not used on CPU).
  std::string master_addr = "127.0.0.1";  ///< MASTER_ADDR: where rank 0 serves the rendezvous store.
  int master_port = 29500;                ///< MASTER_PORT.
  bool distributed() const { return world_size > 1; }
};

/// Reads RANK, WORLD_SIZE, LOCAL_RANK, MASTER_ADDR and MASTER_PORT through `get` (the variable's
/// value, empty when unset). None of RANK and WORLD_SIZE set: one process. WORLD_SIZE 1: one
/// process too (torchrun --nproc_per_node=1).
/// @throws InputError naming the variable and its value: "WORLD_SIZE: must be an integer >= 1,
/// got \"two\"", "RANK: 2 is not below WORLD_SIZE 2", "RANK: set, but WORLD_SIZE is not",
/// "MASTER_PORT: must be 1 to 65535, got \"0\"".
RankEnv RankEnvFrom(const std::function<std::string(const char* name)>& get);
/// The same from this process's environment.
RankEnv RankEnvFromEnvironment();

/// A TCP port on 127.0.0.1 that nobody listens on now (the kernel's choice for port 0), for the
/// rendezvous of ranks started on this machine (`train --nprocs`, tests, benchmarks).
/// @throws InputError when no socket can be bound.
int FreeLoopbackPort();

}  // namespace form2fit::nn
