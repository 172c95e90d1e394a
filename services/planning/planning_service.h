// gRPC adapter of the planning service: C-space updates (subscribed from cspace) and goal/state
// calls -> replan::Replanner -> Trajectory stream. The planning itself lives in common/replan.
#pragma once
#include <prometheus/counter.h>
#include <prometheus/histogram.h>
#include <prometheus/registry.h>

#include <atomic>
#include <condition_variable>
#include <mutex>
#include <optional>
#include <thread>

#include "ilot/replan/replanner.h"
#include "ilot/rpc/latest_stream.h"
#include "ilot/v1/cspace.grpc.pb.h"
#include "ilot/v1/planning.grpc.pb.h"

namespace ilot::planningsvc {

class PlanningServiceImpl final : public v1::PlanningService::Service {
 public:
  PlanningServiceImpl(robot::RobotModel robot, replan::Replanner replanner,
                      std::string cspace_address, prometheus::Registry& registry);
  ~PlanningServiceImpl() override;  ///< stops the C-space subscription

  grpc::Status SetGoal(grpc::ServerContext* ctx, const v1::SetGoalRequest* req,
                       v1::SetGoalResponse* resp) override;
  grpc::Status SetRobotState(grpc::ServerContext* ctx, const v1::RobotState* req,
                             v1::SetRobotStateResponse* resp) override;
  grpc::Status Trajectories(grpc::ServerContext* ctx, const v1::SubscribeTrajectoriesRequest* req,
                            grpc::ServerWriter<v1::Trajectory>* writer) override;
  grpc::Status GetStatus(grpc::ServerContext* ctx, const v1::GetPlanningStatusRequest* req,
                         v1::PlanningStatus* resp) override;
  void Close();

 private:
  void SubscribeLoop();
  /// Replans on the current maps and publishes; mu_ held.
  void ReplanLocked();

  robot::RobotModel robot_;
  std::string cspace_address_;
  std::mutex mu_;
  std::condition_variable cv_;
  replan::Replanner replanner_;
  std::optional<Eigen::VectorXd> goal_, state_;
  bool have_maps_ = false;
  v1::StreamHeader last_source_;
  uint64_t cspace_seq_ = 0, cspace_updates_ = 0, seq_ = 0;
  std::string last_status_;
  rpc::LatestStream<v1::Trajectory> trajectories_;
  std::atomic<bool> closed_{false};
  std::atomic<bool> connected_{false};
  std::unique_ptr<grpc::ClientContext> sub_ctx_;
  std::thread sub_thread_;
  prometheus::Histogram& replan_ms_;
  prometheus::Family<prometheus::Counter>& outcomes_;
  prometheus::Family<prometheus::Counter>& rejected_;
};

}  // namespace ilot::planningsvc
