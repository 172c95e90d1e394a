#include "ilot/rpc/server.h"

#include <grpcpp/ext/proto_server_reflection_plugin.h>
#include <grpcpp/health_check_service_interface.h>
#include <grpcpp/support/server_interceptor.h>
#include <prometheus/counter.h>
#include <prometheus/exposer.h>

#include <csignal>
#include <cstdio>
#include <ctime>
#include <mutex>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"

namespace ilot::rpc {
namespace {

// Counts finished RPCs per method and status code: ilot_rpc_total{service,method,code}.
class MetricsInterceptor final : public grpc::experimental::Interceptor {
 public:
  MetricsInterceptor(grpc::experimental::ServerRpcInfo* info,
                     prometheus::Family<prometheus::Counter>* family, std::string service)
      : method_(info->method()), family_(family), service_(std::move(service)) {}

  void Intercept(grpc::experimental::InterceptorBatchMethods* methods) override {
    if (methods->QueryInterceptionHookPoint(
            grpc::experimental::InterceptionHookPoints::PRE_SEND_STATUS)) {
      const grpc::Status st = methods->GetSendStatus();
      family_
          ->Add({{"service", service_},
                 {"method", method_},
                 {"code", std::to_string(static_cast<int>(st.error_code()))}})
          .Increment();
    }
    methods->Proceed();
  }

 private:
  std::string method_;
  prometheus::Family<prometheus::Counter>* family_;
  std::string service_;
};

class MetricsInterceptorFactory final
    : public grpc::experimental::ServerInterceptorFactoryInterface {
 public:
  MetricsInterceptorFactory(prometheus::Family<prometheus::Counter>* family, std::string service)
      : family_(family), service_(std::move(service)) {}
  grpc::experimental::Interceptor* CreateServerInterceptor(
      grpc::experimental::ServerRpcInfo* info) override {
    return new MetricsInterceptor(info, family_, service_);
  }

 private:
  prometheus::Family<prometheus::Counter>* family_;
  std::string service_;
};

}  // namespace

ServerOptions ServerOptions::FromArgs(const ServicePorts& service, const cli::Args& args) {
  ServerOptions o;
  o.name = std::string(service.name);
  o.listen = cli::FlagOr(args, "--listen", service.listen());
  o.metrics_listen = cli::FlagOr(args, "--metrics-listen", service.metrics_listen());
  return o;
}

absl::StatusOr<std::unique_ptr<Server>> Server::Start(
    const ServerOptions& options, const std::vector<grpc::Service*>& services,
    std::shared_ptr<prometheus::Registry> registry) {
  std::unique_ptr<Server> s(new Server());
  s->options_ = options;
  s->registry_ = registry ? std::move(registry) : std::make_shared<prometheus::Registry>();
  auto& family = prometheus::BuildCounter()
                     .Name("ilot_rpc_total")
                     .Help("Finished RPCs by service, method and gRPC status code")
                     .Register(*s->registry_);

  // /metrics first: once gRPC answers, health says SERVING (readiness probes and tests wait
  // for that), so everything must be up by then.
  if (!options.metrics_listen.empty()) {
    try {
      s->exposer_ = std::make_unique<prometheus::Exposer>(options.metrics_listen);
      s->exposer_->RegisterCollectable(s->registry_);
      const auto listening = s->exposer_->GetListeningPorts();
      s->metrics_port_ = listening.empty() ? 0 : listening.front();
    } catch (const std::exception& e) {
      return absl::UnavailableError(absl::StrCat(options.name, ": cannot serve metrics on ",
                                                 options.metrics_listen, ": ", e.what()));
    }
  }
  grpc::EnableDefaultHealthCheckService(true);
  grpc::reflection::InitProtoReflectionServerBuilderPlugin();
  grpc::ServerBuilder builder;
  builder.AddListeningPort(options.listen, grpc::InsecureServerCredentials(), &s->port_);
  // Without this gRPC binds with SO_REUSEPORT and a second server on a taken port starts fine
  // (calls are then split between the two): a taken port must fail start-up instead.
  builder.AddChannelArgument(GRPC_ARG_ALLOW_REUSEPORT, 0);
  builder.SetMaxReceiveMessageSize(64 << 20);
  for (grpc::Service* svc : services) builder.RegisterService(svc);
  std::vector<std::unique_ptr<grpc::experimental::ServerInterceptorFactoryInterface>> factories;
  factories.push_back(std::make_unique<MetricsInterceptorFactory>(&family, options.name));
  builder.experimental().SetInterceptorCreators(std::move(factories));
  s->server_ = builder.BuildAndStart();
  if (!s->server_ || s->port_ == 0) {
    // gRPC may return a server that listens nowhere: stop it here, quietly.
    if (s->server_) {
      s->server_->Shutdown(std::chrono::system_clock::now());
      s->server_->Wait();
    }
    s->shut_down_ = true;
    return absl::UnavailableError(absl::StrCat(
        "cannot listen on ", options.listen,
        " (address already in use by another process, or not a local address; --listen)"));
  }
  s->server_->GetHealthCheckService()->SetServingStatus(true);
  Log(options.name, "INFO",
      absl::StrFormat("serving gRPC on %s (port %d), metrics on port %d", options.listen, s->port_,
                      s->metrics_port_));
  return s;
}

std::string Server::address() const {
  const auto colon = options_.listen.rfind(':');
  return absl::StrCat(options_.listen.substr(0, colon), ":", port_);
}

void Server::Shutdown(std::chrono::milliseconds grace) {
  if (shut_down_) return;
  shut_down_ = true;
  server_->GetHealthCheckService()->SetServingStatus(false);
  server_->Shutdown(std::chrono::system_clock::now() + grace);
  server_->Wait();
  Log(options_.name, "INFO", "shut down");
}

Server::~Server() { Shutdown(std::chrono::milliseconds(0)); }

void BlockTerminationSignals() {
  sigset_t set;
  sigemptyset(&set);
  sigaddset(&set, SIGTERM);
  sigaddset(&set, SIGINT);
  pthread_sigmask(SIG_BLOCK, &set, nullptr);
}

int WaitForTerminationSignal() {
  sigset_t set;
  sigemptyset(&set);
  sigaddset(&set, SIGTERM);
  sigaddset(&set, SIGINT);
  int sig = 0;
  sigwait(&set, &sig);
  return sig;
}

void Log(const std::string& service, const char* level, const std::string& message) {
  static std::mutex mu;
  const std::time_t t = std::time(nullptr);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", std::gmtime(&t));
  std::lock_guard<std::mutex> lock(mu);
  std::fprintf(stderr, "%s %s %s %s\n", buf, service.c_str(), level, message.c_str());
}

}  // namespace ilot::rpc
