// A fleet of craniods on one store (one SQLite file here; one PostgreSQL database under
// tests/postgres/run_on_postgres.sh): one craniod per robot id, robots side by side, each
// seeing the other's records, and a crashed craniod's restart taking its robot back at once
// and closing only its own interrupted session.
#include <signal.h>
#include <unistd.h>

#include <chrono>
#include <fstream>
#include <thread>

#include "../unit/test_database.h"
#include "../unit/test_dir.h"
#include "craniod_process.h"
#include "http_client.h"

namespace cranio::testing {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

constexpr const char* kPlan =
    R"({"model_id":1,"center_mm":[0,0,71.3],"use_outer_normal":true,"radius_mm":4,"depth_per_turn_mm":0.5})";

class Fleet : public ::testing::Test {
 protected:
  void SetUp() override {
    store_ = test_database(dir_.path() / "shared", "fleet.db");
    fs::create_directories(dir_.path() / "shared");
  }

  // A craniod of the fleet: its own data folder, the shared store and blob folder.
  std::vector<std::string> args(const std::string& robot) const {
    auto a = standard_args(dir_.path() / "web");
    a.insert(a.end(),
             {"--database", store_, "--blob-dir", (dir_.path() / "shared" / "blobs").string(),
              "--robot-id", robot, "--seed-phantom"});
    return a;
  }
  std::unique_ptr<Craniod> start(const std::string& name, const std::string& robot) const {
    return std::make_unique<Craniod>(dir_.path() / name / "data", args(robot));
  }

  static json session(uint16_t port, const std::string& token, int64_t id) {
    return request(port, http::verb::get, "/api/v1/sessions/" + std::to_string(id), token)
        .body_json();
  }
  static json wait_state(uint16_t port, const std::string& token, int64_t id,
                         const std::string& want, double timeout_s = 30) {
    const auto until = Clock::now() + std::chrono::duration<double>(timeout_s);
    json s;
    while (Clock::now() < until) {
      s = session(port, token, id);
      if (s.value("state", "") == want) return s;
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    ADD_FAILURE() << "session " << id << " is " << s.value("state", "?") << ", not " << want;
    return s;
  }
  // A running session on `port`'s robot (real time, so it stays running for minutes).
  static int64_t run_session(uint16_t port, const std::string& token, int64_t plan) {
    auto r =
        request(port, http::verb::post, "/api/v1/sessions", token, json{{"plan_id", plan}}.dump());
    EXPECT_EQ(r.status, 201) << r.body;
    const int64_t id = r.body_json().value("id", int64_t{0});
    EXPECT_EQ(
        request(port, http::verb::post, "/api/v1/sessions/" + std::to_string(id) + "/start", token)
            .status,
        200);
    wait_state(port, token, id, "running");
    return id;
  }

  TempDir dir_;
  std::string store_;
};

TEST_F(Fleet, OneCraniodPerRobotRobotsSideBySideAndACrashedOneTakesItsRobotBack) {
  auto a = start("a", "or-1");
  const std::string admin = a->admin_token();
  ASSERT_FALSE(admin.empty()) << a->stdout_text();

  // The same robot id from a second craniod: refused at start, naming the robot and holder.
  try {
    Craniod b(dir_.path() / "b" / "data", args("or-1"));
    ADD_FAILURE() << "a second craniod started for robot or-1";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("robot 'or-1' is driven by another craniod"),
              std::string::npos)
        << e.what();
  }

  // Another robot on the same store: the token, the model and the plan are shared.
  auto c = start("c", "or-2");
  EXPECT_TRUE(c->admin_token().empty()) << "the store already has an admin";
  auto plan = request(a->port(), http::verb::post, "/api/v1/plans", admin, kPlan);
  ASSERT_EQ(plan.status, 201) << plan.body;
  const int64_t plan_id = plan.body_json()["id"];

  // Both robots mill at the same time; each record names its robot; each craniod lists both.
  const int64_t on_1 = run_session(a->port(), admin, plan_id);
  const int64_t on_2 = run_session(c->port(), admin, plan_id);
  EXPECT_EQ(session(a->port(), admin, on_1)["state"], "running");
  EXPECT_EQ(session(c->port(), admin, on_1)["robot_id"], "or-1");
  EXPECT_EQ(session(a->port(), admin, on_2)["robot_id"], "or-2");
  // One live session per robot still holds within a craniod.
  auto second = request(a->port(), http::verb::post, "/api/v1/sessions", admin,
                        json{{"plan_id", plan_id}}.dump());
  EXPECT_EQ(second.status, 409) << second.body;
  EXPECT_NE(second.body.find("session_live"), std::string::npos) << second.body;

