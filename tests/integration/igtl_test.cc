// craniod's OpenIGTLink server seen by an independent client: OpenIGTLink's own client socket
// and message classes, as 3D Slicer's OpenIGTLinkIF would speak it. A real-time simulated
// craniotomy streams ToolTipToModel at ≥ 30 Hz with valid CRC-64s; the plan arrives as
// polylines; the state and the events arrive as STATUS and STRING; what a client sends moves
// nothing and does not bring the server down.
#include <gtest/gtest.h>
#include <igtlClientSocket.h>
#include <igtlMessageHeader.h>
#include <igtlPolyDataMessage.h>
#include <igtlStatusMessage.h>
#include <igtlStringMessage.h>
#include <igtlTransformMessage.h>

#include <atomic>
#include <boost/asio/ip/tcp.hpp>
#include <chrono>
#include <iostream>
#include <map>
#include <memory>
#include <mutex>
#include <thread>

#include "../unit/test_dir.h"
#include "craniod_process.h"
#include "http_client.h"

namespace cranio::testing {
namespace {

using Clock = std::chrono::steady_clock;

constexpr const char* kPlan =
    R"({"model_id":1,"center_mm":[0,0,71.3],"use_outer_normal":true,"radius_mm":3,"depth_per_turn_mm":1.5})";

uint16_t free_port() {
  boost::asio::io_context io;
  boost::asio::ip::tcp::acceptor a(io, {boost::asio::ip::make_address("127.0.0.1"), 0});
  return a.local_endpoint().port();
}

// What one client received, collected by its own thread.
struct Received {
  struct Pose {
    double t_s;
    float m[4][4];
  };
  std::mutex mutex;
  std::vector<Pose> poses;
  std::map<std::string, int> points_by_polydata;
  std::vector<std::string> states;  // STATUS strings, in order
  std::vector<int> status_codes;
  std::vector<json> strings;  // STRING bodies (JSON)
  int bad_crc = 0, unknown = 0;
};

class Client {
 public:
  explicit Client(uint16_t port) : socket_(igtl::ClientSocket::New()) {
    if (socket_->ConnectToServer("127.0.0.1", port) != 0)
      throw std::runtime_error("cannot connect to OpenIGTLink port " + std::to_string(port));
    socket_->SetReceiveTimeout(200);
    thread_ = std::thread([this] { run(); });
  }
  ~Client() {
    stop_ = true;
    thread_.join();
    socket_->CloseSocket();
  }
  Received& got() { return got_; }
  bool closed_by_server() const { return closed_; }
  void send(igtl::MessageBase& m) {
    m.Pack();
    socket_->Send(m.GetPackPointer(), m.GetPackSize());
  }
  void send_raw(const std::string& bytes) {
    socket_->Send(bytes.data(), static_cast<int>(bytes.size()));
  }

 private:
  // Receive() with a timeout may return part of what was asked: read until all arrived.
  bool receive(void* data, int n) {
    auto* p = static_cast<char*>(data);
    int done = 0;
    while (done < n) {
      if (stop_) return false;
      const int r = socket_->Receive(p + done, n - done);
      if (r == -1) continue;  // timeout: look at stop_ again
      if (r <= 0) {
        closed_ = true;
        return false;
      }
      done += r;
    }
    return true;
  }

  template <typename M>
  typename M::Pointer body(const igtl::MessageHeader::Pointer& h) {
    typename M::Pointer m = M::New();
    m->SetMessageHeader(h);
    m->AllocatePack();
    if (!receive(m->GetPackBodyPointer(), m->GetPackBodySize())) return nullptr;
    if (!(m->Unpack(1) & igtl::MessageHeader::UNPACK_BODY)) {
      std::lock_guard lock(got_.mutex);
      ++got_.bad_crc;
      return nullptr;
    }
    return m;
  }

