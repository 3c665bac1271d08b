// scoe-server's gRPC server; see rpc_server.h.
#include "server/rpc_server.h"

#include <chrono>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "absl/strings/str_cat.h"
#include "google/protobuf/descriptor.h"
#include "grpcpp/ext/proto_server_reflection_plugin.h"
#include "grpcpp/health_check_service_interface.h"
#include "grpcpp/support/server_interceptor.h"
#include "rpc/transport.h"

namespace scoe {
namespace {

// gRPC answers a request whose bytes do not parse as the method's request
// type with INTERNAL and, for proto3 messages, an empty message (a
// synchronous method), or with UNIMPLEMENTED and no message (a callback
// method): a client's mistake reported as the server's, naming nothing.
// This interceptor turns that answer into INVALID_ARGUMENT naming the rpc
// and the type expected.
// One per call; gRPC calls it from one thread at a time.
class BadRequestInterceptor final : public grpc::experimental::Interceptor {
 public:
  explicit BadRequestInterceptor(grpc::experimental::ServerRpcInfo* info)
      : method_(info->method()) {}

  void Intercept(grpc::experimental::InterceptorBatchMethods* m) override {
    using grpc::experimental::InterceptionHookPoints;
    if (m->QueryInterceptionHookPoint(
            InterceptionHookPoints::POST_RECV_MESSAGE) &&
        m->GetRecvMessage() == nullptr) {
      unparsed_ = true;
    }
    if (m->QueryInterceptionHookPoint(
            InterceptionHookPoints::PRE_SEND_STATUS)) {
      const grpc::Status s = m->GetSendStatus();
      const bool internal = s.error_code() == grpc::StatusCode::INTERNAL &&
                            (unparsed_ || s.error_message().empty());
      // A method that exists is implemented: its UNIMPLEMENTED without a
      // message is the callback handler's for a request that did not parse.
      const bool unimplemented =
          s.error_code() == grpc::StatusCode::UNIMPLEMENTED &&
          s.error_message().empty() && Method() != nullptr;
      if (internal || unimplemented) {
        m->ModifySendStatus(grpc::Status(
            grpc::StatusCode::INVALID_ARGUMENT,
            absl::StrCat("the request to ", method_, " is not a valid ",
                         RequestType(), " (its bytes do not parse)")));
      }
    }
    m->Proceed();
  }

 private:
  // The descriptor of "/scoe.v1.JobService/Submit"; null for a method no
  // linked .proto declares.
  const google::protobuf::MethodDescriptor* Method() const {
    std::string name = method_.substr(method_.empty() ? 0 : 1);
    const size_t slash = name.rfind('/');
    if (slash != std::string::npos) name[slash] = '.';
    return google::protobuf::DescriptorPool::generated_pool()->FindMethodByName(
        name);
  }
  // "scoe.v1.SubmitRequest" for "/scoe.v1.JobService/Submit".
  std::string RequestType() const {
    const google::protobuf::MethodDescriptor* d = Method();
    return d != nullptr ? d->input_type()->full_name() : "request message";
  }

  const std::string method_;
  bool unparsed_ = false;
};

class BadRequestInterceptorFactory final
    : public grpc::experimental::ServerInterceptorFactoryInterface {
 public:
  grpc::experimental::Interceptor* CreateServerInterceptor(
      grpc::experimental::ServerRpcInfo* info) override {
    return new BadRequestInterceptor(info);
  }
};

}  // namespace

RpcServer::RpcServer(Hub* hub, rpc::TokenTable tokens)
    : tokens_(std::move(tokens)),
      workers_(hub, &tokens_),
      jobs_(hub, &tokens_) {}

RpcServer::~RpcServer() {
  if (server_ != nullptr) {
    server_->Shutdown(std::chrono::system_clock::now());
    server_->Wait();
  }
}

absl::StatusOr<std::unique_ptr<RpcServer>> RpcServer::Start(
    Hub* hub, rpc::TokenTable tokens, const std::string& listen,
    std::shared_ptr<grpc::ServerCredentials> creds) {
  std::unique_ptr<RpcServer> s(new RpcServer(hub, std::move(tokens)));
  // grpc.health.v1.Health: "" and each scoe service report SERVING while the
  // server runs and NOT_SERVING from SetServing(false) on. It needs no
  // token, so that Docker healthchecks and Kubernetes probes can ask.
  grpc::EnableDefaultHealthCheckService(true);
  // Server reflection (grpc.reflection.v1alpha): generic tools such as
  // grpcurl list and call the services without the .proto files. It tells
  // the schema only (the public .proto files), so it needs no token either.
  grpc::reflection::InitProtoReflectionServerBuilderPlugin();
  grpc::ServerBuilder builder;
  builder.AddListeningPort(listen, std::move(creds), &s->port_);
  builder.SetMaxReceiveMessageSize(rpc::kMaxMessageBytes);
  builder.SetMaxSendMessageSize(rpc::kMaxMessageBytes);
  builder.RegisterService(&s->workers_);
  builder.RegisterService(&s->jobs_);
  std::vector<
      std::unique_ptr<grpc::experimental::ServerInterceptorFactoryInterface>>
      interceptors;
  interceptors.push_back(std::make_unique<BadRequestInterceptorFactory>());
  builder.experimental().SetInterceptorCreators(std::move(interceptors));
  s->server_ = builder.BuildAndStart();
  if (s->server_ == nullptr || s->port_ == 0) {
    return absl::UnavailableError(absl::StrCat("cannot listen on ", listen));
  }
  s->SetServing(true);
  return s;
}

void RpcServer::SetServing(bool serving) {
  grpc::HealthCheckServiceInterface* health = server_->GetHealthCheckService();
  if (!serving) {
    health->SetServingStatus(false);
    return;
  }
  for (const std::string& name :
       {std::string(), std::string(v1::WorkerService::service_full_name()),
        std::string(v1::JobService::service_full_name())}) {
    health->SetServingStatus(name, true);
  }
}

void RpcServer::Shutdown(absl::Duration grace) {
  server_->Shutdown(
      std::chrono::system_clock::now() +
      std::chrono::milliseconds(absl::ToInt64Milliseconds(grace)));
}

void RpcServer::Wait() { server_->Wait(); }

}  // namespace scoe