  // or-1's craniod is killed mid-cut. Restarted on this host, it takes the lease back at once
  // (its holder's process is gone) and turns its own interrupted run into a fault; or-2's run,
  // live in the other craniod, is untouched.
  a->stop(SIGKILL, 5);
  const auto restarted_at = Clock::now();
  a = start("a", "or-1");
  EXPECT_LT(Clock::now() - restarted_at, std::chrono::seconds(10));
  EXPECT_EQ(session(a->port(), admin, on_1)["state"], "fault");
  EXPECT_EQ(session(c->port(), admin, on_2)["state"], "running");
  // or-1's unacknowledged fault blocks or-1, not or-2.
  auto blocked = request(a->port(), http::verb::post, "/api/v1/sessions", admin,
                         json{{"plan_id", plan_id}}.dump());
  EXPECT_EQ(blocked.status, 409);
  EXPECT_NE(blocked.body.find("unacknowledged_fault"), std::string::npos) << blocked.body;
  // It is acknowledged at its robot, by someone who checked that cell: not through or-2.
  auto elsewhere = request(c->port(), http::verb::post,
                           "/api/v1/sessions/" + std::to_string(on_1) + "/acknowledge", admin);
  EXPECT_EQ(elsewhere.status, 409) << elsewhere.body;
  EXPECT_NE(elsewhere.body.find("other_robot"), std::string::npos) << elsewhere.body;
  EXPECT_EQ(session(a->port(), admin, on_1)["state"], "fault");
  EXPECT_EQ(request(c->port(), http::verb::post,
                    "/api/v1/sessions/" + std::to_string(on_2) + "/abort", admin)
                .status,
            200);
  wait_state(c->port(), admin, on_2, "aborted");
  const int64_t next_on_2 = run_session(c->port(), admin, plan_id);
  EXPECT_GT(next_on_2, on_2);

  // A craniod that stops gives its robot back: another may drive or-2 at once.
  EXPECT_EQ(request(c->port(), http::verb::post,
                    "/api/v1/sessions/" + std::to_string(next_on_2) + "/abort", admin)
                .status,
            200);
  EXPECT_EQ(c->stop(SIGTERM, 20), 0);
  auto d = start("d", "or-2");
  EXPECT_TRUE(d->running());
}

// A craniod that stops answering (frozen here with SIGSTOP; a hung host, a cut network) keeps
// its lease until it is stale: another craniod for the same robot is refused until then and
// gets it after. The frozen one, thawed, finds its lease taken: it has fenced itself (no new
// session), for good.
TEST_F(Fleet, AStaleLeaseIsTakenOverAndItsOldHolderIsFenced) {
  auto a = start("a", "or-1");
  const std::string admin = a->admin_token();
  auto plan = request(a->port(), http::verb::post, "/api/v1/plans", admin, kPlan);
  ASSERT_EQ(plan.status, 201) << plan.body;
  const int64_t on_a = run_session(a->port(), admin, plan.body_json()["id"]);
  ASSERT_EQ(::kill(a->pid(), SIGSTOP), 0);
  const auto frozen_at = Clock::now();
  EXPECT_THROW(start("b", "or-1"), std::runtime_error) << "the lease is fresh";
  std::unique_ptr<Craniod> b;
  while (!b && Clock::now() - frozen_at < std::chrono::seconds(30)) {
    try {
      b = start("b", "or-1");
    } catch (const std::runtime_error&) {
      std::this_thread::sleep_for(std::chrono::milliseconds(500));
    }
  }
  ASSERT_TRUE(b) << "the stale lease was never taken";
  const double waited_s = std::chrono::duration<double>(Clock::now() - frozen_at).count();
  // Stale 15 s after its last renewal, which came up to 2 s (kRenewEvery) before the freeze:
  // ≥ 13 s after it. (14 s failed twice in a loaded CI run at 13.6 and 13.8 s: right, not late.)
  EXPECT_GE(waited_s, 12.9) << "taken before it was stale";
  // b drives or-1 now; a, thawed, has not renewed for far longer than 10 s: it fences itself
  // at once — its running session is e-stopped — and learns its lease is gone.
  ASSERT_EQ(::kill(a->pid(), SIGCONT), 0);
  const json stopped = wait_state(a->port(), admin, on_a, "aborted", 10);
  EXPECT_NE(stopped.value("reason", "").find("emergency stop"), std::string::npos) << stopped;
  std::this_thread::sleep_for(std::chrono::seconds(3));
  auto refused = request(a->port(), http::verb::post, "/api/v1/sessions", admin,
                         json{{"plan_id", plan.body_json()["id"]}}.dump());
  EXPECT_EQ(refused.status, 409) << refused.body;
  EXPECT_NE(refused.body.find("robot_lease_lost"), std::string::npos) << refused.body;
  const int64_t on_b = run_session(b->port(), admin, plan.body_json()["id"]);
  EXPECT_EQ(session(b->port(), admin, on_b)["robot_id"], "or-1");
}

// Without --robot-id the first start names the robot after the host and writes that into the
// data folder; later starts read it back (a renamed host keeps its robot's faults and runs).
TEST(RobotId, IsWrittenOnFirstStartAndKeptAfter) {
  TempDir dir;
  const fs::path data = dir.path() / "data";
  std::string first;
  {
    Craniod server(data, standard_args(dir.path() / "web"));
    std::ifstream in(data / "robot-id");
    ASSERT_TRUE(std::getline(in, first)) << "no robot-id file";
    EXPECT_FALSE(first.empty());
  }
  std::ofstream(data / "robot-id") << "or-7\n";  // as if the host had been renamed since
  Craniod again(data, standard_args(dir.path() / "web"));
  EXPECT_NE(again.stderr_text().find("\"robot_id\":\"or-7\""), std::string::npos)
      << again.stderr_text().substr(0, 2000);
}

}  // namespace
}  // namespace cranio::testing
