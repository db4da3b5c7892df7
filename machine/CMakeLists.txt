# toolpose::machine — the machine model: machine files, the embedded default, poses.
toolpose_library(machine
  src/axis_decoder.cpp
  src/drive_monitor.cpp
  src/joint_rates.cpp
  src/json_reader.cpp
  src/machine.cpp
  src/machine_file.cpp
  src/machine_file_can.cpp
  src/machine_file_channels.cpp
  src/machine_file_tools.cpp
  src/mtconnect.cpp
  src/names.cpp
  src/pose.cpp
  src/pose_assembler.cpp
  src/pose_pipeline.cpp
  src/pose_json.cpp
  src/rate.cpp
  src/tools.cpp
  src/units.cpp
  src/urdf.cpp
)
target_link_libraries(toolpose_machine PUBLIC toolpose::kinematics toolpose::can nlohmann_json::nlohmann_json
                      PRIVATE PkgConfig::URDFDOM fmt::fmt)
toolpose_embed_text(toolpose_machine default_machine_json
                    ${PROJECT_SOURCE_DIR}/examples/machines/mill-turn-xyc.json)
