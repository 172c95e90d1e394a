// Conversions between the mission protos (mission.proto) and common/mission's values, with the
// checks only the wire needs (enum ranges, page tokens); the rest of the validation is
// common/mission's (validate.h).
#pragma once
#include "absl/status/statusor.h"
#include "ilot/mission/mission.h"
#include "ilot/v1/mission.pb.h"

namespace ilot::missionsvc {

mission::MissionRequest FromProto(const v1::SubmitMissionRequest& req);
void ToProto(const mission::Mission& m, v1::Mission* out);
void ToProto(const mission::Event& e, v1::MissionEvent* out);
/// The states of a List request; InvalidArgument naming states[i] for an unknown value.
absl::StatusOr<std::vector<mission::State>> StatesFromProto(const v1::ListMissionsRequest& req);
/// The id a page token stands for ("" -> 0); InvalidArgument naming page_token otherwise.
absl::StatusOr<uint64_t> ParsePageToken(const std::string& token);
std::string PageToken(uint64_t after_id);

}  // namespace ilot::missionsvc
