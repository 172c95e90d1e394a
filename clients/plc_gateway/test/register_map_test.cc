// The PLC gateway's register map without a network: PDU decoding, the decision on every kind of
// request (accepted, refused with which exception, what it triggers) and the status encoding.
#include "ilot/plc/register_map.h"

#include <gtest/gtest.h>

#include <array>
#include <limits>

namespace ilot::plc {
namespace {

std::vector<uint8_t> WriteMultiple(uint16_t address, std::vector<uint16_t> values) {
  std::vector<uint8_t> p = {fc::kWriteRegisters,
                            static_cast<uint8_t>(address >> 8),
                            static_cast<uint8_t>(address & 0xFF),
                            static_cast<uint8_t>(values.size() >> 8),
                            static_cast<uint8_t>(values.size() & 0xFF),
                            static_cast<uint8_t>(2 * values.size())};
  for (uint16_t v : values) {
    p.push_back(static_cast<uint8_t>(v >> 8));
    p.push_back(static_cast<uint8_t>(v & 0xFF));
  }
  return p;
}

Pdu Write(uint16_t address, std::vector<uint16_t> values) {
  auto pdu = ParsePdu(WriteMultiple(address, std::move(values)));
  EXPECT_TRUE(pdu.ok()) << pdu.status();
  return *pdu;
}

Pdu Read(uint8_t function, uint16_t address, uint16_t count) {
  Pdu p;
  p.function = function;
  p.address = address;
  p.count = count;
  return p;
}

// Holding registers as after the gateway starts: cycles 1, everything else 0.
std::array<uint16_t, hr::kCount> Fresh() { return {0, 0, 1, 0, 0, 0}; }

TEST(ParsePdu, DecodesWritesAndReads) {
  auto multi = ParsePdu(WriteMultiple(0, {1, 2, 3, 50, 7}));
  ASSERT_TRUE(multi.ok()) << multi.status();
  EXPECT_EQ(multi->function, fc::kWriteRegisters);
  EXPECT_EQ(multi->address, 0);
  EXPECT_EQ(multi->count, 5);
  EXPECT_EQ(multi->values, (std::vector<uint16_t>{1, 2, 3, 50, 7}));

  const std::vector<uint8_t> single = {fc::kWriteRegister, 0x00, 0x04, 0x12, 0x34};
  auto s = ParsePdu(single);
  ASSERT_TRUE(s.ok());
  EXPECT_EQ(s->address, 4);
  EXPECT_EQ(s->values, (std::vector<uint16_t>{0x1234}));

  const std::vector<uint8_t> read = {fc::kReadInput, 0x00, 0x02, 0x00, 0x0D};
  auto r = ParsePdu(read);
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(r->address, 2);
  EXPECT_EQ(r->count, 13);
  EXPECT_TRUE(r->values.empty());
}

TEST(ParsePdu, RefusesMalformed) {
  EXPECT_FALSE(ParsePdu(std::vector<uint8_t>{}).ok());
  EXPECT_FALSE(ParsePdu(std::vector<uint8_t>{fc::kReadHolding, 0, 0, 0}).ok());  // truncated
  auto bad_count = WriteMultiple(0, {1, 2});
  bad_count[5] = 3;  // byte count disagrees with the quantity
  EXPECT_FALSE(ParsePdu(bad_count).ok());
  auto short_data = WriteMultiple(0, {1, 2});
  short_data.pop_back();
  EXPECT_FALSE(ParsePdu(short_data).ok());
  // An unknown function decodes to its code; Check refuses it.
  auto odd = ParsePdu(std::vector<uint8_t>{0x2B, 0x0E, 0x01, 0x00});
  ASSERT_TRUE(odd.ok());
  EXPECT_EQ(odd->function, 0x2B);
}

TEST(RegisterMap, AValidRequestBlockWithANewCounterSubmitsOnce) {
  const RegisterMap dut(3);
  auto holding = Fresh();
  const Decision d = dut.Check(Write(hr::kPick, {2, 3, 4, 60, 9}), holding, false);
  ASSERT_EQ(d.exception, Exception::kNone) << d.why;
  ASSERT_TRUE(d.submit.has_value());
  EXPECT_EQ(d.submit->pick, 1);  // 1-based register, 0-based index
  EXPECT_EQ(d.submit->place, 2);
  EXPECT_EQ(d.submit->cycles, 4);
  EXPECT_EQ(d.submit->priority, 60);
  EXPECT_EQ(d.submit->counter, 9);
  EXPECT_EQ(d.command, Command::kNone);

  // The same counter written again (as applied): no second submit.
  holding = {2, 3, 4, 60, 9, 0};
  const Decision again = dut.Check(Write(hr::kPick, {2, 3, 4, 60, 9}), holding, false);
  EXPECT_EQ(again.exception, Exception::kNone);
  EXPECT_FALSE(again.submit.has_value());
  // Only the counter, a new value: the stored block is submitted.
  const Decision next = dut.Check(Write(hr::kCounter, {10}), holding, false);
  ASSERT_TRUE(next.submit.has_value());
  EXPECT_EQ(next.submit->counter, 10);
  EXPECT_EQ(next.submit->cycles, 4);
  // Counter back to 0: accepted, nothing submitted.
  EXPECT_FALSE(dut.Check(Write(hr::kCounter, {0}), holding, false).submit.has_value());
  // Block fields without the counter: accepted, nothing submitted.
  const Decision fields = dut.Check(Write(hr::kPick, {1, 1}), holding, false);
  EXPECT_EQ(fields.exception, Exception::kNone);
  EXPECT_FALSE(fields.submit.has_value());
}

TEST(RegisterMap, BadValuesAreIllegalDataValue) {
  const RegisterMap dut(2);
  const auto holding = Fresh();
  struct Case {
    uint16_t address;
    std::vector<uint16_t> values;
    const char* what;
  };
  for (const Case& c : std::vector<Case>{
           {hr::kPick, {3}, "pick"},  // 2 stations
           {hr::kPlace, {65535}, "place"},
           {hr::kCycles, {0}, "cycles"},
           {hr::kCycles, {kMaxCycles + 1}, "cycles"},
           {hr::kPriority, {101}, "priority"},
           {hr::kCommand, {4}, "command"},
           {hr::kPick, {1, 2, 1, 0, 7, 9}, "command"},    // the command spoils the whole write
           {hr::kPick, {0, 2, 1, 0, 7}, "pick station"},  // counter with pick "none"
           {hr::kPick, {1, 0, 1, 0, 7}, "place station"},
       }) {
    const Decision d = dut.Check(Write(c.address, c.values), holding, false);
    EXPECT_EQ(d.exception, Exception::kIllegalDataValue) << c.what;
    EXPECT_FALSE(d.submit.has_value()) << c.what;
    EXPECT_NE(d.why.find(c.what), std::string::npos) << d.why;
  }
  // Quantity 0 / over the limit.
  Pdu none = Read(fc::kWriteRegisters, 0, 0);
  EXPECT_EQ(dut.Check(none, holding, false).exception, Exception::kIllegalDataValue);
  EXPECT_EQ(dut.Check(Read(fc::kReadHolding, 0, 0), holding, false).exception,
            Exception::kIllegalDataValue);
  EXPECT_EQ(dut.Check(Read(fc::kReadInput, 0, 126), holding, false).exception,
            Exception::kIllegalDataValue);
}

TEST(RegisterMap, OutsideTheMapIsIllegalDataAddress) {
  const RegisterMap dut(2);
  const auto holding = Fresh();
  EXPECT_EQ(dut.Check(Write(hr::kCount, {1}), holding, false).exception,
            Exception::kIllegalDataAddress);
  EXPECT_EQ(dut.Check(Write(hr::kCommand, {1, 1}), holding, false).exception,
            Exception::kIllegalDataAddress);  // runs past the last register
  EXPECT_EQ(dut.Check(Write(100, {1}), holding, false).exception, Exception::kIllegalDataAddress);
  EXPECT_EQ(dut.Check(Read(fc::kReadHolding, 0, hr::kCount + 1), holding, false).exception,
            Exception::kIllegalDataAddress);
  EXPECT_EQ(dut.Check(Read(fc::kReadInput, ir::kCount - 1, 2), holding, false).exception,
            Exception::kIllegalDataAddress);
  EXPECT_EQ(dut.Check(Read(fc::kReadCoils, 0, 1), holding, false).exception,
            Exception::kIllegalDataAddress);
  EXPECT_EQ(dut.Check(Read(fc::kWriteCoil, 0, 1), holding, false).exception,
            Exception::kIllegalDataAddress);
  // Valid reads.
  EXPECT_EQ(dut.Check(Read(fc::kReadHolding, 0, hr::kCount), holding, false).exception,
            Exception::kNone);
  EXPECT_EQ(dut.Check(Read(fc::kReadInput, 0, ir::kCount), holding, false).exception,
            Exception::kNone);
}

TEST(RegisterMap, UnsupportedFunctionsAndBusy) {
  const RegisterMap dut(2);
  const auto holding = Fresh();
  EXPECT_EQ(dut.Check(Read(0x17, 0, 1), holding, false).exception, Exception::kIllegalFunction);
  EXPECT_EQ(dut.Check(Read(0x16, 0, 1), holding, false).exception, Exception::kIllegalFunction);
  // A new counter while the last request is being submitted.
  const Decision busy = dut.Check(Write(hr::kPick, {1, 2, 1, 0, 3}), holding, true);
  EXPECT_EQ(busy.exception, Exception::kServerBusy);
  EXPECT_FALSE(busy.submit.has_value());
  // A command while busy is fine.
  const Decision cmd = dut.Check(Write(hr::kCommand, {3}), holding, true);
  EXPECT_EQ(cmd.exception, Exception::kNone);
  EXPECT_EQ(cmd.command, Command::kCancel);
}

TEST(EncodeInputRegisters, FreshTelemetry) {
  CellStatus s;
  s.heartbeat = 77;
  s.ack = 9;
  s.request_status = RequestStatus::kAccepted;
  s.mission_id = 0x12345678;
  s.mission_state = 2;
  s.task = 3;
  s.task_count = 5;
  s.telemetry_fresh = true;
  s.safety_connected = true;
  s.controller_connected = true;
  s.moving = true;
  s.speed_override = 0.4567;
  s.people = 2;
  s.min_separation_m = 1.2345;
  s.error = ErrorCode::kCommandRefused;
  std::array<uint16_t, ir::kCount> in{};
  EncodeInputRegisters(s, in);
  EXPECT_EQ(in[ir::kHeartbeat], 77);
  EXPECT_EQ(in[ir::kAck], 9);
  EXPECT_EQ(in[ir::kRequestStatus], 2);
  EXPECT_EQ(in[ir::kMissionIdHigh], 0x1234);
  EXPECT_EQ(in[ir::kMissionIdLow], 0x5678);
  EXPECT_EQ(in[ir::kMissionState], 2);
  EXPECT_EQ(in[ir::kTask], 3);
  EXPECT_EQ(in[ir::kTaskCount], 5);
  EXPECT_EQ(in[ir::kRobotState], static_cast<uint16_t>(RobotState::kMoving));
  EXPECT_EQ(in[ir::kSpeedOverride], 457);
  EXPECT_EQ(in[ir::kPeople], 2);
  EXPECT_EQ(in[ir::kStop], 0);
  EXPECT_EQ(in[ir::kSeparationMm], 1235);
  EXPECT_EQ(in[ir::kError], 4);
  EXPECT_EQ(in[ir::kLinks], 7);

  s.min_separation_m = std::numeric_limits<double>::infinity();
  s.protective_stop = true;
  EncodeInputRegisters(s, in);
  EXPECT_EQ(in[ir::kSeparationMm], kUnknown16);
  EXPECT_EQ(in[ir::kStop], 1);
  EXPECT_EQ(in[ir::kRobotState], static_cast<uint16_t>(RobotState::kProtectiveStop));
  s.min_separation_m = 100.0;  // 100 m: clamped below "nobody"
  EncodeInputRegisters(s, in);
  EXPECT_EQ(in[ir::kSeparationMm], 65534);
}

TEST(EncodeInputRegisters, FailSafeWithoutSafetyData) {
  CellStatus s;
  s.speed_override = 1.0;
  s.min_separation_m = 3.0;
  s.people = 1;
  s.safety_connected = true;
  s.controller_connected = true;
  std::array<uint16_t, ir::kCount> in{};
  EncodeInputRegisters(s, in);  // telemetry not fresh
  EXPECT_EQ(in[ir::kStop], 1);
  EXPECT_EQ(in[ir::kSpeedOverride], 0);
  EXPECT_EQ(in[ir::kSeparationMm], 0);
  EXPECT_EQ(in[ir::kPeople], kUnknown16);
  EXPECT_EQ(in[ir::kRobotState], static_cast<uint16_t>(RobotState::kUnknown));
  EXPECT_EQ(in[ir::kLinks], 0);
  s.telemetry_fresh = true;
  s.safety_connected = false;  // the mission service sees no safety monitor
  EncodeInputRegisters(s, in);
  EXPECT_EQ(in[ir::kStop], 1);
  EXPECT_EQ(in[ir::kSpeedOverride], 0);
  EXPECT_EQ(in[ir::kRobotState], static_cast<uint16_t>(RobotState::kStopped));
  EXPECT_EQ(in[ir::kLinks], 5);
}

TEST(IdempotencyKey, GatewayAndCounter) {
  EXPECT_EQ(IdempotencyKey("line-3", 42), "line-3/42");
  EXPECT_NE(IdempotencyKey("a", 1), IdempotencyKey("b", 1));
}

}  // namespace
}  // namespace ilot::plc
