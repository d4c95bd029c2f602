import json
import math
import os
import subprocess

import numpy as np
import pytest

from conftest import DATA, entry_point
from dat_tools import gains

CASE1 = DATA / "paper-case1.json"
CASE2 = DATA / "paper-case2.json"


def scenario(path, **over):
    d = json.loads(path.read_text())
    d.update(over)
    return d


def write(tmp_path, d, name="s.json"):
    p = tmp_path / name
    p.write_text(json.dumps(d))
    return p


def run(args, capsys):
    rc = gains.main([str(a) for a in args])
    out, err = capsys.readouterr()
    return rc, out, err


# ---------------------------------------------------------------- independent reference
def simulate_linear(alg, n, edges, g, dt, x, v, ups, steps):
    """The contract's recurrence, agent by agent with neighbour sums, sgn and
    inputs removed.  x, v, ups: (n, p).  Written independently of gains.mode_matrix."""
    nbrs = [[] for _ in range(n)]
    for a, b in edges:
        nbrs[a].append(b)
        nbrs[b].append(a)
    al, be, ka = g["alpha"], g["beta"], g.get("kappa", 0.0)
    x, v, ups = x.copy(), v.copy(), ups.copy()
    for _ in range(steps):
        y = np.stack([sum(x[i] - x[j] for j in nbrs[i]) for i in range(n)])
        w = ups - al * y
        if alg == 1:
            dw = np.stack([sum(w[i] - w[j] for j in nbrs[i]) for i in range(n)])
            u = -al * y + be * dw
            ups = ups + dt * (y - be * dw)
        else:
            u = -ka * x - ka * v - al * y + be * w
            ups = ups + dt * (y - be * w)
        x, v = x + dt * v + 0.5 * dt * dt * u, v + dt * u
    return x, v, ups


def modal_prediction(alg, L, g, dt, x, v, ups, steps):
    lam, E = np.linalg.eigh(L)
    cx, cv, cu = E.T @ x, E.T @ v, E.T @ ups
    for j, l in enumerate(lam):
        A = np.linalg.matrix_power(gains.mode_matrix(alg, max(l, 0.0), g["alpha"], g["beta"], g.get("kappa", 0.0), dt),
                                   steps)
        s = A @ np.stack([cx[j], cv[j], cu[j]])
        cx[j], cv[j], cu[j] = s
    return E @ cx, E @ cv, E @ cu


def random_state(n, p, seed, disagreement):
    rng = np.random.default_rng(seed)
    st = [rng.standard_normal((n, p)) for _ in range(3)]
    if disagreement:
        st = [s - s.mean(axis=0) for s in st]
    return st


@pytest.mark.parametrize("path,alg,dt,steps", [(CASE1, 1, 0.001, 400), (CASE2, 2, 0.001, 400),
                                               (CASE1, 1, 0.01, 60), (CASE2, 2, 0.006, 60)])
def test_mode_matrices_match_direct_simulation(path, alg, dt, steps):
    s = scenario(path)
    n = s["n"]
    L = gains.laplacian(n, s["edges"])
    x, v, u = random_state(n, 2, 1, disagreement=(alg == 1))
    sim = simulate_linear(alg, n, s["edges"], s, dt, x, v, u, steps)
    pred = modal_prediction(alg, L, s, dt, x, v, u, steps)
    for a, b in zip(sim, pred):
        scale = max(1.0, np.abs(a).max())
        assert np.abs(a - b).max() <= 1e-9 * scale


@pytest.mark.parametrize("path,dt", [(CASE1, 0.001), (CASE1, 0.01), (CASE2, 0.001), (CASE2, 0.006)])
def test_spectral_radius_matches_growth_rate(path, dt):
    s = scenario(path, dt=dt)
    an = gains.analyse(gains.validate(s))
    n = s["n"]
    st = random_state(n, 1, 2, disagreement=(s["algorithm"] == 1))
    norm = lambda st: math.sqrt(sum(float(np.sum(q * q)) for q in st))
    chunk = 20
    for _ in range(30):  # power iteration, renormalised so unstable runs do not overflow
        st = [q / norm(st) for q in st]
        st = simulate_linear(s["algorithm"], n, s["edges"], s, dt, *st, chunk)
    rate = norm(st) ** (1.0 / chunk)
    assert rate == pytest.approx(an.radius_verdict, rel=2e-3)
    assert (rate < 1.0) == an.stable


