// The PLC gateway's Modbus register map (clients/plc_gateway/README.md has the table) and its
// pure logic: decoding a request PDU, deciding whether a request is accepted or answered with a
// Modbus exception (before anything is applied), and encoding the cell's state into the input
// registers. No socket, no libmodbus, no gRPC: unit-tested on its own.
//   ilot::plc::RegisterMap map(/*station_count=*/2);
//   auto pdu = ilot::plc::ParsePdu(bytes);                  // function code onwards
//   auto d = map.Check(*pdu, holding, /*busy=*/false);      // d.exception != kNone: refuse
//   if (d.submit) ...;                                      // a new request counter: submit it
// Addresses are Modbus PDU addresses (0-based; mbpoll's reference = address + 1).
#pragma once
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "absl/status/statusor.h"

namespace ilot::plc {

/// Holding registers (the PLC writes; FC 3 reads them back, FC 6 / FC 16 write them).
namespace hr {
inline constexpr uint16_t kPick = 0;      ///< station index of the pick, 1-based; 0 = none
inline constexpr uint16_t kPlace = 1;     ///< station index of the place, 1-based; 0 = none
inline constexpr uint16_t kCycles = 2;    ///< pick-and-place cycles, 1..kMaxCycles
inline constexpr uint16_t kPriority = 3;  ///< 0..kMaxPriority
inline constexpr uint16_t kCounter = 4;   ///< request counter: a new value submits one mission
inline constexpr uint16_t kCommand = 5;   ///< Command for the last mission (each write acts)
inline constexpr uint16_t kCount = 6;
}  // namespace hr

/// Input registers (the PLC reads with FC 4).
namespace ir {
inline constexpr uint16_t kHeartbeat = 0;      ///< +1 every 100 ms (wraps)
inline constexpr uint16_t kAck = 1;            ///< request counter last handled (handshake)
inline constexpr uint16_t kRequestStatus = 2;  ///< RequestStatus of that request
inline constexpr uint16_t kMissionIdHigh = 3;  ///< last mission id, bits 31..16
inline constexpr uint16_t kMissionIdLow = 4;   ///< last mission id, bits 15..0
inline constexpr uint16_t kMissionState = 5;   ///< ilot.v1.MissionState of the last mission
inline constexpr uint16_t kTask = 6;           ///< its current task index (0-based)
inline constexpr uint16_t kTaskCount = 7;      ///< its number of tasks
inline constexpr uint16_t kRobotState = 8;     ///< RobotState
inline constexpr uint16_t kSpeedOverride = 9;  ///< safety monitor's override x 1000 (0..1000)
inline constexpr uint16_t kPeople = 10;        ///< people tracked; 65535 = unknown
inline constexpr uint16_t kStop = 11;          ///< 1: protective stop (or no safety data)
inline constexpr uint16_t kSeparationMm = 12;  ///< nearest separation, mm; 65535 = nobody
inline constexpr uint16_t kError = 13;         ///< ErrorCode of the last request / command
inline constexpr uint16_t kLinks = 14;         ///< bit 0 telemetry fresh, 1 safety, 2 controller
inline constexpr uint16_t kCount = 15;
}  // namespace ir

inline constexpr uint16_t kMaxCycles = 100;  ///< mission.proto: at most 100 tasks
inline constexpr uint16_t kMaxPriority = 100;
inline constexpr uint16_t kUnknown16 = 65535;

enum class Command : uint16_t { kNone = 0, kHold = 1, kResume = 2, kCancel = 3 };
enum class RequestStatus : uint16_t { kIdle = 0, kSubmitting = 1, kAccepted = 2, kRefused = 3 };
enum class RobotState : uint16_t { kUnknown = 0, kStopped = 1, kMoving = 2, kProtectiveStop = 3 };
enum class ErrorCode : uint16_t {
  kNone = 0,
  kUnavailable = 1,     ///< the mission service did not answer
  kInvalid = 2,         ///< the mission service refused the request (INVALID_ARGUMENT)
  kKeyConflict = 3,     ///< the counter's key made another mission (ALREADY_EXISTS)
  kCommandRefused = 4,  ///< hold / resume / cancel not possible in the mission's state
  kNoMission = 5,       ///< a command before any mission
  kOther = 6,
};

/// Modbus exception codes the gateway answers with.
enum class Exception : uint8_t {
  kNone = 0,
  kIllegalFunction = 0x01,
  kIllegalDataAddress = 0x02,
  kIllegalDataValue = 0x03,
  kServerBusy = 0x06,
};

/// Modbus function codes.
namespace fc {
inline constexpr uint8_t kReadCoils = 0x01;
inline constexpr uint8_t kReadDiscreteInputs = 0x02;
inline constexpr uint8_t kReadHolding = 0x03;
inline constexpr uint8_t kReadInput = 0x04;
inline constexpr uint8_t kWriteCoil = 0x05;
inline constexpr uint8_t kWriteRegister = 0x06;
inline constexpr uint8_t kWriteCoils = 0x0F;
inline constexpr uint8_t kWriteRegisters = 0x10;
}  // namespace fc

/// One request PDU, decoded.
struct Pdu {
  uint8_t function = 0;
  uint16_t address = 0;
  uint16_t count = 0;            ///< registers / bits addressed (1 for FC 5 and 6)
  std::vector<uint16_t> values;  ///< FC 6 / FC 16: the values written
};

/// Decodes `pdu` (the function code and what follows; no MBAP header). InvalidArgument for a
/// truncated PDU or an FC 16 whose byte count disagrees with its quantity. Unknown function codes
/// decode to their code only (Check refuses them).
absl::StatusOr<Pdu> ParsePdu(std::span<const uint8_t> pdu);

/// A validated mission request: 0-based station indices.
struct MissionRequest {
  int pick = 0, place = 0;
  int cycles = 1;
  int priority = 0;
  uint16_t counter = 0;
};

/// What to do with a request.
struct Decision {
  Exception exception = Exception::kNone;  ///< kNone: reply normally (the write is applied)
  std::string why;                         ///< for the log when refused
  std::optional<MissionRequest> submit;    ///< the counter changed: submit this
  Command command = Command::kNone;        ///< a command register write
};

/// The register map of a gateway for a scenario with `station_count` stations.
class RegisterMap {
 public:
  explicit RegisterMap(int station_count) : station_count_(station_count) {}

