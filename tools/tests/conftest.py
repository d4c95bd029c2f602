"""Shared fixtures: the generated LCM types, synthetic logs, a small DAT simulation."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

from dat_tools._common import load_dat_types

DATA = Path(__file__).parent / "data"
PREFIX = "DAT_4242_"
RUN = 4242


@pytest.fixture(scope="session")
def dat():
    return load_dat_types()


def entry_point(name: str) -> str:
    """The installed console script of the venv running the tests."""
    p = Path(sys.executable).parent / name
    assert p.exists(), f"{p} missing: is dat-tools installed (pip install -e tools)?"
    return str(p)


def ring_laplacian(n):
    L = np.zeros((n, n))
    for i in range(n):
        j = (i + 1) % n
        L[i, j] = L[j, i] = -1
        L[i, i] += 1
        L[j, j] += 1
    return L


def simulate_case1(steps=2000, dt=1e-3, n=10, alpha=20.0, beta=400.0, gamma=5.0, truth_every=10):
    """The paper's case 1 (Algorithm 1, ring), discretised per the firmware/plant
    contract including the sgn terms.  Returns a list of per-TRUTH dicts."""
    L = ring_laplacian(n)
    nbrs = [np.nonzero(L[i] < 0)[0] for i in range(n)]
    b = np.arange(-4, 6, dtype=float)
    x = np.stack([0.1 * b, -0.2 * b], axis=1)
    v = np.stack([0.2 * b, 0.1 * b], axis=1)
    r, vr = x.copy(), v.copy()
    ups = np.zeros((n, 2))
    idx = np.arange(1, n + 1)[:, None]

    def ar(t):
        m = np.mod(t, 2.0)
        return 0.1 * np.stack([np.sin(5 * t) + m, np.cos(5 * t) + m], axis=0)[None, :] * idx

    out = []
    for k in range(steps + 1):
        t = k * dt
        a = ar(t)
        y = L @ x
        w = ups - alpha * y
        sg = np.stack([np.sign(w[i] - w[nbrs[i]]).sum(axis=0) for i in range(n)])
        u = -alpha * y + beta * (L @ w) + gamma * sg + a
        if k % truth_every == 0 or k == steps:
            last = k == steps
            out.append(dict(step=k, t=t, x=x.copy(), v=v.copy(), r=r.copy(), vr=vr.copy(),
                            u=np.zeros_like(u) if last else u.copy(), w=np.zeros_like(w) if last else w.copy()))
        ups = ups + dt * (y - beta * (L @ w) - gamma * sg - a)
        x, v = x + dt * v + 0.5 * dt * dt * u, v + dt * u
        r, vr = r + dt * vr + 0.5 * dt * dt * a, vr + dt * a
    return out


def truth_msg(dat, rec, run=RUN, dim=None):
    m = dat.truth_t()
    m.run, m.step, m.t = run, rec["step"], rec["t"]
    n, p = rec["x"].shape
    m.n, m.dim = n, dim or p

    def pad(a):
        return [list(row) + [0.0] * (3 - len(row)) for row in a.tolist()]

    for f in ("x", "v", "r", "vr", "u", "w"):
        setattr(m, f, pad(rec[f]))
    return m


def synthetic_records(steps, n=3, p=2, final=None):
    """TRUTH records at the given steps with known values:
    x[i][k] = step + 10 i + 0.1 k, v = -x, r = 2x, vr = x / 3, u = 1, w = 0.5."""
    recs = []
    for s in steps:
        x = np.array([[s + 10 * i + 0.1 * k for k in range(p)] for i in range(n)], dtype=float)
        recs.append(dict(step=s, t=s * 1e-3, x=x, v=-x, r=2 * x, vr=x / 3,
                         u=np.ones((n, p)), w=0.5 * np.ones((n, p))))
    return recs


def write_log(path, items):
    """items: (utime, channel, lcm message or bytes)."""
    import lcm

    log = lcm.EventLog(str(path), "w", overwrite=True)
    for utime, channel, msg in items:
        log.write_event(utime, channel, msg if isinstance(msg, bytes) else msg.encode())
    log.close()
    return path


def write_truth_log(path, dat, recs, prefix=PREFIX, run=RUN, t0=1_700_000_000_000_000, extra=()):
    items = [(t0 + int(rec["t"] * 1e6), prefix + "TRUTH", truth_msg(dat, rec, run)) for rec in recs]
    items += list(extra)
    items.sort(key=lambda it: it[0])
    return write_log(path, items)


def patch_message(path, channel, index, patch):
    """Corrupts, in place, the data of the index-th message of channel in the
    lcm-logger log at path (its length kept, so the log's framing stays whole):
    patch(bytearray of the data) edits it.  Returns (its event number in the
    log, the byte its event header starts at, its data before the change);
    the log is walked here, by its 28-byte event headers."""
    import struct
    from types import SimpleNamespace

    buf = bytearray(path.read_bytes())
    off, k = 0, 0
    while off < len(buf):
        _sync, num, _utime, clen, dlen = struct.unpack_from(">4sqqii", buf, off)
        a = off + 28 + clen
        if buf[off + 28:a].decode() == channel:
            if k == index:
                data = bytearray(buf[a:a + dlen])
                old = bytes(data)
                patch(data)
                assert len(data) == dlen
                buf[a:a + dlen] = data
                path.write_bytes(bytes(buf))
                return SimpleNamespace(num=num, byte=off, data=old)
            k += 1
        off = a + dlen
    raise AssertionError(f"{path}: no message {index} on {channel}")


def set_truth_n(data, n=100000):
    """patch_message's patch: dat.truth_t's n field (after the fingerprint, run, step, t) set to n."""
    import struct

    struct.pack_into(">i", data, 28, n)


def flip_fingerprint(data):
    """patch_message's patch: the fingerprint's first byte inverted (no generated type has it)."""
    data[0] ^= 0xFF
