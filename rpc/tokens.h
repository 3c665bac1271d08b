// Bearer tokens and their roles (docs/distributed.md, "Security"): reading a
// secret file that only its owner may read, the server's tokens file (one
// `ROLE TOKEN` per line), the lookup of a presented token in constant time,
// and how a client finds its token (file or environment, never a command
// line). Stateless functions and an immutable table, safe from any thread.
#ifndef SCOE_RPC_TOKENS_H_
#define SCOE_RPC_TOKENS_H_

#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"

namespace scoe::rpc {

// What a token may do. kAdmin: everything; kWorker: the WorkerService
// (register, lease, extend, complete, fetch models); kViewer: the JobService's
// reads (get, list, watch, results, sweeps) and the Lab.
enum class TokenRole { kAdmin, kWorker, kViewer };

// "admin", "worker", "viewer".
const char* TokenRoleName(TokenRole r);
// The roles as a tokens file spells them: "admin, worker, viewer".
const char* AllowedTokenRoles();

// Compares two secrets in time that depends on their lengths only (no early
// exit at the first differing byte).
bool SameSecret(absl::string_view a, absl::string_view b);

// The contents of a secret file (a token or a tokens file). Refused, with the
// mode or owner it has and what is needed, unless it is a regular file
// (symlinks followed) that neither group nor others may read or write (mode
// 0600 or 0400) and that is owned by the process's effective user; root may
// read a file of any owner (it could anyway), never one open to others.
absl::StatusOr<std::string> ReadSecretFile(const std::string& path);

// A token as a file holds it: surrounding whitespace dropped; refused when
// empty or when it has a character outside printable ASCII without spaces
// (0x21..0x7e, what an HTTP/2 header value and a tokens file line can carry).
// `where` names the source in the error.
absl::StatusOr<std::string> CleanToken(absl::string_view text,
                                       const std::string& where);

// The server's tokens and their roles. Empty: the server is open (every call
// allowed, as without --token-file). Immutable after construction.
class TokenTable {
 public:
  TokenTable() = default;  // open

  // One token with every right (scoe-server --token-file).
  static TokenTable SingleAdmin(std::string token);
  // Parses a tokens file: one `ROLE TOKEN` per line, ROLE one of
  // AllowedTokenRoles(); blank lines and lines starting with '#' are
  // skipped. Refused with the line number: an unknown role, a line without
  // exactly two fields, a token given twice (even under the same role), a
  // file with no token. `where` names the file in errors.
  static absl::StatusOr<TokenTable> Parse(absl::string_view text,
                                          const std::string& where);
  // ReadSecretFile + Parse.
  static absl::StatusOr<TokenTable> Load(const std::string& path);

  bool open() const { return entries_.empty(); }
  size_t size() const { return entries_.size(); }
  // The role of `token`, or nullopt. Compares against every entry without
  // stopping at a match, so the time says nothing of which (or whether) one
  // matched.
  std::optional<TokenRole> Find(absl::string_view token) const;

 private:
  std::vector<std::pair<std::string, TokenRole>> entries_;
};

// How a client (scoe, scoe-worker) finds its token, first match wins:
// `token_file` (--token-file, or $SCOE_TOKEN_FILE where the binary maps it),
// read with ReadSecretFile; `token` (set by code, e.g. tests); the
// environment variable SCOE_TOKEN. None: empty (no token sent).
absl::StatusOr<std::string> LoadClientToken(const std::string& token,
                                            const std::string& token_file);

}  // namespace scoe::rpc

#endif  // SCOE_RPC_TOKENS_H_