  /// Decides on `pdu` given the holding registers as they are (`holding`, hr::kCount values),
  /// without changing them. Refused: an unsupported function code (ILLEGAL_FUNCTION); an address
  /// range outside the map or any coil / discrete input (ILLEGAL_DATA_ADDRESS); a quantity of 0
  /// or over the Modbus limit, a value out of its register's range, or a new counter whose
  /// request block is incomplete or invalid (ILLEGAL_DATA_VALUE); a new counter while the last
  /// request is still being submitted (`busy`: SERVER_DEVICE_BUSY).
  [[nodiscard]] Decision Check(const Pdu& pdu, std::span<const uint16_t> holding, bool busy) const;

  [[nodiscard]] int station_count() const { return station_count_; }

 private:
  int station_count_;
};

/// The cell as the input registers show it.
struct CellStatus {
  uint16_t heartbeat = 0;
  uint16_t ack = 0;
  RequestStatus request_status = RequestStatus::kIdle;
  uint64_t mission_id = 0;
  uint16_t mission_state = 0;
  uint32_t task = 0, task_count = 0;
  bool telemetry_fresh = false;  ///< false: robot unknown, stop = 1, override 0, people unknown
  bool safety_connected = false;
  bool controller_connected = false;
  bool protective_stop = false;
  bool moving = false;
  double speed_override = 0;
  uint32_t people = 0;
  double min_separation_m = 0;  ///< +inf: nobody
  ErrorCode error = ErrorCode::kNone;
};

/// Writes `s` into `input` (ir::kCount registers), clamping every value to 16 bits. Fail-safe:
/// without fresh telemetry or without the safety monitor, stop = 1 and override = 0.
void EncodeInputRegisters(const CellStatus& s, std::span<uint16_t> input);

/// The idempotency key of request `counter` of gateway `gateway_id`: "<gateway_id>/<counter>".
std::string IdempotencyKey(const std::string& gateway_id, uint16_t counter);

}  // namespace ilot::plc
