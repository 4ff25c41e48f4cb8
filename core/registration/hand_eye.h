// Hand-eye calibration from robot / camera pose pairs with OpenCV's calibrateHandEye: Park
// (the default) cross-checked by a second method (Tsai by default); their disagreement is
// reported, and a large one means the pairs are poor (too little rotation, bad detections).
//   eye_in_hand: the camera rides on the flange; the result is T_flange_camera.
//   eye_to_hand: the camera is fixed in the cell; the result is T_base_camera.
// Each pair: T_base_flange (robot) and T_camera_target (a calibration target seen by the camera).
#pragma once

#include <Eigen/Geometry>
#include <string>
#include <vector>

#include "registration/point_cloud.h"

namespace cranio::registration {

struct HandEyePair {
  Eigen::Isometry3d T_base_flange, T_camera_target;
};

struct HandEyeResult {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();  // flange_camera or base_camera
  std::string method, check_method;
  double disagreement_deg = 0, disagreement_mm = 0;
  bool agree = false;
  // How well the result closes the loop: the target's pose in the other fixed frame, per
  // pair, about its mean.
  double residual_rotation_deg = 0, residual_translation_mm = 0;
};

// Throws RegistrationError("invalid_parameter", …) for fewer than 3 pairs or an unknown method.
HandEyeResult calibrate_hand_eye(const std::vector<HandEyePair>& pairs, bool eye_in_hand,
                                 const std::string& method = "park",
                                 const std::string& check_method = "tsai", double agree_deg = 0.5,
                                 double agree_mm = 2.0);

}  // namespace cranio::registration
