#pragma once
/// The PostgreSQL historian sink (docs/interface.md, "PostgreSQL"): `toolposed --postgres
/// CONNINFO [--postgres-rate-hz N] [--postgres-spool DIR]
/// [--postgres-spool-max BYTES] [--postgres-retention-days D]`. The rows and the schema are
/// historian.hpp's.

#include <cstdint>
#include <memory>
#include <string>

#include "toolpose/service/sink.hpp"

namespace CLI {
class App;
}  // namespace CLI

namespace toolpose::service {

struct PostgresArgs {
  std::string conninfo;  ///< --postgres; empty: no historian
  double rate_hz = 100;  ///< poses written per second at most; 0: every pose
  std::string spool;     ///< --postgres-spool DIR; empty: none
  std::uint64_t spool_max = std::uint64_t{1} << 30;  ///< --postgres-spool-max, bytes
  int retention_days = 0;                            ///< --postgres-retention-days; 0: keep all
};
void add_postgres_options(CLI::App& app, PostgresArgs& args);
/// The sink the options ask for, null without --postgres. Throws SinkError (exit 2) for a
/// connection string that is not one or holds a password, and (exit 1) for a spool directory
/// that cannot be used. It connects on its own thread.
std::unique_ptr<Sink> make_postgres_sink(const PostgresArgs& args, SinkContext& context);

}  // namespace toolpose::service
