# The PostgreSQL sink (docs/guides/postgresql.md): the historian's writer on a thread of its
# own, with reconnects and a spool.
toolpose_sink(postgres
  SOURCES src/postgres_sink.cpp
  LIBS toolpose::historian PkgConfig::LIBPQ)
