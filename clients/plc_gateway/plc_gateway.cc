// The PLC gateway: Modbus TCP server loop, submit/command worker and the two stream followers.
#include "plc_gateway.h"

#include <arpa/inet.h>
#include <errno.h>
#include <modbus.h>
#include <netinet/in.h>
#include <sys/select.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <thread>

#include "absl/strings/str_cat.h"

namespace ilot::plc {
namespace {

constexpr int64_t kTelemetryStaleNs = 1'000'000'000;
constexpr int64_t kHeartbeatNs = 100'000'000;
constexpr int64_t kRetryNs = 1'000'000'000;
constexpr auto kCallTimeout = std::chrono::seconds(3);

void Log(const std::string& message) {
  std::fprintf(stderr, "plc-gateway: %s\n", message.c_str());
  std::fflush(stderr);
}

ErrorCode FromGrpc(grpc::StatusCode c) {
  switch (c) {
    case grpc::StatusCode::OK:
      return ErrorCode::kNone;
    case grpc::StatusCode::UNAVAILABLE:
    case grpc::StatusCode::DEADLINE_EXCEEDED:
      return ErrorCode::kUnavailable;
    case grpc::StatusCode::INVALID_ARGUMENT:
      return ErrorCode::kInvalid;
    case grpc::StatusCode::ALREADY_EXISTS:
      return ErrorCode::kKeyConflict;
    case grpc::StatusCode::FAILED_PRECONDITION:
      return ErrorCode::kCommandRefused;
    default:
      return ErrorCode::kOther;
  }
}

ErrorCode FromAbsl(const absl::Status& s) {
  return FromGrpc(static_cast<grpc::StatusCode>(static_cast<int>(s.code())));
}

mes::ClientOptions MesOptions() {
  mes::ClientOptions o;
  o.call_timeout = std::chrono::milliseconds(3000);
  o.submit_attempts = 3;
  return o;
}

}  // namespace

PlcGateway::PlcGateway(GatewayOptions options, std::shared_ptr<grpc::Channel> mission,
                       const util::Clock& clock)
    : options_(std::move(options)),
      clock_(clock),
      map_(static_cast<int>(options_.stations.size())),
      mes_(mission, MesOptions()),
      stub_(v1::MissionService::NewStub(mission)) {}

PlcGateway::~PlcGateway() {
  if (mapping_ != nullptr) modbus_mapping_free(mapping_);
  if (server_fd_ >= 0) ::close(server_fd_);
  if (ctx_ != nullptr) modbus_free(ctx_);
}

absl::Status PlcGateway::Listen() {
  const std::string where = absl::StrCat("--listen-modbus ", options_.host, ":", options_.port);
  ctx_ = modbus_new_tcp(options_.host.c_str(), options_.port);
  if (ctx_ == nullptr) return absl::InvalidArgumentError(where + ": " + modbus_strerror(errno));
  server_fd_ = modbus_tcp_listen(ctx_, options_.max_clients);
  if (server_fd_ < 0) {
    return absl::UnavailableError(where + ": cannot listen: " + modbus_strerror(errno));
  }
  sockaddr_in addr{};
  socklen_t len = sizeof addr;
  if (::getsockname(server_fd_, reinterpret_cast<sockaddr*>(&addr), &len) != 0) {
    return absl::InternalError(where + ": getsockname: " + std::strerror(errno));
  }
  port_ = ntohs(addr.sin_port);
  mapping_ = modbus_mapping_new(0, 0, hr::kCount, ir::kCount);
  if (mapping_ == nullptr) return absl::InternalError("modbus_mapping_new failed");
  mapping_->tab_registers[hr::kCycles] = 1;
  start_ns_ = clock_.MonotonicNs();
  {
    std::lock_guard<std::mutex> lock(mu_);
    RefreshInputs();
  }
  Log(absl::StrCat("Modbus TCP on ", options_.host, ":", port_, ", unit ", options_.unit_id, ", ",
                   options_.stations.size(), " stations"));
  return absl::OkStatus();
}

void PlcGateway::RefreshInputs() {
  const int64_t now = clock_.MonotonicNs();
  status_.heartbeat = static_cast<uint16_t>(((now - start_ns_) / kHeartbeatNs) & 0xFFFF);
  status_.telemetry_fresh = last_telemetry_ns_ != 0 && now - last_telemetry_ns_ < kTelemetryStaleNs;
  EncodeInputRegisters(status_, std::span<uint16_t>(mapping_->tab_input_registers, ir::kCount));
}

void PlcGateway::Run(std::stop_token stop) {
  std::thread worker([this] { Worker(); });
  std::thread events([this] { FollowEvents(); });
  std::thread telemetry([this] { FollowTelemetry(); });
  std::vector<int> clients;
  while (!stop.stop_requested()) {
    fd_set rd;
    FD_ZERO(&rd);
    FD_SET(server_fd_, &rd);
    int max_fd = server_fd_;
    for (int fd : clients) {
      FD_SET(fd, &rd);
      max_fd = std::max(max_fd, fd);
    }
    timeval tv{0, 100'000};
    const int n = ::select(max_fd + 1, &rd, nullptr, nullptr, &tv);
    if (n < 0) {
      if (errno == EINTR) continue;
      Log(absl::StrCat("select: ", std::strerror(errno)));
      break;
    }
    if (n == 0) continue;
    if (FD_ISSET(server_fd_, &rd)) {
      const int fd = ::accept4(server_fd_, nullptr, nullptr, SOCK_CLOEXEC);
      if (fd >= 0) {
        if (static_cast<int>(clients.size()) >= options_.max_clients || fd >= FD_SETSIZE) {
          Log(absl::StrCat("connection refused: ", options_.max_clients, " clients already"));
          ::close(fd);
        } else {
          clients.push_back(fd);
        }
      }
    }
    for (auto it = clients.begin(); it != clients.end();) {
      if (!FD_ISSET(*it, &rd)) {
        ++it;
        continue;
      }
      modbus_set_socket(ctx_, *it);
      uint8_t query[MODBUS_TCP_MAX_ADU_LENGTH];
      const int rc = modbus_receive(ctx_, query);
      if (rc > 0) {
        HandleRequest(query, rc);
        ++it;
      } else if (rc == -1) {  // closed by the peer, or a malformed frame: drop the connection
        ::close(*it);
        it = clients.erase(it);
      } else {
        ++it;
      }
    }
  }
  for (int fd : clients) ::close(fd);
  follow_stop_ = true;
  sleep_stop_.request_stop();
  {
    std::lock_guard<std::mutex> lock(mu_);
    stopping_ = true;
  }
  cv_.notify_all();
  worker.join();
  events.join();
  telemetry.join();
}

void PlcGateway::HandleRequest(const uint8_t* query, int length) {
  const int header = modbus_get_header_length(ctx_);
  if (length <= header) return;
  const int unit = query[header - 1];
  if (unit != options_.unit_id) {
    Log(absl::StrCat("refused: unit ", unit, " (this gateway is unit ", options_.unit_id, ")"));
    modbus_reply_exception(ctx_, query, MODBUS_EXCEPTION_GATEWAY_TARGET);
    return;
  }
  const auto pdu =
      ParsePdu(std::span<const uint8_t>(query + header, static_cast<size_t>(length - header)));
  if (!pdu.ok()) {
    Log(absl::StrCat("refused: ", pdu.status().message()));
    modbus_reply_exception(ctx_, query, MODBUS_EXCEPTION_ILLEGAL_DATA_VALUE);
    return;
  }
  std::unique_lock<std::mutex> lock(mu_);
  RefreshInputs();
  const Decision d =
      map_.Check(*pdu, std::span<const uint16_t>(mapping_->tab_registers, hr::kCount), busy_);
  if (d.exception != Exception::kNone) {
    lock.unlock();
    Log("refused: " + d.why);
    modbus_reply_exception(ctx_, query, static_cast<unsigned>(d.exception));
    return;
  }
  if (d.submit) {
    busy_ = true;
    pending_request_ = d.submit;
    status_.request_status = RequestStatus::kSubmitting;
    RefreshInputs();
  }
  if (d.command != Command::kNone) pending_command_ = d.command;
  lock.unlock();
  if (d.submit || d.command != Command::kNone) cv_.notify_all();
  modbus_reply(ctx_, query, length, mapping_);
}

void PlcGateway::Worker() {
  std::unique_lock<std::mutex> lock(mu_);
  while (true) {
    cv_.wait(lock, [&] { return stopping_ || pending_request_ || pending_command_; });
    if (stopping_) return;
    if (pending_request_) {
      const MissionRequest r = *pending_request_;
      pending_request_.reset();
      lock.unlock();
      SubmitRequest(r);
      lock.lock();
      busy_ = false;
    } else {
      const Command c = *pending_command_;
      pending_command_.reset();
      lock.unlock();
      RunCommand(c);
      lock.lock();
    }
  }
}

void PlcGateway::SubmitRequest(const MissionRequest& r) {
  v1::SubmitMissionRequest req;
  for (int i = 0; i < r.cycles; ++i) {
    v1::PickPlaceTask* t = req.add_tasks();
    t->mutable_pick()->set_station(options_.stations[static_cast<size_t>(r.pick)]);
    t->mutable_place()->set_station(options_.stations[static_cast<size_t>(r.place)]);
  }
  req.set_priority(r.priority);
  req.set_idempotency_key(IdempotencyKey(options_.gateway_id, r.counter));
  req.set_description(absl::StrCat(options_.gateway_id, " request ", r.counter));
  auto resp = mes_.Submit(req);
  std::lock_guard<std::mutex> lock(mu_);
  status_.ack = r.counter;
  if (!resp.ok()) {
    status_.request_status = RequestStatus::kRefused;
    status_.error = FromAbsl(resp.status());
    Log(absl::StrCat("request ", r.counter,
                     " refused by the mission service: ", resp.status().ToString()));
    return;
  }
  const v1::Mission& m = resp->mission();
  status_.request_status = RequestStatus::kAccepted;
  status_.error = ErrorCode::kNone;
  status_.mission_id = m.id();
  status_.task_count = static_cast<uint32_t>(m.tasks_size());
  status_.mission_state = static_cast<uint16_t>(m.state());
  status_.task = m.current_task();
  if (auto it = seen_.find(m.id()); it != seen_.end()) {  // its events arrived first
    status_.mission_state = it->second.first;
    status_.task = it->second.second;
  }
  Log(absl::StrCat("request ", r.counter, ": mission ", m.id(),
                   resp->created() ? " submitted" : " (already made by this key)", ", ", r.cycles,
                   " x ", options_.stations[static_cast<size_t>(r.pick)], " -> ",
                   options_.stations[static_cast<size_t>(r.place)]));
}

void PlcGateway::RunCommand(Command c) {
  uint64_t id = 0;
  {
    std::lock_guard<std::mutex> lock(mu_);
    id = status_.mission_id;
    if (id == 0) {
      status_.error = ErrorCode::kNoMission;
      Log("command refused: no mission yet");
      return;
    }
  }
  grpc::ClientContext ctx;
  ctx.set_deadline(std::chrono::system_clock::now() + kCallTimeout);
  v1::Mission m;
  grpc::Status st;
  const std::string reason = options_.gateway_id + ": PLC command";
  switch (c) {
    case Command::kHold: {
      v1::HoldMissionRequest req;
      req.set_id(id);
      req.set_reason(reason);
      st = stub_->Hold(&ctx, req, &m);
      break;
    }
    case Command::kResume: {
      v1::ResumeMissionRequest req;
      req.set_id(id);
      st = stub_->Resume(&ctx, req, &m);
      break;
    }
    case Command::kCancel: {
      v1::CancelMissionRequest req;
      req.set_id(id);
      req.set_reason(reason);
      st = stub_->Cancel(&ctx, req, &m);
      break;
    }
    case Command::kNone:
      return;
  }
  std::lock_guard<std::mutex> lock(mu_);
  status_.error = FromGrpc(st.error_code());
  if (!st.ok()) {
    Log(absl::StrCat("command ", static_cast<int>(c), " on mission ", id,
                     " refused: ", st.error_message()));
    return;
  }
  if (status_.mission_id == m.id()) {
    status_.mission_state = static_cast<uint16_t>(m.state());
    status_.task = m.current_task();
  }
}

void PlcGateway::FollowEvents() {
  while (!follow_stop_) {
    auto last = mes_.FollowEvents(
        0, 0,
        [this](const v1::MissionEvent& e) {
          std::lock_guard<std::mutex> lock(mu_);
          seen_[e.mission_id()] = {static_cast<uint16_t>(e.state()), e.task()};
          while (seen_.size() > 4096) seen_.erase(seen_.begin());
          if (e.mission_id() == status_.mission_id) {
            status_.mission_state = static_cast<uint16_t>(e.state());
            status_.task = e.task();
          }
          return true;
        },
        &follow_stop_);
    if (!last.ok() && !follow_stop_) Log("Watch: " + last.status().ToString());
    clock_.SleepFor(kRetryNs, sleep_stop_.get_token());
  }
}

void PlcGateway::FollowTelemetry() {
  while (!follow_stop_) {
    const absl::Status st = mes_.FollowTelemetry(
        [this](const v1::CellTelemetry& t) {
          bool moving = false;
          for (double v : t.joint_velocities()) moving |= std::abs(v) > 1e-3;
          std::lock_guard<std::mutex> lock(mu_);
          last_telemetry_ns_ = clock_.MonotonicNs();
          status_.safety_connected = t.safety_connected();
          status_.controller_connected = t.controller_connected();
          status_.protective_stop = t.protective_stop();
          status_.moving = moving;
          status_.speed_override = t.speed_override();
          status_.people = t.people();
          status_.min_separation_m = t.min_separation_m();
          return true;
        },
        &follow_stop_);
    if (!st.ok() && !follow_stop_) Log("Telemetry: " + st.ToString());
    clock_.SleepFor(kRetryNs, sleep_stop_.get_token());
  }
}

}  // namespace ilot::plc
