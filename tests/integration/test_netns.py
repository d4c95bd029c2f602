"""Agents spread over three network namespaces, as over three hosts (issue 6, multi-host).

The test creates its own network: namespaces <P>a, <P>b, <P>c, each with a veth
link to a bridge that lives in a fourth namespace <P>br (nothing is added to
the host's own network namespace), addresses 10.213.0.1-3/24, and a route for
224.0.0.0/4 over the veth, so that multicast with ttl=1 crosses the bridge
and reaches the other namespaces (and nothing else: the bridge has no uplink).

The launcher, the plant and the loggers run in <P>a, agents i = 0..5 run in
namespace a, b or c by i mod 3 (the launcher's --bin-dir points to wrappers
that `ip netns exec` the real binaries).  The run uses ttl=1, explicitly, on
every bus (the only place in the project where ttl is not 0).  Its
trajectory must be byte-identical to the same scenario run on one host.

Skipped, with the reason, where namespaces cannot be created (not root, no
`ip`, or the kernel refuses).
"""

from __future__ import annotations

import os
import shutil
import subprocess
from pathlib import Path

import pytest

from sil_helpers import BIN as _BIN, ENV, export, scenario_with

BIN = _BIN.resolve()  # the wrappers exec it from another directory
P = f"datns{os.getpid() % 10000}"
SPOKES = ("a", "b", "c")
N = 6
URL_TTL1 = "udpm://239.255.76.67:7667?ttl=1"


def ip(*args, ns=None, check=True):
    cmd = ["ip"] + (["-n", ns] if ns else []) + list(args)
    return subprocess.run(cmd, capture_output=True, text=True, check=check, timeout=30)


def teardown():
    for x in SPOKES + ("br",):
        subprocess.run(["ip", "netns", "del", P + x], capture_output=True, timeout=30)


@pytest.fixture(scope="module")
def netns():
    if os.geteuid() != 0:
        pytest.skip("multi-host test needs root to create network namespaces")
    if shutil.which("ip") is None:
        pytest.skip("multi-host test needs iproute2's ip")
    teardown()
    try:
        ip("netns", "add", P + "br")
    except subprocess.CalledProcessError as e:
        pytest.skip(f"this machine cannot create network namespaces: {e.stderr.strip()}")
    try:
        ip("link", "add", "br0", "type", "bridge", ns=P + "br")
        ip("link", "set", "br0", "type", "bridge", "mcast_snooping", "0", ns=P + "br")
        ip("link", "set", "br0", "up", ns=P + "br")
        for k, x in enumerate(SPOKES, start=1):
            ns = P + x
            ip("netns", "add", ns)
            ip("link", "set", "lo", "up", ns=ns)
            ip("link", "add", "veth0", "netns", ns, "type", "veth", "peer", "name", f"p{x}", "netns", P + "br")
            ip("link", "set", f"p{x}", "master", "br0", ns=P + "br")
            ip("link", "set", f"p{x}", "up", ns=P + "br")
            ip("addr", "add", f"10.213.0.{k}/24", "dev", "veth0", ns=ns)
            ip("link", "set", "veth0", "up", ns=ns)
            ip("route", "add", "224.0.0.0/4", "dev", "veth0", ns=ns)
    except subprocess.CalledProcessError as e:
        teardown()
        pytest.skip(f"cannot build the test network: {' '.join(e.cmd)}: {e.stderr.strip()}")
    yield {x: P + x for x in SPOKES}
    teardown()


def scenario(tmp_path: Path) -> Path:
    return scenario_with(tmp_path, "netns", n=N, duration=2)


def wrappers(tmp_path: Path, spokes: dict) -> Path:
    """A --bin-dir whose dat-agent runs agent i in namespace spokes[i mod 3]."""
    d = tmp_path / "bin"
    d.mkdir()
    nss = " ".join(spokes[x] for x in SPOKES)
    (d / "dat-agent").write_text(f"""#!/bin/bash
# run dat-agent --id I ... in namespace number I mod 3
set -e
id=
prev=
for a in "$@"; do [ "$prev" = --id ] && id=$a; prev=$a; done
nss=({nss})
# inside the namespace: record where this agent really runs, then become it
exec ip netns exec "${{nss[$((id % 3))]}}" /bin/bash -c \
    'ip netns identify > "$0/where.$1"; shift; exec "$@"' {d} "$id" {BIN}/dat-agent "$@"
""")
    for exe in BIN.iterdir():
        if exe.name.startswith("dat-") and exe.name != "dat-agent" and os.access(exe, os.X_OK):
            (d / exe.name).symlink_to(exe)
    for f in d.iterdir():
        if not f.is_symlink():
            f.chmod(0o755)
    return d


def test_agents_over_three_namespaces_give_the_one_host_trajectory(netns, tmp_path):
    scn = scenario(tmp_path)
    one = subprocess.run([str(BIN / "dat-sil"), str(scn), "--out", str(tmp_path / "one"), "--progress", "0"],
                         capture_output=True, text=True, env=ENV, timeout=300)
    assert one.returncode == 0, one.stderr
    bindir = wrappers(tmp_path, netns)
    res = subprocess.run(["ip", "netns", "exec", netns["a"], str(BIN / "dat-sil"), str(scn),
                          "--out", str(tmp_path / "multi"), "--progress", "0", "--bin-dir", str(bindir),
                          "--url", URL_TTL1, "--multi-host"],
                         capture_output=True, text=True, env=ENV, timeout=300)
    assert res.returncode == 0, res.stderr
    assert "warning: --url ttl=1" in res.stderr  # ttl > 0 is never silent
    # each agent really ran in its namespace (the wrapper asked the kernel, from inside)
    where = {i: (bindir / f"where.{i}").read_text().split() for i in range(N)}
    assert where == {i: [netns[SPOKES[i % 3]]] for i in range(N)}, where
    a = export(tmp_path / "one")
    b = export(tmp_path / "multi")
    assert len(a) > 10_000
    assert a == b
