// The Lab's JSON API (docs/distributed.md, "The Lab"): read-only, GET only,
// under /api/v1/. Answers are protobuf's JSON mapping of the JobService
// messages (JobStatus, ListResponse, SweepStatus, ListSweepsResponse) and of
// proto/lab.proto's, so the API and gRPC say the same thing:
//   /api/v1/jobs                 ListResponse
//   /api/v1/jobs/<id>            JobStatus
//   /api/v1/jobs/<id>/curve      LabCurve (test curve, SCoE rounds, the
//                                random partner's curve)
//   /api/v1/jobs/<id>/hardest    LabHardest (each with its SVG grid)
//   /api/v1/jobs/<id>/population LabPopulation (lab_views.h)
//   /api/v1/jobs/<id>/episode?scenario=ID   LabEpisode
//   /api/v1/jobs/<id>/certify    LabCertify (with the failure atlas)
//   /api/v1/workers              LabWorkers
//   /api/v1/sweeps               ListSweepsResponse
//   /api/v1/sweeps/<id>          SweepStatus
// Errors are a LabError: 404 for an unknown path, job or sweep, 405 for any
// method but GET, 400 for a bad query (naming what is allowed), 409 for a
// job with no model yet. Authentication is the HTTP layer's (lab_server.h).
//
// Threading: reads the Hub through its public methods only (hub.h), so it
// may be called from any number of threads at once.
#ifndef SCOE_SERVER_LAB_LAB_API_H_
#define SCOE_SERVER_LAB_LAB_API_H_

#include <string>

#include "server/hub.h"
#include "server/lab/lab_views.h"

namespace scoe::lab {

struct HttpAnswer {
  int code = 200;
  std::string content_type = "application/json; charset=utf-8";
  std::string body;
  // Extra header lines, each ending in "\r\n".
  std::string headers;
  // May be cached by the browser (the built-in assets); everything else is
  // Cache-Control: no-store.
  bool cacheable = false;
};

// A LabError answer.
HttpAnswer JsonError(int code, const std::string& message);

// Answers `method` on `path` (the URL path) with `query` (the text after
// '?', URL-encoded).
HttpAnswer ServeApi(Hub& hub, LabViews& views, const std::string& method,
                    const std::string& path, const std::string& query = "");

}  // namespace scoe::lab

#endif  // SCOE_SERVER_LAB_LAB_API_H_