def test_laplacian_ring10():
    s = scenario(CASE1)
    ev = gains.laplacian_eigs(gains.laplacian(10, s["edges"]))
    assert ev[0] == 0.0
    assert ev[1] == pytest.approx(2 - 2 * math.cos(2 * math.pi / 10))
    assert f"{ev[1]:.3f}" == "0.382" and f"{ev[-1]:.3f}" == "4.000"


def test_case1(capsys):
    rc, out, err = run(["--json", CASE1], capsys)
    assert rc == 0 and err == ""
    assert "graph Laplacian: lambda2(L) = 0.382, lambdan(L) = 4.000" in out
    l2, ln = 2 - 2 * math.cos(math.pi / 5), 4.0
    beta_req = (1 + 20 ** 4 * ln ** 2) / (4 * l2 * (20 * l2 - 1) * 19)
    assert f"required > {1 / l2:.4g}, given 20: met" in out
    assert f"required > {9 * 3.442196:.4g}, given 5: NOT met" in out
    assert f"required > {beta_req:.4g}, given 400: NOT met" in out
    assert "WARNING: 2 sufficient condition(s) of Theorem 3.1 not met (gamma, beta)" in out
    assert "result: the discretised linear loop is stable" in out
    an = gains.analyse(gains.validate(scenario(CASE1)))
    assert 0.99 < an.radius < 1.0
    # the stiffest filter mode 1 - dt beta lambdan reaches -1 at dt = 2 / (beta lambdan)
    assert an.dt_max == pytest.approx(2 / (400 * 4), rel=1e-3)
    assert "largest stable period: 0.00125 s" in out


def test_case2(capsys):
    rc, out, err = run([CASE2], capsys)  # a .json SCENARIO is read directly
    assert rc == 0 and err == ""
    assert "Theorem 4.1" in out and "lambda2(L) = 0.382, lambdan(L) = 4.000" in out
    l2, ln, k, a, n = 2 - 2 * math.cos(math.pi / 5), 4.0, 2.0, 10.0, 10
    gamma_req = (a + 1) / (a - math.sqrt(n)) * (k * 19.42954 + k * 2.0 + 1.0)
    beta_req = (k ** 2 / (k + (a - 1) * l2)
                + ((k - 1) ** 2 + 2 * a ** 2 * (k - 1) * ln + a ** 4 * ln ** 2) / (a * l2 + k - 1)) / (4 * (a - 1))
    assert "kappa > 1: required > 1, given 2: met" in out
    assert f"required > {math.sqrt(10):.4g}, given 10: met" in out
    assert f"required > {gamma_req:.4g}, given 50: NOT met" in out
    assert f"required > {beta_req:.4g}, given 450: NOT met" in out
    assert "average mode" in out
    assert "result: the discretised linear loop is stable" in out
    an = gains.analyse(gains.validate(scenario(CASE2)))
    assert an.dt_max == pytest.approx(2 / 450, rel=1e-3)  # 1 - dt beta reaches -1


def test_unstable_period(tmp_path, capsys):
    p = write(tmp_path, scenario(CASE1, dt=0.01))
    rc, out, err = run(["--json", p], capsys)
    assert rc == 1
    assert "ERROR" in err and "unstable" in err
    an = gains.analyse(gains.validate(scenario(CASE1, dt=0.01)))
    assert an.radius > 1
    assert f"spectral radius {an.radius:.6f}" in err
    assert "dt = 0.01 s" in err and "largest stable period 0.00125 s" in err
    assert "period-2" in err
    rc, out, err = run(["--json", p, "--force"], capsys)
    assert rc == 0 and err == ""
    assert "WARNING (--force): the discretised closed loop is unstable" in out


def test_largest_stable_period_is_the_boundary():
    for path in (CASE1, CASE2):
        s = gains.validate(scenario(path))
        lams = gains.relevant_lambdas(s["algorithm"], gains.laplacian_eigs(gains.laplacian(s["n"], s["edges"])))
        dtm = gains.largest_stable_dt(s["algorithm"], lams, s)
        assert gains.max_radius(s["algorithm"], lams, s, dtm * 0.999) < 1
        assert gains.max_radius(s["algorithm"], lams, s, dtm * 1.001) >= 1
        for f in (0.1, 0.5, 0.9):  # stable all the way below it
            assert gains.max_radius(s["algorithm"], lams, s, dtm * f) < 1


def test_lightly_damped_warning(tmp_path, capsys):
    rc, out, err = run(["--json", write(tmp_path, scenario(CASE1, dt=0.0012))], capsys)
    assert rc == 0
    assert "WARNING: lightly damped mode near z = -1 at lambda = 4.000" in out
    rc, out, err = run(["--json", CASE1], capsys)
    assert "lightly damped" not in out


