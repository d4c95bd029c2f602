#!/usr/bin/env python3
"""Writes the reproducers of tests/fuzz/repro/ from the generated seeds (README.md here).

    make_repro.py SEEDS_DIR      (SEEDS_DIR = build/fuzz/seeds, from `make fuzz-build`)
Each one is a valid seed with one field changed, so that it is small and its cause obvious.
"""
import os
import struct
import sys

here = os.path.dirname(os.path.abspath(__file__))
seeds = sys.argv[1] if len(sys.argv) > 1 else "build/fuzz/seeds"


def seed(t, name):
    with open(os.path.join(seeds, t, name), "rb") as f:
        return bytearray(f.read())


def put(t, name, data):
    os.makedirs(os.path.join(here, t), exist_ok=True)
    with open(os.path.join(here, t, name), "wb") as f:
        f.write(bytes(data))


# dat_sensor_t: num_neighbors at byte 33 (hash 8, run 4, step 8, t 8, agent 4, dim 1)
s = seed("sensor", "ident-step0")            # 2 neighbours, 210 bytes
put("sensor", "truncated-after-rel-pos-row", s[:34 + 8 + 24 + 4])   # leak: neighbor[], rel_pos, rows
s2 = bytearray(s)
s2[33] = 0xFF                                                # num_neighbors = -1
put("sensor", "negative-num-neighbors", s2)                  # malloc(4 * -1) = malloc(2^64 - 4)

# dat_event_t: hash 8, run 4, step 8, then string kind (int32 length incl. NUL, bytes), string reason
e = seed("event", "end")
kind_end = 20 + 4 + 4                                        # "end\0"
put("event", "unterminated-kind", e[:20] + struct.pack(">i", 3) + b"end" + e[kind_end:])
put("event", "zero-length-reason", e[:kind_end] + struct.pack(">i", 0))  # malloc(0), no '\0'; strlen reads on
put("event", "huge-reason-length", e[:kind_end] + struct.pack(">i", 0x10000000))  # 256 MiB malloc, leaked

# dat_hello_t: hash 8, run 4, agent 4, pid 4, algorithm 1, dim 1, num_neighbors 1 (byte 22), neighbor 4n, arith
h = seed("hello", "agent0")                                  # arith "double"
arith_at = 23 + 8
put("hello", "unterminated-arith", h[:arith_at] + struct.pack(">i", 6) + b"double")
h2 = bytearray(h)
h2[22] = 0x80                                                # num_neighbors = -128
put("hello", "negative-num-neighbors", h2)
put("hello", "truncated-arith", h[:arith_at + 4 + 2])        # leak: neighbor[] and the arith buffer

# dat_cm_task_on_payload: config byte, split byte 0, then 20 bytes of a sensor (hash matches)
c = seed("cm_payload", "sensor-sel00")
put("cm_payload", "short-sensor", c[:2] + c[2:2 + 20])
