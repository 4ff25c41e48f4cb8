#include "fri_client.h"

#include <algorithm>
#include <cmath>

namespace cranio::fri {
namespace {

Joints joints_of(const JointValues& v) {
  Joints q{};
  for (int i = 0; i < 7 && i < v.value_size(); ++i) q[size_t(i)] = v.value(i);
  return q;
}

void put(JointValues* v, const Joints& q) {
  v->clear_value();
  for (double x : q) v->add_value(x);
}

}  // namespace

FriClient::FriClient(GuardLimits limits, std::function<Eigen::Vector3d(const Joints&)> fk,
                     int watchdog_periods)
    : limits_(limits), fk_(std::move(fk)), watchdog_periods_(watchdog_periods) {}

void FriClient::fault(const std::string& reason) {
  if (status_.fault.empty()) status_.fault = reason;
}

void FriClient::hold(const std::string& reason) {
  fault(reason);
  target_.reset();
}

void FriClient::set_target(const Joints& q_rad) {
  if (status_.fault.empty()) target_ = q_rad;
}

bool FriClient::check(double now_s) {
  if (status_.last_receive_s >= 0 &&
      now_s - status_.last_receive_s > watchdog_periods_ * status_.send_period_s)
    fault("no monitoring message for " +
          std::to_string(int(std::lround(1000 * (now_s - status_.last_receive_s)))) + " ms (" +
          std::to_string(watchdog_periods_) + " send periods)");
  return !status_.fault.empty();
}

Joints FriClient::guarded_step() {
  const double dt = status_.send_period_s;
  const Joints& prev = status_.commanded_rad;
  if (!target_ || !status_.fault.empty()) {
    last_velocity_.fill(0);
    return prev;  // hold
  }
  // Follow the target within the joints' velocity and acceleration limits and the tool-tip
  // speed limit; a target the robot cannot follow closely under them is a fault, not
  // something to chase.
  Joints next{}, velocity{};
  for (size_t j = 0; j < 7; ++j) {
    const double lo = limits_.lower_rad[j] + limits_.margin_rad,
                 hi = limits_.upper_rad[j] - limits_.margin_rad;
    if ((*target_)[j] < lo || (*target_)[j] > hi) {
      fault("command guard: joint " + std::to_string(j + 1) + " target outside its limits");
      return prev;
    }
    double v = ((*target_)[j] - prev[j]) / dt;
    const double dv = limits_.max_acceleration_rad_s2 * dt;
    v = std::clamp(v, last_velocity_[j] - dv, last_velocity_[j] + dv);
    v = std::clamp(v, -limits_.max_velocity_rad_s[j], limits_.max_velocity_rad_s[j]);
    velocity[j] = v;
    next[j] = prev[j] + v * dt;
  }
  const double tcp_speed = (fk_(next) - fk_(prev)).norm() / dt;
  const bool speed_limited = tcp_speed > limits_.max_tcp_speed_mm_s;
  if (speed_limited) {
    const double scale = 0.999 * limits_.max_tcp_speed_mm_s / tcp_speed;
    for (size_t j = 0; j < 7; ++j) {
      velocity[j] *= scale;
      next[j] = prev[j] + velocity[j] * dt;
    }
  }
  for (size_t j = 0; j < 7; ++j)
    if (std::abs((*target_)[j] - next[j]) > limits_.max_lag_rad) {
      fault(std::string("command guard: ") +
            (speed_limited ? "tool-tip speed limit (" +
                                 std::to_string(int(limits_.max_tcp_speed_mm_s)) +
                                 " mm/s): the target runs away, joint "
                           : "joint ") +
            std::to_string(j + 1) + " " + std::to_string((*target_)[j] - next[j]) +
            " rad behind");
      return prev;
    }
  last_velocity_ = velocity;
  return next;
}

std::optional<std::string> FriClient::on_datagram(std::string_view bytes, double now_s) {
  std::string why;
  const auto m = decode_monitoring(bytes, &why);
  if (!m) {
    ++(why.find("identifier") != std::string::npos ? status_.foreign : status_.malformed);
    return std::nullopt;
  }
  ++status_.received;
  const uint32_t seq = m->header().sequencecounter();
  if (status_.received > 1 && seq != status_.last_sequence + 1) {
    ++status_.gaps;
    if (status_.commanding)
      fault("sequence gap: " + std::to_string(status_.last_sequence) + " then " +
            std::to_string(seq));
  }
  status_.last_sequence = seq;
  status_.last_receive_s = now_s;
  if (m->has_connectioninfo()) {
    const auto& c = m->connectioninfo();
    status_.state = c.sessionstate();
    status_.quality = c.quality();
    if (c.has_sendperiod() && c.sendperiod() > 0) status_.send_period_s = c.sendperiod() / 1000.0;
  }
  if (m->has_robotinfo() && m->robotinfo().has_safetystate()) {
    status_.safety = m->robotinfo().safetystate();
    if (status_.safety != NORMAL_OPERATION) fault("robot safety stop (state " +
                                                  std::to_string(int(status_.safety)) + ")");
  }
  if (m->has_monitordata() && m->monitordata().has_measuredjointposition()) {
    status_.measured_rad = joints_of(m->monitordata().measuredjointposition());
    status_.have_measurement = true;
  }
  if (m->has_ipodata() && m->ipodata().has_jointposition())
    status_.ipo_rad = joints_of(m->ipodata().jointposition());

  if (status_.state == IDLE) {
    status_.commanding = false;
    return std::nullopt;
  }
  FRICommandMessage reply;
  auto* h = reply.mutable_header();
  h->set_messageidentifier(kCommandMessageId);
  h->set_sequencecounter(++own_sequence_);
  h->set_reflectedsequencecounter(seq);
  if (status_.state == COMMANDING_WAIT) {
    // Echo the interpolator: the first command must start where the robot is.
    status_.commanded_rad = status_.ipo_rad;
    last_velocity_.fill(0);
    put(reply.mutable_commanddata()->mutable_jointposition(), status_.ipo_rad);
  } else if (status_.state == COMMANDING_ACTIVE) {
    if (!status_.commanding) {
      status_.commanded_rad = status_.ipo_rad;
      last_velocity_.fill(0);
    }
    status_.commanding = true;
    if (status_.quality < GOOD) fault("connection quality below GOOD while commanding");
    status_.commanded_rad = guarded_step();
    put(reply.mutable_commanddata()->mutable_jointposition(), status_.commanded_rad);
  } else {
    status_.commanding = false;  // monitoring: a header only (FRI 2.x)
  }
  ++status_.replies;
  return encode(reply);
}

}  // namespace cranio::fri
