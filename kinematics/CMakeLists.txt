# toolpose::kinematics — rotations, transforms, joints, trees, DH, IK. Depends on Eigen only:
# no IO, no JSON, no logging.
toolpose_library(kinematics
  src/angles.cpp
  src/axis_angle.cpp
  src/dh.cpp
  src/euler.cpp
  src/factor.cpp
  src/joint.cpp
  src/mill_turn_ik.cpp
  src/quaternion.cpp
  src/rotation.cpp
  src/rotation2d.cpp
  src/transform.cpp
  src/tree.cpp
)
target_link_libraries(toolpose_kinematics PUBLIC Eigen3::Eigen)
