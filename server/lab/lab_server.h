// The Lab: scoe-server's read-only web view (--http-listen; off by default).
// One civetweb server serves the pages (the same HTML shell for /, /jobs/<id>,
// /jobs/<id>/atlas, /workers and /sweeps; lab.js draws each from the JSON API),
// the assets built into the binary (lab_assets.h) and the API (lab_api.h).
//
// Security, when the server has tokens: every page, asset and API call needs
// an admin or viewer token (a worker token is refused: the Lab is for
// people). The API takes `Authorization: Bearer <token>`; a browser logs in
// with the form the 401 page shows (POST /login, the only POST there is), which
// sets an HttpOnly, SameSite=Strict cookie holding a random session id (never
// the token); sessions live in memory for 12 hours, at most 1024 of them.
// Every answer carries Content-Security-Policy: default-src 'self' (no inline
// script or style, no other origin) and X-Content-Type-Options: nosniff.
// User-named things (job and sweep names) reach the page only as JSON and are
// put in the document as text, never as markup.
//
// Threading: civetweb's worker threads call the handler concurrently; the
// sessions are behind mu_; the Hub is read through its public methods; the
// computed views (views_) guard their own caches.
#ifndef SCOE_SERVER_LAB_LAB_SERVER_H_
#define SCOE_SERVER_LAB_LAB_SERVER_H_

#include <map>
#include <memory>
#include <string>

#include "absl/base/thread_annotations.h"
#include "absl/status/statusor.h"
#include "absl/synchronization/mutex.h"
#include "absl/time/time.h"
#include "rpc/tokens.h"
#include "server/hub.h"
#include "server/lab/lab_api.h"

struct mg_context;
struct mg_connection;

namespace scoe::lab {

class LabServer final {
 public:
  // Starts serving on `listen` ("HOST:PORT"; port 0: any free port). An
  // open table means no authentication.
  static absl::StatusOr<std::unique_ptr<LabServer>> Start(
      Hub* hub, const std::string& listen, rpc::TokenTable tokens);
  ~LabServer();
  LabServer(const LabServer&) = delete;
  LabServer& operator=(const LabServer&) = delete;

  int port() const { return port_; }

  // The answer to one request (what the civetweb handler sends), for tests.
  struct Request {
    std::string method, path, authorization, cookie, body;
    // The URL's query string (after '?'), as sent.
    std::string query = "";
  };
  HttpAnswer Handle(const Request& req);

 private:
  LabServer(Hub* hub, rpc::TokenTable tokens);
  static int OnRequest(mg_connection* conn, void* self);
  // Whether `token` may use the Lab (admin or viewer).
  bool MayView(absl::string_view token) const;
  bool Authorized(const Request& req);
  HttpAnswer Login(const Request& req);
  std::string NewSession();

  Hub* const hub_;
  const rpc::TokenTable tokens_;
  LabViews views_;
  mg_context* ctx_ = nullptr;
  int port_ = 0;
  absl::Mutex mu_;
  // Session id -> when it was created.
  std::map<std::string, absl::Time> sessions_ ABSL_GUARDED_BY(mu_);
};

}  // namespace scoe::lab

#endif  // SCOE_SERVER_LAB_LAB_SERVER_H_
