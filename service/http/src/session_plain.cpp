// The plain-TCP session (server_impl.hpp, start_plain_session): its own translation unit, beside
// session_tls.cpp.
#include "http_session.hpp"

namespace toolpose::service {

std::shared_ptr<Connection> start_plain_session(tcp::socket socket,
                                                std::shared_ptr<HttpServer::Impl> server,
                                                SlotPtr slot) {
  auto session =
      std::make_shared<Session<PlainStream>>(std::move(socket), std::move(server), std::move(slot));
  session->start();
  return session;
}

}  // namespace toolpose::service
