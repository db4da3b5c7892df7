# toolpose::historian — the PostgreSQL historian's writer: the schema, the COPY batches, the
# spool's segments. A library of its own, linked by the PostgreSQL sink (historian/sink) and by
# `toolpose replay --postgres`; it knows no HTTP and no service.
toolpose_library(historian
  src/historian.cpp
  src/postgres_writer.cpp
  src/spool.cpp
)
target_link_libraries(toolpose_historian
  PUBLIC toolpose::machine
  PRIVATE PkgConfig::LIBPQ ZLIB::ZLIB)
