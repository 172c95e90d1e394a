#!/usr/bin/env python3
"""Writes the generated seeds of tests/fuzz/corpus (README.md): small .ilotlog recordings.

The .npy seeds are written by hand-made headers below too; the LUT seeds come from
`ilotctl lut build` (README.md). A seed's first byte is the target's mode byte (1: the target
fixes the checksums; see ilotlog_fuzz.cc)."""
import os
import struct

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))


def npy(name, descr, shape, data, version=1):
    d = os.path.join(HERE, 'corpus', 'npy_fuzz')
    os.makedirs(d, exist_ok=True)
    if shape:
        sh = '(' + ', '.join(str(s) for s in shape) + (',)' if len(shape) == 1 else ')')
    else:
        sh = '()'
    hdr = "{'descr': '%s', 'fortran_order': False, 'shape': %s, }" % (descr, sh)
    pre = 10 if version == 1 else 12
    hdr += ' ' * (64 - (pre + len(hdr) + 1) % 64) + '\n'
    if version == 1:
        head = b'\x93NUMPY\x01\x00' + struct.pack('<H', len(hdr))
    else:
        head = b'\x93NUMPY' + bytes([version, 0]) + struct.pack('<I', len(hdr))
    with open(os.path.join(d, name), 'wb') as f:
        f.write(head + hdr.encode() + data)


def s(b):
    return struct.pack('<Q', len(b)) + b


def record(payload):
    return struct.pack('<IQQ', 0x4c444e42, len(payload), 0) + payload


def ilotlog(name, scenario, robot, records):
    d = os.path.join(HERE, 'corpus', 'ilotlog_fuzz')
    os.makedirs(d, exist_ok=True)
    with open(os.path.join(ROOT, scenario), 'rb') as f:
        yaml = f.read()
    with open(os.path.join(ROOT, robot), 'rb') as f:
        robot_yaml = f.read()
    body = b'ILOTRAW1' + struct.pack('<II', 1, 0) + s(scenario.encode()) + s(yaml) + s(robot_yaml)
    body += struct.pack('<Q', 0)  # header checksum: fixed by the target (mode byte 1)
    for r in records:
        body += record(r)
    with open(os.path.join(d, name), 'wb') as f:
        f.write(b'\x01' + body)


def frame(kind, sensor, stamp, data):
    return struct.pack('<IIq', kind, sensor, stamp) + data


def bundle(stamp, q, frames):
    p = struct.pack('<qI', stamp, 1 if q is not None else 0)
    if q is not None:
        p += struct.pack('<I', len(q)) + struct.pack('<%dd' % len(q), *q)
    p += struct.pack('<I', len(frames)) + b''.join(frames)
    return p


npy('u8_3d.npy', '|u1', (2, 3, 4), bytes(range(24)))
npy('f32_2d.npy', '<f4', (2, 3), struct.pack('<6f', 0, .2, .4, .6, .8, 1))
npy('i32_1d.npy', '<i4', (3,), struct.pack('<3i', 1, -2, 3))
npy('bool_2d.npy', '|b1', (2, 2), bytes([1, 0, 0, 1]))
npy('scalar.npy', '<i4', (), struct.pack('<i', 7))
npy('empty.npy', '|u1', (0, 3), b'')
npy('v2.npy', '<f4', (4,), struct.pack('<4f', 0, 1, 2, 3), version=2)
npy('v3.npy', '|u1', (3,), bytes([1, 2, 3]), version=3)
npy('u8_6d.npy', '|u1', (1, 1, 1, 1, 2, 1), bytes([0, 1]))

tof = frame(0, 0, 1000, struct.pack('<ii', 2, 2) + struct.pack('<4f', 1.0, 1.5, 0.0, 2.0))
rgb = frame(1, 1, 1000, struct.pack('<ii', 2, 1) + bytes([0, 0, 255, 0, 255, 0]))
lidar = frame(2, 2, 1000, struct.pack('<ddI', -1.0, 0.5, 3) + struct.pack('<3f', 1, 2, 0))
ilotlog('scara-table.ilotlog', 'scenarios/scara-table.yaml', 'robots/abb-irb910sc-3d.yaml',
        [bundle(0, [0.0, 0.1, 0.0, 0.0], []), bundle(1000, None, [tof, rgb, lidar]),
         bundle(2000, [0.1, 0.2, 0.0, 0.0], [lidar])])
ilotlog('cooking-island.ilotlog', 'scenarios/cooking-island.yaml', 'robots/ur5e.yaml',
        [bundle(5, [0.0] * 6, [tof])])
ilotlog('header-only.ilotlog', 'scenarios/scara-table.yaml', 'robots/abb-irb910sc-3d.yaml', [])
