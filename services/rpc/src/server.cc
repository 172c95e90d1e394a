#include "ilot/rpc/server.h"

#include <grpcpp/ext/proto_server_reflection_plugin.h>
#include <grpcpp/health_check_service_interface.h>
#include <grpcpp/impl/server_builder_option.h>
#include <grpcpp/impl/server_builder_plugin.h>
#include <grpcpp/impl/server_initializer.h>
#include <grpcpp/support/server_interceptor.h>
#include <openssl/crypto.h>
#include <prometheus/counter.h>
#include <prometheus/exposer.h>

#include <condition_variable>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <fstream>
#include <mutex>
#include <thread>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "ilot/rpc/limits.h"

namespace ilot::rpc {
namespace {

// Counts finished RPCs per method and status code: ilot_rpc_total{service,method,code}.
class MetricsInterceptor final : public grpc::experimental::Interceptor {
 public:
  MetricsInterceptor(grpc::experimental::ServerRpcInfo* info,
                     prometheus::Family<prometheus::Counter>* family, std::string service)
      : method_(MethodLabel(info->method())), family_(family), service_(std::move(service)) {}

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

// Records the full names of the services a builder registers ("ilot.v1.CSpaceService"), so that
// health checking answers for each of them, not only for the server as a whole ("").
class ServiceNamesPlugin final : public grpc::ServerBuilderPlugin {
 public:
  explicit ServiceNamesPlugin(std::vector<std::string>* names) : names_(names) {}
  std::string name() override { return "ilot_service_names"; }
  void InitServer(grpc::ServerInitializer* si) override { *names_ = *si->GetServiceList(); }
  void Finish(grpc::ServerInitializer*) override {}
  void ChangeArguments(const std::string&, void*) override {}

 private:
  std::vector<std::string>* names_;
};

class ServiceNamesOption final : public grpc::ServerBuilderOption {
 public:
  explicit ServiceNamesOption(std::vector<std::string>* names) : names_(names) {}
  void UpdateArguments(grpc::ChannelArguments*) override {}
  void UpdatePlugins(std::vector<std::unique_ptr<grpc::ServerBuilderPlugin>>* plugins) override {
    plugins->push_back(std::make_unique<ServiceNamesPlugin>(names_));
  }

 private:
  std::vector<std::string>* names_;
};

}  // namespace

ServerOptions ServerOptions::FromArgs(const ServicePorts& service, const cli::Args& args) {
  ServerOptions o;
  o.name = std::string(service.name);
  o.listen = cli::FlagOr(args, "--listen", service.listen());
  o.metrics_listen = cli::FlagOr(args, "--metrics-listen", service.metrics_listen());
  auto max_receive = cli::FlagInt(args, "--max-receive-bytes",
                                  limits::MaxRequestBytes(service.name), 1024, 1 << 30);
  if (!max_receive.ok()) {
    o.status = max_receive.status();
    return o;
  }
  o.max_receive_message_bytes = *max_receive;
  auto security = Security::FromArgs(args, o.name);
  if (!security.ok()) {
    o.status = security.status();
    return o;
  }
  if (security->insecure && !IsLoopbackAddress(o.listen)) {
    o.status = absl::InvalidArgumentError(
        absl::StrCat("--insecure serves plaintext on loopback only, not on --listen ", o.listen));
    return o;
  }
  if (!security->insecure && security->cert_path.empty()) {
    o.status = absl::InvalidArgumentError(
        absl::StrCat(o.name, ": a server needs its certificate (--tls-cert and --tls-key)"));
    return o;
  }
  auto creds = Credentials::Load(*security);
  if (!creds.ok()) {
    o.status = creds.status();
    return o;
  }
  o.credentials = *std::move(creds);
  if (const auto auth = cli::Flag(args, "--metrics-auth")) {
    std::ifstream in(*auth);
    std::getline(in, o.metrics_basic_auth);
    if (!in || o.metrics_basic_auth.find(':') == std::string::npos) {
      o.status = absl::InvalidArgumentError(
          absl::StrCat("--metrics-auth ", *auth, ": expected one line `user:password`"));
    }
  }
  return o;
}

absl::StatusOr<std::unique_ptr<Server>> Server::Start(
    const ServerOptions& options, const std::vector<grpc::Service*>& services,
    std::shared_ptr<prometheus::Registry> registry) {
  if (!options.status.ok()) return options.status;
  if (!options.credentials) {
    return absl::InvalidArgumentError(absl::StrCat(options.name, ": no credentials"));
  }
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
      if (!options.metrics_basic_auth.empty()) {
        const std::string expected = options.metrics_basic_auth;
        s->exposer_->RegisterAuth(
            [expected](const std::string& user, const std::string& password) {
              const std::string given = user + ":" + password;
              return given.size() == expected.size() &&
                     CRYPTO_memcmp(given.data(), expected.data(), given.size()) == 0;
            },
            "ilot");
      }
      const auto listening = s->exposer_->GetListeningPorts();
      s->metrics_port_ = listening.empty() ? 0 : listening.front();
    } catch (const std::exception& e) {
      return absl::UnavailableError(absl::StrCat(options.name, ": cannot serve metrics on ",
                                                 options.metrics_listen, ": ", e.what()));
    }
  }
  auto& auth = prometheus::BuildCounter()
                   .Name("ilot_rpc_auth_total")
                   .Help(
                       "Authentication and access decisions by service, method and result "
                       "(ok, open, unauthenticated, permission_denied)")
                   .Register(*s->registry_);
  if (options.credentials->insecure()) {
    Log(options.name, "WARN",
        "--insecure: plaintext gRPC on loopback, callers identified by bearer tokens only");
  }

