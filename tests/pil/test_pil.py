"""Processor in the loop (make pil-test): the Cortex-M production image under
QEMU as agent 0 of a closed-loop lockstep dat-sil run, through dat-pil-agent
(sil/pil_agent.c, mk/pil.mk; firmware/port/cortex-m/README.md, "Processor in
the loop").

- closed loop, per target of $DAT_PIL_TARGETS: a short paper case 1
  ($DAT_PIL_DURATION s) with the image as agent 0 is bit-identical to the
  all-host lockstep run of the same scenario in the image's arithmetic
  (every TRUTH message's t, x, v, u, w), and QEMU is gone after it;
- dat-pil-agent's refusals (exit 2: a configuration the image was not built
  for, another arithmetic, --realtime, --rejoin, no image);
- its QEMU error paths, with a stand-in for qemu-system-arm (fake_qemu.py):
  QEMU missing, exiting before or after connecting UART0, never connecting,
  silent, an image that is another agent; each exits non-zero naming QEMU,
  and the stand-in is stopped;
- with the real image and no plant: its HELLO reaches the plant's inbox with
  the run id and the bridge's pid, the join timeout ends it (exit 3), and
  SIGTERM or SIGKILL of the bridge takes QEMU with it.

Directories: $DAT_BUILD (build/), $DAT_PIL_WORK (build/pil-test: the
scenario copy, the runs and the --bin-dir wrappers mk/pil.mk made there).
"""

from __future__ import annotations

import json
import os
import re
import signal
import socket
import struct
import subprocess
import sys
import time
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "integration"))
from sil_helpers import ENV, GEN_PY, REPO, free_port_base, reaped  # noqa: E402

BUILD = Path(os.environ.get("DAT_BUILD", REPO / "build"))
WORK = Path(os.environ.get("DAT_PIL_WORK", BUILD / "pil-test"))
TARGETS = os.environ.get("DAT_PIL_TARGETS", "cortex-m4f cortex-m3 cortex-m0").split()
DURATION = float(os.environ.get("DAT_PIL_DURATION", "1"))
ARITH = {"cortex-m4f": "float", "cortex-m3": "fixed", "cortex-m0": "fixed"}
# the target of the refusal and error-path tests: one whose image make pil-test built
# (PIL_TEST_TARGETS=cortex-m0 builds the M0's only)
ONE = "cortex-m4f" if "cortex-m4f" in TARGETS else TARGETS[0]
CASE1 = REPO / "sil" / "scenarios" / "paper-case1.scn"
FAKE = Path(__file__).resolve().parent / "fake_qemu.py"


def image(target: str) -> Path:
    return BUILD / "target" / target / "dat-firmware.elf"


def bridge(arith: str) -> Path:
    return BUILD / f"host-{arith}" / "dat-pil-agent"


def alive(pid: int) -> bool:
    """pid exists and is not a zombie (an orphan under a pid 1 that does not reap)."""
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return False
    return stat.rsplit(")", 1)[1].split()[0] != "Z"


def gone_within(pid: int, seconds: float) -> bool:
    t0 = time.monotonic()
    while time.monotonic() - t0 < seconds:
        if not alive(pid):
            return True
        time.sleep(0.05)
    return not alive(pid)


def qemu_pid(stderr: str) -> int:
    m = re.search(r"under QEMU \(pid (\d+)\)", stderr)
    assert m, f"no QEMU start in:\n{stderr}"
    return int(m.group(1))


# ---------------------------------------------------------------- closed loop

def case1_lasting(seconds: float, path: Path) -> Path:
    """paper case 1 with duration = seconds, written to path."""
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(re.sub(r"^duration\s*=.*$", f"duration  = {seconds:g}", CASE1.read_text(), flags=re.M))
    return path


def short_case1() -> Path:
    return case1_lasting(DURATION, WORK / "paper-case1-short.scn")


def truth(log: Path) -> dict:
    import lcm
    sys.path.insert(0, str(GEN_PY))
    from dat import truth_t
    out = {}
    for ev in lcm.EventLog(str(log), "r"):
        if ev.channel.endswith("_TRUTH"):
            m = truth_t.decode(ev.data)
            assert m.step not in out, f"{log}: TRUTH({m.step}) twice"
            out[m.step] = (m.t, m.x, m.v, m.u, m.w)  # doubles as Python floats: compared exactly
    return out


def sil(arith: str, scn: Path, out: Path, bin_dir: Path, timeout: float):
    res = subprocess.run([str(BUILD / f"host-{arith}" / "dat-sil"), str(scn), "--out", str(out),
                          "--bin-dir", str(bin_dir)], capture_output=True, text=True, timeout=timeout, env=ENV)
    assert res.returncode == 0, res.stderr[-3000:]
    return res


_host_runs: dict[str, dict] = {}


def host_truth(arith: str, scn: Path) -> dict:
    if arith not in _host_runs:
        out = WORK / f"host-{arith}"
        sil(arith, scn, out, BUILD / f"host-{arith}", timeout=120)
        _host_runs[arith] = truth(out / "log.lcm")
    return _host_runs[arith]


@pytest.mark.parametrize("target", TARGETS)
def test_closed_loop_is_bit_identical_to_the_host_run(target):
    arith = ARITH[target]
    scn = short_case1()
    bin_dir = WORK / f"bin-{target}"
    assert (bin_dir / "dat-agent").exists(), f"{bin_dir}: made by make pil-test (mk/pil.mk)"
    out = WORK / target
    t0 = time.monotonic()
    res = sil(arith, scn, out, bin_dir, timeout=60 + 200 * DURATION)
    wall = time.monotonic() - t0
    # the image really was agent 0 (not a host dat-agent by a wrapper's mistake)
    assert f"agent 0: {target} image {image(target)} under QEMU" in res.stderr, res.stderr[-2000:]
    steps = round(DURATION / 1e-3)
    m = re.search(r"agent 0: image frames in (\d+), out (\d+)", res.stderr)
    assert m and int(m.group(1)) >= 2 * steps and int(m.group(2)) >= 3 * steps, res.stderr[-2000:]
    assert not alive(qemu_pid(res.stderr)), "QEMU outlived the run"
    pil = truth(out / "log.lcm")
    host = host_truth(arith, scn)
    assert len(host) == steps // 10 + 1, sorted(host)[-3:]
    assert sorted(pil) == sorted(host), "the PIL run's TRUTH steps differ from the host run's"
    differing = [k for k in sorted(host) if pil[k] != host[k]]
    assert not differing, (f"{target}: {len(differing)} of {len(host)} TRUTH messages differ from the all-host "
                           f"{arith} run, first at step {differing[0]}")
    print(f"{target}: {steps} steps in {wall:.1f} s, {len(host)} TRUTH bit-identical to host-{arith}")


