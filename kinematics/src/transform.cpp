#include "toolpose/kinematics/transform.hpp"

namespace toolpose::kinematics {

Eigen::Matrix4d Transform::matrix() const {
  Eigen::Matrix4d M = Eigen::Matrix4d::Identity();
  M.topLeftCorner<3, 3>() = R;
  M.topRightCorner<3, 1>() = p;
  return M;
}

bool Transform::is_approx(const Transform& other, double tolerance) const {
  return (R - other.R).cwiseAbs().maxCoeff() <= tolerance &&
         (p - other.p).cwiseAbs().maxCoeff() <= tolerance;
}

}  // namespace toolpose::kinematics
