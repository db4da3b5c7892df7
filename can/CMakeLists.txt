# toolpose::can — CAN frames, candump text formats, DBC import and signal decoding, frame sources.
# Depends on no other project library. <linux/can.h> appears only in the SocketCAN source.
toolpose_library(can
  src/candump.cpp
  src/candump_file.cpp
  src/dbc.cpp
  src/decode.cpp
  src/frame.cpp
  src/line_reader.cpp
  src/replay_source.cpp
  src/socketcan.cpp
  src/socketcan_source.cpp
  src/source.cpp
  src/time_format.cpp
)
target_link_libraries(toolpose_can PUBLIC Boost::headers PRIVATE ZLIB::ZLIB Threads::Threads)
toolpose_embed_text(toolpose_can default_dbc ${PROJECT_SOURCE_DIR}/examples/mill-turn.dbc)
