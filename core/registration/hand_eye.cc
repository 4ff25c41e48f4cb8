#include "registration/hand_eye.h"

#include <map>
#include <opencv2/calib3d.hpp>
#include <opencv2/core/eigen.hpp>

namespace cranio::registration {
namespace {

int method_code(const std::string& name, const std::string& field) {
  static const std::map<std::string, int> kMethods = {
      {"tsai", cv::CALIB_HAND_EYE_TSAI},
      {"park", cv::CALIB_HAND_EYE_PARK},
      {"horaud", cv::CALIB_HAND_EYE_HORAUD},
      {"andreff", cv::CALIB_HAND_EYE_ANDREFF},
      {"daniilidis", cv::CALIB_HAND_EYE_DANIILIDIS}};
  auto it = kMethods.find(name);
  if (it == kMethods.end())
    throw RegistrationError(
        "invalid_parameter",
        field + ": unknown method '" + name + "' (tsai, park, horaud, andreff, daniilidis)",
        {{"field", field}});
  return it->second;
}

Eigen::Isometry3d solve(const std::vector<HandEyePair>& pairs, bool eye_in_hand, int method) {
  std::vector<cv::Mat> R_g2b, t_g2b, R_t2c, t_t2c;
  for (const auto& p : pairs) {
    // Eye-to-hand is the same problem with the robot's poses inverted (base seen from the
    // flange): the solver then returns the camera in the base frame.
    const Eigen::Isometry3d G = eye_in_hand ? p.T_base_flange : p.T_base_flange.inverse();
    cv::Mat R, t;
    cv::eigen2cv(Eigen::Matrix3d(G.linear()), R);
    cv::eigen2cv(Eigen::Vector3d(G.translation()), t);
    R_g2b.push_back(R);
    t_g2b.push_back(t);
    cv::Mat Rc, tc;
    cv::eigen2cv(Eigen::Matrix3d(p.T_camera_target.linear()), Rc);
    cv::eigen2cv(Eigen::Vector3d(p.T_camera_target.translation()), tc);
    R_t2c.push_back(Rc);
    t_t2c.push_back(tc);
  }
  cv::Mat R, t;
  cv::calibrateHandEye(R_g2b, t_g2b, R_t2c, t_t2c, R, t,
                       static_cast<cv::HandEyeCalibrationMethod>(method));
  Eigen::Matrix3d Re;
  Eigen::Vector3d te;
  cv::cv2eigen(R, Re);
  cv::cv2eigen(t, te);
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  X.linear() = Eigen::Quaterniond(Re).normalized().toRotationMatrix();
  X.translation() = te;
  return X;
}

double angle_deg(const Eigen::Matrix3d& R) {
  return Eigen::AngleAxisd(R).angle() * 180 / M_PI;
}

}  // namespace

HandEyeResult calibrate_hand_eye(const std::vector<HandEyePair>& pairs, bool eye_in_hand,
                                 const std::string& method, const std::string& check_method,
                                 double agree_deg, double agree_mm) {
  if (pairs.size() < 3)
    throw RegistrationError("invalid_parameter",
                            "pairs: hand-eye calibration needs at least 3 pose pairs (got " +
                                std::to_string(pairs.size()) + "), better 10+ with rotation",
                            {{"field", "pairs"}});
  HandEyeResult r;
  r.method = method;
  r.check_method = check_method;
  r.T = solve(pairs, eye_in_hand, method_code(method, "method"));
  const Eigen::Isometry3d C = solve(pairs, eye_in_hand, method_code(check_method, "check_method"));
  r.disagreement_deg = angle_deg(r.T.linear().transpose() * C.linear());
  r.disagreement_mm = (r.T.translation() - C.translation()).norm();
  r.agree = r.disagreement_deg <= agree_deg && r.disagreement_mm <= agree_mm;
  // The target is fixed (in the base for eye-in-hand, on the flange for eye-to-hand): its
  // pose through each pair should be the same.
  std::vector<Eigen::Isometry3d> fixed;
  for (const auto& p : pairs)
    fixed.push_back(eye_in_hand ? p.T_base_flange * r.T * p.T_camera_target
                                : p.T_base_flange.inverse() * r.T * p.T_camera_target);
  Eigen::Vector3d mean_t = Eigen::Vector3d::Zero();
  for (const auto& f : fixed) mean_t += f.translation();
  mean_t /= double(fixed.size());
  double rot2 = 0, tr2 = 0;
  for (const auto& f : fixed) {
    rot2 += std::pow(angle_deg(fixed.front().linear().transpose() * f.linear()), 2);
    tr2 += (f.translation() - mean_t).squaredNorm();
  }
  r.residual_rotation_deg = std::sqrt(rot2 / double(fixed.size()));
  r.residual_translation_mm = std::sqrt(tr2 / double(fixed.size()));
  return r;
}

}  // namespace cranio::registration
