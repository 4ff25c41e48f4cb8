// The FRI client: the wire format against fixed bytes, the protocol logic message by message,
// and whole sessions against the UDP emulator with every injected fault ending held with a
// reason.
#include <gtest/gtest.h>

#include <chrono>
#include <thread>

#include "fri_client.h"
#include "fri_emulator.h"
#include "fri_link.h"

namespace cranio::fri {
namespace {

std::string bytes(std::initializer_list<int> b) {
  std::string s;
  for (int x : b) s.push_back(static_cast<char>(x));
  return s;
}

GuardLimits iiwa_limits() {
  GuardLimits g;
  const double deg = M_PI / 180;
  const double lim[7] = {170, 120, 170, 120, 170, 120, 175};
  const double vel[7] = {85, 85, 100, 75, 130, 135, 135};  // ../shared/data/robot
  for (int j = 0; j < 7; ++j) {
    g.lower_rad[size_t(j)] = -lim[j] * deg;
    g.upper_rad[size_t(j)] = lim[j] * deg;
    g.max_velocity_rad_s[size_t(j)] = vel[j] * deg;
  }
  g.max_tcp_speed_mm_s = 200;  // the toy FK below is not the robot's
  return g;
}

// A stand-in forward kinematics for the speed guard: 400 mm per radian of any joint.
Eigen::Vector3d toy_fk(const Joints& q) {
  Eigen::Vector3d p = Eigen::Vector3d::Zero();
  for (size_t j = 0; j < 7; ++j) p[j % 3] += 400 * q[j];
  return p;
}

FRIMonitoringMessage monitoring(uint32_t seq, SessionState state, ConnectionQuality quality,
                                const Joints& q) {
  FRIMonitoringMessage m;
  m.mutable_header()->set_messageidentifier(kMonitoringMessageId);
  m.mutable_header()->set_sequencecounter(seq);
  m.mutable_header()->set_reflectedsequencecounter(0);
  m.mutable_connectioninfo()->set_sessionstate(state);
  m.mutable_connectioninfo()->set_quality(quality);
  m.mutable_connectioninfo()->set_sendperiod(10);
  for (double x : q) {
    m.mutable_monitordata()->mutable_measuredjointposition()->add_value(x);
    m.mutable_ipodata()->mutable_jointposition()->add_value(x);
  }
  return m;
}

TEST(FriWire, AHeaderAndUnpackedDoublesEncodeToTheFixedBytes) {
  FRICommandMessage c;
  c.mutable_header()->set_messageidentifier(kCommandMessageId);  // 0x34001
  c.mutable_header()->set_sequencecounter(5);
  c.mutable_header()->set_reflectedsequencecounter(4);
  c.mutable_commanddata()->mutable_jointposition()->add_value(1.0);
  // 0A 09 | 08 81 80 0D | 10 05 | 18 04   header: id 0x34001 as a varint, counters
  // 12 0B | 0A 09 | 09 00..F0 3F          commandData { jointPosition { value: 1.0 (fixed64) } }
  const std::string expected = bytes({0x0A, 0x08, 0x08, 0x81, 0x80, 0x0D, 0x10, 0x05, 0x18, 0x04,
                                      0x12, 0x0B, 0x0A, 0x09, 0x09, 0, 0, 0, 0, 0, 0, 0xF0, 0x3F});
  EXPECT_EQ(encode(c), expected);
  std::string why;
  const auto back = decode_command(expected, &why);
  ASSERT_TRUE(back) << why;
  EXPECT_EQ(back->header().sequencecounter(), 5u);
  EXPECT_EQ(back->commanddata().jointposition().value(0), 1.0);
}

TEST(FriWire, AMonitoringMessageRoundTripsAndPackedDoublesAreAccepted) {
  const Joints q{0.1, -0.2, 0.3, -1.4, 0.5, 0.6, -0.7};
  const auto m = monitoring(42, COMMANDING_ACTIVE, EXCELLENT, q);
  std::string why;
  const auto back = decode_monitoring(encode(m), &why);
  ASSERT_TRUE(back) << why;
  EXPECT_EQ(back->header().sequencecounter(), 42u);
  EXPECT_EQ(back->connectioninfo().sessionstate(), COMMANDING_ACTIVE);
  for (int j = 0; j < 7; ++j) EXPECT_EQ(back->monitordata().measuredjointposition().value(j), q[size_t(j)]);
  // The controller's nanopb writes doubles unpacked; a packed JointValues parses all the same.
  const std::string packed_joint = bytes({0x0A, 0x08, 0, 0, 0, 0, 0, 0, 0xF0, 0x3F});
  JointValues v;
  ASSERT_TRUE(v.ParseFromString(packed_joint));
  ASSERT_EQ(v.value_size(), 1);
  EXPECT_EQ(v.value(0), 1.0);
  // Wrong id, garbage, oversize: refused with a reason.
  FRIMonitoringMessage wrong = m;
  wrong.mutable_header()->set_messageidentifier(kCommandMessageId);
  EXPECT_FALSE(decode_monitoring(encode(wrong), &why));
  EXPECT_NE(why.find("identifier"), std::string::npos);
  EXPECT_FALSE(decode_monitoring("\xff\xff\xff", &why));
  EXPECT_FALSE(decode_monitoring(std::string(1600, '\0'), &why));
  EXPECT_NE(why.find("1500"), std::string::npos);
}

TEST(FriClientLogic, CommandsOnlyWhenActiveFromTheInterpolatorAndEchoesTheSequence) {
  FriClient c(iiwa_limits(), toy_fk);
  const Joints q0{0, 0.5, 0, -1.2, 0, 1.0, 0};
  std::string why;
  EXPECT_FALSE(c.on_datagram(encode(monitoring(1, IDLE, POOR, q0)), 0.00));  // IDLE: silence
  auto r = c.on_datagram(encode(monitoring(2, MONITORING_READY, GOOD, q0)), 0.01);
  ASSERT_TRUE(r);
  auto cmd = decode_command(*r, &why);
  EXPECT_EQ(cmd->header().reflectedsequencecounter(), 2u);
  EXPECT_FALSE(cmd->has_commanddata());  // monitoring: a header only
  c.set_target({0.01, 0.5, 0, -1.2, 0, 1.0, 0});
  r = c.on_datagram(encode(monitoring(3, COMMANDING_WAIT, GOOD, q0)), 0.02);
  cmd = decode_command(*r, &why);
  EXPECT_EQ(cmd->commanddata().jointposition().value(0), 0.0);  // the interpolator, echoed
  r = c.on_datagram(encode(monitoring(4, COMMANDING_ACTIVE, GOOD, q0)), 0.03);
  cmd = decode_command(*r, &why);
  EXPECT_EQ(cmd->header().reflectedsequencecounter(), 4u);
  // Ramped from rest within the acceleration limit (5 rad/s²): 0.05 rad/s × 10 ms.
  EXPECT_NEAR(cmd->commanddata().jointposition().value(0), 0.0005, 1e-12);
  EXPECT_TRUE(c.status().fault.empty()) << c.status().fault;
  // Foreign and malformed datagrams are ignored and counted.
  FRIMonitoringMessage foreign = monitoring(5, COMMANDING_ACTIVE, GOOD, q0);
  foreign.mutable_header()->set_messageidentifier(7);
  EXPECT_FALSE(c.on_datagram(encode(foreign), 0.035));
  EXPECT_FALSE(c.on_datagram("junk", 0.036));
  EXPECT_EQ(c.status().foreign, 1u);
  EXPECT_EQ(c.status().malformed, 1u);
}

TEST(FriClientLogic, EachGuardAndProtocolFaultHoldsWithAReason) {
  const Joints q0{0, 0.5, 0, -1.2, 0, 1.0, 0};
  auto active = [&](FriClient& c) {
    c.on_datagram(encode(monitoring(1, COMMANDING_WAIT, GOOD, q0)), 0.0);
    c.on_datagram(encode(monitoring(2, COMMANDING_ACTIVE, GOOD, q0)), 0.01);
  };
  std::string why;
  {  // a jump no joint can make in 10 ms
    FriClient c(iiwa_limits(), toy_fk);
    active(c);
    c.set_target({0.5, 0.5, 0, -1.2, 0, 1.0, 0});
    const auto r = decode_command(*c.on_datagram(encode(monitoring(3, COMMANDING_ACTIVE, GOOD, q0)), 0.02), &why);
    EXPECT_NE(c.status().fault.find("rad behind"), std::string::npos) << c.status().fault;
    EXPECT_EQ(r->commanddata().jointposition().value(0), 0.0);  // held
  }
  {  // beyond a joint limit
    FriClient c(iiwa_limits(), toy_fk);
    active(c);
    c.set_target({0, 0.5, 0, -2.2, 0, 1.0, 0});
    c.on_datagram(encode(monitoring(3, COMMANDING_ACTIVE, GOOD, q0)), 0.02);
    EXPECT_NE(c.status().fault.find("limits"), std::string::npos) << c.status().fault;
  }
  {  // a sequence gap while commanding
    FriClient c(iiwa_limits(), toy_fk);
    active(c);
    c.on_datagram(encode(monitoring(5, COMMANDING_ACTIVE, GOOD, q0)), 0.02);
    EXPECT_NE(c.status().fault.find("sequence gap"), std::string::npos);
  }
  {  // quality below GOOD while commanding
    FriClient c(iiwa_limits(), toy_fk);
    active(c);
    c.on_datagram(encode(monitoring(3, COMMANDING_ACTIVE, FAIR, q0)), 0.02);
    EXPECT_NE(c.status().fault.find("quality"), std::string::npos);
  }
  {  // the watchdog
    FriClient c(iiwa_limits(), toy_fk, 3);
    active(c);
    EXPECT_FALSE(c.check(0.025));
    EXPECT_TRUE(c.check(0.05));
    EXPECT_NE(c.status().fault.find("no monitoring message"), std::string::npos);
  }
}

using testing::Emulator;
using testing::EmulatorFaults;

// A link on an ephemeral port, the emulator sending to it.
struct Rig {
  explicit Rig(EmulatorFaults f = {}, double tcp_limit = 200)
      : link("127.0.0.1", 0, FriClient([&] {
                                 auto g = iiwa_limits();
                                 g.max_tcp_speed_mm_s = tcp_limit;
                                 return g;
                               }(),
                               toy_fk)),
        emu(link.port(), 10, f) {}
  ClientStatus status() {
    ClientStatus s;
    while (!link.try_status(&s)) std::this_thread::yield();
    return s;
  }
  bool wait_state(int state, double seconds) {
    const auto until = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
    while (std::chrono::steady_clock::now() < until) {
      if (emu.state() == state) return true;
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    return false;
  }
  FriLink link;
  Emulator emu;
};

TEST(FriSession, MonitorThenCommandAJointMoveThenStopAgainstTheEmulator) {
  Rig rig;
  ASSERT_TRUE(rig.wait_state(MONITORING_READY, 2.0)) << "never got to MONITORING_READY";
  rig.emu.start_commanding();
  ASSERT_TRUE(rig.wait_state(COMMANDING_ACTIVE, 2.0));
  // Move joint 1 by 0.05 rad in 0.5 s, in small steps as the executor would.
  Joints q = rig.emu.joints();
  const double start = q[0];
  for (int k = 1; k <= 50; ++k) {
    q[0] = start + 0.001 * k;
    while (!rig.link.try_set_target(q)) std::this_thread::yield();
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  EXPECT_NEAR(rig.emu.joints()[0], start + 0.05, 1e-9);
  const auto s = rig.status();
  EXPECT_TRUE(s.fault.empty()) << s.fault;
  EXPECT_EQ(rig.emu.bad_reflections(), 0u);
  EXPECT_LE(rig.emu.late_replies(), 3u);  // a scheduling hiccup on a loaded CI machine
  EXPECT_GT(rig.emu.commands(), 50u);
  rig.emu.stop_commanding();
  EXPECT_TRUE(rig.wait_state(MONITORING_READY, 1.0));
}

TEST(FriSession, InjectedFaultsEndHeldWithTheirReasons) {
  struct Case {
    const char* name;
    EmulatorFaults faults;
    const char* reason;
  };
  EmulatorFaults loss;
  loss.drop_probability = 0.05;
  EmulatorFaults fair;
  fair.quality_drop_at_cycle = 40;
  EmulatorFaults safety;
  safety.safety_stop_at_cycle = 40;
  EmulatorFaults silent;
  silent.silent_after_cycle = 40;
  EmulatorFaults reorder;
  reorder.reorder = true;
  for (const Case& c : {Case{"packet loss", loss, "sequence gap"},
                        Case{"quality drop", fair, "quality"},
                        Case{"safety stop", safety, "safety stop"},
                        Case{"silence", silent, "no monitoring message"},
                        Case{"reordering", reorder, "sequence gap"}}) {
    Rig rig(c.faults);
    ASSERT_TRUE(rig.wait_state(MONITORING_READY, 2.0)) << c.name;
    rig.emu.start_commanding();
    const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(3);
    ClientStatus s;
    while (std::chrono::steady_clock::now() < until) {
      s = rig.status();
      if (!s.fault.empty()) break;
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    EXPECT_NE(s.fault.find(c.reason), std::string::npos) << c.name << ": '" << s.fault << "'";
    // Held: whatever is asked now, the robot does not move.
    const Joints before = rig.emu.joints();
    Joints far = before;
    far[0] += 0.001;
    rig.link.try_set_target(far);
    std::this_thread::sleep_for(std::chrono::milliseconds(60));
    EXPECT_EQ(rig.emu.joints(), before) << c.name;
  }
}

TEST(FriSession, TheToolTipSpeedGuardTrips) {
  Rig rig({}, 20);  // 20 mm/s
  ASSERT_TRUE(rig.wait_state(MONITORING_READY, 2.0));
  rig.emu.start_commanding();
  ASSERT_TRUE(rig.wait_state(COMMANDING_ACTIVE, 2.0));
  Joints q = rig.emu.joints();
  // 0.1 rad/s, i.e. 40 mm/s with the toy kinematics: held to 20 mm/s, it falls behind.
  for (int k = 0; k < 200; ++k) {
    q[0] += 0.001;
    while (!rig.link.try_set_target(q)) std::this_thread::yield();
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  EXPECT_NE(rig.status().fault.find("tool-tip speed limit"), std::string::npos)
      << rig.status().fault;
}

}  // namespace
}  // namespace cranio::fri
