// The PLC gateway's register map: request decoding, validation and status encoding.
#include "ilot/plc/register_map.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "absl/strings/str_cat.h"

namespace ilot::plc {
namespace {

uint16_t Be16(std::span<const uint8_t> p, size_t at) {
  return static_cast<uint16_t>((p[at] << 8) | p[at + 1]);
}

Decision Refuse(Exception e, std::string why) {
  Decision d;
  d.exception = e;
  d.why = std::move(why);
  return d;
}

// Modbus limits of one request (Modbus application protocol v1.1b3, 6.3 / 6.4 / 6.12).
constexpr uint16_t kMaxReadRegisters = 125;
constexpr uint16_t kMaxWriteRegisters = 123;

const char* HoldingName(uint16_t a) {
  switch (a) {
    case hr::kPick:
      return "pick station";
    case hr::kPlace:
      return "place station";
    case hr::kCycles:
      return "cycles";
    case hr::kPriority:
      return "priority";
    case hr::kCounter:
      return "request counter";
    case hr::kCommand:
      return "command";
    default:
      return "?";
  }
}

// The range [lo, hi] a holding register accepts.
std::pair<int, int> HoldingRange(uint16_t a, int stations) {
  switch (a) {
    case hr::kPick:
    case hr::kPlace:
      return {0, stations};
    case hr::kCycles:
      return {1, kMaxCycles};
    case hr::kPriority:
      return {0, kMaxPriority};
    case hr::kCommand:
      return {0, static_cast<int>(Command::kCancel)};
    default:
      return {0, 65535};
  }
}

Decision CheckRead(const Pdu& pdu, uint16_t size, const char* table) {
  if (pdu.count < 1 || pdu.count > kMaxReadRegisters) {
    return Refuse(Exception::kIllegalDataValue,
                  absl::StrCat("read of ", pdu.count, " registers (1..", kMaxReadRegisters, ")"));
  }
  if (pdu.address + pdu.count > size) {
    return Refuse(Exception::kIllegalDataAddress,
                  absl::StrCat(table, " ", pdu.address, "..", pdu.address + pdu.count - 1,
                               " outside 0..", size - 1));
  }
  return {};
}

}  // namespace

absl::StatusOr<Pdu> ParsePdu(std::span<const uint8_t> p) {
  if (p.empty()) return absl::InvalidArgumentError("pdu: empty");
  Pdu pdu;
  pdu.function = p[0];
  switch (pdu.function) {
    case fc::kReadCoils:
    case fc::kReadDiscreteInputs:
    case fc::kReadHolding:
    case fc::kReadInput:
    case fc::kWriteCoil:
    case fc::kWriteRegister:
      if (p.size() != 5) {
        return absl::InvalidArgumentError(
            absl::StrCat("pdu: function ", pdu.function, " has ", p.size(), " bytes, not 5"));
      }
      pdu.address = Be16(p, 1);
      if (pdu.function == fc::kWriteRegister) {
        pdu.count = 1;
        pdu.values = {Be16(p, 3)};
      } else if (pdu.function == fc::kWriteCoil) {
        pdu.count = 1;
      } else {
        pdu.count = Be16(p, 3);
      }
      return pdu;
    case fc::kWriteCoils:
    case fc::kWriteRegisters: {
      if (p.size() < 6) {
        return absl::InvalidArgumentError(
            absl::StrCat("pdu: function ", pdu.function, " truncated (", p.size(), " bytes)"));
      }
      pdu.address = Be16(p, 1);
      pdu.count = Be16(p, 3);
      const size_t bytes = p[5];
      const size_t want =
          pdu.function == fc::kWriteRegisters ? 2u * pdu.count : (pdu.count + 7u) / 8u;
      if (bytes != want || p.size() != 6 + bytes) {
        return absl::InvalidArgumentError(absl::StrCat(
            "pdu: byte count ", bytes, " for ", pdu.count, " values in ", p.size() - 6, " bytes"));
      }
      if (pdu.function == fc::kWriteRegisters) {
        for (size_t i = 0; i < pdu.count; ++i) pdu.values.push_back(Be16(p, 6 + 2 * i));
      }
      return pdu;
    }
    default:
      return pdu;
  }
}

Decision RegisterMap::Check(const Pdu& pdu, std::span<const uint16_t> holding, bool busy) const {
  switch (pdu.function) {
    case fc::kReadCoils:
    case fc::kReadDiscreteInputs:
    case fc::kWriteCoil:
    case fc::kWriteCoils:
      return Refuse(Exception::kIllegalDataAddress, "no coils or discrete inputs are mapped");
    case fc::kReadHolding:
      return CheckRead(pdu, hr::kCount, "holding registers");
    case fc::kReadInput:
      return CheckRead(pdu, ir::kCount, "input registers");
    case fc::kWriteRegister:
    case fc::kWriteRegisters:
      break;
    default:
      return Refuse(Exception::kIllegalFunction,
                    absl::StrCat("function code ", pdu.function, " not supported"));
  }
  if (pdu.count < 1 || pdu.count > kMaxWriteRegisters || pdu.values.size() != pdu.count) {
    return Refuse(Exception::kIllegalDataValue,
                  absl::StrCat("write of ", pdu.count, " registers (1..", kMaxWriteRegisters, ")"));
  }
  if (pdu.address + pdu.count > hr::kCount) {
    return Refuse(Exception::kIllegalDataAddress,
                  absl::StrCat("holding registers ", pdu.address, "..", pdu.address + pdu.count - 1,
                               " outside 0..", hr::kCount - 1, " (input registers are read-only)"));
  }
  if (holding.size() < hr::kCount) {
    return Refuse(Exception::kIllegalDataValue, "internal: holding registers missing");
  }
  std::vector<uint16_t> after(holding.begin(), holding.begin() + hr::kCount);
  bool counter_written = false, command_written = false;
  for (uint16_t i = 0; i < pdu.count; ++i) {
    const uint16_t a = pdu.address + i;
    const uint16_t v = pdu.values[i];
    const auto [lo, hi] = HoldingRange(a, station_count_);
    if (v < lo || v > hi) {
      return Refuse(
          Exception::kIllegalDataValue,
          absl::StrCat(HoldingName(a), " (register ", a, "): ", v, " outside ", lo, "..", hi));
    }
    after[a] = v;
    counter_written |= a == hr::kCounter;
    command_written |= a == hr::kCommand;
  }
  Decision d;
  if (counter_written && after[hr::kCounter] != holding[hr::kCounter] && after[hr::kCounter] != 0) {
    if (busy) {
      return Refuse(Exception::kServerBusy, "the last request is still being submitted");
    }
    for (uint16_t a : {hr::kPick, hr::kPlace}) {
      if (after[a] == 0) {
        return Refuse(Exception::kIllegalDataValue,
                      absl::StrCat("request ", after[hr::kCounter], ": ", HoldingName(a),
                                   " (register ", a, ") is 0 (none)"));
      }
    }
    if (after[hr::kCycles] < 1 || after[hr::kCycles] > kMaxCycles) {
      return Refuse(Exception::kIllegalDataValue,
                    absl::StrCat("request ", after[hr::kCounter], ": cycles ", after[hr::kCycles],
                                 " outside 1..", kMaxCycles));
    }
    d.submit = MissionRequest{.pick = after[hr::kPick] - 1,
                              .place = after[hr::kPlace] - 1,
                              .cycles = after[hr::kCycles],
                              .priority = after[hr::kPriority],
                              .counter = after[hr::kCounter]};
  }
  if (command_written) d.command = static_cast<Command>(after[hr::kCommand]);
  return d;
}

void EncodeInputRegisters(const CellStatus& s, std::span<uint16_t> in) {
  if (in.size() < ir::kCount) return;
  auto clamp16 = [](double v) -> uint16_t {
    if (!(v > 0)) return 0;  // also NaN
    return v >= 65535.0 ? uint16_t{65535} : static_cast<uint16_t>(std::lround(v));
  };
  const bool safe_data = s.telemetry_fresh && s.safety_connected;
  in[ir::kHeartbeat] = s.heartbeat;
  in[ir::kAck] = s.ack;
  in[ir::kRequestStatus] = static_cast<uint16_t>(s.request_status);
  in[ir::kMissionIdHigh] = static_cast<uint16_t>((s.mission_id >> 16) & 0xFFFF);
  in[ir::kMissionIdLow] = static_cast<uint16_t>(s.mission_id & 0xFFFF);
  in[ir::kMissionState] = s.mission_state;
  in[ir::kTask] = static_cast<uint16_t>(std::min<uint32_t>(s.task, 65535));
  in[ir::kTaskCount] = static_cast<uint16_t>(std::min<uint32_t>(s.task_count, 65535));
  RobotState robot = RobotState::kUnknown;
  if (s.telemetry_fresh && s.protective_stop) {
    robot = RobotState::kProtectiveStop;
  } else if (s.telemetry_fresh && s.controller_connected) {
    robot = s.moving ? RobotState::kMoving : RobotState::kStopped;
  }
  in[ir::kRobotState] = static_cast<uint16_t>(robot);
  in[ir::kSpeedOverride] =
      safe_data ? clamp16(std::clamp(s.speed_override, 0.0, 1.0) * 1000.0) : uint16_t{0};
  in[ir::kPeople] =
      s.telemetry_fresh ? static_cast<uint16_t>(std::min<uint32_t>(s.people, 65534)) : kUnknown16;
  in[ir::kStop] = (!safe_data || s.protective_stop) ? 1 : 0;
  in[ir::kSeparationMm] = !safe_data ? uint16_t{0}
                          : std::isinf(s.min_separation_m)
                              ? kUnknown16
                              : std::min<uint16_t>(clamp16(s.min_separation_m * 1000.0), 65534);
  in[ir::kError] = static_cast<uint16_t>(s.error);
  in[ir::kLinks] = static_cast<uint16_t>((s.telemetry_fresh ? 1 : 0) |
                                         (s.telemetry_fresh && s.safety_connected ? 2 : 0) |
                                         (s.telemetry_fresh && s.controller_connected ? 4 : 0));
}

std::string IdempotencyKey(const std::string& gateway_id, uint16_t counter) {
  return absl::StrCat(gateway_id, "/", counter);
}

}  // namespace ilot::plc