  void run() {
    const auto t0 = Clock::now();
    while (!stop_) {
      igtl::MessageHeader::Pointer h = igtl::MessageHeader::New();
      h->InitPack();
      if (!receive(h->GetPackPointer(), h->GetPackSize())) return;
      h->Unpack();
      const std::string type = h->GetDeviceType(), device = h->GetDeviceName();
      if (type == "TRANSFORM") {
        auto m = body<igtl::TransformMessage>(h);
        if (!m) continue;
        Received::Pose p{std::chrono::duration<double>(Clock::now() - t0).count(), {}};
        m->GetMatrix(p.m);
        std::lock_guard lock(got_.mutex);
        if (device == "ToolTipToModel") got_.poses.push_back(p);
      } else if (type == "POLYDATA") {
        auto m = body<igtl::PolyDataMessage>(h);
        if (!m) continue;
        std::lock_guard lock(got_.mutex);
        got_.points_by_polydata[device] = m->GetPoints()->GetNumberOfPoints();
      } else if (type == "STATUS") {
        auto m = body<igtl::StatusMessage>(h);
        if (!m) continue;
        std::lock_guard lock(got_.mutex);
        if (device == "Cranio") {
          got_.states.push_back(m->GetStatusString());
          got_.status_codes.push_back(m->GetCode());
        }
      } else if (type == "STRING") {
        auto m = body<igtl::StringMessage>(h);
        if (!m) continue;
        std::lock_guard lock(got_.mutex);
        got_.strings.push_back(json::parse(m->GetString()));
        got_.strings.back()["device"] = device;
      } else {
        std::vector<char> skip(h->GetBodySizeToRead());
        if (!receive(skip.data(), static_cast<int>(skip.size()))) return;
        std::lock_guard lock(got_.mutex);
        ++got_.unknown;
      }
    }
  }

