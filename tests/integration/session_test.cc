// Sessions through the real craniod with the real plugins (sim, cma, executors): a whole
// simulated craniotomy from the REST API watched over the live WebSocket, its recording
// replayed offline to the same decisions, pause/resume, the e-stop within one cycle, a safety
// trip and its acknowledge, refusals that name the field, and a session record that survives
// a restart (and a kill in mid-run).
#include <signal.h>
#include <sys/socket.h>

#include <boost/asio/ip/tcp.hpp>
#include <chrono>
#include <fstream>
#include <thread>

#include "../unit/test_dir.h"
#include "craniod_process.h"
#include "http_client.h"
#include "perception/evaluate.h"
#include "recording/recording.h"

namespace cranio::testing {
namespace {

using Clock = std::chrono::steady_clock;

// A 4 mm window at the phantom's vertex, 0.5 mm per turn: ~4 min simulated.
constexpr const char* kPlan =
    R"({"model_id":1,"center_mm":[0,0,71.3],"use_outer_normal":true,"radius_mm":4,"depth_per_turn_mm":0.5})";
// A smaller, steeper one for the tests that stop early.
constexpr const char* kQuickPlan =
    R"({"model_id":1,"center_mm":[0,0,71.3],"use_outer_normal":true,"radius_mm":3,"depth_per_turn_mm":1.5})";

class SessionTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = std::make_unique<TempDir>();
    auto args = standard_args(dir_->path() / "web");
    args.push_back("--seed-phantom");
    server_ = std::make_unique<Craniod>(dir_->path() / "data", args);
    operator_ = make_token("operator");
    viewer_ = make_token("viewer");
    plan_ = make_plan(kPlan);
    quick_plan_ = make_plan(kQuickPlan);
  }
  static void TearDownTestSuite() {
    server_.reset();
    dir_.reset();
  }
  static std::string make_token(const std::string& role) {
    auto r = request(port(), http::verb::post, "/api/v1/tokens", server_->admin_token(),
                     json{{"name", role}, {"role", role}}.dump());
    EXPECT_EQ(r.status, 201) << r.body;
    return r.body_json().value("token", "");
  }
  static int64_t make_plan(const char* body) {
    auto r = request(port(), http::verb::post, "/api/v1/plans", server_->admin_token(), body);
    EXPECT_EQ(r.status, 201) << r.body;
    return r.body_json().value("id", int64_t{0});
  }
  static uint16_t port() { return server_->port(); }

