#pragma once
/// Tokens and roles (docs/interface.md, "Tokens"): the token file, the constant-time match of a
/// request's bearer token, and the decision — allowed, 401 or 403 — for a request.

#include <array>
#include <cstdint>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

namespace toolpose::service {

enum class Role { read, write };

struct ApiToken {
  std::string name;  ///< what the log says instead of the token
  Role role = Role::read;
  std::string token;
};

/// A token file that cannot be used: `FILE:LINE: reason`, or `FILE: reason`.
class TokenFileError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Parses `NAME ROLE TOKEN` lines (ROLE `read` or `write`; blank lines and `#` comments skipped).
/// Refuses a malformed line, an unknown role, a name or a token given twice, and a token shorter
/// than 16 characters. Pure: `file` names the text in messages.
std::vector<ApiToken> parse_token_file(std::string_view text, const std::string& file);

/// Reads and parses a token file; refuses one whose mode lets the group or others read or write
/// it (`mode 0644 lets others read it: chmod 600 FILE`).
std::vector<ApiToken> load_token_file(const std::string& path);

/// Who a request is, from its token.
class Authorizer {
 public:
  Authorizer() = default;
  /// `tokens` empty: no token file (every write is forbidden).
  Authorizer(std::vector<ApiToken> tokens, bool read_needs_token);

  bool has_tokens() const { return !tokens_.empty(); }
  bool read_needs_token() const { return read_needs_token_; }

  /// The token that equals `presented`, or nullptr. Every token is compared, each in constant
  /// time (their SHA-256 digests, so lengths leak nothing either).
  const ApiToken* find(std::string_view presented) const;

  enum class Verdict { allowed, missing, unknown, forbidden, read_only };
  struct Decision {
    Verdict verdict = Verdict::allowed;
    const ApiToken* token = nullptr;  ///< the token that was presented, when known
  };
  /// `write`: the request changes something; `open`: it is served without a token even with
  /// --read-needs-token (/healthz). `presented`: the bearer token, if any.
  Decision decide(bool write, bool open, std::optional<std::string_view> presented) const;

 private:
  struct Entry {
    ApiToken token;
    std::array<unsigned char, 32> digest;
  };
  std::vector<Entry> tokens_;
  bool read_needs_token_ = false;
};

/// The bearer token of an `Authorization` header value (`Bearer TOKEN`, the scheme in any case),
/// or nullopt.
std::optional<std::string_view> bearer_token(std::string_view authorization);

}  // namespace toolpose::service
