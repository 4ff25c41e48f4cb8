// HTTP abuse against the real craniod on loopback, with bounded loops: unauthenticated bodies,
// slowloris headers, trickled bodies, thousands of idle sockets, the in-flight byte budget and
// the connection cap. After each, GET /health answers within 100 ms; after all of it a whole
// simulated craniotomy still completes. Deadlines are shortened by flags so that the suite
// runs in seconds; the rules are the same as with the defaults.
#include <sys/resource.h>
#include <sys/socket.h>

#include <boost/asio/connect.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/write.hpp>
#include <chrono>
#include <cstring>
#include <fstream>
#include <thread>

#include "server_fixture.h"

namespace cranio::testing {
namespace {

namespace net = boost::asio;
using tcp = net::ip::tcp;
using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

// A blocking socket with a receive timeout: what a hostile client holds open.
class RawConnection {
 public:
  explicit RawConnection(uint16_t port) : socket_(io_context()) {
    socket_.connect({net::ip::make_address("127.0.0.1"), port});
    timeval tv{5, 0};
    setsockopt(socket_.native_handle(), SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
  }
  bool send(const std::string& bytes) {
    boost::system::error_code ec;
    net::write(socket_, net::buffer(bytes), ec);
    return !ec;
  }
  // Everything until the server closes (or the 5 s receive timeout).
  std::string read_all() {
    std::string out;
    char buf[4096];
    for (;;) {
      const ssize_t n = ::recv(socket_.native_handle(), buf, sizeof buf, 0);
      if (n <= 0) break;
      out.append(buf, static_cast<size_t>(n));
    }
    return out;
  }
  // The status line's code of the first response, reading at most until it is complete.
  int read_status() {
    std::string out;
    char buf[4096];
    while (out.find("\r\n") == std::string::npos) {
      const ssize_t n = ::recv(socket_.native_handle(), buf, sizeof buf, 0);
      if (n <= 0) return 0;
      out.append(buf, static_cast<size_t>(n));
    }
    return out.size() > 12 ? std::stoi(out.substr(9, 3)) : 0;
  }

 private:
  static net::io_context& io_context() {
    static net::io_context ioc;  // one for all: a context holds file descriptors of its own
    return ioc;
  }
  tcp::socket socket_;
};

std::string upload_header(const std::string& token, uint64_t length,
                          const std::string& target = "/api/v1/blobs") {
  std::string h =
      "POST " + target + " HTTP/1.1\r\nHost: x\r\nContent-Type: application/octet-stream\r\n";
  if (!token.empty()) h += "Authorization: Bearer " + token + "\r\n";
  return h + "Content-Length: " + std::to_string(length) + "\r\n\r\n";
}

// CPU seconds craniod has used (user + system), from /proc.
double cpu_seconds(pid_t pid) {
  std::ifstream stat("/proc/" + std::to_string(pid) + "/stat");
  std::string text((std::istreambuf_iterator<char>(stat)), {});
  std::istringstream rest(text.substr(text.rfind(')') + 2));
  std::string field;
  for (int i = 3; i < 14; ++i) rest >> field;  // up to utime (field 14)
  double utime = 0, stime = 0;
  rest >> utime >> stime;
  return (utime + stime) / static_cast<double>(sysconf(_SC_CLK_TCK));
}

class Abuse : public ServerTest {
 protected:
  static void SetUpTestSuite() {
    dir_ = std::make_unique<TempDir>();
    make_web_root(dir_->path() / "web");
    auto args = standard_args(dir_->path() / "web");
    for (const char* a : {"--seed-phantom", "--header-timeout-ms", "1000", "--body-idle-timeout-ms",
                          "3000", "--body-grace-ms", "1000", "--min-body-bytes-per-s", "65536",
                          "--max-connections", "32", "--max-inflight-body-bytes", "3145728"})
      args.push_back(a);
    server_ = std::make_unique<Craniod>(dir_->path() / "data", args);
    ASSERT_FALSE(server_->admin_token().empty()) << server_->stdout_text();
  }

