# toolpose::can — CAN frames, the candump text formats, DBC import and signal decoding, EDS/DCF
# import and the CANopen protocol frames: pure code
# (parsers and decoders take text and bytes, give values), no Boost, no sockets. Depends on no
# other project library. The frame sources are in io/, a library of their own.
toolpose_library(can
  src/bus_state.cpp
  src/candump.cpp
  src/candump_format.cpp
  src/canopen.cpp
  src/candump_file.cpp
  src/dbc.cpp
  src/dbc_message.cpp
  src/dbc_parser.cpp
  src/decode.cpp
  src/eds.cpp
  src/frame.cpp
  src/line_reader.cpp
  src/time_format.cpp
)
target_link_libraries(toolpose_can PRIVATE ZLIB::ZLIB)
toolpose_embed_text(toolpose_can default_dbc ${PROJECT_SOURCE_DIR}/examples/mill-turn.dbc)

add_subdirectory(io)
