#include "form2fit/nn/ranks.h"

#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <charconv>
#include <cstdlib>
#include <cstring>

#include <fmt/format.h>

#include "form2fit/common/error.h"

namespace form2fit::nn {

namespace {

int IntegerVariable(const char* name, const std::string& value, int lo, int hi, const char* what) {
  int v = 0;
  const char* end = value.data() + value.size();
  const auto [ptr, ec] = std::from_chars(value.data(), end, v);
  if (ec != std::errc() || ptr != end || v < lo || v > hi)
    throw InputError(fmt::format("{}: must be {}, got \"{}\"", name, what, value));
  return v;
}

}  // namespace

RankEnv RankEnvFrom(const std::function<std::string(const char* name)>& get) {
  RankEnv env;
  const std::string rank = get("RANK"), world = get("WORLD_SIZE");
  if (rank.empty() && world.empty()) return env;
  if (world.empty()) throw InputError("RANK: set, but WORLD_SIZE is not (torchrun sets both)");
  if (rank.empty()) throw InputError("WORLD_SIZE: set, but RANK is not (torchrun sets both)");
  env.world_size = IntegerVariable("WORLD_SIZE", world, 1, 1 << 20, "an integer >= 1");
  env.rank = IntegerVariable("RANK", rank, 0, 1 << 20, "an integer >= 0");
  if (env.rank >= env.world_size) throw InputError(fmt::format("RANK: {} is not below WORLD_SIZE {}", env.rank, env.world_size));
  if (const std::string local = get("LOCAL_RANK"); !local.empty())
    env.local_rank = IntegerVariable("LOCAL_RANK", local, 0, 1 << 20, "an integer >= 0");
  if (const std::string addr = get("MASTER_ADDR"); !addr.empty()) env.master_addr = addr;
  if (const std::string port = get("MASTER_PORT"); !port.empty())
    env.master_port = IntegerVariable("MASTER_PORT", port, 1, 65535, "1 to 65535");
  else if (env.distributed())
    throw InputError("MASTER_PORT: not set (the rendezvous port of rank 0; torchrun sets it)");
  return env;
}

RankEnv RankEnvFromEnvironment() {
  return RankEnvFrom([](const char* name) {
    const char* v = std::getenv(name);
    return v ? std::string(v) : std::string();
  });
}

int FreeLoopbackPort() {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  if (fd < 0) throw InputError(fmt::format("cannot open a socket: {}", std::strerror(errno)));
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  addr.sin_port = 0;
  socklen_t len = sizeof(addr);
  if (::bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof(addr)) != 0 || ::getsockname(fd, reinterpret_cast<sockaddr*>(&addr), &len) != 0) {
    const std::string why = std::strerror(errno);
    ::close(fd);
    throw InputError(fmt::format("cannot find a free loopback port: {}", why));
  }
  ::close(fd);
  return ntohs(addr.sin_port);
}

}  // namespace form2fit::nn
