"""A stand-in for qemu-system-arm in dat-pil-agent's error-path tests
(tests/pil/test_pil.py): it takes QEMU's command line as dat-pil-agent gives
it, writes its pid to $FAKE_QEMU_PIDFILE and then does what $FAKE_QEMU_MODE
says:

  exit3          exit 3 at once, UART0 never connected
  no-connect     never connect UART0, sleep
  silent         connect UART0, send nothing, sleep
  die            connect UART0, exit 5 after 0.5 s
  wrong-hello    connect UART0, send agent 3's HELLO (framed), then sleep
  hello-only     connect UART0, send agent 0's HELLO every 20 ms and nothing else
  no-read        connect UART0, never read it, sleep
  shut-die       connect UART0, shut its reading side (a write to it fails: EPIPE), exit 6 after 1 s
"""

import os
import socket
import struct
import sys
import time

mode = os.environ["FAKE_QEMU_MODE"]
with open(os.environ["FAKE_QEMU_PIDFILE"], "w") as f:
    f.write(str(os.getpid()))

args = sys.argv[1:]
path = None
for i, a in enumerate(args):
    if a == "-chardev":
        opts = dict(kv.split("=", 1) for kv in args[i + 1].split(",")[1:] if "=" in kv)
        path = opts.get("path")
        if opts.get("abstract") == "on":
            path = "\0" + path  # dat-pil-agent's socket has no file (abstract namespace)
if mode == "exit3":
    sys.exit(3)
if mode == "no-connect":
    time.sleep(60)
    sys.exit(0)
s = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
s.connect(path)


def frame(payload: bytes) -> bytes:
    body = struct.pack("<H", len(payload)) + payload
    s0 = s1 = 0
    for b in body:
        s0 = (s0 + b) % 255
        s1 = (s1 + s0) % 255
    return b"\xd4\x7a" + body + bytes([s0, s1])


if mode == "die":
    time.sleep(0.5)
    sys.exit(5)
if mode == "shut-die":
    s.shutdown(socket.SHUT_RD)
    time.sleep(1.0)
    sys.exit(6)
if mode in ("wrong-hello", "hello-only"):
    sys.path.insert(0, os.environ["FAKE_QEMU_GEN_PY"])
    from dat import hello_t

    h = hello_t()
    h.run, h.pid, h.algorithm, h.dim, h.num_neighbors, h.arith = -1, 0, 1, 2, 2, os.environ.get("FAKE_QEMU_ARITH", "float")
    h.agent, h.neighbor = (3, [2, 4]) if mode == "wrong-hello" else (0, [1, 9])
    for _ in range(50 if mode == "wrong-hello" else 3000):
        s.sendall(frame(h.encode()))
        time.sleep(0.02)
time.sleep(60)
