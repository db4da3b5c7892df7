// toolposed — the live service. main() only reads the options and runs the service.
#include "toolpose/service/app.hpp"

int main(int argc, char** argv) {
  toolpose::service::ServiceOptions options;
  if (auto code = toolpose::service::parse_options(argc, argv, options)) return *code;
  return toolpose::service::run_service(options);
}
