// toolposed — the live service. main() only reads the options and runs the service.
#include <string>

#include "toolpose/service/app.hpp"
#include "toolpose/version.hpp"

int main(int argc, char** argv) {
  toolpose::service::ServiceOptions options;
  options.version = std::string("toolposed ") + toolpose::kVersion;
  if (*toolpose::kRevision) options.version += std::string(" (git ") + toolpose::kRevision + ")";
  if (auto code = toolpose::service::parse_options(argc, argv, options)) return *code;
  return toolpose::service::run_service(options);
}
