// The start of the in-process gRPC tests (rpc_roles_test.cc,
// rpc_input_test.cc): a Hub in a temporary data directory, served by
// RpcServer (as scoe-server builds it) on a free loopback port, a channel to
// it as the binaries make theirs, and stubs of both services.
#ifndef SCOE_TESTS_SERVER_RPC_FIXTURE_H_
#define SCOE_TESTS_SERVER_RPC_FIXTURE_H_

#include <memory>
#include <string>
#include <utility>

#include "gtest/gtest.h"
#include "proto/scoe_service.grpc.pb.h"
#include "rpc/tokens.h"
#include "rpc/transport.h"
#include "server/hub.h"
#include "server/rpc_server.h"
#include "tests/testing/temp_dir.h"

namespace scoe::testing {

class RpcFixture : public ::testing::Test {
 protected:
  // Starts the Hub (leases of an hour: none expires during a test) and the
  // server with `tokens`. Call from SetUp, under ASSERT_NO_FATAL_FAILURE.
  void StartServer(rpc::TokenTable tokens) {
    ASSERT_TRUE(tmp_.ok()) << tmp_.error();
    HubOptions o;
    o.data_dir = tmp_.path() + "/data";
    o.lease = absl::Seconds(3600);
    hub_ = std::make_unique<Hub>(o);
    ASSERT_TRUE(hub_->Start().ok());
    auto server = RpcServer::Start(hub_.get(), std::move(tokens), "127.0.0.1:0",
                                   grpc::InsecureServerCredentials());
    ASSERT_TRUE(server.ok()) << server.status();
    server_ = *std::move(server);
    address_ = absl::StrCat("127.0.0.1:", server_->port());
    rpc::ClientOptions c;
    c.server = address_;
    channel_ = *rpc::MakeChannel(c);
    jobs_ = v1::JobService::NewStub(channel_);
    workers_ = v1::WorkerService::NewStub(channel_);
  }
  void TearDown() override {
    if (hub_) hub_->Shutdown();
    server_.reset();
  }

  TempDir tmp_{"scoe-rpc-test-"};
  std::unique_ptr<Hub> hub_;
  std::unique_ptr<RpcServer> server_;
  std::string address_;
  std::shared_ptr<grpc::Channel> channel_;
  std::unique_ptr<v1::JobService::Stub> jobs_;
  std::unique_ptr<v1::WorkerService::Stub> workers_;
};

}  // namespace scoe::testing

#endif  // SCOE_TESTS_SERVER_RPC_FIXTURE_H_