  igtl::ClientSocket::Pointer socket_;
  std::thread thread_;
  std::atomic<bool> stop_{false}, closed_{false};
  Received got_;
};

template <typename Pred>
bool eventually(Pred pred, double timeout_s) {
  const auto until = Clock::now() + std::chrono::duration<double>(timeout_s);
  while (Clock::now() < until) {
    if (pred()) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  return pred();
}

std::string session_state(uint16_t port, const std::string& token, int64_t id) {
  return request(port, http::verb::get, "/api/v1/sessions/" + std::to_string(id), token)
      .body_json()
      .value("state", "");
}

TEST(Igtl, ARealTimeCraniotomyStreamsToolPlanStateAndEventsToAnIndependentClient) {
  TempDir dir;
  const uint16_t igtl_port = free_port();
  auto args = standard_args(dir.path() / "web");
  args.insert(args.end(), {"--seed-phantom", "--igtl-port", std::to_string(igtl_port)});
  Craniod server(dir.path() / "data", args);
  const std::string& admin = server.admin_token();

  Client early(igtl_port);  // connected before anything exists: told "idle"
  ASSERT_TRUE(eventually(
      [&] {
        std::lock_guard lock(early.got().mutex);
        return !early.got().states.empty();
      },
      5));
  {
    std::lock_guard lock(early.got().mutex);
    EXPECT_EQ(early.got().states.front(), "idle");
  }

  auto plan = request(server.port(), http::verb::post, "/api/v1/plans", admin, kPlan);
  ASSERT_EQ(plan.status, 201) << plan.body;
  const json plan_json = plan.body_json();
  auto created = request(server.port(), http::verb::post, "/api/v1/sessions", admin,
                         json{{"plan_id", plan_json["id"]}}.dump());  // real time
  ASSERT_EQ(created.status, 201) << created.body;
  const int64_t id = created.body_json()["id"];

  // Armed: the plan reaches the early client, and a late one gets it on connect.
  ASSERT_TRUE(eventually(
      [&] {
        std::lock_guard lock(early.got().mutex);
        return early.got().points_by_polydata.count("T_aux") > 0;
      },
      5));
  Client late(igtl_port);
  ASSERT_TRUE(eventually(
      [&] {
        std::lock_guard lock(late.got().mutex);
        return late.got().points_by_polydata.count("T_aux") > 0 && !late.got().states.empty();
      },
      5));
  {
    std::lock_guard lock(late.got().mutex);
    EXPECT_GT(late.got().points_by_polydata["T_main"], 100);
    EXPECT_GT(late.got().points_by_polydata["T_aux"], 10);
    EXPECT_EQ(late.got().states.back(), "armed");
  }

  // A third client pushes a TRANSFORM at the server as if to command the tool, then garbage.
  Client pusher(igtl_port);
  {
    igtl::TransformMessage::Pointer push = igtl::TransformMessage::New();
    push->SetDeviceName("ToolTipToModel");
    igtl::Matrix4x4 m;
    igtl::IdentityMatrix(m);
    m[2][3] = -50;  // 50 mm into the head, were it obeyed
    push->SetMatrix(m);
    pusher.send(*push);
  }

  auto started = request(server.port(), http::verb::post,
                         "/api/v1/sessions/" + std::to_string(id) + "/start", admin);
  ASSERT_EQ(started.status, 200) << started.body;
  std::this_thread::sleep_for(std::chrono::seconds(3));
  pusher.send_raw(std::string(64, 'x'));  // not OpenIGTLink: that client is dropped
  EXPECT_TRUE(eventually([&] { return pusher.closed_by_server(); }, 5));
  EXPECT_EQ(session_state(server.port(), admin, id), "running");  // nothing it sent moved it

  auto aborted = request(server.port(), http::verb::post,
                         "/api/v1/sessions/" + std::to_string(id) + "/abort", admin);
  ASSERT_EQ(aborted.status, 200) << aborted.body;
  ASSERT_TRUE(eventually(
      [&] {
        std::lock_guard lock(early.got().mutex);
        return !early.got().states.empty() && early.got().states.back() == "aborted";
      },
      10));
  std::this_thread::sleep_for(std::chrono::milliseconds(300));

  std::unique_lock lock(early.got().mutex);
  const Received& r = early.got();
  EXPECT_EQ(r.bad_crc, 0);
  EXPECT_EQ(r.unknown, 0);
  // The rate over the streaming window, on the client's clock.
  ASSERT_GT(r.poses.size(), 60u);
  const double span_s = r.poses.back().t_s - r.poses.front().t_s;
  const double rate_hz = (r.poses.size() - 1) / span_s;
  EXPECT_GE(rate_hz, 30.0) << r.poses.size() << " poses in " << span_s << " s";
  double worst_gap_s = 0;
  for (size_t i = 1; i < r.poses.size(); ++i)
    worst_gap_s = std::max(worst_gap_s, r.poses[i].t_s - r.poses[i - 1].t_s);
  EXPECT_LT(worst_gap_s, 0.25);
  std::cout << "ToolTipToModel: " << r.poses.size() << " poses in " << span_s << " s (" << rate_hz
            << " Hz), worst gap " << worst_gap_s * 1e3 << " ms\n";
  // In the model frame, sent as RAS: the vertex window (R 3 mm) is at LPS (0, 0, 71.3), and
  // after 3 s the tool is milling it; the matrix is a rotation.
  const auto& last = r.poses.back().m;
  Eigen::Matrix3d R;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) R(i, j) = last[i][j];
  EXPECT_NEAR((R.transpose() * R - Eigen::Matrix3d::Identity()).norm(), 0, 1e-4);
  EXPECT_NEAR(R.determinant(), 1, 1e-4);
  // The tool axis (the TCP's y) points as the plan's does, seen in RAS: a needle model drawn
  // along it in Slicer lies along the real tool, not mirrored away from the bone.
  const json full =
      request(server.port(), http::verb::get,
              "/api/v1/plans/" + std::to_string(plan_json["id"].get<int64_t>()), admin)
          .body_json();
  const json& cols = full["result"]["main"]["columns"];
  const json& rows = full["result"]["main"]["rows"];
  const auto col = [&](const char* name) {
    return static_cast<size_t>(std::find(cols.begin(), cols.end(), name) - cols.begin());
  };
  const json& w = rows[rows.size() / 2];
  const Eigen::Quaterniond q(w[col("qw")], w[col("qx")], w[col("qy")], w[col("qz")]);
  const Eigen::Vector3d axis_lps = q.normalized() * Eigen::Vector3d::UnitY();
  const Eigen::Vector3d axis_ras(-axis_lps.x(), -axis_lps.y(), axis_lps.z());
  EXPECT_GT(R.col(1).dot(axis_ras), 0.7)
      << "sent " << R.col(1).transpose() << ", planned " << axis_ras.transpose();
  const Eigen::Vector3d tip_ras(last[0][3], last[1][3], last[2][3]);
  std::cout << "last tip (RAS) " << tip_ras.transpose() << "\n";
  EXPECT_LT((tip_ras - Eigen::Vector3d(0, 0, 71.3)).norm(), 8) << tip_ras.transpose();
  // The state went armed → running → aborted, and the events came as JSON strings.
  const auto has_state = [&](const std::string& s) {
    return std::find(r.states.begin(), r.states.end(), s) != r.states.end();
  };
  EXPECT_TRUE(has_state("armed") && has_state("running") && has_state("aborted"));
  bool started_event = false, aborted_event = false;
  for (const json& s : r.strings)
    if (s["device"] == "CranioEvent") {
      EXPECT_EQ(s["session_id"], id);
      started_event |= s["type"] == "started";
      aborted_event |= s["type"] == "aborted";
    }
  EXPECT_TRUE(started_event);
  EXPECT_TRUE(aborted_event);
  // After the end no pose streams.
  const size_t poses_at_end = r.poses.size();
  lock.unlock();
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  lock.lock();
  EXPECT_LE(r.poses.size(), poses_at_end + 1);
  // The pushed TRANSFORM was logged as ignored; the server still answers.
  EXPECT_NE(server.stderr_text().find("igtl.message_ignored"), std::string::npos);
  EXPECT_EQ(request(server.port(), http::verb::get, "/api/v1/health", "").status, 200);
}

TEST(Igtl, ANinthClientIsRefusedAndTheEightKeepTheirStream) {
  TempDir dir;
  const uint16_t igtl_port = free_port();
  Craniod server(dir.path() / "data", {"--igtl-port", std::to_string(igtl_port)});
  std::vector<std::unique_ptr<Client>> clients;
  for (int i = 0; i < 8; ++i) clients.push_back(std::make_unique<Client>(igtl_port));
  for (auto& c : clients)
    ASSERT_TRUE(eventually(
        [&] {
          std::lock_guard lock(c->got().mutex);
          return !c->got().states.empty();
        },
        5));
  Client ninth(igtl_port);
  EXPECT_TRUE(eventually([&] { return ninth.closed_by_server(); }, 5));
  {
    std::lock_guard lock(ninth.got().mutex);
    EXPECT_TRUE(ninth.got().states.empty());
  }
  EXPECT_NE(server.stderr_text().find("igtl.client_refused"), std::string::npos);
  for (auto& c : clients) EXPECT_FALSE(c->closed_by_server());
  EXPECT_EQ(request(server.port(), http::verb::get, "/api/v1/health", "").status, 200);
}

TEST(Igtl, ABusyPortIsAClearStartupErrorAndZeroTurnsItOff) {
  TempDir dir;
  boost::asio::io_context io;
  boost::asio::ip::tcp::acceptor taken(io, {boost::asio::ip::make_address("127.0.0.1"), 0});
  const std::string port = std::to_string(taken.local_endpoint().port());
  try {
    Craniod busy(dir.path() / "a", {"--igtl-port", port});
    ADD_FAILURE() << "craniod started on a taken OpenIGTLink port";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("OpenIGTLink: cannot listen on 127.0.0.1:" + port),
              std::string::npos)
        << e.what();
  }
  Craniod off(dir.path() / "b", {"--igtl-port", "0"});
  EXPECT_EQ(off.stderr_text().find("igtl.listening"), std::string::npos);
}

}  // namespace
}  // namespace cranio::testing
