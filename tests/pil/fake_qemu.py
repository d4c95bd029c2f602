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
  close-die      connect UART0, close it after 0.5 s, exit 7 0.3 s later
  die-on-input   connect UART0, send agent 0's HELLO every 20 ms until a byte comes in, then exit 5
  answer         connect UART0, send agent 0's HELLO every 20 ms until a frame comes in; write each frame's
                 payload (hex, a line each) to $FAKE_QEMU_RXFILE and answer a SENSOR(k) with a FILTER(k) and a
                 COMMAND(k) (status 0, rejected 3)
  noisy          connect UART0, send framing errors (a frame of length 0, one longer than any payload, one with
                 a bad checksum) and 5 of agent 0's HELLOs (the first after a stray sync byte), then sleep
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
if mode == "close-die":
    time.sleep(0.5)
    s.close()
    time.sleep(0.3)
    sys.exit(7)
if mode == "shut-die":
    s.shutdown(socket.SHUT_RD)
    time.sleep(1.0)
    sys.exit(6)
def hello(agent=0, neighbor=(1, 9)) -> bytes:
    sys.path.insert(0, os.environ["FAKE_QEMU_GEN_PY"])
    from dat import hello_t

    h = hello_t()
    h.run, h.pid, h.algorithm, h.dim, h.num_neighbors, h.arith = -1, 0, 1, 2, 2, os.environ.get("FAKE_QEMU_ARITH", "float")
    h.agent, h.neighbor = agent, list(neighbor)
    return h.encode()


if mode == "die-on-input":
    s.setblocking(False)
    while True:
        try:
            if s.recv(1):
                sys.exit(5)
        except BlockingIOError:
            pass
        s.sendall(frame(hello()))
        time.sleep(0.02)
if mode == "answer":
    sys.path.insert(0, os.environ["FAKE_QEMU_GEN_PY"])
    from dat import command_t, filter_t, sensor_t

    rx, buf = open(os.environ["FAKE_QEMU_RXFILE"], "w", buffering=1), b""
    s.setblocking(False)
    heard = False
    while True:
        try:
            got = s.recv(4096)
            if not got:
                sys.exit(0)
            buf += got
        except BlockingIOError:
            if not heard:
                s.sendall(frame(hello()))
            time.sleep(0.02)
            continue
        while len(buf) >= 4:
            i = buf.find(b"\xd4\x7a")
            if i < 0:
                buf = buf[-1:]
                break
            buf = buf[i:]
            n = struct.unpack("<H", buf[2:4])[0]
            if len(buf) < 6 + n:
                break
            payload, buf = buf[4:4 + n], buf[6 + n:]
            heard = True
            rx.write(payload.hex() + "\n")
            if payload[:8] == sensor_t._get_packed_fingerprint():
                f = filter_t()
                f.run, f.step, f.agent, f.dim, f.w = struct.unpack(">iq", payload[8:20]) + (0, 2, [0.5, -0.75, 0.0])
                c = command_t()
                c.run, c.step, c.agent, c.dim = struct.unpack(">iq", payload[8:20]) + (0, 2)
                c.u, c.w, c.status, c.saturations, c.rejected = [0.0] * 3, [0.0] * 3, 0, 0, 3
                s.setblocking(True)
                s.sendall(frame(f.encode()) + frame(c.encode()))
                s.setblocking(False)
if mode == "noisy":
    bad = bytearray(frame(hello()))
    bad[-1] ^= 0xFF  # its second checksum byte
    s.sendall(b"\xd4\x7a\x00\x00" + b"\xd4\x7a\xff\xff" + bytes(64) + bytes(bad) + b"\xd4" + frame(hello()))
    for _ in range(4):
        time.sleep(0.02)
        s.sendall(frame(hello()))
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