  static json create(json body, int expect = 201) {
    auto r = request(port(), http::verb::post, "/api/v1/sessions", operator_, body.dump());
    EXPECT_EQ(r.status, expect) << r.body;
    return r.body_json();
  }
  static json command(int64_t id, const std::string& what, int expect = 200) {
    auto r = request(port(), http::verb::post,
                     "/api/v1/sessions/" + std::to_string(id) + "/" + what, operator_);
    EXPECT_EQ(r.status, expect) << what << ": " << r.body;
    return r.body_json();
  }
  static json get(int64_t id) {
    return request(port(), http::verb::get, "/api/v1/sessions/" + std::to_string(id), viewer_)
        .body_json();
  }
  // Polls until the session's state satisfies `pred` (or the time runs out).
  template <typename Pred>
  static json wait_for(int64_t id, Pred pred, double timeout_s = 60) {
    const auto until = Clock::now() + std::chrono::duration<double>(timeout_s);
    json s;
    while (Clock::now() < until) {
      s = get(id);
      if (pred(s["state"].get<std::string>())) return s;
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    ADD_FAILURE() << "session " << id << " still " << s["state"];
    return s;
  }
  static bool ended(const std::string& s) { return s == "done" || s == "aborted" || s == "fault"; }

  static inline std::unique_ptr<TempDir> dir_;
  static inline std::unique_ptr<Craniod> server_;
  static inline std::string operator_, viewer_;
  static inline int64_t plan_ = 0, quick_plan_ = 0;
};

TEST_F(SessionTest, AWholeCraniotomyFromTheApiWatchedLiveThenReplayedOffline) {
  // With completion by the ring (off by default, docs/execution.md): the network shipped since
  // 2026-12-24 calls the breakthrough a few tenths of a millimetre early and only the ring's
  // passes finish that; the paper's T_mod once left 0.30 mm on this phantom (measured in CI).
  const json s = create({{"plan_id", plan_},
                         {"realtime", false},
                         {"executor_params", {{"ring_completion", 1}}}});
  ASSERT_EQ(s["state"], "armed");
  const int64_t id = s["id"];
  WsClient ws(port(), "/api/v1/sessions/" + std::to_string(id) + "/live?rate_hz=100", viewer_);
  const json snap = ws.read();
  ASSERT_EQ(snap["type"], "snapshot");
  EXPECT_EQ(snap["session"]["state"], "armed");
  command(id, "start");
  std::set<std::string> events, states;
  size_t frames = 0;
  bool end = false;
  json last_frame;
  double loudest_band_db = -200;
  while (!end) {
    const json m = ws.read(120);
    const std::string type = m["type"];
    if (type == "frame") {
      ++frames;
      last_frame = m;
      if (m["phase"] == "main")
        loudest_band_db = std::max(loudest_band_db, m["sound_bands_db"][4].get<double>());
    } else if (type == "event") {
      events.insert(m["event"]["type"].get<std::string>());
    } else if (type == "state") {
      states.insert(m["state"].get<std::string>());
    } else if (type == "end") {
      end = true;
      EXPECT_EQ(m["session"]["state"], "done");
    }
  }
  for (const char* e : {"started", "breakthrough_detected", "t_mod_started", "done"})
    EXPECT_TRUE(events.count(e)) << "no event " << e;
  for (const char* st : {"running", "breakthrough", "residual", "retracting", "done"})
    EXPECT_TRUE(states.count(st)) << "never " << st;
  EXPECT_GT(frames, 200u);  // at most 100 per second of wall time, however fast the sim runs
  for (const char* k : {"tcp", "xi", "feed_mm_s", "force_n", "sound_rms", "sound_bands_db", "raw",
                        "belief", "state", "delta_mm"})
    EXPECT_TRUE(last_frame.contains(k)) << k;
  EXPECT_EQ(last_frame["sound_bands_db"].size(), 8u);
  EXPECT_GT(loudest_band_db, -80.0);  // the spindle and the cut are heard

  const json done = get(id);
  ASSERT_EQ(done["state"], "done") << done["reason"];
  const json& truth = done["truth"];
  ASSERT_TRUE(truth.is_object());
  EXPECT_TRUE(truth["flap_free"].get<bool>()) << truth.dump();
  EXPECT_FALSE(truth["dural_injury"].get<bool>());
  EXPECT_LE(truth["residual_mean_mm"].get<double>(), 0.3);

  // The recording: every cycle, and the perception's decisions reproduce offline.
  auto rec_r = request(port(), http::verb::get,
                       "/api/v1/sessions/" + std::to_string(id) + "/recording", viewer_);
  ASSERT_EQ(rec_r.status, 200);
  TempDir tmp;
  const auto file = tmp.path() / "s.crec";
  std::ofstream(file, std::ios::binary) << rec_r.body;
  const auto rec = recording::read(file);
  EXPECT_EQ(rec.cycles.size(), done["stats"]["cycles"].get<size_t>());
  EXPECT_EQ(rec.wrench.size(), 10 * rec.cycles.size());
  const auto model = perception::read_model(CRANIO_MODEL_DIR "/cma-craniotomy.cpm");
  const auto replay = perception::replay_recording(model, rec, "session");
  EXPECT_GT(replay.compared, 10000u);
  EXPECT_EQ(replay.equal, replay.compared);
  EXPECT_EQ(replay.recorded_breakthrough_cycle, replay.replayed_breakthrough_cycle);
  EXPECT_GE(replay.recorded_breakthrough_cycle, 0);

  // A late subscriber to an ended session gets the record and the end.
  WsClient late(port(), "/api/v1/sessions/" + std::to_string(id) + "/live", viewer_);
  EXPECT_EQ(late.read()["type"], "snapshot");
  EXPECT_EQ(late.read()["type"], "end");

  // The recording replayed in the same messages, 100× faster than it happened.
  WsClient replayed(
      port(), "/api/v1/sessions/" + std::to_string(id) + "/live?replay=1&speed=100&rate_hz=50",
      viewer_);
  const json rs = replayed.read();
  EXPECT_EQ(rs["type"], "snapshot");
  EXPECT_TRUE(rs.value("replay", false));
  size_t replayed_frames = 0;
  bool replayed_breakthrough = false;
  for (;;) {
    const json m = replayed.read(30);
    if (m["type"] == "frame") ++replayed_frames;
    if (m["type"] == "event" && m["event"]["type"] == "breakthrough_detected")
      replayed_breakthrough = true;
    if (m["type"] == "end") break;
  }
  EXPECT_GT(replayed_frames, 50u);
  EXPECT_TRUE(replayed_breakthrough);
}

TEST_F(SessionTest, EmergencyStopFromAViewerTakesEffectWithinOneCycle) {
  const int64_t id = create({{"plan_id", quick_plan_}})["id"];  // real time
  command(id, "start");
  std::this_thread::sleep_for(std::chrono::milliseconds(600));
  auto r = request(port(), http::verb::post, "/api/v1/estop", viewer_);
  ASSERT_EQ(r.status, 200) << r.body;
  const json stopped = r.body_json()["stopped"];
  ASSERT_EQ(stopped.size(), 1u);
  EXPECT_EQ(stopped[0]["session_id"], id);
  const uint64_t asked_at = stopped[0]["cycle"];
  const json s = wait_for(id, ended, 10);
  EXPECT_EQ(s["state"], "aborted");
  EXPECT_EQ(s["reason"], "emergency stop");
  EXPECT_GT(asked_at, 30u);
  EXPECT_LE(s["stats"]["stopped_at_cycle"].get<uint64_t>(), asked_at + 1);
  const auto ev = request(port(), http::verb::get,
                          "/api/v1/sessions/" + std::to_string(id) + "/events", viewer_)
                      .body_json()["items"];
  EXPECT_EQ(ev.back()["type"], "estop");
}

TEST_F(SessionTest, PauseHoldsResumeContinuesAbortEnds) {
  const int64_t id = create({{"plan_id", quick_plan_}})["id"];
  command(id, "start");
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  command(id, "pause");
  wait_for(
      id, [](const std::string& s) { return s == "paused"; }, 5);
  command(id, "pause", 409);  // already paused
  command(id, "start", 409);  // already started
  command(id, "resume");
  wait_for(
      id, [](const std::string& s) { return s == "running"; }, 5);
  command(id, "abort");
  const json s = wait_for(id, ended, 10);
  EXPECT_EQ(s["state"], "aborted");
  EXPECT_EQ(s["reason"], "aborted by the operator");
  EXPECT_TRUE(s["has_recording"].get<bool>());
  command(id, "resume", 409);
  std::set<std::string> types;
  const json events = request(port(), http::verb::get,
                              "/api/v1/sessions/" + std::to_string(id) + "/events", viewer_)
                          .body_json();
  for (const auto& e : events["items"]) types.insert(e["type"].get<std::string>());
  for (const char* t : {"paused", "resumed", "aborted"})
    EXPECT_TRUE(types.count(t)) << t << " in " << ::testing::PrintToString(types);
}

TEST_F(SessionTest, ATripEndsInAFaultThatBlocksNewSessionsUntilAcknowledged) {
  const int64_t id = create(
      {{"plan_id", quick_plan_}, {"realtime", false}, {"limits", {{"max_force_n", 2}}}})["id"];
  command(id, "start");
  const json s = wait_for(id, ended, 30);
  ASSERT_EQ(s["state"], "fault");
  EXPECT_NE(s["reason"].get<std::string>().find("force limit"), std::string::npos) << s["reason"];
  const json refused = create({{"plan_id", quick_plan_}}, 409);
  EXPECT_EQ(refused["error"]["code"], "unacknowledged_fault");
  command(id, "acknowledge");
  EXPECT_EQ(get(id)["state"], "aborted");
  command(id, "acknowledge", 409);
  const int64_t next = create({{"plan_id", quick_plan_}})["id"];
  command(next, "abort");
  wait_for(next, ended, 10);
}

TEST_F(SessionTest, RefusalsNameTheFieldAndAcceptedSessionsStay) {
  auto field_of = [](const json& j) { return j["error"]["details"].value("field", ""); };
  EXPECT_EQ(field_of(create({{"plan_id", plan_}, {"sped", 2}}, 422)), "sped");
  EXPECT_EQ(field_of(create(json::object(), 422)), "plan_id");
  EXPECT_EQ(field_of(create({{"plan_id", 999}}, 422)), "plan_id");
  EXPECT_EQ(field_of(create({{"plan_id", plan_}, {"executor", "teleport"}}, 422)), "executor");
  EXPECT_EQ(field_of(create({{"plan_id", plan_}, {"perception", nullptr}}, 422)), "perception");
  EXPECT_EQ(field_of(create({{"plan_id", plan_}, {"speed", 500}}, 422)), "speed");
  EXPECT_EQ(field_of(create({{"plan_id", plan_}, {"limits", {{"max_torque", 1}}}}, 422)),
            "limits.max_torque");
  EXPECT_EQ(field_of(create({{"plan_id", plan_}, {"T_base_model", {{1, 0, 0}}}}, 422)),
            "T_base_model");
  // A viewer may watch and e-stop, not create.
  auto r = request(port(), http::verb::post, "/api/v1/sessions", viewer_,
                   json{{"plan_id", plan_}}.dump());
  EXPECT_TRUE(is_error(r, 403, "forbidden"));
  // One robot, one live session.
  const int64_t id = create({{"plan_id", quick_plan_}})["id"];
  EXPECT_EQ(create({{"plan_id", quick_plan_}}, 409)["error"]["code"], "session_live");
  EXPECT_EQ(request(port(), http::verb::get,
                    "/api/v1/sessions/" + std::to_string(id) + "/recording", viewer_)
                .status,
            404);
  command(id, "abort");
  EXPECT_EQ(get(id)["state"], "aborted");
  EXPECT_EQ(request(port(), http::verb::get, "/api/v1/sessions/424242", viewer_).status, 404);
  EXPECT_EQ(request(port(), http::verb::get, "/api/v1/health").status, 200);
}

// A client that connects, upgrades and never reads, with a tiny receive buffer: its queue
// fills and drops while the loop keeps its 100 Hz for the others.
TEST_F(SessionTest, ASlowWebSocketClientLosesFramesAndDoesNotSlowTheLoop) {
  const int64_t id = create({{"plan_id", quick_plan_}})["id"];
  boost::asio::io_context ioc;
  boost::asio::ip::tcp::socket slow(ioc);
  slow.open(boost::asio::ip::tcp::v4());
  slow.set_option(boost::asio::socket_base::receive_buffer_size(2048));
  slow.connect({boost::asio::ip::make_address("127.0.0.1"), port()});
  const std::string upgrade = "GET /api/v1/sessions/" + std::to_string(id) +
                              "/live?rate_hz=100&access_token=" + viewer_ +
                              " HTTP/1.1\r\nHost: x\r\nUpgrade: websocket\r\nConnection: "
                              "Upgrade\r\nSec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\n"
                              "Sec-WebSocket-Version: 13\r\n\r\n";
  boost::asio::write(slow, boost::asio::buffer(upgrade));
  WsClient fast(port(), "/api/v1/sessions/" + std::to_string(id) + "/live?rate_hz=100", viewer_);
  ASSERT_EQ(fast.read()["type"], "snapshot");
  command(id, "start");
  uint64_t first = 0, last = 0;
  const auto t0 = Clock::now();
  while (Clock::now() - t0 < std::chrono::seconds(3)) {
    const json m = fast.read();
    if (m["type"] != "frame") continue;
    if (!first) first = m["cycle"];
    last = m["cycle"];
  }
  command(id, "abort");
  const json s = wait_for(id, ended, 10);
  // ~300 cycles in 3 s at 100 Hz; the slow client held up nothing. A loop held by the client
  // would be late by whole seconds; the lateness figures themselves are a benchmark's
  // (bench/session_jitter.py), not this test's: under a loaded CI machine p99 reaches ~7 ms.
  EXPECT_GE(last - first, 270u);
  EXPECT_LT(s["stats"]["lateness_p99_ms"].get<double>(), 50.0);
  EXPECT_EQ(s["stats"]["dropped_frames"], 0);
}

TEST(SessionRestart, ARecordSurvivesARestartAndAKilledRunIsClosedAsAFault) {
  TempDir dir;
  auto args = standard_args(dir.path() / "web");
  args.push_back("--seed-phantom");
  int64_t done_id = 0, killed_id = 0;
  std::string token;
  {
    Craniod first(dir.path() / "data", args);
    token = first.admin_token();
    auto plan = request(first.port(), http::verb::post, "/api/v1/plans", token, kQuickPlan);
    ASSERT_EQ(plan.status, 201) << plan.body;
    const json body = {{"plan_id", plan.body_json()["id"]}, {"realtime", false}};
    auto s = request(first.port(), http::verb::post, "/api/v1/sessions", token, body.dump());
    ASSERT_EQ(s.status, 201) << s.body;
    done_id = s.body_json()["id"];
    request(first.port(), http::verb::post,
            "/api/v1/sessions/" + std::to_string(done_id) + "/start", token);
    for (int i = 0; i < 3000; ++i) {
      auto g = request(first.port(), http::verb::get, "/api/v1/sessions/" + std::to_string(done_id),
                       token);
      const std::string st = g.body_json()["state"];
      if (st == "done" || st == "aborted" || st == "fault") break;
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    // A second one, killed while it runs in real time.
    auto k = request(first.port(), http::verb::post, "/api/v1/sessions", token,
                     json{{"plan_id", plan.body_json()["id"]}}.dump());
    ASSERT_EQ(k.status, 201) << k.body;
    killed_id = k.body_json()["id"];
    request(first.port(), http::verb::post,
            "/api/v1/sessions/" + std::to_string(killed_id) + "/start", token);
    std::this_thread::sleep_for(std::chrono::milliseconds(500));
    first.stop(SIGKILL);
  }
  Craniod second(dir.path() / "data", args);
  auto done =
      request(second.port(), http::verb::get, "/api/v1/sessions/" + std::to_string(done_id), token)
          .body_json();
  EXPECT_EQ(done["state"], "done") << done.dump();
  EXPECT_TRUE(done["truth"].is_object());
  EXPECT_TRUE(done["has_recording"].get<bool>());
  auto rec = request(second.port(), http::verb::get,
                     "/api/v1/sessions/" + std::to_string(done_id) + "/recording", token);
  EXPECT_EQ(rec.status, 200);
  EXPECT_GT(rec.body.size(), 100000u);
  auto events = request(second.port(), http::verb::get,
                        "/api/v1/sessions/" + std::to_string(done_id) + "/events", token)
                    .body_json()["items"];
  EXPECT_EQ(events.back()["type"], "done");
  auto killed = request(second.port(), http::verb::get,
                        "/api/v1/sessions/" + std::to_string(killed_id), token)
                    .body_json();
  // The robot may have been moving: a fault, acknowledged before the next session.
  EXPECT_EQ(killed["state"], "fault");
  EXPECT_NE(killed["reason"].get<std::string>().find("craniod stopped"), std::string::npos)
      << killed["reason"];
  auto refused = request(second.port(), http::verb::post, "/api/v1/sessions", token,
                         json{{"plan_id", done["plan_id"]}}.dump());
  EXPECT_TRUE(is_error(refused, 409, "unacknowledged_fault")) << refused.body;
  auto ack = request(second.port(), http::verb::post,
                     "/api/v1/sessions/" + std::to_string(killed_id) + "/acknowledge", token);
  EXPECT_EQ(ack.status, 200) << ack.body;
  auto again = request(second.port(), http::verb::post, "/api/v1/sessions", token,
                       json{{"plan_id", done["plan_id"]}}.dump());
  EXPECT_EQ(again.status, 201) << again.body;
}

}  // namespace
}  // namespace cranio::testing
