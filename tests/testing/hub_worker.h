// The test as a worker of an in-process Hub (server/hub.h): runs a leased
// unit with a UnitRunner (fetching the model an eval unit names) and hands
// in its result. gtest-free: failures come back as a status.
#ifndef SCOE_TESTS_TESTING_HUB_WORKER_H_
#define SCOE_TESTS_TESTING_HUB_WORKER_H_

#include <string>
#include <utility>

#include "absl/status/statusor.h"
#include "common/runner/unit_runner.h"
#include "proto/scoe_service.pb.h"
#include "server/hub.h"

namespace scoe::testing {

inline absl::StatusOr<v1::CompleteUnitResponse> RunAndComplete(
    Hub& hub, UnitRunner& runner, const std::string& worker,
    const v1::LeaseUnitResponse& lease) {
  const WorkUnit& u = lease.unit();
  v1::CompleteUnitRequest req;
  req.set_worker_id(worker);
  req.set_lease_id(lease.lease_id());
  req.mutable_result()->set_job_id(u.job_id());
  req.mutable_result()->set_unit_id(u.unit_id());
  if (u.has_train()) {
    auto t = runner.RunTrain(u.train());
    if (!t.ok()) return t.status();
    *req.mutable_result()->mutable_train() = *t;
  } else {
    v1::GetModelRequest m;
    m.set_job_id(u.job_id());
    m.set_version(u.eval().model_version());
    auto model = hub.GetModel(m);
    if (!model.ok()) return model.status();
    auto e = runner.RunEval(u.eval(), model->model());
    if (!e.ok()) return e.status();
    *req.mutable_result()->mutable_eval() = *e;
  }
  // Moved in, as the callback service hands it over (Hub::StartComplete): a
  // training result's learner state goes to its learner file, not the log.
  return hub.CompleteUnit(std::move(req));
}

}  // namespace scoe::testing

#endif  // SCOE_TESTS_TESTING_HUB_WORKER_H_
