// The names of the wire's job states (v1::JobState, proto/scoe_service.proto)
// as the server logs them and the CLI prints them, and which states are final.
// Pure functions.
#ifndef SCOE_RPC_JOB_STATE_H_
#define SCOE_RPC_JOB_STATE_H_

#include "proto/scoe_service.pb.h"

namespace scoe::rpc {

// "running", "succeeded", "failed", "cancelled", "queued" or "unknown".
const char* JobStateName(v1::JobState s);
// True for the states a job does not leave: succeeded, failed, cancelled.
bool JobEnded(v1::JobState s);

}  // namespace scoe::rpc

#endif  // SCOE_RPC_JOB_STATE_H_
