#include "form2fit/inspect/server.h"

#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <atomic>
#include <fstream>
#include <thread>
#include <vector>

#include <httplib.h>
#include <gtest/gtest.h>

#include "form2fit/common/error.h"
#include "form2fit/common/json.h"
#include "form2fit/inspect/assets.h"
#include "form2fit/perception/test/test_util.h"

namespace form2fit::inspect {
namespace {

namespace fs = std::filesystem;
using perception::testing::TempDir;

/// A server on a free loopback port over a folder with one PNG, one secret file beside the folder
/// and a link from inside to it.
class ServerTest : public ::testing::Test {
 protected:
  void SetUp() override {
    fs::create_directories(tmp_.path() / "data" / "seq_000000");
    std::ofstream(tmp_.path() / "data" / "seq_000000" / "a.png") << "\x89PNG fake";
    std::ofstream(tmp_.path() / "data" / "notes.json") << "{\"x\": 1}";
    std::ofstream(tmp_.path() / "secret.txt") << "secret";
    fs::create_symlink(tmp_.path() / "secret.txt", tmp_.path() / "data" / "secret.txt");
    Sources s;
    s.eval = tmp_.path() / "data";  // any folder: /files/eval/...
    inspector_ = std::make_unique<Inspector>(s);
    ServeOptions o;
    o.port = 0;
    o.read_timeout_s = 1;
    server_ = std::make_unique<Server>(*inspector_, o);
    port_ = server_->Bind();
    thread_ = std::thread([this] { server_->Listen(); });
  }
  void TearDown() override {
    server_->Stop();
    thread_.join();
  }
  /// Sends `bytes` on a fresh connection; the status code of the answer (0: none).
  int Raw(const std::string& bytes) const {
    const int fd = socket(AF_INET, SOCK_STREAM, 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_port = htons(static_cast<uint16_t>(port_));
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    if (connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0) {
      close(fd);
      return 0;
    }
    size_t sent = 0;
    while (sent < bytes.size()) {
      const ssize_t n = send(fd, bytes.data() + sent, bytes.size() - sent, MSG_NOSIGNAL);
      if (n <= 0) break;
      sent += static_cast<size_t>(n);
    }
    std::string answer;
    char buf[4096];
    for (ssize_t n; (n = recv(fd, buf, sizeof buf, 0)) > 0;) answer.append(buf, static_cast<size_t>(n));
    close(fd);
    if (answer.rfind("HTTP/1.1 ", 0) != 0) return 0;
    return std::stoi(answer.substr(9, 3));
  }
  int Get(const std::string& target) const { return Raw("GET " + target + " HTTP/1.1\r\nHost: 127.0.0.1\r\nConnection: close\r\n\r\n"); }
  TempDir tmp_{"server"};
  std::unique_ptr<Inspector> inspector_;
  std::unique_ptr<Server> server_;
  std::thread thread_;
  int port_ = 0;
};

TEST_F(ServerTest, ServesThePageItsAssetsTheApiAndTheGivenFolder) {
  httplib::Client client("127.0.0.1", port_);
  const auto page = client.Get("/");
  ASSERT_TRUE(page);
  EXPECT_EQ(page->status, 200);
  EXPECT_NE(page->body.find("form2fit inspect"), std::string::npos);
  EXPECT_EQ(page->get_header_value("Content-Type"), "text/html; charset=utf-8");
  for (const std::string_view name : AssetNames()) {
    const auto a = client.Get(("/assets/" + std::string(name)).c_str());
    ASSERT_TRUE(a);
    EXPECT_EQ(a->status, 200) << name;
    EXPECT_EQ(a->body, std::string(FindAsset(name)->bytes));
  }
  const auto status = client.Get("/api/status");
  ASSERT_TRUE(status);
  EXPECT_EQ(Json::parse(status->body)["eval"], (tmp_.path() / "data").string());
  const auto file = client.Get("/files/eval/seq_000000/a.png");
  ASSERT_TRUE(file);
  EXPECT_EQ(file->status, 200);
  EXPECT_EQ(file->body, "\x89PNG fake");
  EXPECT_EQ(file->get_header_value("Content-Type"), "image/png");
  EXPECT_EQ(client.Get("/files/data/notes.json")->status, 404) << "a folder that was not given";
}

TEST_F(ServerTest, TraversalEncodedNamesLinksOutAndNulBytesAreRefused) {
  EXPECT_EQ(Get("/files/eval/notes.json"), 200);
  for (const std::string target :
       {"/files/eval/../secret.txt", "/files/eval/seq_000000/../../secret.txt", "/files/eval/%2e%2e/secret.txt",
        "/files/eval/%2E%2E%2Fsecret.txt", "/files/eval/..%2fsecret.txt", "/files/eval/secret.txt", "/files/eval//etc/passwd",
        "/files/eval/notes.json%00.png", "/files/eval/seq_000000%5c..%5c..%5csecret.txt", "/../etc/passwd", "/files/eval/.",
        "/assets/../index.html"}) {
    const int code = Get(target);
    EXPECT_GE(code, 400) << target;
    EXPECT_LT(code, 500) << target;
  }
  EXPECT_EQ(Get("/files/eval/secret.txt"), 403) << "a link out of the folder";
  EXPECT_EQ(Get("/files/eval/missing.png"), 404);
  EXPECT_EQ(Get("/api/status"), 200) << "still serving";
}

TEST_F(ServerTest, MalformedOversizedAndForeignRequestsGet4xxAndTheServerGoesOn) {
  EXPECT_EQ(Raw("GARBAGE\r\n\r\n"), 400);
  EXPECT_EQ(Raw("GET /api/status HTTP/1.1\r\nHost: evil.example:80\r\nConnection: close\r\n\r\n"), 403) << "DNS rebinding";
  EXPECT_EQ(Raw("POST /api/status HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Length: 3\r\nConnection: close\r\n\r\nabc"), 405);
  EXPECT_EQ(Raw("DELETE /files/eval/notes.json HTTP/1.1\r\nHost: 127.0.0.1\r\nConnection: close\r\n\r\n"), 405);
  const int long_target = Get("/api/status?x=" + std::string(9000, 'a'));
  EXPECT_GE(long_target, 400);
  EXPECT_LT(long_target, 500);
  const int long_header = Raw("GET /api/status HTTP/1.1\r\nHost: 127.0.0.1\r\nX-Big: " + std::string(20000, 'b') + "\r\nConnection: close\r\n\r\n");
  EXPECT_TRUE(long_header == 0 || (long_header >= 400 && long_header < 500)) << long_header;
  const int big_body = Raw("GET /api/status HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Length: 100000\r\nConnection: close\r\n\r\n" +
                           std::string(100000, 'c'));
  EXPECT_TRUE(big_body == 0 || (big_body >= 400 && big_body < 500)) << big_body;
  EXPECT_EQ(Get("/api/plan?scene=%ff%fe"), 400);
  EXPECT_EQ(Get("/api/status"), 200) << "still serving";
}

TEST_F(ServerTest, ManyConcurrentClientsAndIdleConnectionsAreAllAnswered) {
  // Idle connections that never send a request hold a worker until the read timeout at most.
  std::vector<int> idle;
  for (int i = 0; i < 3; ++i) {
    const int fd = socket(AF_INET, SOCK_STREAM, 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_port = htons(static_cast<uint16_t>(port_));
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    ASSERT_EQ(connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof a), 0);
    idle.push_back(fd);
  }
  constexpr int kClients = 8, kRequests = 25;
  std::atomic<int> ok{0};
  std::vector<std::thread> clients;
  for (int c = 0; c < kClients; ++c)
    clients.emplace_back([&, c] {
      httplib::Client client("127.0.0.1", port_);
      const char* targets[] = {"/api/status", "/files/eval/seq_000000/a.png", "/assets/inspect.js", "/files/eval/../secret.txt"};
      const int want[] = {200, 200, 200, 400};
      for (int i = 0; i < kRequests; ++i) {
        const int t = (c + i) % 4;
        const auto r = client.Get(targets[t]);
        if (r && r->status == want[t]) ++ok;
      }
    });
  for (auto& t : clients) t.join();
  for (const int fd : idle) close(fd);
  EXPECT_EQ(ok.load(), kClients * kRequests);
}

TEST(Server, ABusyPortIsAClearErrorAndLoopbackIsRecognised) {
  Sources s;
  Inspector inspector(s);
  ServeOptions o;
  o.port = 0;
  Server first(inspector, o);
  o.port = first.Bind();
  Server second(inspector, o);
  try {
    second.Bind();
    ADD_FAILURE() << "a second server bound the same port";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("--port: cannot listen on 127.0.0.1:"), std::string::npos) << e.what();
  }
  EXPECT_TRUE(IsLoopback("127.0.0.1"));
  EXPECT_TRUE(IsLoopback("localhost"));
  EXPECT_FALSE(IsLoopback("0.0.0.0"));
}

}  // namespace
}  // namespace form2fit::inspect
