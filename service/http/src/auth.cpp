#include "toolpose/service/auth.hpp"

#include <sys/stat.h>

#include <algorithm>
#include <cstdio>

#include <openssl/crypto.h>
#include <openssl/sha.h>

#include "toolpose/machine/json_reader.hpp"

namespace toolpose::service {
namespace {

std::array<unsigned char, 32> digest(std::string_view s) {
  std::array<unsigned char, 32> d{};
  SHA256(reinterpret_cast<const unsigned char*>(s.data()), s.size(), d.data());
  return d;
}

bool blank(char c) {
  return c == ' ' || c == '\t' || c == '\r';
}

}  // namespace

std::vector<ApiToken> parse_token_file(std::string_view text, const std::string& file) {
  std::vector<ApiToken> out;
  std::vector<std::size_t> line_of;
  std::size_t line_no = 0, pos = 0;
  auto fail = [&](const std::string& why) {
    throw TokenFileError(file + ":" + std::to_string(line_no) + ": " + why);
  };
  while (pos < text.size()) {
    const std::size_t eol = std::min(text.find('\n', pos), text.size());
    std::string_view line = text.substr(pos, eol - pos);
    pos = eol + 1;
    ++line_no;
    std::vector<std::string_view> words;
    for (std::size_t i = 0; i < line.size();) {
      if (blank(line[i])) {
        ++i;
        continue;
      }
      if (line[i] == '#' && words.empty()) break;  // a comment line
      const std::size_t start = i;
      while (i < line.size() && !blank(line[i])) ++i;
      words.push_back(line.substr(start, i - start));
    }
    if (words.empty()) continue;
    if (words.size() != 3)
      fail("expected NAME ROLE TOKEN (3 words), got " + std::to_string(words.size()));
    ApiToken t;
    t.name = std::string(words[0]);
    if (words[1] == "read") {
      t.role = Role::read;
    } else if (words[1] == "write") {
      t.role = Role::write;
    } else {
      fail("unknown role '" + std::string(words[1]) + "' (expected read or write)");
    }
    t.token = std::string(words[2]);
    if (t.token.size() < 16) {
      // The token itself is never printed, not even here.
      fail("the token of '" + t.name + "' is " + std::to_string(t.token.size()) +
           " characters long: give at least 16 (openssl rand -hex 32 makes one)");
    }
    for (std::size_t k = 0; k < out.size(); ++k) {
      if (out[k].name == t.name)
        fail("the name '" + t.name + "' is given twice (first on line " +
             std::to_string(line_of[k]) + ")");
      if (out[k].token == t.token)
        fail("the token of '" + t.name + "' is the token of '" + out[k].name + "' (line " +
             std::to_string(line_of[k]) + "): each name needs its own");
    }
    out.push_back(std::move(t));
    line_of.push_back(line_no);
  }
  return out;
}

std::vector<ApiToken> load_token_file(const std::string& path) {
  struct stat st {};
  if (stat(path.c_str(), &st) != 0)
    throw TokenFileError(path + ": cannot open token file: no such file");
  if ((st.st_mode & 077) != 0) {
    char mode[8];
    std::snprintf(mode, sizeof mode, "%04o", static_cast<unsigned>(st.st_mode & 07777));
    throw TokenFileError(path + ": mode " + mode + " lets " +
                         ((st.st_mode & 007) ? "others" : "the group") +
                         " read or write it: chmod 600 " + path);
  }
  std::string text;
  try {
    text = machine::read_text_file(path, "token file");
  } catch (const machine::InputFileError& e) {
    throw TokenFileError(e.what());
  }
  std::vector<ApiToken> tokens = parse_token_file(text, path);
  if (tokens.empty()) throw TokenFileError(path + ": no token in the file");
  return tokens;
}

Authorizer::Authorizer(std::vector<ApiToken> tokens, bool read_needs_token)
    : read_needs_token_(read_needs_token) {
  for (ApiToken& t : tokens) {
    const auto d = digest(t.token);
    tokens_.push_back({std::move(t), d});
  }
}

const ApiToken* Authorizer::find(std::string_view presented) const {
  const auto d = digest(presented);
  const ApiToken* found = nullptr;
  for (const Entry& e : tokens_) {  // all of them, whatever matched before
    if (CRYPTO_memcmp(e.digest.data(), d.data(), d.size()) == 0) found = &e.token;
  }
  return found;
}

Authorizer::Decision Authorizer::decide(bool write, bool open,
                                        std::optional<std::string_view> presented) const {
  Decision d;
  if (write && tokens_.empty()) {
    d.verdict = Verdict::read_only;
    return d;
  }
  const bool needed = write || (read_needs_token_ && !open);
  if (!needed) return d;
  if (!presented) {
    d.verdict = Verdict::missing;
    return d;
  }
  d.token = find(*presented);
  if (!d.token) {
    d.verdict = Verdict::unknown;
  } else if (write && d.token->role != Role::write) {
    d.verdict = Verdict::forbidden;
  }
  return d;
}

std::optional<std::string_view> bearer_token(std::string_view h) {
  while (!h.empty() && blank(h.front())) h.remove_prefix(1);
  if (h.size() < 7) return std::nullopt;
  std::string scheme(h.substr(0, 6));
  std::transform(scheme.begin(), scheme.end(), scheme.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  if (scheme != "bearer" || !blank(h[6])) return std::nullopt;
  h.remove_prefix(7);
  while (!h.empty() && blank(h.front())) h.remove_prefix(1);
  while (!h.empty() && blank(h.back())) h.remove_suffix(1);
  if (h.empty()) return std::nullopt;
  return h;
}

}  // namespace toolpose::service
