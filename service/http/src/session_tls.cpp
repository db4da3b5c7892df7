// The TLS session (server_impl.hpp, start_tls_session): its own translation unit, beside
// session_plain.cpp.
#include "http_session.hpp"

namespace toolpose::service {

std::shared_ptr<Connection> start_tls_session(tcp::socket socket,
                                              std::shared_ptr<HttpServer::Impl> server,
                                              SlotPtr slot,
                                              std::shared_ptr<net::ssl::context> context,
                                              bool over_cap) {
  auto session = std::make_shared<Session<TlsStream>>(
      std::move(socket), std::move(server), std::move(slot), std::move(context), over_cap);
  session->start();
  return session;
}

}  // namespace toolpose::service
