# toolpose::can_io — where CAN frames come from and go to: the SocketCAN source and writer (on
# Asio; <linux/can.h> appears only here), the paced replay of candump files, the clock they use.
toolpose_library(can_io
  src/replay_source.cpp
  src/socketcan.cpp
  src/socketcan_source.cpp
  src/source.cpp
)
target_link_libraries(toolpose_can_io PUBLIC toolpose::can Boost::headers PRIVATE Threads::Threads)
