#!/usr/bin/env python3
"""Every unary gRPC client call in services/, clients/ and bench/ sets a deadline.

For each `grpc::ClientContext NAME;` the first RPC made with `&NAME` (within 40 lines) is looked
up in the protos: a unary method needs `rpc::SetDeadline(NAME, ...)`, `NAME.set_deadline(...)`
or a `deadline(NAME)` helper between the declaration and the call; a streaming method relies on
keepalive instead (services/rpc/README.md, Limits). Prints each offence; exit 1 if any.
  check_deadlines.py SOURCE_DIR
"""
import glob
import os
import re
import sys

root = sys.argv[1] if len(sys.argv) > 1 else "."
unary, streaming = set(), set()
rpc_re = re.compile(r"rpc\s+(\w+)\s*\(\s*(stream\s+)?[\w.]+\s*\)\s*returns\s*\(\s*(stream\s+)?")
for proto in glob.glob(os.path.join(root, "proto", "**", "*.proto"), recursive=True):
    for m in rpc_re.finditer(open(proto).read()):
        (streaming if m.group(2) or m.group(3) else unary).add(m.group(1))
unary.add("Check")  # grpc.health.v1.Health (not among ilot's protos)
streaming.update({"Watch", "ServerReflectionInfo"})
if not unary:
    sys.exit(f"no rpc found under {root}/proto")

bad, checked = [], 0
sources = []
for d in ("services", "clients", "bench"):
    for ext in ("cc", "h"):
        sources += glob.glob(os.path.join(root, d, "**", "*." + ext), recursive=True)
for path in sorted(sources):
    if path.endswith("_test.cc") or "/test/" in path:
        continue
    lines = open(path, errors="replace").read().split("\n")
    for i, line in enumerate(lines):
        m = re.search(r"grpc::ClientContext\s+(\w+)\s*;", line)
        if not m:
            continue
        var = m.group(1)
        window = "\n".join(lines[i : i + 40])
        call = re.search(r"(\w+)\(\s*&" + var + r"\b", window)
        if not call or call.group(1) not in unary | streaming:
            continue
        checked += 1
        if call.group(1) in streaming and call.group(1) not in unary:
            continue
        before = window[: call.start()]
        if re.search(
            r"SetDeadline\(\s*" + var + r"\b|" + var + r"\.set_deadline\(|deadline\(\s*" + var + r"\s*\)",
            before,
        ):
            continue
        bad.append(f"{os.path.relpath(path, root)}:{i + 1}: {call.group(1)} without a deadline")

for b in bad:
    print(b)
print(f"{checked} client calls checked, {len(bad)} unary without a deadline")
sys.exit(1 if bad or checked == 0 else 0)