@pytest.mark.skipif("cortex-m0" not in TARGETS, reason="the M0 (the fastest under QEMU) is not in DAT_PIL_TARGETS")
def test_closed_loop_with_lost_duplicated_and_reordered_messages_is_bit_identical():
    """Lockstep with fault injection (every process's sends): the run stays
    bit-identical to the loss-free all-host run. A lost FILTER of the image's
    stalled the run ("agent(s) 1 still wait for neighbours after 1 s"): the
    image does not answer a neighbour's repeated FILTER(k), dat-agent does, and
    the plant re-sends SENSOR(k) only to agents without a COMMAND(k); the bridge
    answers it now. Repeats and older steps of a neighbour's FILTER no longer
    reach the image (it counted them as rejected; dat-agent ignores them). Under heavier
    loss (these rates) a neighbour's lost FILTER(k) stalled it too (at step 429): a waiting
    dat-agent re-sends its FILTER(k) to the neighbours it lacks every --retransmit-ms, the
    image keeps no timer; the bridge does that for it now. A lost COMMAND of the image cost
    100 ms a try (its answer to the repeated SENSOR went through UART0 after --repeat-ms), and a
    CI run went over the plant's 1 s agent timeout (step 414); the bridge answers a repeated
    SENSOR of a finished step now (the test after this one)."""
    target, arith = "cortex-m0", "fixed"
    # 0.5 s: heavy loss makes each step slow; the stall was at step 429
    scn = case1_lasting(0.5, WORK / "paper-case1-faults.scn")
    out = WORK / f"{target}-faults"
    res = subprocess.run([str(BUILD / f"host-{arith}" / "dat-sil"), str(scn), "--out", str(out),
                          "--bin-dir", str(WORK / f"bin-{target}"),
                          "--faults", "drop=0.2,dup=0.1,reorder=0.1,delay=0.05:5,seed=12"],
                         capture_output=True, text=True, timeout=60 + 200 * DURATION, env=ENV)
    assert res.returncode == 0, res.stderr[-3000:]
    m = re.search(r"(\d+) repeated FILTERs answered with the image's, (\d+) re-sent to a neighbour whose FILTER "
                  r"was missing, (\d+) repeated SENSORs of a finished step answered", res.stderr)
    assert m, res.stderr[-2000:]
    assert int(m.group(1)) > 0 and int(m.group(2)) > 0 and int(m.group(3)) > 0, m.group(0)
    slowest = json.loads((out / "summary.json").read_text())["slowest_step"]
    assert 0 <= slowest["step"] < 500 and 0 < slowest["wall_s"] < slowest["agent_timeout_s"] == 1, slowest
    pil = truth(out / "log.lcm")
    sil(arith, scn, WORK / f"host-{arith}-faults", BUILD / f"host-{arith}", timeout=120)  # loss-free
    host = truth(WORK / f"host-{arith}-faults" / "log.lcm")
    assert len(host) == 51 and sorted(pil) == sorted(host)
    differing = [k for k in sorted(host) if pil[k] != host[k]]
    assert not differing, f"{len(differing)} of {len(host)} TRUTH messages differ, first at step {differing[0]}"


@pytest.mark.skipif("cortex-m0" not in TARGETS, reason="the M0 (the fastest under QEMU) is not in DAT_PIL_TARGETS")
def test_an_image_stopped_mid_run_is_named_by_the_bridge(tmp_path):
    """QEMU stopped (SIGSTOP) while the run steps: the plant's agent timeout (1 s) fires before
    the bridge's --silence-timeout (5 s), so only dat-sil's "agent 0 went silent" named it, and
    neither QEMU nor the image was mentioned. The bridge now says, at the plant's abort, that
    the image had not answered its SENSOR, and QEMU's state; QEMU does not outlive the run."""
    scn = case1_lasting(60, tmp_path / "c1.scn")
    out = tmp_path / "o"
    proc = subprocess.Popen([str(BUILD / "host-fixed" / "dat-sil"), str(scn), "--out", str(out), "--progress", "0.2",
                             "--bin-dir", str(WORK / "bin-cortex-m0")],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, env=ENV)
    qemu = None
    with reaped(proc):
        lines = []
        while not (qemu and lines[-1].startswith("progress:")):
            lines.append(proc.stderr.readline())
            assert lines[-1], "".join(lines)  # EOF before the run stepped
            m = re.search(r"under QEMU \(pid (\d+)\)", lines[-1])
            qemu = int(m.group(1)) if m else qemu
        os.kill(qemu, signal.SIGSTOP)  # the QEMU this test's run started
        try:
            err = "".join(lines) + proc.stderr.read()
            proc.wait(timeout=30)
        finally:
            if alive(qemu):
                os.kill(qemu, signal.SIGKILL)
    assert proc.returncode == 1, err
    assert re.search(rf"agent 0: the run was aborted while the image had not answered the SENSOR given to it "
                     rf"[\d.]+ s before \(QEMU pid {qemu}, cortex-m0, .*dat-firmware\.elf, is stopped \(SIGSTOP", err), err
    assert gone_within(qemu, 2), "QEMU outlived the run"


# ---------------------------------------------------------------- refusals

def agent_args(base: int, **repl) -> list[str]:
    """agent 0's command line as dat-sil gives it for paper case 1 (sil/launcher.c, agent_argv)."""
    args = {"--id": "0", "--n": "10", "--algorithm": "1", "--p": "2", "--neighbors": "1,9", "--alpha": "20",
            "--beta": "400", "--gamma": "5", "--kappa": "0", "--dt": "0.001", "--eps": "0",
            "--upsilon0": "0,0,0", "--run": "7", "--prefix": "DAT_7_",
            "--url": f"udpm://239.255.76.67:{base + 15}?ttl=0", "--port-base": str(base),
            "--plant-timeout": "5", "--join-timeout": "3"}
    args.update(repl)
    out = []
    for k, v in args.items():
        if v is not None:
            out += [k, v]
    return out


def run_bridge(arith: str, target: str, img, base: int, *extra, timeout=30, env=None, **repl):
    cmd = [str(bridge(arith)), "--target", target, "--image", str(img), *extra, *agent_args(base, **repl)]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, env=env or ENV)


def test_the_configuration_accepted_is_main_c_s():
    """dat-pil-agent's copy of the image's configuration (sil/pil_agent.c, IMG_*, accepted with
    agent_args(), which the closed loop runs) is what main.c and dat_cm_board.h build."""
    main = (REPO / "firmware/port/cortex-m/main.c").read_text()
    board = (REPO / "firmware/port/cortex-m/dat_cm_board.h").read_text()

    def core(field):
        m = re.search(rf"cfg\.core\.{field} = (.*);", main)
        assert m, f"main.c sets no cfg.core.{field}"
        return m.group(1)

    define = {k: int(v) for k, v in re.findall(r"#define (DAT_CM_\w+) (\d+)u?\n", board)}
    n = define["DAT_CM_RING_N"]
    me = define["DAT_CM_AGENT_ID"]
    args = dict(zip(agent_args(1024)[::2], agent_args(1024)[1::2]))
    assert core("algorithm") == "DAT_ALG1_VEL_FREE" and args["--algorithm"] == "1"
    assert int(core("dim")) == int(args["--p"]) and int(core("num_neighbors")) == 2
    for field in ("alpha", "beta", "gamma"):
        assert core(field) == f"dat_from_double({float(args['--' + field])!r})", (field, core(field))
    assert core("dt") == "dat_from_double(1.0 / DAT_CM_RATE_HZ)" and 1.0 / define["DAT_CM_RATE_HZ"] == float(args["--dt"])
    assert core("boundary_eps") == "dat_zero()" and float(args["--eps"]) == 0
    assert "upsilon0" not in main and args["--upsilon0"] == "0,0,0"  # the static cfg's zeros
    assert (me, n) == (int(args["--id"]), int(args["--n"]))
    assert sorted({(me + 1) % n, (me + n - 1) % n}) == [int(j) for j in args["--neighbors"].split(",")]


