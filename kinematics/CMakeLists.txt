# toolpose::kinematics — rotations, transforms, joints, trees, DH, IK. Depends on Eigen only:
# no IO, no JSON, no logging.
add_library(toolpose_kinematics
  src/angles.cpp
  src/axis_angle.cpp
  src/dh.cpp
  src/euler.cpp
  src/joint.cpp
  src/mill_turn_ik.cpp
  src/quaternion.cpp
  src/rotation.cpp
  src/rotation2d.cpp
  src/transform.cpp
  src/tree.cpp
)
add_library(toolpose::kinematics ALIAS toolpose_kinematics)
target_include_directories(toolpose_kinematics PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(toolpose_kinematics PUBLIC Eigen3::Eigen)
toolpose_set_warnings(toolpose_kinematics)
