#pragma once
/// HTTP's own counters (docs/architecture.md, "Rooms and links": each room owns its counters):
/// connections refused, TLS handshakes that failed, requests refused for their token. The
/// server and its sessions count them; the API's /metrics renders them beside the responses.

#include <atomic>
#include <cstdint>
#include <string_view>

namespace toolpose::service {

struct HttpCounters {
  std::atomic<std::uint64_t> connections_refused{0};     ///< beyond --max-connections
  std::atomic<std::uint64_t> tls_handshake_failures{0};  ///< HTTPS: handshakes that failed
  /// Requests refused for their token (docs/interface.md, "Tokens"), by reason.
  std::atomic<std::uint64_t> auth_missing{0};          ///< no token where one is needed
  std::atomic<std::uint64_t> auth_unknown{0};          ///< a token that is not in the file
  std::atomic<std::uint64_t> auth_read_only_token{0};  ///< a read token on a write
  std::atomic<std::uint64_t> auth_no_tokens{0};        ///< a write without --api-tokens

  /// One more request refused for `reason`: "missing", "unknown", "read_only_token" or
  /// "no_tokens".
  void count_auth_failure(std::string_view reason) {
    auto& c = reason == "missing"     ? auth_missing
              : reason == "unknown"   ? auth_unknown
              : reason == "no_tokens" ? auth_no_tokens
                                      : auth_read_only_token;
    c.fetch_add(1, std::memory_order_relaxed);
  }
};

}  // namespace toolpose::service