@pytest.mark.parametrize("opt,value,named", [
    ("--id", "1", "--id 1, but the image"),
    ("--n", "12", "--n 12, but the image"),
    ("--algorithm", "2", "--algorithm 2, but the image"),
    ("--p", "3", "--p 3, but the image"),
    ("--neighbors", "1,2", "--neighbors 1,2, but the image"),
    ("--neighbors", "1,9,5", "--neighbors 1,9,5, but the image"),
    ("--neighbors", "2,9", "--neighbors 2,9, but the image"),
    ("--alpha", "21", "--alpha 21, but the image"),
    ("--beta", "300", "--beta 300, but the image"),
    ("--gamma", "5.5", "--gamma 5.5, but the image"),
    ("--dt", "0.002", "--dt 0.002, but the image"),
    ("--eps", "0.01", "--eps 0.01, but the image"),
    ("--upsilon0", "0,0.5", "--upsilon0 (each component) 0.5, but the image"),
    ("--upsilon0", "0,0,0.5", "--upsilon0 (each component) 0.5, but the image"),
])
def test_a_configuration_the_image_was_not_built_for_is_refused(opt, value, named):
    base = free_port_base()
    res = run_bridge(ARITH[ONE], ONE, image(ONE), base, **{opt: value})
    assert res.returncode == 2, res.stderr
    assert named in res.stderr and "nothing started" in res.stderr, res.stderr


@pytest.mark.parametrize("arith,target", [("double", "cortex-m4f"), ("float", "cortex-m3"), ("fixed", "cortex-m4f")])
def test_another_arithmetic_than_the_image_s_is_refused(arith, target):
    if target not in TARGETS:
        pytest.skip(f"{target} is not in DAT_PIL_TARGETS")
    res = run_bridge(arith, target, image(target), free_port_base())
    assert res.returncode == 2, res.stderr
    assert f"the {target} image computes in {ARITH[target]}" in res.stderr, res.stderr
    assert f"build/host-{ARITH[target]}/dat-pil-agent" in res.stderr, res.stderr


@pytest.mark.parametrize("extra,named", [
    (["--realtime"], "--realtime: the image runs the lockstep protocol only"),
    (["--rejoin"], "--rejoin: a fresh image waits for SENSOR(0)"),
    (["--target", "cortex-m7"], "--target cortex-m7: expected cortex-m4f, cortex-m3 or cortex-m0"),
])
def test_what_the_image_cannot_do_is_refused(extra, named):
    res = run_bridge(ARITH[ONE], ONE, image(ONE), free_port_base(), *extra)
    assert res.returncode == 2, res.stderr
    assert named in res.stderr, res.stderr


@pytest.mark.parametrize("value", ["", "0,0,0,0", "0,,0", "0,0,"])
def test_a_malformed_upsilon0_is_refused(value):
    """--upsilon0 is 1 to 3 decimal numbers, as dat-agent takes it: '' was taken for
    none given (the image's zeros), as an empty last entry was for the end of the list."""
    res = run_bridge(ARITH[ONE], ONE, image(ONE), free_port_base(), **{"--upsilon0": value})
    assert res.returncode == 2, res.stderr
    assert res.stderr == f"dat-pil-agent: bad --upsilon0 '{value}'\n", res.stderr


def test_a_missing_image_is_named():
    res = run_bridge(ARITH[ONE], ONE, "/nonexistent/dat-firmware.elf", free_port_base())
    assert res.returncode == 2, res.stderr
    assert "--image /nonexistent/dat-firmware.elf: No such file or directory" in res.stderr, res.stderr
    assert f"make firmware TARGET={ONE}" in res.stderr, res.stderr


# ---------------------------------------------------------------- QEMU error paths (stand-in)

def stand_in(tmp_path: Path, mode: str) -> tuple[Path, dict, Path]:
    """A qemu-system-arm stand-in (fake_qemu.py in MODE) for --qemu: its path, the environment
    that selects the mode, and the file it writes its pid to."""
    pidfile = tmp_path / "fake.pid"
    env = dict(ENV, FAKE_QEMU_MODE=mode, FAKE_QEMU_PIDFILE=str(pidfile), FAKE_QEMU_GEN_PY=str(GEN_PY),
               FAKE_QEMU_ARITH=ARITH[ONE])
    fake = tmp_path / "qemu"
    fake.write_text(f"#!/bin/sh\nexec {sys.executable} {FAKE} \"$@\"\n")
    fake.chmod(0o755)
    return fake, env, pidfile


def kill_stand_in(pidfile: Path) -> None:
    """SIGKILL the stand-in this test started, if it outlived the bridge (the test has failed then)."""
    if pidfile.exists() and alive(int(pidfile.read_text())):
        os.kill(int(pidfile.read_text()), signal.SIGKILL)


@pytest.mark.parametrize("mode,rc,named", [
    ("exit3", 1, "exited with code 3 before it connected UART0"),
    ("no-connect", 1, "did not connect UART0"),
    ("silent", 1, "sent nothing on UART0 for"),
    ("die", 1, "exited with code 5 before the run started (before SENSOR(0))"),
    # closed UART0 and ended 0.3 s later: named by its end (the bridge gives QEMU a second), not "closed UART0"
    ("close-die", 1, "exited with code 7 before the run started (before SENSOR(0))"),
    ("wrong-hello", 2, "is not the agent asked for: its HELLO says agent 3"),
])
def test_a_dead_silent_or_wrong_qemu_is_named_and_stopped(tmp_path, mode, rc, named):
    fake, env, pidfile = stand_in(tmp_path, mode)
    t0 = time.monotonic()
    try:
        # a short silence timeout only where silence is the point: a stand-in held up on a
        # loaded machine must not be taken for a silent one in the other modes
        res = run_bridge(ARITH[ONE], ONE, image(ONE), free_port_base(), "--qemu", str(fake),
                         "--silence-timeout", "1" if mode == "silent" else "8", "--connect-timeout", "1.5",
                         env=env, timeout=20)
        took = time.monotonic() - t0
        assert res.returncode == rc, res.stderr
        assert named in res.stderr, res.stderr
        assert took < 10, f"took {took:.1f} s"
        assert pidfile.exists(), "the stand-in was not started"
        assert gone_within(int(pidfile.read_text()), 2), "the stand-in QEMU outlived dat-pil-agent"
    finally:
        kill_stand_in(pidfile)


def test_a_bridge_killed_before_qemu_connects_leaves_no_file(tmp_path):
    """UART0's socket is in the abstract namespace: a SIGKILL of the bridge while it waits for
    QEMU to connect leaves nothing in $TMPDIR (until 2026-12-24 it left its dat-pil-XXXXXX
    directory with the socket file in it), and the socket is gone with the process."""
    fake, env, pidfile = stand_in(tmp_path, "no-connect")
    tmpdir = tmp_path / "tmpdir"
    tmpdir.mkdir()
    env = dict(env, TMPDIR=str(tmpdir))
    err = tmp_path / "stderr"
    try:
        with open(err, "w") as f, reaped(subprocess.Popen(
                [str(bridge(ARITH[ONE])), "--target", ONE, "--image", str(image(ONE)), "--qemu", str(fake),
                 "--connect-timeout", "30", *agent_args(free_port_base())], stderr=f, env=env)) as proc:
            t0 = time.monotonic()
            while not pidfile.exists() and time.monotonic() - t0 < 10:
                time.sleep(0.05)
            assert pidfile.exists(), f"the stand-in did not start: {err.read_text()}"
            name = f"@dat-pil-{proc.pid}-"
            assert any(name in line for line in Path("/proc/net/unix").read_text().splitlines()), \
                "the bridge's socket is not in the abstract namespace"
            proc.kill()
            proc.wait(timeout=10)
        assert list(tmpdir.iterdir()) == [], list(tmpdir.iterdir())
        assert not any(name in line for line in Path("/proc/net/unix").read_text().splitlines())
        assert gone_within(int(pidfile.read_text()), 5), "the stand-in outlived the bridge (PR_SET_PDEATHSIG)"
    finally:
        kill_stand_in(pidfile)


