#include "server/lab/lab_server.h"

#include <civetweb.h>

#include <cstdio>
#include <random>
#include <string>
#include <utility>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/time/clock.h"
#include "server/lab/lab_assets.h"

namespace scoe::lab {
namespace {

constexpr char kCookie[] = "scoe_lab_session";
constexpr size_t kMaxSessions = 1024;
constexpr absl::Duration kSessionLife = absl::Hours(12);
constexpr size_t kMaxBody = 4096;

HttpAnswer Asset(const std::string& name, int code = 200) {
  const LabAsset* a = FindLabAsset(name);
  if (a == nullptr) {
    HttpAnswer out;
    out.code = 404;
    out.content_type = "text/plain; charset=utf-8";
    out.body = "not found\n";
    return out;
  }
  HttpAnswer out;
  out.code = code;
  out.content_type = a->type;
  if (out.content_type.rfind("text/", 0) == 0 ||
      out.content_type == "application/javascript") {
    out.content_type += "; charset=utf-8";
  }
  out.body.assign(reinterpret_cast<const char*>(a->data), a->size);
  // The pages (lab.html, login.html) are always fetched again; scripts and
  // styles are the binary's own and may be kept for an hour.
  out.cacheable = name.find(".html") == std::string::npos;
  return out;
}

// "/", "/jobs", "/workers", "/sweeps", "/jobs/<id>" and "/jobs/<id>/atlas".
bool IsPage(const std::string& path) {
  if (path == "/" || path == "/jobs" || path == "/workers" ||
      path == "/sweeps") {
    return true;
  }
  if (path.rfind("/jobs/", 0) != 0 || path.size() <= 6) return false;
  const size_t slash = path.find('/', 6);
  return slash == std::string::npos ||
         (slash > 6 && path.compare(slash, std::string::npos, "/atlas") == 0);
}

const char* Reason(int code) {
  switch (code) {
    case 200:
      return "OK";
    case 303:
      return "See Other";
    case 400:
      return "Bad Request";
    case 401:
      return "Unauthorized";
    case 404:
      return "Not Found";
    case 405:
      return "Method Not Allowed";
    case 409:
      return "Conflict";
    default:
      return "Error";
  }
}

}  // namespace

LabServer::LabServer(Hub* hub, rpc::TokenTable tokens)
    : hub_(hub), tokens_(std::move(tokens)), views_(hub) {}

LabServer::~LabServer() {
  if (ctx_ != nullptr) mg_stop(ctx_);
}

absl::StatusOr<std::unique_ptr<LabServer>> LabServer::Start(
    Hub* hub, const std::string& listen, rpc::TokenTable tokens) {
  std::unique_ptr<LabServer> lab(new LabServer(hub, std::move(tokens)));
  mg_init_library(0);
  const char* options[] = {"listening_ports",
                           listen.c_str(),
                           "num_threads",
                           "4",
                           "enable_keep_alive",
                           "yes",
                           "request_timeout_ms",
                           "10000",
                           nullptr};
  mg_callbacks callbacks{};
  lab->ctx_ = mg_start(&callbacks, nullptr, options);
  if (lab->ctx_ == nullptr) {
    return absl::UnavailableError(
        absl::StrCat("cannot serve the Lab on ", listen));
  }
  mg_set_request_handler(lab->ctx_, "/", &LabServer::OnRequest, lab.get());
  mg_server_port ports[4];
  const int n = mg_get_server_ports(lab->ctx_, 4, ports);
  lab->port_ = n > 0 ? ports[0].port : 0;
  return lab;
}

int LabServer::OnRequest(mg_connection* conn, void* self) {
  const mg_request_info* info = mg_get_request_info(conn);
  Request req;
  req.method = info->request_method ? info->request_method : "";
  req.path = info->local_uri ? info->local_uri : "";
  req.query = info->query_string ? info->query_string : "";
  if (const char* h = mg_get_header(conn, "Authorization")) {
    req.authorization = h;
  }
  if (const char* h = mg_get_header(conn, "Cookie")) req.cookie = h;
  if (req.method == "POST") {
    char buf[kMaxBody];
    int got;
    while (req.body.size() < kMaxBody &&
           (got = mg_read(conn, buf, sizeof(buf))) > 0) {
      req.body.append(buf, got);
    }
  }
  const HttpAnswer a = static_cast<LabServer*>(self)->Handle(req);
  std::string head = absl::StrFormat(
      "HTTP/1.1 %d %s\r\nContent-Type: %s\r\nContent-Length: %d\r\n"
      "Content-Security-Policy: default-src 'self'; frame-ancestors 'none'; "
      "form-action 'self'\r\nX-Content-Type-Options: nosniff\r\n"
      "Referrer-Policy: no-referrer\r\nCache-Control: %s\r\n%s\r\n",
      a.code, Reason(a.code), a.content_type, a.body.size(),
      a.cacheable ? "private, max-age=3600" : "no-store", a.headers);
  // One write: a second small one would wait for the client's delayed ACK
  // (Nagle), about 40 ms on Linux.
  if (req.method != "HEAD") head += a.body;
  mg_write(conn, head.data(), head.size());
  return a.code;
}

std::string LabServer::NewSession() {
  std::random_device rd;  // the kernel's randomness, not a job's stream
  std::string id;
  for (int i = 0; i < 8; ++i) absl::StrAppendFormat(&id, "%08x", rd());
  absl::MutexLock lock(&mu_);
  const absl::Time now = absl::Now();
  for (auto it = sessions_.begin(); it != sessions_.end();) {
    it = now - it->second > kSessionLife ? sessions_.erase(it) : std::next(it);
  }
  while (sessions_.size() >= kMaxSessions) {
    auto oldest = sessions_.begin();
    for (auto it = sessions_.begin(); it != sessions_.end(); ++it) {
      if (it->second < oldest->second) oldest = it;
    }
    sessions_.erase(oldest);
  }
  sessions_[id] = now;
  return id;
}

bool LabServer::MayView(absl::string_view token) const {
  const std::optional<rpc::TokenRole> role = tokens_.Find(token);
  return role == rpc::TokenRole::kAdmin || role == rpc::TokenRole::kViewer;
}

bool LabServer::Authorized(const Request& req) {
  if (tokens_.open()) return true;
  const std::string bearer = "Bearer ";
  if (req.authorization.compare(0, bearer.size(), bearer) == 0 &&
      MayView(absl::string_view(req.authorization).substr(bearer.size()))) {
    return true;
  }
  char sid[128];
  if (req.cookie.empty() ||
      mg_get_cookie(req.cookie.c_str(), kCookie, sid, sizeof(sid)) <= 0) {
    return false;
  }
  absl::MutexLock lock(&mu_);
  auto it = sessions_.find(sid);
  if (it == sessions_.end()) return false;
  if (absl::Now() - it->second > kSessionLife) {
    sessions_.erase(it);
    return false;
  }
  return true;
}

HttpAnswer LabServer::Login(const Request& req) {
  HttpAnswer a;
  if (!tokens_.open()) {
    std::vector<char> tok(req.body.size() + 1);
    const int n = mg_get_var(req.body.data(), req.body.size(), "token",
                             tok.data(), tok.size());
    if (n < 0 || !MayView(absl::string_view(tok.data(), n))) {
      return Asset("login.html", 401);
    }
    a.headers = absl::StrCat("Set-Cookie: ", kCookie, "=", NewSession(),
                             "; Path=/; HttpOnly; SameSite=Strict\r\n");
  }
  a.code = 303;
  a.content_type = "text/plain; charset=utf-8";
  a.headers += "Location: /\r\n";
  return a;
}

HttpAnswer LabServer::Handle(const Request& req) {
  const bool api = req.path.rfind("/api/", 0) == 0;
  if (req.path == "/login") {
    if (req.method == "POST") return Login(req);
    if (req.method == "GET") return Asset("login.html");
  }
  if (!Authorized(req)) {
    if (api) {
      HttpAnswer a =
          JsonError(401, "this server needs an admin or viewer token");
      a.headers = "WWW-Authenticate: Bearer realm=\"scoe\"\r\n";
      return a;
    }
    return Asset("login.html", 401);
  }
  if (api) return ServeApi(*hub_, views_, req.method, req.path, req.query);
  if (req.method != "GET" && req.method != "HEAD") {
    HttpAnswer a = JsonError(405, "the Lab is read-only (GET)");
    a.headers = "Allow: GET\r\n";
    return a;
  }
  if (IsPage(req.path)) return Asset("lab.html");
  if (req.path.rfind("/assets/", 0) == 0) return Asset(req.path.substr(8));
  return Asset("");  // 404
}

}  // namespace scoe::lab
