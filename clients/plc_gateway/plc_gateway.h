// The PLC gateway: a Modbus TCP server (libmodbus) in front of the mission service. A PLC writes
// a mission request into holding registers and reads the cell's state from input registers
// (register_map.h, README.md). Every request is checked before it is applied (RegisterMap::Check:
// a bad one is answered with a Modbus exception and changes nothing); a new request counter
// submits one mission with the idempotency key "<gateway id>/<counter>"; the input registers are
// fed from the mission service's Watch (mission state, task) and Telemetry (robot, override,
// stop, people, separation) streams. Only the protos are known (clients/mes's MesClient).
//   ilot::plc::PlcGateway gw(options, channel, ilot::util::RealClock::Instance());
//   if (auto st = gw.Listen(); !st.ok()) ...;
//   gw.Run(stop_token);                        // serves until stop is requested
// Threading: Run serves Modbus on the calling thread (one request at a time, any number of
// connections up to max_clients) and runs three threads of its own (submit/commands, Watch,
// Telemetry); the register map is touched by the Modbus thread only.
#pragma once
#include <grpcpp/grpcpp.h>

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <stop_token>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "ilot/mes/mes_client.h"
#include "ilot/plc/register_map.h"
#include "ilot/util/clock.h"
#include "ilot/v1/mission.grpc.pb.h"

typedef struct _modbus modbus_t;
struct _modbus_mapping_t;

namespace ilot::plc {

struct GatewayOptions {
  std::string host = "127.0.0.1";          ///< IPv4 address to listen on
  int port = 1502;                         ///< 0: any free port (see PlcGateway::port())
  int unit_id = 1;                         ///< the Modbus unit identifier answered (others: 0x0B)
  std::string gateway_id = "plc-gateway";  ///< idempotency key prefix
  std::vector<std::string> stations;       ///< the scenario's stations, in order
  int max_clients = 8;
};

class PlcGateway {
 public:
  PlcGateway(GatewayOptions options, std::shared_ptr<grpc::Channel> mission,
             const util::Clock& clock);
  ~PlcGateway();
  PlcGateway(const PlcGateway&) = delete;
  PlcGateway& operator=(const PlcGateway&) = delete;

  /// Binds the Modbus TCP socket. Unavailable naming the address when it cannot.
  absl::Status Listen();
  /// The bound port (after Listen).
  [[nodiscard]] int port() const { return port_; }
  /// Serves until `stop` is requested (polled every 100 ms), then stops its threads.
  void Run(std::stop_token stop);

 private:
  void HandleRequest(const uint8_t* query, int length);
  void Worker();
  void FollowEvents();
  void FollowTelemetry();
  void SubmitRequest(const MissionRequest& r);
  void RunCommand(Command c);
  void RefreshInputs();  // mu_ held

  GatewayOptions options_;
  const util::Clock& clock_;
  RegisterMap map_;
  mes::MesClient mes_;
  std::unique_ptr<v1::MissionService::Stub> stub_;
  modbus_t* ctx_ = nullptr;
  _modbus_mapping_t* mapping_ = nullptr;
  int server_fd_ = -1;
  int port_ = 0;
  int64_t start_ns_ = 0;

  std::mutex mu_;
  std::condition_variable cv_;
  CellStatus status_;                                       // guarded by mu_
  int64_t last_telemetry_ns_ = 0;                           // guarded by mu_; 0: never
  std::map<uint64_t, std::pair<uint16_t, uint32_t>> seen_;  // mission -> (state, task); mu_
  std::optional<MissionRequest> pending_request_;           // mu_
  std::optional<Command> pending_command_;                  // mu_
  bool busy_ = false;                                       // mu_: a request not yet handled
  bool stopping_ = false;                                   // mu_
  std::atomic<bool> follow_stop_{false};                    // ends the MesClient followers
  std::stop_source sleep_stop_;                             // ends their retry pauses
};

}  // namespace ilot::plc