def test_alg1_beta_undefined_and_met(tmp_path, capsys):
    # a complete graph K4 (lambda2 = lambdan = 4) with gains that meet everything
    edges = [[a, b] for a in range(4) for b in range(a + 1, 4)]
    d = scenario(CASE1, n=4, edges=edges, graph="complete", alpha=3.0, beta=1e5, gamma=100.0, dt=1e-6)
    rc, out, err = run(["--json", write(tmp_path, d)], capsys)
    assert rc == 0
    assert "lambda2(L) = 4.000, lambdan(L) = 4.000" in out
    assert "NOT met" not in out and "WARNING: " not in out
    d = scenario(CASE1, alpha=0.5)
    rc, out, err = run(["--json", write(tmp_path, d)], capsys)
    assert "required > undefined" in out and "needs alpha > 1" in out


def test_scenario_bin(tmp_path, capsys):
    scn = tmp_path / "paper-case1.scn"
    scn.write_text("# fake\n")
    fake = tmp_path / "dat-scenario"
    fake.write_text(f"""#!/bin/sh
[ "$1" = --json ] && [ "$2" = --bounds ] && [ "$3" = "{scn}" ] || {{ echo "bad args: $*" >&2; exit 3; }}
cat "{CASE1}"
""")
    fake.chmod(0o755)
    rc, out, err = run([scn, "--scenario-bin", fake], capsys)
    assert rc == 0, err
    assert "scenario paper-case1" in out and "lambda2(L) = 0.382" in out
    rc, out, err = run([scn, "--scenario-bin", tmp_path / "missing"], capsys)
    assert rc == 2 and "not found" in err
    fake.write_text("#!/bin/sh\necho 'x.scn:3: unknown key' >&2; exit 1\n")
    rc, out, err = run([scn, "--scenario-bin", fake], capsys)
    assert rc == 2 and "unknown key" in err


def test_bad_input(tmp_path, capsys):
    rc, out, err = run(["--json", tmp_path / "nope.json"], capsys)
    assert rc == 2 and "No such file" in err
    bad = tmp_path / "bad.json"
    bad.write_text("{")
    assert run(["--json", bad], capsys)[0] == 2
    d = scenario(CASE1, edges=[[0, 1], [2, 3]], n=4)
    rc, out, err = run(["--json", write(tmp_path, d)], capsys)
    assert rc == 2 and "not connected" in err
    d = scenario(CASE2)
    del d["kappa"]
    rc, out, err = run(["--json", write(tmp_path, d)], capsys)
    assert rc == 2 and "kappa" in err
    rc, out, err = run(["--json", write(tmp_path, scenario(CASE1, edges=[[0, 10]]))], capsys)
    assert rc == 2 and "bad edge" in err
    rc, out, err = run(["--json", write(tmp_path, scenario(CASE1, dt=0))], capsys)
    assert rc == 2 and "dt must be > 0" in err
    rc, out, err = run([tmp_path / "nonexistent-scenario"], capsys)
    assert rc == 2 and "no such scenario" in err


def test_console_script(tmp_path):
    r = subprocess.run([entry_point("dat-gains"), "--json", str(CASE1)], capture_output=True, text=True)
    assert r.returncode == 0 and "lambda2(L) = 0.382" in r.stdout
    p = write(tmp_path, scenario(CASE1, dt=0.01))
    r = subprocess.run([entry_point("dat-gains"), "--json", str(p)], capture_output=True, text=True)
    assert r.returncode == 1 and "ERROR" in r.stderr


REAL_BIN = gains.DEFAULT_SCENARIO_BIN


@pytest.mark.skipif(not REAL_BIN.exists(), reason="build/host-double/dat-scenario not built")
@pytest.mark.parametrize("name,alg", [("paper-case1", 1), ("paper-case2", 2)])
def test_real_dat_scenario(name, alg, capsys):
    """The real dat-scenario's JSON gives the same verdicts as the fixtures."""
    rc, out, err = run([name], capsys)
    assert rc == 0, err
    assert f"scenario {name}" in out and f"algorithm {alg}" in out
    assert "lambda2(L) = 0.382, lambdan(L) = 4.000" in out
    assert out.count("NOT met") == 2
    fixture = gains.analyse(gains.validate(scenario(CASE1 if alg == 1 else CASE2)))
    real = gains.analyse(gains.load_scenario(name))
    assert real.radius == pytest.approx(fixture.radius, rel=1e-12)
    for a, b in zip(real.conds, fixture.conds):
        assert a.met == b.met and a.required == pytest.approx(b.required, rel=1e-3)