def test_only_the_qemu_the_bridge_started_can_be_uart0(tmp_path):
    """An abstract socket has no file permissions: any local process can connect to it. One that
    connects before QEMU was taken for UART0 (QEMU then found the socket refused); the bridge
    checks the peer (SO_PEERCRED) and shuts out every process but its QEMU. Here the stand-in
    never connects: the interloper is shut out, named, and the bridge still waits for QEMU
    (exit 1 after --connect-timeout, "did not connect UART0")."""
    fake, env, pidfile = stand_in(tmp_path, "no-connect")
    err = tmp_path / "stderr"
    me = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
    try:
        with open(err, "w") as f, reaped(subprocess.Popen(
                [str(bridge(ARITH[ONE])), "--target", ONE, "--image", str(image(ONE)), "--qemu", str(fake),
                 "--connect-timeout", "3", *agent_args(free_port_base())], stderr=f, env=env)) as proc:
            name, t0 = None, time.monotonic()
            while name is None and time.monotonic() - t0 < 10:
                for line in Path("/proc/net/unix").read_text().splitlines():
                    m = re.search(rf"@(dat-pil-{proc.pid}-[0-9a-f]+)$", line)
                    name = m.group(1) if m else name
                time.sleep(0.02)
            assert name, f"no socket of the bridge: {err.read_text()}"
            me.connect("\0" + name)
            rc = proc.wait(timeout=20)
        text = err.read_text()
        assert rc == 1, text
        assert f"a process other than QEMU (pid {os.getpid()}) connected to UART0's socket @{name}: shut out" in text, text
        assert "did not connect UART0" in text and "under QEMU" not in text, text
    finally:
        me.close()
        kill_stand_in(pidfile)


def lc02(channel: str, payload: bytes, seq: int) -> bytes:
    """An LCM short message (docs/transport.md), as dtp and liblcm send it."""
    return struct.pack(">II", 0x4C433032, seq) + channel.encode() + b"\0" + payload


def sensor_like(step: int) -> bytes:
    """170 bytes with the step where a SENSOR has it (byte 12): enough for the bridge, which
    frames what the image is to judge."""
    return bytes(12) + struct.pack(">q", step) + bytes(150)


@pytest.mark.parametrize("mode,sensors,named", [
    ("hello-only", 1, ("has not answered the SENSOR given to it",)),
    ("no-read", 3000, ("takes no UART0 input",)),
    # QEMU gone just as the bridge writes to UART0 (the write fails with EPIPE before a read
    # sees the end; the stand-in shuts UART0's reading side and exits 6 a second later): the
    # bridge names QEMU's end as when a read sees it, not only "writing to QEMU's UART0: Broken
    # pipe"; its end is named when it comes within the bridge's second of grace (it does, unless
    # the machine holds the stand-in up), else that QEMU closed UART0
    ("shut-die", 1, ("exited with code 6", "closed UART0 (Broken pipe); stopping it")),
    # QEMU gone at the first bytes of SENSOR(0): the run had started
    ("die-on-input", 1, ("exited with code 5 during the run",)),
])
def test_an_image_that_does_not_answer_or_read_is_named_and_stopped(tmp_path, mode, sensors, named):
    """named: what stderr says, one of them"""
    fake, env, pidfile = stand_in(tmp_path, mode)
    base = free_port_base()
    err = tmp_path / "stderr"
    with open(err, "w") as f:
        proc = subprocess.Popen([str(bridge(ARITH[ONE])), "--target", ONE, "--image", str(image(ONE)),
                                 "--qemu", str(fake), "--silence-timeout", "1.5" if mode == "hello-only" else "60",
                                 *agent_args(base)], stderr=f, env=env)
    tx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    tx.setsockopt(socket.IPPROTO_IP, socket.IP_MULTICAST_TTL, 0)
    try:
        with reaped(proc):
            t0 = time.monotonic()
            while not pidfile.exists() and time.monotonic() - t0 < 10:
                time.sleep(0.05)
            time.sleep(0.5)  # connected, (hello-only) saying hello
            for k in range(sensors):
                tx.sendto(lc02("DAT_7_SENSOR_0", sensor_like(k), k), ("239.255.76.67", base + 2))
                if k % 50 == 49:
                    time.sleep(0.005)  # not faster than the bridge's inbox takes them
            rc = proc.wait(timeout=20)
        text = err.read_text()
        assert rc == 1, text
        assert "writing to QEMU's UART0" not in text, text
        assert any(s in text for s in named), text
        assert gone_within(int(pidfile.read_text()), 2), "the stand-in QEMU outlived dat-pil-agent"
    finally:
        tx.close()
        kill_stand_in(pidfile)


def test_a_qemu_that_cannot_be_run_is_named():
    res = run_bridge(ARITH[ONE], ONE, image(ONE), free_port_base(), "--qemu", "/nonexistent/qemu")
    assert res.returncode == 1, res.stderr
    assert "cannot run /nonexistent/qemu" in res.stderr, res.stderr
    assert "exited with code 127 before it connected UART0" in res.stderr, res.stderr


# ---------------------------------------------------------------- the real image, no plant

def start_bridge(target: str, base: int, err: Path, **repl) -> subprocess.Popen:
    """dat-pil-agent with the real image; its stderr into the file err (not a pipe: a QEMU
    left running would hold a pipe open and a read of it would wait for ever)."""
    with open(err, "w") as f:
        return subprocess.Popen([str(bridge(ARITH[target])), "--target", target, "--image", str(image(target)),
                                 *agent_args(base, **repl)], stderr=f, text=True, env=ENV)


def wait_qemu_child(proc: subprocess.Popen, seconds: float = 10) -> int:
    from sil_helpers import child_pids
    t0 = time.monotonic()
    while time.monotonic() - t0 < seconds:
        kids = child_pids(proc.pid, "qemu-system-arm")
        if kids:
            return kids[0]
        assert proc.poll() is None, f"dat-pil-agent exited with {proc.returncode}"
        time.sleep(0.05)
    pytest.fail("no QEMU child within 10 s")


@pytest.mark.parametrize("target", TARGETS)
def test_the_image_s_hello_reaches_the_plant_with_the_run_and_no_plant_ends_it(tmp_path, target):
    import lcm
    sys.path.insert(0, str(GEN_PY))
    from dat import hello_t
    base = free_port_base()
    got = []
    lc = lcm.LCM(f"udpm://239.255.76.67:{base}?ttl=0")  # the plant's inbox
    lc.subscribe("DAT_7_HELLO", lambda ch, data: got.append(hello_t.decode(data)))
    t0 = time.monotonic()
    with reaped(start_bridge(target, base, tmp_path / "stderr", **{"--join-timeout": "2"})) as proc:
        q = wait_qemu_child(proc)
        while proc.poll() is None and time.monotonic() - t0 < 15:
            lc.handle_timeout(50)
        rc = proc.wait(timeout=15)
    err = (tmp_path / "stderr").read_text()
    try:
        assert rc == 3, err
        assert not alive(q), "QEMU outlived dat-pil-agent"
    finally:
        if alive(q):
            os.kill(q, signal.SIGKILL)
    assert "no message from the plant for 2 s, before its first SENSOR (--join-timeout)" in err, err
    assert len(got) >= 10, f"{len(got)} hellos in 2 s (the image sends one every 20 ms)"
    h = got[0]
    assert (h.run, h.agent, h.pid, h.algorithm, h.dim, list(h.neighbor), h.arith) == \
        (7, 0, proc.pid, 1, 2, [1, 9], ARITH[target])


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGKILL])
def test_qemu_is_stopped_with_the_bridge(tmp_path, sig):
    with reaped(start_bridge(ONE, free_port_base(), tmp_path / "stderr")) as proc:
        q = wait_qemu_child(proc)
        time.sleep(0.3)
        proc.send_signal(sig)
        rc = proc.wait(timeout=10)
    try:
        assert rc == (128 + sig if sig == signal.SIGTERM else -sig), (rc, (tmp_path / "stderr").read_text())
        assert gone_within(q, 5), f"QEMU (pid {q}) outlived dat-pil-agent's {sig.name}"
    finally:
        if alive(q):
            os.kill(q, signal.SIGKILL)  # the test's own QEMU (a child of the bridge it started)


