#!/usr/bin/python3
"""The mission API driven from Python with Debian's python3-grpcio, as an MES integrator in
another language would: stubs generated from the same protos (protoc + grpc_python_plugin),
mutual TLS as role mes. The mission service runs alone (no safety monitor: nothing may start, so
every mission stays where the calls put it), on a fresh database:
  submit (idempotency key), bad requests naming the field, roles, list with filters and paging,
  hold / resume / cancel, Watch replay with after_sequence across a kill -9 of the service.
Usage: mission_python_test.py BIN_DIR TLS_DIR SOURCE_DIR"""
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def main():
    bin_dir, tls_dir, src = sys.argv[1:4]
    work = tempfile.mkdtemp(prefix="ilot_mission_py_")
    gen = os.path.join(work, "gen")
    os.makedirs(gen)
    subprocess.run(["protoc", "--proto_path=" + os.path.join(src, "proto"),
                    "--python_out=" + gen, "--grpc_python_out=" + gen,
                    "--plugin=protoc-gen-grpc_python=" + shutil.which("grpc_python_plugin"),
                    "ilot/v1/mission.proto", "ilot/v1/auth.proto", "ilot/v1/common.proto",
                    "ilot/v1/planning.proto", "ilot/v1/safety.proto"], check=True)
    sys.path.insert(0, gen)
    import grpc  # noqa: E402  (Debian's python3-grpcio)
    from ilot.v1 import common_pb2, mission_pb2 as pb, mission_pb2_grpc as rpc  # noqa: E402

    port, metrics = free_port(), free_port()
    db = os.path.join(work, "cell.db")
    argv = [os.path.join(bin_dir, "mission"), "--scenario",
            os.path.join(src, "scenarios", "scara-table.yaml"), "--db", db,
            "--listen", "127.0.0.1:%d" % port, "--metrics-listen", "127.0.0.1:%d" % metrics,
            "--tls-dir", tls_dir, "--safety", "127.0.0.1:%d" % free_port()]
    log = open(os.path.join(work, "mission.log"), "w")
    proc = subprocess.Popen(argv, stderr=log)

    def channel(identity):
        def read(name):
            with open(os.path.join(tls_dir, name), "rb") as f:
                return f.read()
        creds = grpc.ssl_channel_credentials(read("ca.pem"), read(identity + ".key"),
                                             read(identity + ".pem"))
        return grpc.secure_channel("127.0.0.1:%d" % port, creds,
                                   options=[("grpc.ssl_target_name_override", "localhost")])

    failures = []

    def check(cond, what):
        if not cond:
            failures.append(what)
            print("FAIL:", what)

    def wait_up():
        for _ in range(200):
            try:
                rpc.MissionServiceStub(channel("mes")).List(pb.ListMissionsRequest(), timeout=1)
                return
            except grpc.RpcError:
                time.sleep(0.1)
        raise SystemExit("mission service did not come up:\n" + open(log.name).read())

    try:
        wait_up()
        mes = rpc.MissionServiceStub(channel("mes"))

        def stations(*pairs, key=""):
            return pb.SubmitMissionRequest(
                tasks=[pb.PickPlaceTask(pick=pb.Target(station=a), place=pb.Target(station=b))
                       for a, b in pairs], idempotency_key=key, priority=5)

        r = mes.Submit(stations(("pick", "place"), ("place", "pick"), key="py-order-1"), timeout=5)
        check(r.created and r.mission.state == pb.MISSION_STATE_QUEUED, "first submit queued")
        check(len(r.mission.tasks) == 2 and r.mission.tasks[0].pick_station == "pick",
              "tasks stored")
        first = r.mission.id
        again = mes.Submit(stations(("pick", "place"), ("place", "pick"), key="py-order-1"),
                           timeout=5)
        check(not again.created and again.mission.id == first, "same key, same mission")
        try:
            mes.Submit(stations(("pick", "oven")), timeout=5)
            check(False, "unknown station accepted")
        except grpc.RpcError as e:
            check(e.code() == grpc.StatusCode.INVALID_ARGUMENT, "unknown station code")
            check(e.details().startswith("tasks[0].place.station:"), "field named: " + e.details())
        try:
            mes.Submit(stations(("pick", "place"), key="py-order-1"), timeout=5)
            check(False, "key reuse with another request accepted")
        except grpc.RpcError as e:
            check(e.code() == grpc.StatusCode.ALREADY_EXISTS, "key conflict code")
        bad = pb.SubmitMissionRequest(tasks=[pb.PickPlaceTask(
            pick=pb.Target(joints={"values": [0.0, float("nan"), 0.0, 0.0]}),
            place=pb.Target(station="place"))])
        try:
            mes.Submit(bad, timeout=5)
            check(False, "NaN accepted")
        except grpc.RpcError as e:
            check(e.details().startswith("tasks[0].pick.joints[1] (q2):"), e.details())
        unreachable = pb.SubmitMissionRequest(tasks=[pb.PickPlaceTask(
            pick=pb.Target(position_m=common_pb2.Vec3(x=5.0, y=0.0, z=0.0)),
            place=pb.Target(station="place"))])
        try:
            mes.Submit(unreachable, timeout=10)
            check(False, "unreachable position accepted")
        except grpc.RpcError as e:
            check(e.code() == grpc.StatusCode.INVALID_ARGUMENT and
                  e.details().startswith("tasks[0].pick.position_m: unreachable"), e.details())
        try:
            rpc.MissionServiceStub(channel("planning")).Submit(stations(("pick", "place")),
                                                                timeout=5)
            check(False, "a service submitted")
        except grpc.RpcError as e:
            check(e.code() == grpc.StatusCode.PERMISSION_DENIED, "role service may not submit")

        second = mes.Submit(stations(("place", "pick")), timeout=5).mission.id
        third = mes.Submit(stations(("pick", "place")), timeout=5).mission.id
        check(mes.Hold(pb.HoldMissionRequest(id=second, reason="py hold"), timeout=5).state
              == pb.MISSION_STATE_HELD, "hold")
        try:
            mes.Hold(pb.HoldMissionRequest(id=second), timeout=5)
            check(False, "double hold accepted")
        except grpc.RpcError as e:
            check(e.code() == grpc.StatusCode.FAILED_PRECONDITION, "double hold refused")
        check(mes.Resume(pb.ResumeMissionRequest(id=second), timeout=5).state
              == pb.MISSION_STATE_QUEUED, "resume queues again")
        check(mes.Cancel(pb.CancelMissionRequest(id=third, reason="py"), timeout=5).state
              == pb.MISSION_STATE_CANCELLED, "cancel")
        page = mes.List(pb.ListMissionsRequest(page_size=2), timeout=5)
        check([m.id for m in page.missions] == [first, second] and page.next_page_token,
              "first page")
        page2 = mes.List(pb.ListMissionsRequest(page_size=2, page_token=page.next_page_token),
                         timeout=5)
        check([m.id for m in page2.missions] == [third] and not page2.next_page_token,
              "last page")
        queued = mes.List(pb.ListMissionsRequest(states=[pb.MISSION_STATE_QUEUED]), timeout=5)
        check([m.id for m in queued.missions] == [first, second], "state filter")
        try:
            mes.List(pb.ListMissionsRequest(page_token="garbage"), timeout=5)
            check(False, "bad page token accepted")
        except grpc.RpcError as e:
            check(e.details().startswith("page_token:"), e.details())

        def watch(after, count, stub=mes):
            got = []
            stream = stub.Watch(pb.WatchMissionsRequest(after_sequence=after), timeout=3)
            try:
                for e in stream:
                    got.append(e)
                    if len(got) == count:
                        stream.cancel()
                        break
            except grpc.RpcError as e:
                if e.code() not in (grpc.StatusCode.DEADLINE_EXCEEDED, grpc.StatusCode.CANCELLED):
                    raise
            return got

        # 3 submits + hold + resume + cancel = 6 events.
        part1 = watch(0, 4)
        check([e.header.sequence for e in part1] == [1, 2, 3, 4], "replay from 0")
        proc.send_signal(signal.SIGKILL)
        proc.wait()
        proc = subprocess.Popen(argv, stderr=log)
        wait_up()
        mes = rpc.MissionServiceStub(channel("mes"))
        part2 = watch(part1[-1].header.sequence, 10)  # ends on the deadline: only 2 remain
        check([e.header.sequence for e in part2] == [5, 6], "reconnect: the rest, once each")
        check(part2[-1].type == pb.MISSION_EVENT_TYPE_CANCELLED, "last event is the cancel")
        check(mes.Get(pb.GetMissionRequest(id=first), timeout=5).state == pb.MISSION_STATE_QUEUED,
              "state survives kill -9")
        fourth = mes.Submit(stations(("pick", "place")), timeout=5).mission.id
        check(fourth == third + 1, "ids go on")
        part3 = watch(part2[-1].header.sequence, 1)
        check([e.header.sequence for e in part3] == [7], "sequence goes on after the restart")
    finally:
        proc.send_signal(signal.SIGTERM)
        try:
            proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            proc.kill()
            failures.append("no clean SIGTERM shutdown")
    if failures:
        print(open(log.name).read())
        print("%d failures" % len(failures))
        return 1
    shutil.rmtree(work, ignore_errors=True)
    print("mission_python_test: all checks passed")
    return 0


if __name__ == "__main__":
    sys.exit(main())
