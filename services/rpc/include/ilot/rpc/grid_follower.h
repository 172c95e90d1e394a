// Follows a perception service's GridUpdates stream (a snapshot, then the deltas) for as long as
// the returned follower lives, reconnecting with backoff (rpc::StreamFollower): how cspace and
// planning mirror perception's semantic grid.
//   auto f = rpc::FollowGridUpdates("planning", rpc::MakeChannel(addr, *credentials), addr,
//                                   [&](const v1::GridDelta& d) { ... });  // follower's thread
#pragma once
#include <memory>
#include <string>

#include "ilot/rpc/stream_follower.h"
#include "ilot/v1/perception.grpc.pb.h"

namespace ilot::rpc {

inline std::unique_ptr<StreamFollower<v1::GridDelta>> FollowGridUpdates(
    const std::string& log_name, std::shared_ptr<grpc::Channel> channel, const std::string& address,
    typename StreamFollower<v1::GridDelta>::OnMessage on_delta) {
  std::shared_ptr<v1::PerceptionService::Stub> perception =
      v1::PerceptionService::NewStub(std::move(channel));
  return std::make_unique<StreamFollower<v1::GridDelta>>(
      log_name, "perception GridUpdates at " + address,
      [perception](grpc::ClientContext* ctx) {
        return perception->GridUpdates(ctx, v1::SubscribeRequest());
      },
      std::move(on_delta));
}

}  // namespace ilot::rpc