def test_a_bridge_stopped_and_terminated_with_its_qemu_exits_for_the_signal(tmp_path):
    """dat-sil stops a run with SIGTERM to each agent's process group, so QEMU ends by the same
    signal as the bridge; a bridge that was stopped (SIGSTOP) and is continued after its QEMU
    is gone exits for the signal (143). It said "QEMU ... exited with code 0 before the run
    started" and exited 1 (a review's reproduction)."""
    with reaped(start_bridge(ONE, free_port_base(), tmp_path / "stderr")) as proc:
        q = wait_qemu_child(proc)
        time.sleep(0.3)
        try:
            proc.send_signal(signal.SIGSTOP)
            proc.send_signal(signal.SIGTERM)
            os.kill(q, signal.SIGTERM)
            assert gone_within(q, 5), f"QEMU (pid {q}) did not end by its SIGTERM"
            time.sleep(0.3)
        finally:
            proc.send_signal(signal.SIGCONT)
        rc = proc.wait(timeout=10)
    err = (tmp_path / "stderr").read_text()
    assert rc == 128 + signal.SIGTERM, (rc, err)
    assert "exited with code" not in err and "closed UART0" not in err, err


@pytest.mark.parametrize("scenario,rc,said", [
    ("paper-case1.scn", 0, "paper-case1.scn: agent 0 is the configuration of the cortex-m0 image"),
    ("paper-case2.scn", 2, "paper-case2.scn:{algorithm}: agent 0: --algorithm 2, but the image"),
    ("paper-case1-bl.scn", 2, "paper-case1-bl.scn:{boundary_eps}: agent 0: --eps 0.070000000000000007, but the image"),
])
def test_check_scenario_says_whether_the_image_can_be_agent_0(scenario, rc, said):
    """make pil runs dat-pil-agent --check-scenario before dat-sil: a scenario the image cannot
    run was started (plant, logger, nine agents) and failed as "agent 0 died" (exit 1), and
    the previous run's outputs were gone; now nothing starts (exit 2). The refusal names the
    file and the line of the key (file:line)."""
    scn = REPO / "sil" / "scenarios" / scenario
    # {key}: the number of the line that sets key (the files' comments may move it)
    lines = {m.group(1): i for i, line in enumerate(scn.read_text().splitlines(), 1)
             if (m := re.match(r"\s*(\w+)\s*=", line))}
    said = re.sub(r"\{(\w+)\}", lambda m: str(lines[m.group(1)]), said)
    res = subprocess.run([str(bridge("fixed")), "--target", "cortex-m0", "--image", str(image("cortex-m0")),
                          "--check-scenario", str(scn)],
                         capture_output=True, text=True, timeout=20, env=ENV)
    assert res.returncode == rc, res.stderr
    assert said in res.stdout + res.stderr


def test_make_pil_refuses_a_scenario_the_image_cannot_run_before_anything_starts(tmp_path):
    res = subprocess.run(["make", "--no-print-directory", "-C", str(REPO), "pil-run", "TARGET=cortex-m0",
                          "PIL_SCENARIO=sil/scenarios/paper-case2.scn"],
                         capture_output=True, text=True, timeout=120, env=ENV)
    assert res.returncode == 2, res.stdout + res.stderr
    assert "paper-case2.scn: refused for the cortex-m0 image as agent 0 (above); nothing started" in res.stderr, res.stderr
    assert "dat-sil" not in res.stdout, res.stdout


# ---------------------------------------------------------------- the bridge's retransmission, the real image

class Wire:
    """The plant's and agent 0's neighbours' inboxes (lcm, ttl=0) and sends to agent 0's inbox,
    for one run (run 7, prefix DAT_7_, agent_args())."""

    def __init__(self, base: int):
        import lcm
        sys.path.insert(0, str(GEN_PY))
        from dat import command_t, filter_t, hello_t
        self.base, self.seq, self.got = base, 0, []
        self.inboxes = {who: lcm.LCM(f"udpm://239.255.76.67:{base + (0 if who == 'plant' else 2 + who)}?ttl=0")
                        for who in ("plant", 1, 9)}
        decode = {"DAT_7_HELLO": hello_t.decode, "DAT_7_COMMAND_0": command_t.decode, "DAT_7_FILTER_0": filter_t.decode}
        for who, lc in self.inboxes.items():
            for ch, dec in decode.items():
                lc.subscribe(ch, lambda c, data, who=who, dec=dec: self.got.append((time.monotonic(), who, dec(data))))
        self.tx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.tx.setsockopt(socket.IPPROTO_IP, socket.IP_MULTICAST_TTL, 0)

    def send(self, channel: str, msg) -> None:
        self.tx.sendto(lc02(channel, msg.encode(), self.seq), ("239.255.76.67", self.base + 2))
        self.seq += 1

    def pump(self, seconds: float) -> None:
        import select
        end = time.monotonic() + seconds
        while (left := end - time.monotonic()) > 0:
            ready, _, _ = select.select([lc.fileno() for lc in self.inboxes.values()], [], [], left)
            for lc in self.inboxes.values():
                if lc.fileno() in ready:
                    lc.handle()

    def wait_for(self, what, seconds: float, since: float = 0.0):
        """the first message got after `since` for which what(who, msg) holds, pumping up to `seconds`"""
        end = time.monotonic() + seconds
        while True:
            for t, who, m in self.got:
                if t > since and what(who, m):
                    return t, m
            if time.monotonic() > end:
                return None
            self.pump(0.02)

    def close(self) -> None:
        self.tx.close()


def sensor_0(step: int):
    from dat import sensor_t
    m = sensor_t()
    m.run, m.step, m.t, m.agent, m.dim, m.num_neighbors, m.neighbor = 7, step, step * 0.001, 0, 2, 2, [1, 9]
    m.rel_pos = [[0.5, -0.25, 0.0], [-1.0, 0.5, 0.0]]
    m.pos, m.vel, m.r, m.vr, m.ar = [1.0, 2.0, 0.0], [0.0] * 3, [0.5, 0.5, 0.0], [0.0] * 3, [0.0] * 3
    return m


def filter_of(agent: int, step: int):
    from dat import filter_t
    m = filter_t()
    m.run, m.step, m.agent, m.dim, m.w = 7, step, agent, 2, [0.125, -0.25, 0.0]
    return m