  // After every attack: the server answers its health check at once.
  void TearDown() override {
    const auto t0 = Clock::now();
    EXPECT_EQ(request(port(), http::verb::get, "/api/v1/health").status, 200);
    EXPECT_LT(seconds_since(t0), 0.1) << "health took " << seconds_since(t0) << " s";
  }
};

TEST_F(Abuse, FortyUnauthenticatedUploadsOf200MibAreRefusedBeforeTheirBodies) {
  std::vector<std::unique_ptr<RawConnection>> clients;
  const auto t0 = Clock::now();
  for (int i = 0; i < 40; ++i) {
    clients.push_back(std::make_unique<RawConnection>(port()));
    ASSERT_TRUE(clients.back()->send(upload_header("", 200ull << 20)));
  }
  for (auto& c : clients) EXPECT_EQ(c->read_status(), 401);
  EXPECT_LT(seconds_since(t0), 2.0) << "the refusals waited for bodies that never came";
  EXPECT_LT(proc_status_mib(server_->pid(), "VmRSS"), 400);
}

TEST_F(Abuse, AViewersUploadIs403BeforeItsBody) {
  RawConnection c(port());
  ASSERT_TRUE(c.send(upload_header(token_with_role("viewer"), 1000)));
  EXPECT_EQ(c.read_status(), 403);
}

TEST_F(Abuse, ABodyLargerThanTheRouteTakesIs413BeforeItIsRead) {
  // A JSON route takes the JSON limit, not the upload limit.
  RawConnection c(port());
  ASSERT_TRUE(
      c.send("POST /api/v1/tokens HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\n"
             "Authorization: Bearer " +
             admin() + "\r\nContent-Length: 900000\r\n\r\n"));
  EXPECT_EQ(c.read_status(), 413);
}

TEST_F(Abuse, TheInFlightBudgetRefusesAFourthMibWhileThreeAreBeingReceived) {
  const std::string token = token_with_role("planner");
  std::vector<std::unique_ptr<RawConnection>> holding;
  for (int i = 0; i < 3; ++i) {
    holding.push_back(std::make_unique<RawConnection>(port()));
    ASSERT_TRUE(holding.back()->send(upload_header(token, 1u << 20)));
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  RawConnection fourth(port());
  ASSERT_TRUE(fourth.send(upload_header(token, 1u << 20)));
  const std::string reply = fourth.read_all();
  EXPECT_EQ(reply.rfind("HTTP/1.1 503", 0), 0u) << reply;
  EXPECT_NE(reply.find("budget"), std::string::npos) << reply;
  EXPECT_NE(reply.find("Retry-After: 1"), std::string::npos) << reply;
  holding.clear();  // the held bodies end: their bytes return to the budget
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  auto ok = request(port(), http::verb::post, "/api/v1/blobs", token, std::string(1u << 20, 'b'),
                    "application/octet-stream");
  EXPECT_EQ(ok.status, 201) << ok.body;
}

TEST_F(Abuse, ASlowlorisHeaderIsCutAtTheHeaderDeadline) {
  RawConnection c(port());
  const auto t0 = Clock::now();
  bool cut = false;
  const std::string header = "GET /api/v1/health HTTP/1.1\r\nHost: x\r\nX-Slow: ";
  for (size_t i = 0; i < 40 && !cut; ++i) {
    cut = !c.send(std::string(1, i < header.size() ? header[i] : 'z'));
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  if (!cut) cut = c.read_all().empty();  // the server closed without answering
  EXPECT_TRUE(cut);
  EXPECT_LT(seconds_since(t0), 4.5);
}

TEST_F(Abuse, ATrickledBodyIs408OnceBelowTheMinimumRate) {
  const std::string token = token_with_role("planner");
  RawConnection c(port());
  ASSERT_TRUE(c.send(upload_header(token, 500000)));
  const auto t0 = Clock::now();
  // 10 KB/s: far below the 64 KiB/s this server asks once its 1 s grace has passed.
  while (seconds_since(t0) < 4 && c.send(std::string(1000, 'x')))
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  const std::string reply = c.read_all();
  EXPECT_EQ(reply.rfind("HTTP/1.1 408", 0), 0u) << reply;
  EXPECT_NE(reply.find("body_too_slow"), std::string::npos) << reply;
}

TEST_F(Abuse, ThousandsOfIdleSocketsDoNotLockOutTheEstop) {
  // The cap is 32 here: idle sockets are closed, oldest first, to make room; the server
  // neither spins nor refuses a real request.
  // As many as this process may open (the soft file limit raised to the hard one).
  rlimit files{};
  getrlimit(RLIMIT_NOFILE, &files);
  files.rlim_cur = files.rlim_max;
  setrlimit(RLIMIT_NOFILE, &files);
  const int sockets = static_cast<int>(std::min<rlim_t>(2000, files.rlim_cur - 100));
  ASSERT_GT(sockets, 200);
  std::vector<std::unique_ptr<RawConnection>> idle;
  const double cpu0 = cpu_seconds(server_->pid());
  const auto t0 = Clock::now();
  for (int i = 0; i < sockets; ++i) idle.push_back(std::make_unique<RawConnection>(port()));
  const auto t1 = Clock::now();
  auto estop = request(port(), http::verb::post, "/api/v1/estop", token_with_role("viewer"));
  EXPECT_EQ(estop.status, 200) << estop.body;
  EXPECT_LT(seconds_since(t1), 0.5);
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  const double cpu = cpu_seconds(server_->pid()) - cpu0;
  EXPECT_LT(cpu, 0.5 * seconds_since(t0)) << "craniod used " << cpu << " s of CPU";
}

size_t count_of(const std::string& text, const std::string& what) {
  size_t n = 0;
  for (size_t at = text.find(what); at != std::string::npos; at = text.find(what, at + 1)) ++n;
  return n;
}

TEST_F(Abuse, OutOfFileDescriptorsTheAcceptorBacksOffLogsOnceAndRecovers) {
  // The cap sits below the file limit, so the API alone cannot run craniod out of
  // descriptors; here its limit is cut to what it holds plus 4 while it runs (prlimit), so
  // accept() fails with EMFILE. It used to re-arm at once: 100 % CPU and a log line each time.
  const pid_t pid = server_->pid();
  const auto fd_dir = std::filesystem::path("/proc") / std::to_string(pid) / "fd";
  const auto open_fds = std::distance(std::filesystem::directory_iterator(fd_dir), {});
  rlimit tight{}, old{};
  ASSERT_EQ(prlimit(pid, RLIMIT_NOFILE, nullptr, &old), 0);
  tight.rlim_cur = static_cast<rlim_t>(open_fds + 4);
  tight.rlim_max = old.rlim_max;
  ASSERT_EQ(prlimit(pid, RLIMIT_NOFILE, &tight, nullptr), 0) << std::strerror(errno);
  const size_t logged_before = count_of(server_->stderr_text(), "accept failed");
  std::vector<std::unique_ptr<RawConnection>> clients;
  for (int i = 0; i < 24; ++i) clients.push_back(std::make_unique<RawConnection>(port()));
  const double cpu0 = cpu_seconds(pid);
  std::this_thread::sleep_for(std::chrono::seconds(2));
  const double cpu = cpu_seconds(pid) - cpu0;
  EXPECT_LT(cpu, 0.3) << "craniod used " << cpu << " s of CPU in 2 s out of descriptors";
  const size_t logged = count_of(server_->stderr_text(), "accept failed") - logged_before;
  EXPECT_GE(logged, 1u) << "accept never failed: the limit did not bite";
  // One line per streak, not per failure (the back-off retries ~8 times in 2 s): a streak
  // ends when an accepted idle connection reaches the header deadline (1 s here) and frees
  // its descriptor, so two or three streaks fit in the 2 s.
  EXPECT_LE(logged, 3u) << "one line per streak of failures, not one per failure";
  // Descriptors back: the connections waiting in the backlog are served within the longest
  // back-off (1 s), an e-stop among them.
  ASSERT_EQ(prlimit(pid, RLIMIT_NOFILE, &old, nullptr), 0);
  clients.clear();
  const auto t0 = Clock::now();
  auto estop = request(port(), http::verb::post, "/api/v1/estop", token_with_role("viewer"));
  EXPECT_EQ(estop.status, 200) << estop.body;
  EXPECT_LT(seconds_since(t0), 1.5);
}

TEST_F(Abuse, WhenEveryConnectionIsMidRequestNewOnesGet503AndStalledOnesAreCut) {
  // 40 requests whose bodies never come, against a cap of 32: the ones admitted are closed at
  // the body's idle deadline (3 s here), the ones beyond the cap told at once to retry.
  std::vector<std::unique_ptr<RawConnection>> busy;
  for (int i = 0; i < 40; ++i) {
    busy.push_back(std::make_unique<RawConnection>(port()));
    busy.back()->send(
        "POST /api/v1/tokens HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\n"
        "Authorization: Bearer " +
        admin() + "\r\nContent-Length: 100\r\n\r\n");
    // Time for the server to read the header: a connection still waiting for its header is
    // the one the cap evicts (status 0 below), not a reason to refuse the newcomer.
    std::this_thread::sleep_for(std::chrono::milliseconds(30));
  }
  const auto t0 = Clock::now();
  std::map<int, int> statuses;  // 0: closed without an answer
  for (auto& c : busy) ++statuses[c->read_status()];
  EXPECT_GE(statuses[503], 4);
  EXPECT_EQ(statuses[503] + statuses[0], 40) << "a request was neither refused nor cut";
  EXPECT_LT(seconds_since(t0), 4.5) << "the stalled bodies were not cut at their deadline";
}

TEST_F(Abuse, AWebSocketFloodOfPingsAndGarbageIsAnsweredWithoutHoldingAnythingUp) {
  // 5000 messages without reading a reply, on 20 sockets at once: the replies queue (512 a
  // client, the oldest dropped), nothing waits for the flooding clients.
  const std::string viewer = token_with_role("viewer");
  std::vector<std::unique_ptr<WsClient>> sockets;
  for (int i = 0; i < 20; ++i)
    sockets.push_back(std::make_unique<WsClient>(port(), "/api/v1/events", viewer));
  for (int i = 0; i < 250; ++i)
    for (auto& ws : sockets) ws->write(i % 2 ? R"({"type":"ping"})" : std::string(1000, '['));
  const auto t0 = Clock::now();
  EXPECT_EQ(request(port(), http::verb::get, "/api/v1/health").status, 200);
  EXPECT_LT(seconds_since(t0), 0.1);
  EXPECT_EQ(sockets.front()->read()["type"], "hello");  // still served, in order
}

TEST_F(Abuse, AfterAllOfItAWholeSimulatedCraniotomyStillCompletes) {
  const std::string op = token_with_role("operator");
  auto plan = request(
      port(), http::verb::post, "/api/v1/plans", admin(),
      R"({"model_id":1,"center_mm":[0,0,71.3],"use_outer_normal":true,"radius_mm":4,"depth_per_turn_mm":0.5})");
  ASSERT_EQ(plan.status, 201) << plan.body;
  auto s = request(port(), http::verb::post, "/api/v1/sessions", op,
                   json{{"plan_id", plan.body_json()["id"]}, {"realtime", false}}.dump());
  ASSERT_EQ(s.status, 201) << s.body;
  const std::string id = std::to_string(s.body_json()["id"].get<int64_t>());
  ASSERT_EQ(request(port(), http::verb::post, "/api/v1/sessions/" + id + "/start", op).status, 200);
  std::string state;
  for (const auto until = Clock::now() + std::chrono::seconds(120); Clock::now() < until;) {
    state = request(port(), http::verb::get, "/api/v1/sessions/" + id, op).body_json()["state"];
    if (state == "done" || state == "aborted" || state == "fault") break;
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  EXPECT_EQ(state, "done");
}

}  // namespace
}  // namespace cranio::testing
