#pragma once
/// Wiring the service together: machine, telemetry, data path, API, HTTP server, signals.

#include "toolpose/service/options.hpp"

namespace toolpose::service {

/// Runs toolposed until SIGINT/SIGTERM; returns the exit code.
int run_service(const ServiceOptions& options);

}  // namespace toolpose::service