@pytest.mark.skipif("cortex-m0" not in TARGETS, reason="the M0 (the fastest under QEMU) is not in DAT_PIL_TARGETS")
def test_the_bridge_re_sends_the_image_s_filter_while_it_waits_and_answers_a_repeated_sensor_after(tmp_path):
    """1. The image keeps no retransmission timer; while it has sent FILTER(k) and no COMMAND(k),
    the bridge re-sends that FILTER(k) every --retransmit-ms to the neighbour whose FILTER(k) it
    has not given the image (a finished neighbour answers a repeat with its own). To every
    repeated SENSOR(k) the image answers "waiting" (COMMAND(k), status 1); until 2026-12-24 that
    answer ended the bridge's retransmission, and a step waited on the plant's repeats alone.
    2. A repeat of the SENSOR(k) of a step the image has finished (the plant lost its COMMAND(k))
    is answered by the bridge with the image's COMMAND(k), here with QEMU stopped; before, it
    went to the image after --repeat-ms (100 ms), so each lost COMMAND of the image cost 100 ms,
    and under heavy loss (make pil-test's fault run, seed 12; the CI of 2026-12-24) a step of
    the closed loop went over the plant's 1 s agent timeout. A SENSOR(k) that differs from the
    one the image was given is the image's to judge: not answered by the bridge."""
    base = free_port_base()
    wire = Wire(base)
    try:
        with reaped(start_bridge("cortex-m0", base, tmp_path / "stderr", **{"--join-timeout": "20"})) as proc:
            wait_qemu_child(proc)
            assert wire.wait_for(lambda who, m: who == "plant" and hasattr(m, "arith"), 10), "no HELLO from the image"
            wire.send("DAT_7_SENSOR_0", sensor_0(0))
            first = wire.wait_for(lambda who, m: who == 1 and getattr(m, "step", None) == 0 and hasattr(m, "w"), 10)
            assert first, "no FILTER_0(0) at neighbour 1"
            wire.send("DAT_7_FILTER_9", filter_of(9, 0))  # 9's is in, 1's is not: the image waits for 1
            wire.pump(0.25)  # past --repeat-ms (100 ms): the next SENSOR(0) goes to the image
            wire.send("DAT_7_SENSOR_0", sensor_0(0))
            said = wire.wait_for(lambda who, m: who == "plant" and hasattr(m, "status") and m.status == 1, 10)
            assert said, "the image did not answer the repeated SENSOR(0) with \"waiting\""
            t_wait = said[0]
            wire.pump(0.5)
            to = {who: sum(1 for t, w, m in wire.got if t > t_wait + 0.05 and w == who and hasattr(m, "w")
                           and not hasattr(m, "u")) for who in (1, 9)}
            assert to[1] >= 20, f"{to[1]} FILTER_0(0) re-sent to neighbour 1 in the 0.45 s after \"waiting\" " \
                                f"(--retransmit-ms 5)"
            assert to[9] == 0, f"{to[9]} FILTER_0(0) re-sent to neighbour 9, whose FILTER(0) the image has"
            wire.send("DAT_7_FILTER_1", filter_of(1, 0))
            done = wire.wait_for(lambda who, m: who == "plant" and hasattr(m, "status") and m.status == 0, 10)
            assert done, "no COMMAND(0) after both neighbours' FILTER(0)"
            t_done = done[0]
            wire.pump(0.3)
            after = sum(1 for t, w, m in wire.got if t > t_done + 0.05 and w == 1 and hasattr(m, "w")
                        and not hasattr(m, "u"))
            assert after == 0, f"{after} FILTER_0(0) re-sent after the image's COMMAND(0)"
            q = wait_qemu_child(proc)
            os.kill(q, signal.SIGSTOP)  # this test's QEMU: from here only the bridge can answer
            try:
                t_stop = time.monotonic()
                other = sensor_0(0)
                other.pos = [1.0, 2.5, 0.0]  # not the SENSOR(0) the image was given
                wire.send("DAT_7_SENSOR_0", other)
                assert not wire.wait_for(lambda who, m: who == "plant" and hasattr(m, "status"), 0.5, t_stop), \
                    "the bridge answered a SENSOR(0) that is not the one the image was given"
                t_rep = time.monotonic()
                wire.send("DAT_7_SENSOR_0", sensor_0(0))
                rep = wire.wait_for(lambda who, m: who == "plant" and hasattr(m, "status"), 2, t_rep)
                assert rep, "no answer to the repeated SENSOR(0) of the finished step with the image stopped"
                assert (rep[1].step, rep[1].status, list(rep[1].u), list(rep[1].w)) == \
                    (0, 0, list(done[1].u), list(done[1].w)), "the answer is not the image's COMMAND(0)"
                assert wire.wait_for(lambda who, m: who == 9 and hasattr(m, "w") and not hasattr(m, "u"), 2, t_rep), \
                    "the answer did not include the image's FILTER(0) (the image sends both)"
            finally:
                os.kill(q, signal.SIGCONT)
            proc.terminate()
            proc.wait(timeout=10)
    finally:
        wire.close()


@pytest.mark.skipif("cortex-m0" not in TARGETS, reason="the M0 (the fastest under QEMU) is not in DAT_PIL_TARGETS")
def test_the_image_s_agent_killed_mid_run_is_named_and_qemu_is_gone(tmp_path):
    """dat-sil --kill-agent 0@K with the image in the loop: the bridge SIGKILLs itself at
    SENSOR(K) (QEMU, its child, goes with it: PR_SET_PDEATHSIG); the run fails (exit 1) naming
    agent 0, before the end, and no QEMU is left."""
    out = tmp_path / "out"
    res = subprocess.run([str(BUILD / "host-fixed" / "dat-sil"), str(case1_lasting(0.2, tmp_path / "case1-short.scn")), "--out", str(out),
                          "--bin-dir", str(WORK / "bin-cortex-m0"), "--kill-agent", "0@40"],
                         capture_output=True, text=True, timeout=120, env=ENV)
    assert res.returncode == 1, res.stderr[-3000:]
    assert re.search(r"agent 0 \(pid (\d+)\) was killed by signal 9", res.stderr), res.stderr[-3000:]
    s = json.loads((out / "summary.json").read_text())
    assert s["status"] == "agent died" and s["steps_done"] < 200, s
    qemus = [int(p) for p in re.findall(r"agent 0: cortex-m0 image .* under QEMU \(pid (\d+)\)", res.stderr)]
    assert qemus, res.stderr[-3000:]
    assert all(gone_within(q, 5) for q in qemus), f"QEMU {qemus} outlived the run"


def test_a_restart_of_the_image_s_agent_is_refused_before_anything_starts(tmp_path):
    """dat-sil --restart-agent 0@K starts a fresh agent 0 with --rejoin at step K, which the image
    cannot do (a fresh image waits for SENSOR(0)): dat-pil-agent refuses it (exit 2). That came
    when the restart came, with the run half done ("agent 0 exited with code 2"); dat-sil now
    asks the agent program first (--check-only) and starts nothing (exit 2, no output directory)."""
    out = tmp_path / "out"
    res = subprocess.run([str(BUILD / "host-fixed" / "dat-sil"), str(case1_lasting(0.2, tmp_path / "case1-short.scn")), "--out", str(out),
                          "--bin-dir", str(WORK / "bin-cortex-m0"), "--restart-agent", "0@40"],
                         capture_output=True, text=True, timeout=60, env=ENV)
    assert res.returncode == 2, res.stderr[-3000:]
    assert "agent 0: --rejoin: a fresh image waits for SENSOR(0), it cannot join a run under way" in res.stderr
    assert re.search(r"dat-sil: --restart-agent 0@40: agent 0's program .*bin-cortex-m0/dat-agent refuses the "
                     r"restarted agent's command line \(--rejoin; it exited with code 2, above\); nothing started",
                     res.stderr), res.stderr
    assert "under QEMU" not in res.stderr and not out.exists(), res.stderr


def test_real_time_mode_with_the_image_is_refused_before_anything_starts(tmp_path):
    """dat-sil --realtime with the image as agent 0: dat-pil-agent refuses --realtime (the image
    runs the lockstep protocol only). That came once the logger, the plant and the other agents
    had started ("agent 0 exited with code 2", exit 1); dat-sil now checks agent 0's command line
    with its program first (--check-only) and starts nothing (exit 2, no output directory)."""
    out = tmp_path / "out"
    res = subprocess.run([str(BUILD / "host-fixed" / "dat-sil"), str(case1_lasting(0.2, tmp_path / "case1-short.scn")),
                          "--out", str(out), "--bin-dir", str(WORK / "bin-cortex-m0"), "--realtime", "--rt-priority", "0"],
                         capture_output=True, text=True, timeout=60, env=ENV)
    assert res.returncode == 2, res.stderr[-3000:]
    assert "agent 0: --realtime: the image runs the lockstep protocol only" in res.stderr, res.stderr
    assert re.search(r"dat-sil: agent 0: agent 0's program .*bin-cortex-m0/dat-agent refuses its command line \(it "
                     r"exited with code 2, above\); nothing started", res.stderr), res.stderr
    assert "under QEMU" not in res.stderr and "real-time mode:" not in res.stderr and not out.exists(), res.stderr


