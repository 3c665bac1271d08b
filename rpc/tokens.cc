// Tokens, roles and secret files; see tokens.h.
#include "rpc/tokens.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <map>

#include "absl/strings/ascii.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_split.h"

namespace scoe::rpc {
namespace {

std::optional<TokenRole> ParseRole(absl::string_view s) {
  if (s == "admin") return TokenRole::kAdmin;
  if (s == "worker") return TokenRole::kWorker;
  if (s == "viewer") return TokenRole::kViewer;
  return std::nullopt;
}

// The first character a token may not hold, or npos.
size_t BadTokenChar(absl::string_view t) {
  for (size_t i = 0; i < t.size(); ++i) {
    const unsigned char c = static_cast<unsigned char>(t[i]);
    if (c < 0x21 || c > 0x7e) return i;
  }
  return absl::string_view::npos;
}

}  // namespace

const char* TokenRoleName(TokenRole r) {
  switch (r) {
    case TokenRole::kAdmin:
      return "admin";
    case TokenRole::kWorker:
      return "worker";
    case TokenRole::kViewer:
      return "viewer";
  }
  return "?";
}

const char* AllowedTokenRoles() { return "admin, worker, viewer"; }

bool SameSecret(absl::string_view a, absl::string_view b) {
  unsigned char diff = a.size() != b.size();
  const size_t n = a.size() > b.size() ? a.size() : b.size();
  for (size_t i = 0; i < n; ++i) {
    const unsigned char x = i < a.size() ? a[i] : 0;
    const unsigned char y = i < b.size() ? b[i] : 0;
    diff |= x ^ y;
  }
  return diff == 0;
}

absl::StatusOr<std::string> ReadSecretFile(const std::string& path) {
  // One descriptor for the check and the read: the file checked is the file
  // read.
  const int fd = open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) {
    return absl::NotFoundError(absl::StrCat("cannot open secret file ", path,
                                            ": ", std::strerror(errno)));
  }
  struct stat st;
  if (fstat(fd, &st) != 0) {
    const int e = errno;
    close(fd);
    return absl::InternalError(
        absl::StrCat("cannot stat ", path, ": ", std::strerror(e)));
  }
  const uid_t me = geteuid();
  std::string problem;
  if (!S_ISREG(st.st_mode)) {
    problem = absl::StrCat("secret file ", path, " is not a regular file");
  } else if ((st.st_mode & 077) != 0) {
    problem = absl::StrFormat(
        "secret file %s has mode %04o, open to %s; it must be readable by "
        "its owner only: mode 0600 or 0400 (chmod 600 %s), owned by uid %d "
        "(the user this process runs as)",
        path, st.st_mode & 07777,
        (st.st_mode & 070) != 0 && (st.st_mode & 07) != 0 ? "group and others"
        : (st.st_mode & 070) != 0                         ? "its group"
                                                          : "others",
        path, me);
  } else if (st.st_uid != me && me != 0) {
    problem = absl::StrFormat(
        "secret file %s is owned by uid %d, not by uid %d (the user this "
        "process runs as); it must be the process's own file, mode 0600 or "
        "0400",
        path, st.st_uid, me);
  }
  if (!problem.empty()) {
    close(fd);
    return absl::PermissionDeniedError(problem);
  }
  std::string out;
  char buf[4096];
  for (;;) {
    const ssize_t n = read(fd, buf, sizeof(buf));
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) {
      const int e = errno;
      close(fd);
      return absl::InternalError(
          absl::StrCat("cannot read ", path, ": ", std::strerror(e)));
    }
    if (n == 0) break;
    out.append(buf, n);
    if (out.size() > (1 << 20)) {
      close(fd);
      return absl::InvalidArgumentError(absl::StrCat(
          "secret file ", path, " is larger than 1 MiB: not a token file"));
    }
  }
  close(fd);
  return out;
}

absl::StatusOr<std::string> CleanToken(absl::string_view text,
                                       const std::string& where) {
  const absl::string_view t = absl::StripAsciiWhitespace(text);
  if (t.empty()) {
    return absl::InvalidArgumentError(
        absl::StrCat(where, " holds no token (it is empty)"));
  }
  if (const size_t bad = BadTokenChar(t); bad != absl::string_view::npos) {
    return absl::InvalidArgumentError(absl::StrFormat(
        "%s: the token has byte 0x%02x at position %d; a token is printable "
        "ASCII without spaces (0x21..0x7e)",
        where, static_cast<unsigned char>(t[bad]), bad + 1));
  }
  return std::string(t);
}

TokenTable TokenTable::SingleAdmin(std::string token) {
  TokenTable t;
  t.entries_.emplace_back(std::move(token), TokenRole::kAdmin);
  return t;
}

absl::StatusOr<TokenTable> TokenTable::Parse(absl::string_view text,
                                             const std::string& where) {
  TokenTable table;
  std::map<std::string, int> seen;  // token -> line
  int line_no = 0;
  for (absl::string_view line : absl::StrSplit(text, '\n')) {
    ++line_no;
    line = absl::StripAsciiWhitespace(line);
    if (line.empty() || line[0] == '#') continue;
    const std::string at = absl::StrCat(where, ":", line_no);
    std::vector<absl::string_view> f =
        absl::StrSplit(line, absl::ByAnyChar(" \t"), absl::SkipEmpty());
    if (f.size() != 2) {
      return absl::InvalidArgumentError(
          absl::StrCat(at, ": expected `ROLE TOKEN` (two fields; ROLE one of ",
                       AllowedTokenRoles(), "), got ", f.size(), " field",
                       f.size() == 1 ? "" : "s"));
    }
    const std::optional<TokenRole> role = ParseRole(f[0]);
    if (!role) {
      return absl::InvalidArgumentError(
          absl::StrCat(at, ": unknown role '", f[0],
                       "' (allowed roles: ", AllowedTokenRoles(), ")"));
    }
    auto token = CleanToken(f[1], at);
    if (!token.ok()) return token.status();
    auto [it, fresh] = seen.emplace(*token, line_no);
    if (!fresh) {
      return absl::InvalidArgumentError(
          absl::StrCat(at, ": the token of line ", it->second,
                       " again (each token has one role; give each role its "
                       "own token)"));
    }
    table.entries_.emplace_back(*std::move(token), *role);
  }
  if (table.entries_.empty()) {
    return absl::InvalidArgumentError(absl::StrCat(
        where, " has no token: write one `ROLE TOKEN` per line, ROLE one of ",
        AllowedTokenRoles()));
  }
  return table;
}

absl::StatusOr<TokenTable> TokenTable::Load(const std::string& path) {
  auto text = ReadSecretFile(path);
  if (!text.ok()) return text.status();
  return Parse(*text, path);
}

std::optional<TokenRole> TokenTable::Find(absl::string_view token) const {
  std::optional<TokenRole> found;
  for (const auto& [t, role] : entries_) {
    // No early exit: every entry is compared.
    if (SameSecret(t, token)) found = role;
  }
  return found;
}

absl::StatusOr<std::string> LoadClientToken(const std::string& token,
                                            const std::string& token_file) {
  if (!token_file.empty()) {
    auto text = ReadSecretFile(token_file);
    if (!text.ok()) return text.status();
    return CleanToken(*text, "token file " + token_file);
  }
  if (!token.empty()) return CleanToken(token, "the token");
  if (const char* env = std::getenv("SCOE_TOKEN");
      env != nullptr && env[0] != '\0') {
    return CleanToken(env, "$SCOE_TOKEN");
  }
  return std::string();
}

}  // namespace scoe::rpc