  grpc::EnableDefaultHealthCheckService(true);
  grpc::reflection::InitProtoReflectionServerBuilderPlugin();
  grpc::ServerBuilder builder;
  const std::string service = options.name;
  builder.AddListeningPort(
      options.listen,
      options.credentials->ServerCredentials(
          [&auth, service](const std::string& method, const char* result) {
            auth.Add({{"service", service}, {"method", method}, {"result", result}}).Increment();
          }),
      &s->port_);
  // Without this gRPC binds with SO_REUSEPORT and a second server on a taken port starts fine
  // (calls are then split between the two): a taken port must fail start-up instead.
  builder.AddChannelArgument(GRPC_ARG_ALLOW_REUSEPORT, 0);
  builder.SetMaxReceiveMessageSize(options.max_receive_message_bytes);
  builder.AddChannelArgument(GRPC_ARG_MAX_CONCURRENT_STREAMS, options.max_concurrent_streams);
  builder.AddChannelArgument(GRPC_ARG_KEEPALIVE_TIME_MS, 20000);
  builder.AddChannelArgument(GRPC_ARG_KEEPALIVE_TIMEOUT_MS, 10000);
  builder.AddChannelArgument(GRPC_ARG_KEEPALIVE_PERMIT_WITHOUT_CALLS, 1);
  builder.AddChannelArgument(GRPC_ARG_HTTP2_MIN_RECV_PING_INTERVAL_WITHOUT_DATA_MS, 10000);
  builder.AddChannelArgument(GRPC_ARG_HTTP2_MAX_PING_STRIKES, 2);
  for (grpc::Service* svc : services) builder.RegisterService(svc);
  std::vector<std::unique_ptr<grpc::experimental::ServerInterceptorFactoryInterface>> factories;
  factories.push_back(std::make_unique<MetricsInterceptorFactory>(&family, options.name));
  builder.experimental().SetInterceptorCreators(std::move(factories));
  builder.SetOption(std::make_unique<ServiceNamesOption>(&s->service_names_));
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
  s->SetServing(true);
  Log(options.name, "INFO",
      absl::StrFormat("serving gRPC on %s (port %d), metrics on port %d", options.listen, s->port_,
                      s->metrics_port_));
  return s;
}

void Server::SetServing(bool serving) {
  auto* health = server_->GetHealthCheckService();
  health->SetServingStatus(serving);
  for (const std::string& name : service_names_) health->SetServingStatus(name, serving);
}

std::string Server::address() const {
  const auto colon = options_.listen.rfind(':');
  return absl::StrCat(options_.listen.substr(0, colon), ":", port_);
}

void Server::Shutdown(std::chrono::milliseconds grace) {
  if (shut_down_) return;
  shut_down_ = true;
  SetServing(false);
  server_->Shutdown(std::chrono::system_clock::now() + grace);
  server_->Wait();
  Log(options_.name, "INFO", "shut down");
}

Server::~Server() { Shutdown(std::chrono::milliseconds(0)); }

namespace {

std::mutex g_signal_mu;
std::condition_variable g_signal_cv;
int g_signal = 0;             // the termination signal received, 0 before
bool g_serving_wait = false;  // WaitForTerminationSignal has been called

sigset_t TerminationSignals() {
  sigset_t set;
  sigemptyset(&set);
  sigaddset(&set, SIGTERM);
  sigaddset(&set, SIGINT);
  return set;
}

}  // namespace

void BlockTerminationSignals() {
  const sigset_t set = TerminationSignals();
  pthread_sigmask(SIG_BLOCK, &set, nullptr);
  // One thread takes the signals from now on: during start-up (a blocking open, a long load)
  // a signal ends the process at once; once serving, the first one starts a graceful shutdown
  // and a second one ends the process.
  std::thread([set] {
    for (int received = 0;; ++received) {
      int sig = 0;
      if (sigwait(&set, &sig) != 0) continue;
      std::unique_lock<std::mutex> lock(g_signal_mu);
      if (!g_serving_wait || received > 0) {
        std::fprintf(stderr, "terminated by signal %d %s\n", sig,
                     g_serving_wait ? "during shutdown" : "during start-up");
        std::_Exit(128 + sig);
      }
      g_signal = sig;
      g_signal_cv.notify_all();
    }
  }).detach();
}

int WaitForTerminationSignal() {
  std::unique_lock<std::mutex> lock(g_signal_mu);
  g_serving_wait = true;
  g_signal_cv.wait(lock, [] { return g_signal != 0; });
  return g_signal;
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