def test_a_url_with_a_ttl_is_refused_without_multi_host():
    """--url with ttl=1 would send the run's multicast off this host: refused (exit 2) unless
    --multi-host (--check-only: were it accepted, nothing would be sent either)."""
    base = free_port_base()
    res = run_bridge(ARITH[ONE], ONE, image(ONE), base, "--check-only", **{"--url": f"udpm://239.255.76.67:{base + 15}?ttl=1"})
    assert res.returncode == 2, res.stderr
    assert "ttl=1 would send multicast off this host" in res.stderr, res.stderr


@pytest.mark.parametrize("base,rc", [(65524, 0), (65525, 2)])
def test_the_port_base_must_leave_room_for_the_run_s_ports(base, rc):
    """--port-base B takes ports B .. B + n + 1 (n + 2 of them): 65524 is the highest for n = 10
    (--check-only: nothing started)."""
    res = run_bridge(ARITH[ONE], ONE, image(ONE), base, "--check-only", **{"--url": "udpm://239.255.76.67:7667?ttl=0"})
    assert res.returncode == rc, res.stderr
    assert ("--port-base must leave room for 12 ports" in res.stderr) == (rc == 2), res.stderr


def test_check_scenario_refuses_an_upsilon0_other_than_the_image_s(tmp_path):
    """--check-scenario takes upsilon0 from the file as dat-sil gives it to agent 0: the image's is
    zero (its static cfg), so upsilon0 = 0, 0.5 is refused, naming the line."""
    scn = tmp_path / "ups.scn"
    text = re.sub(r"^upsilon0\s*=.*$", "upsilon0  = 0, 0.5", CASE1.read_text(), flags=re.M)
    scn.write_text(text)
    line = next(i for i, l in enumerate(text.splitlines(), 1) if l.startswith("upsilon0"))
    res = subprocess.run([str(bridge("fixed")), "--target", "cortex-m0", "--image", str(image("cortex-m0")),
                          "--check-scenario", str(scn)], capture_output=True, text=True, timeout=20, env=ENV)
    assert res.returncode == 2, res.stdout + res.stderr
    assert f"{scn}:{line}: agent 0: --upsilon0 (each component) 0.5, but the image" in res.stderr, res.stderr


# ---------------------------------------------------------------- the bridge's own checks (stand-in)

def bridge_with(tmp_path: Path, mode: str, base: int, *extra, env_extra=None, **repl) -> tuple[subprocess.Popen, Path, Path]:
    """dat-pil-agent with the stand-in in MODE (stderr into tmp_path/stderr); the process, the
    stderr file and the stand-in's pid file. Run it under reaped()."""
    fake, env, pidfile = stand_in(tmp_path, mode)
    env.update(env_extra or {})
    err = tmp_path / "stderr"
    with open(err, "w") as f:
        proc = subprocess.Popen([str(bridge(ARITH[ONE])), "--target", ONE, "--image", str(image(ONE)),
                                 "--qemu", str(fake), *extra, *agent_args(base, **repl)], stderr=f, env=env)
    return proc, err, pidfile


def wait_started(pidfile: Path, proc: subprocess.Popen, err: Path) -> None:
    t0 = time.monotonic()
    while not pidfile.exists() and time.monotonic() - t0 < 10:
        assert proc.poll() is None, err.read_text()
        time.sleep(0.05)
    assert pidfile.exists(), f"the stand-in was not started: {err.read_text()}"
    time.sleep(0.5)  # connected, saying hello


def multicast_tx() -> socket.socket:
    tx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    tx.setsockopt(socket.IPPROTO_IP, socket.IP_MULTICAST_TTL, 0)
    return tx


def test_uart0_framing_errors_are_counted_and_the_frames_after_them_kept(tmp_path):
    """dat_frame.c's receiver, as the bridge reads UART0 with it: a frame of length 0, one longer
    than any payload and one with a bad second checksum byte are counted (bad 3) and dropped; a
    stray sync byte before a frame's D4 7A loses nothing (the next four HELLOs and that one: 5)."""
    proc, err, pidfile = bridge_with(tmp_path, "noisy", free_port_base(), "--silence-timeout", "30",
                                     **{"--join-timeout": "2"})
    try:
        with reaped(proc):
            rc = proc.wait(timeout=30)
        text = err.read_text()
        assert rc == 3, text
        m = re.search(r"image frames in (\d+), out \d+ \(\d+ repeats held back\), bad (\d+), unknown (\d+)", text)
        assert m, text
        assert (int(m.group(1)), int(m.group(2)), int(m.group(3))) == (5, 3, 0), m.group(0)
    finally:
        kill_stand_in(pidfile)


def test_the_image_s_frames_are_relayed_and_an_event_before_sensor_0_is_not_given_to_it(tmp_path):
    """The stand-in answers a SENSOR(k) with a FILTER(k) and a COMMAND(k) (rejected 3), and records
    what UART0 gave it. The neighbours' FILTERs and the SENSOR reach it byte for byte, the EVENT
    before SENSOR(0) does not (the image would count it as a rejection); its FILTER goes to both
    neighbours at once (neither has asked for it: the bridge's FILTER(k) replies and re-sends are
    not what delivers it), its COMMAND to the plant; its count of rejections is reported."""
    sys.path.insert(0, str(GEN_PY))
    from dat import event_t
    base = free_port_base()
    rxfile = tmp_path / "rx"
    wire = Wire(base)
    proc, err, pidfile = bridge_with(tmp_path, "answer", base, "--silence-timeout", "30",
                                     env_extra={"FAKE_QEMU_RXFILE": str(rxfile)})

    def event(kind):
        e = event_t()
        e.run, e.step, e.kind, e.reason = 7, -1, kind, ""
        return e

    try:
        with reaped(proc):
            wait_started(pidfile, proc, err)
            assert wire.wait_for(lambda who, m: who == "plant" and hasattr(m, "arith"), 10), "no HELLO"
            wire.send("DAT_7_EVENT", event("start"))
            wire.send("DAT_7_FILTER_9", filter_of(9, 0))
            wire.send("DAT_7_FILTER_1", filter_of(1, 0))
            wire.pump(0.3)
            t_sensor = time.monotonic()
            wire.send("DAT_7_SENSOR_0", sensor_0(0))
            cmd = wire.wait_for(lambda who, m: who == "plant" and hasattr(m, "status"), 10, t_sensor)
            assert cmd, f"no COMMAND_0(0) at the plant: {err.read_text()}"
            for who in (1, 9):
                f = wire.wait_for(lambda w, m: w == who and hasattr(m, "w") and not hasattr(m, "u"), 5, t_sensor)
                assert f and (f[1].step, f[1].agent, list(f[1].w)) == (0, 0, [0.5, -0.75, 0.0]), \
                    f"the image's FILTER_0(0) did not reach neighbour {who}"
            wire.send("DAT_7_EVENT", event("end"))
            rc = proc.wait(timeout=10)
        text = err.read_text()
        assert rc == 0, text
        assert (cmd[1].step, cmd[1].status, cmd[1].rejected) == (0, 0, 3), cmd[1]
        assert "the image rejected 3 messages" in text, text
        got = rxfile.read_text().split()
        assert sorted(got[:2]) == sorted([filter_of(9, 0).encode().hex(), filter_of(1, 0).encode().hex()]) \
            and got[2] == sensor_0(0).encode().hex(), got
        assert event("start").encode().hex() not in got, "the EVENT before SENSOR(0) was given to the image"
    finally:
        wire.close()
        kill_stand_in(pidfile)


