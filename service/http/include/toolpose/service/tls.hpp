#pragma once
/// HTTPS for toolposed's port (docs/interface.md, "HTTPS"): a server context on OpenSSL with TLS
/// 1.2 and 1.3 only, Mozilla's "intermediate" ciphers, session resumption and, with a client CA,
/// mutual TLS. The pair is loaded at start and again on SIGHUP; a reload that fails keeps the
/// pair in use.

#include <memory>
#include <stdexcept>
#include <string>

namespace boost::asio::ssl {
class context;
}

namespace toolpose::service {

struct TlsFiles {
  std::string cert;       ///< PEM: the server certificate, then its intermediates
  std::string key;        ///< PEM: its private key
  std::string client_ca;  ///< PEM: the CA client certificates must be signed by; empty: none asked
};

/// A file that does not load, a key that does not match its certificate: what() names the file
/// and OpenSSL's reason.
class TlsError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Builds a server context from the files; throws TlsError.
std::shared_ptr<boost::asio::ssl::context> make_server_context(const TlsFiles& files);

/// One line about the loaded certificate for the log: subject, expiry, and a warning when it has
/// expired or is not valid yet.
std::string describe_certificate(const boost::asio::ssl::context& context);

/// The context new connections get. reload() and current() are called on the I/O thread only;
/// a connection keeps the context it started with.
class TlsContexts {
 public:
  explicit TlsContexts(TlsFiles files);  // throws TlsError
  std::shared_ptr<boost::asio::ssl::context> current() const { return current_; }
  const TlsFiles& files() const { return files_; }
  /// Loads the files again. On success the new pair serves new connections and the result says
  /// so; on failure the old pair stays and the result names why (and `ok` is false).
  struct Reload {
    bool ok;
    std::string message;
  };
  Reload reload();

 private:
  TlsFiles files_;
  std::shared_ptr<boost::asio::ssl::context> current_;
};

}  // namespace toolpose::service
