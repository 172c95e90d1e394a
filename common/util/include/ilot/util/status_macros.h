// Status propagation macros (absl has none in Debian 12's version).
//   ILOT_ASSIGN_OR_RETURN(auto robot, RobotModel::Load(path));   // declares or assigns
//   ILOT_RETURN_IF_ERROR(robot.Attach(part));
#pragma once
#include <utility>

#include "absl/status/status.h"

#define ILOT_STATUS_CONCAT_INNER(a, b) a##b
#define ILOT_STATUS_CONCAT(a, b) ILOT_STATUS_CONCAT_INNER(a, b)
#define ILOT_ASSIGN_OR_RETURN_IMPL(tmp, lhs, expr) \
  auto tmp = (expr);                               \
  if (!tmp.ok()) return tmp.status();              \
  lhs = *std::move(tmp)
#define ILOT_ASSIGN_OR_RETURN(lhs, expr) \
  ILOT_ASSIGN_OR_RETURN_IMPL(ILOT_STATUS_CONCAT(status_or_, __LINE__), lhs, expr)
#define ILOT_RETURN_IF_ERROR(expr)                                    \
  do {                                                                \
    if (absl::Status status_ = (expr); !status_.ok()) return status_; \
  } while (0)