def test_messages_of_another_run_are_counted_and_an_abort_ends_it_with_rtstats(tmp_path):
    """An EVENT abort of another run (run 8) and a message on another run's prefix (DAT_8_) do not
    stop the bridge of run 7: both are its rejections (run=2), which the end-of-run RTSTATS to
    the plant carries when run 7's abort ends it (exit 0). With no SENSOR pending, the abort
    does not say that the image had not answered one."""
    import lcm
    sys.path.insert(0, str(GEN_PY))
    from dat import event_t, rtstats_t
    base = free_port_base()
    got = []
    lc = lcm.LCM(f"udpm://239.255.76.67:{base}?ttl=0")  # the plant's inbox
    lc.subscribe("DAT_7_RTSTATS_0", lambda ch, data: got.append(rtstats_t.decode(data)))
    tx = multicast_tx()
    proc, err, pidfile = bridge_with(tmp_path, "hello-only", base, "--silence-timeout", "30")

    def abort(run):
        e = event_t()
        e.run, e.step, e.kind, e.reason = run, 3, "abort", "a test"
        return e.encode()

    try:
        with reaped(proc):
            wait_started(pidfile, proc, err)
            tx.sendto(lc02("DAT_7_EVENT", abort(8), 0), ("239.255.76.67", base + 2))
            tx.sendto(lc02("DAT_8_SENSOR_0", sensor_like(0), 1), ("239.255.76.67", base + 2))
            t0 = time.monotonic()
            while time.monotonic() - t0 < 1:
                lc.handle_timeout(50)
            assert proc.poll() is None, f"run 8's abort stopped run 7's bridge: {err.read_text()}"
            tx.sendto(lc02("DAT_7_EVENT", abort(7), 2), ("239.255.76.67", base + 2))
            while proc.poll() is None and time.monotonic() - t0 < 15:
                lc.handle_timeout(50)
            rc = proc.wait(timeout=10)
            for _ in range(10):
                lc.handle_timeout(20)
        text = err.read_text()
        assert rc == 0, text
        assert "the bridge rejected 2 messages: run=2" in text, text
        assert "had not answered the SENSOR" not in text, text
        assert got, "no RTSTATS_0 at the plant at the end of the run"
        assert (got[0].run, got[0].agent, list(got[0].rejected)) == (7, 0, [0, 2, 0, 0, 0, 0, 0]), got[0]
    finally:
        tx.close()
        kill_stand_in(pidfile)


def test_repeats_of_an_unanswered_sensor_do_not_put_off_the_silence_timeout(tmp_path):
    """--silence-timeout runs from the first SENSOR given to the image that it has not answered:
    the plant's repeats of it (every 10 ms in a run, here every 0.2 s) do not restart it, or a
    stuck image would never be named while the plant keeps asking."""
    base = free_port_base()
    tx = multicast_tx()
    proc, err, pidfile = bridge_with(tmp_path, "hello-only", base, "--silence-timeout", "1")
    try:
        with reaped(proc):
            wait_started(pidfile, proc, err)
            t0, k = time.monotonic(), 0
            while proc.poll() is None and time.monotonic() - t0 < 15:
                tx.sendto(lc02("DAT_7_SENSOR_0", sensor_like(0), k), ("239.255.76.67", base + 2))
                k += 1
                time.sleep(0.2)
            assert proc.poll() is not None, "the bridge still waits after 15 s of repeated SENSOR(0)s (--silence-timeout 1)"
            rc = proc.wait(timeout=10)
        text = err.read_text()
        assert rc == 1, text
        assert "has not answered the SENSOR given to it" in text, text
    finally:
        tx.close()
        kill_stand_in(pidfile)


def test_after_sensor_0_the_plant_timeout_ends_it_not_the_join_timeout(tmp_path):
    """SENSOR(0) joins the run: from then --plant-timeout (1 s here) is the plant's silence
    allowed (exit 3), not --join-timeout (30 s)."""
    base = free_port_base()
    tx = multicast_tx()
    proc, err, pidfile = bridge_with(tmp_path, "hello-only", base, "--silence-timeout", "60",
                                     **{"--plant-timeout": "1", "--join-timeout": "30"})
    try:
        with reaped(proc):
            wait_started(pidfile, proc, err)
            tx.sendto(lc02("DAT_7_SENSOR_0", sensor_like(0), 0), ("239.255.76.67", base + 2))
            rc = proc.wait(timeout=20)
        text = err.read_text()
        assert rc == 3, text
        assert "no message from the plant for 1 s; exiting" in text, text
    finally:
        tx.close()
        kill_stand_in(pidfile)


def test_exit_at_step_exits_75_at_that_sensor(tmp_path):
    """--exit-at-step K (dat-sil --exit-agent): the bridge exits 75 at SENSOR(K), as dat-agent does."""
    base = free_port_base()
    tx = multicast_tx()
    proc, err, pidfile = bridge_with(tmp_path, "hello-only", base, "--silence-timeout", "60",
                                     "--exit-at-step", "2")
    try:
        with reaped(proc):
            wait_started(pidfile, proc, err)
            for k in range(3):
                tx.sendto(lc02("DAT_7_SENSOR_0", sensor_like(k), k), ("239.255.76.67", base + 2))
                time.sleep(0.05)
            rc = proc.wait(timeout=20)
        text = err.read_text()
        assert rc == 75, text
        assert "fault injection: exiting at step 2" in text, text
        assert gone_within(int(pidfile.read_text()), 2), "the stand-in QEMU outlived dat-pil-agent"
    finally:
        tx.close()
        kill_stand_in(pidfile)


def test_an_image_whose_hello_has_another_arithmetic_is_refused(tmp_path):
    """The image's HELLO names its arithmetic: one other than --target's (an image of another
    build) is not the agent asked for (exit 2), though its agent and neighbours are right."""
    other = "fixed" if ARITH[ONE] != "fixed" else "float"
    proc, err, pidfile = bridge_with(tmp_path, "hello-only", free_port_base(), "--silence-timeout", "8",
                                     env_extra={"FAKE_QEMU_ARITH": other})
    try:
        with reaped(proc):
            rc = proc.wait(timeout=20)
        text = err.read_text()
        assert rc == 2, text
        assert f"is not the agent asked for: its HELLO says agent 0, algorithm 1, p 2, 2 neighbours (1, 9), " \
               f"arithmetic {other}" in text, text
        assert gone_within(int(pidfile.read_text()), 2), "the stand-in QEMU outlived dat-pil-agent"
    finally:
        kill_stand_in(pidfile)


def test_a_sigterm_while_qemu_has_not_connected_exits_for_the_signal(tmp_path):
    """A SIGTERM while the bridge waits for QEMU to connect UART0 (dat-sil stopping the run) ends it
    with 128 + 15, as at any other time, and stops QEMU."""
    proc, err, pidfile = bridge_with(tmp_path, "no-connect", free_port_base(), "--connect-timeout", "30")
    try:
        with reaped(proc):
            t0 = time.monotonic()
            while not pidfile.exists() and time.monotonic() - t0 < 10:
                time.sleep(0.05)
            assert pidfile.exists(), err.read_text()
            time.sleep(0.3)
            proc.send_signal(signal.SIGTERM)
            rc = proc.wait(timeout=10)
        text = err.read_text()
        assert rc == 128 + signal.SIGTERM, (rc, text)
        assert "did not connect UART0" not in text, text
        assert gone_within(int(pidfile.read_text()), 5), "the stand-in QEMU outlived dat-pil-agent"
    finally:
        kill_stand_in(pidfile)
