#include "toolpose/service/tls.hpp"

#include <sys/stat.h>

#include <cerrno>
#include <cstring>

#include <openssl/err.h>
#include <openssl/ssl.h>
#include <openssl/x509.h>
#include <boost/asio/ssl/context.hpp>

namespace toolpose::service {

namespace ssl = boost::asio::ssl;

namespace {

// Mozilla's "intermediate" server profile (version 5.7): TLS 1.2 ciphers with forward secrecy and
// AEAD only; TLS 1.3 keeps OpenSSL's suites, which are the profile's.
constexpr const char* kCiphers12 =
    "ECDHE-ECDSA-AES128-GCM-SHA256:ECDHE-RSA-AES128-GCM-SHA256:"
    "ECDHE-ECDSA-AES256-GCM-SHA384:ECDHE-RSA-AES256-GCM-SHA384:"
    "ECDHE-ECDSA-CHACHA20-POLY1305:ECDHE-RSA-CHACHA20-POLY1305:"
    "DHE-RSA-AES128-GCM-SHA256:DHE-RSA-AES256-GCM-SHA384:DHE-RSA-CHACHA20-POLY1305";
constexpr const char* kGroups = "X25519:prime256v1:secp384r1";

// OpenSSL's queued reasons, oldest first, then cleared.
std::string openssl_reason() {
  std::string out;
  while (const unsigned long e = ERR_get_error()) {
    char text[256];
    ERR_error_string_n(e, text, sizeof text);
    if (!out.empty()) out += "; ";
    out += text;
  }
  return out.empty() ? "unknown OpenSSL error" : out;
}

// A file that is not there or not readable, said the way the shell would, before OpenSSL's
// less direct "system library" reason.
void require_readable(const std::string& what, const std::string& path) {
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0) {
    throw TlsError(what + " " + path + ": " + std::strerror(errno));
  }
  if (!S_ISREG(st.st_mode)) throw TlsError(what + " " + path + ": not a regular file");
}

// A pass phrase is never asked for (there is no one at the terminal of a service).
int no_pass_phrase(char*, int, int, void*) {
  return 0;
}

}  // namespace

std::shared_ptr<ssl::context> make_server_context(const TlsFiles& files) {
  require_readable("--tls-cert", files.cert);
  require_readable("--tls-key", files.key);
  if (!files.client_ca.empty()) require_readable("--tls-client-ca", files.client_ca);
  ERR_clear_error();
  auto context = std::make_shared<ssl::context>(ssl::context::tls_server);
  SSL_CTX* ctx = context->native_handle();
  auto fail = [](const std::string& what) { throw TlsError(what + ": " + openssl_reason()); };
  if (SSL_CTX_set_min_proto_version(ctx, TLS1_2_VERSION) != 1) fail("TLS versions");
  // The client's cipher order (the profile's choice: clients know whether they have AES in
  // hardware); no compression (CRIME), no renegotiation.
  SSL_CTX_set_options(ctx, SSL_OP_NO_COMPRESSION | SSL_OP_NO_RENEGOTIATION);
  if (SSL_CTX_set_cipher_list(ctx, kCiphers12) != 1) fail("ciphers");
  if (SSL_CTX_set1_groups_list(ctx, kGroups) != 1) fail("groups");
  SSL_CTX_set_dh_auto(ctx, 1);  // the DHE suites with OpenSSL's built-in ffdhe groups
  // Resumption: the server's session cache (kept small) and tickets; the id context is what
  // lets a session resume when client certificates are asked for.
  SSL_CTX_set_session_cache_mode(ctx, SSL_SESS_CACHE_SERVER);
  SSL_CTX_sess_set_cache_size(ctx, 1024);
  static constexpr unsigned char kSessionContext[] = "toolposed";
  SSL_CTX_set_session_id_context(ctx, kSessionContext, sizeof kSessionContext - 1);
  SSL_CTX_set_default_passwd_cb(ctx, no_pass_phrase);

  if (SSL_CTX_use_certificate_chain_file(ctx, files.cert.c_str()) != 1) {
    fail("--tls-cert " + files.cert + ": not a PEM certificate chain");
  }
  const std::string mismatch =
      "--tls-key " + files.key + " does not belong to the certificate in " + files.cert;
  if (SSL_CTX_use_PrivateKey_file(ctx, files.key.c_str(), SSL_FILETYPE_PEM) != 1) {
    // OpenSSL compares the key with the certificate as it loads it.
    if (ERR_GET_REASON(ERR_peek_last_error()) == X509_R_KEY_VALUES_MISMATCH) fail(mismatch);
    fail("--tls-key " + files.key + ": not an unencrypted PEM private key");
  }
  if (SSL_CTX_check_private_key(ctx) != 1) fail(mismatch);
  if (!files.client_ca.empty()) {
    if (SSL_CTX_load_verify_locations(ctx, files.client_ca.c_str(), nullptr) != 1) {
      fail("--tls-client-ca " + files.client_ca + ": not a PEM certificate");
    }
    // The CA names sent to clients, so that one with several certificates picks the right one.
    STACK_OF(X509_NAME)* names = SSL_load_client_CA_file(files.client_ca.c_str());
    if (names == nullptr) fail("--tls-client-ca " + files.client_ca + ": no certificate in it");
    SSL_CTX_set_client_CA_list(ctx, names);
    SSL_CTX_set_verify(ctx, SSL_VERIFY_PEER | SSL_VERIFY_FAIL_IF_NO_PEER_CERT, nullptr);
  }
  return context;
}

std::string describe_certificate(const ssl::context& context) {
  X509* cert = SSL_CTX_get0_certificate(const_cast<ssl::context&>(context).native_handle());
  if (cert == nullptr) return "no certificate";
  char subject[512];
  X509_NAME_oneline(X509_get_subject_name(cert), subject, sizeof subject);
  std::string out = subject;
  BIO* bio = BIO_new(BIO_s_mem());
  ASN1_TIME_print(bio, X509_get0_notAfter(cert));
  char* text = nullptr;
  const long n = BIO_get_mem_data(bio, &text);
  out += ", valid until " + std::string(text, static_cast<std::size_t>(n));
  BIO_free(bio);
  if (X509_cmp_current_time(X509_get0_notAfter(cert)) < 0)
    out += " (EXPIRED: clients will refuse it)";
  if (X509_cmp_current_time(X509_get0_notBefore(cert)) > 0) out += " (NOT VALID YET)";
  return out;
}

TlsContexts::TlsContexts(TlsFiles files)
    : files_(std::move(files)), current_(make_server_context(files_)) {}

TlsContexts::Reload TlsContexts::reload() {
  try {
    current_ = make_server_context(files_);
    return {true, "TLS: reloaded " + files_.cert + ": " + describe_certificate(*current_)};
  } catch (const TlsError& e) {
    return {false, std::string("TLS: reload failed, keeping the certificate in use: ") + e.what()};
  }
}

}  // namespace toolpose::service
