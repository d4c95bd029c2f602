import json
import math
import os
import re
import subprocess
import sys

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
    ard = scenario(CASE1)["bounds"]["ard_bar"]
    assert f"required > {9 * ard:.4g}, given 5: NOT met" in out
    assert f"required > {beta_req:.4g}, given 400: NOT met" in out
    req = {c.name: c.required for c in gains.conditions(scenario(CASE1), l2, ln)}  # to the last digits
    assert (req["alpha"], req["gamma"], req["beta"]) == (pytest.approx(1 / l2, rel=1e-12),
                                                        pytest.approx(9 * ard, rel=1e-12),
                                                        pytest.approx(beta_req, rel=1e-12))
    assert "WARNING: 2 sufficient condition(s) of Theorem 3.3 not met (gamma, beta)" in out
    assert "(input bounds: maxima over the run's samples, t = 0 .. 20 s; Assumption 3.1 takes the sup" in out
    assert "reached at t" not in out  # ard_bar is reached at t = 14 s, not at the end
    assert "boundary layer" not in out
    assert "result: the discretised linear loop is stable" in out
    an = gains.analyse(gains.validate(scenario(CASE1)))
    assert 0.99 < an.radius < 1.0
    # the stiffest filter mode 1 - dt beta lambdan reaches -1 at dt = 2 / (beta lambdan)
    assert an.dt_max == pytest.approx(2 / (400 * 4), rel=1e-3)
    assert "largest stable period: 0.00125 s" in out


def test_case2(capsys):
    rc, out, err = run([CASE2], capsys)  # a .json SCENARIO is read directly
    assert rc == 0 and err == ""
    assert "Theorem 4.2" in out and "lambda2(L) = 0.382, lambdan(L) = 4.000" in out
    l2, ln, k, a, n = 2 - 2 * math.cos(math.pi / 5), 4.0, 2.0, 10.0, 10
    b = scenario(CASE2)["bounds"]
    gamma_req = (a + 1) / (a - math.sqrt(n)) * (k * b["r_bar"] + k * b["vr_bar"] + b["ar_bar"])
    beta_req = (k ** 2 / (k + (a - 1) * l2)
                + ((k - 1) ** 2 + 2 * a ** 2 * (k - 1) * ln + a ** 4 * ln ** 2) / (a * l2 + k - 1)) / (4 * (a - 1))
    assert "kappa > 1: required > 1, given 2: met" in out
    assert f"required > {math.sqrt(10):.4g}, given 10: met" in out
    assert f"required > {gamma_req:.4g}, given 50: NOT met" in out
    assert f"required > {beta_req:.4g}, given 450: NOT met" in out
    # the bounds themselves, not only their 4 printed digits (the first term of beta's
    # is 3e-4 of it: a wrong (alpha - 1) l2 there does not show in the printout)
    req = {c.name: c.required for c in gains.conditions(scenario(CASE2), l2, ln)}
    assert req["gamma"] == pytest.approx(gamma_req, rel=1e-12)
    assert req["beta"] == pytest.approx(beta_req, rel=1e-12)
    assert "average mode" in out
    assert "result: the discretised linear loop is stable" in out
    an = gains.analyse(gains.validate(scenario(CASE2)))
    assert an.dt_max == pytest.approx(2 / 450, rel=1e-3)  # 1 - dt beta reaches -1
    # r_i grows without bound in case 2 (v_i^r has the mean -0.1 i): its maximum is at the run's end
    assert (f"WARNING: r_bar = {b['r_bar']:.4g} is reached at t = 20 s, in the run's last 1 % (duration 20 s): "
            "the input may still be growing") in out
    assert "vr_bar = " not in out.split("WARNING: r_bar")[1]  # vr_bar is periodic: reached at t = 11 s


def test_bounds_warning_needs_the_end_of_the_run(tmp_path, capsys):
    # the same bound reached at 19.7 s of 20 (not the last 1 %) is not flagged; at 19.9 s it is
    # (bounds_half = bounds: the maxima did not rise in the run's second half, the other rule)
    for t, flagged in ((19.7, False), (19.9, True)):
        d = scenario(CASE2)
        d["bounds_half"] = dict(d["bounds"])
        d["bounds_t"]["r_bar"] = t
        rc, out, err = run(["--json", write(tmp_path, d)], capsys)
        assert rc == 0 and ("WARNING: r_bar" in out) == flagged
    d = scenario(CASE1)
    d["bounds_t"]["ard_bar"] = 20.0  # Algorithm 1 uses ard_bar only
    d["bounds_t"]["r_bar"] = 20.0
    rc, out, err = run(["--json", write(tmp_path, d)], capsys)
    assert "WARNING: ard_bar = " in out and "WARNING: r_bar" not in out
    d = scenario(CASE2)
    del d["bounds_t"]  # optional: older JSON has none
    rc, out, err = run(["--json", write(tmp_path, d)], capsys)
    assert rc == 0 and "reached at t" not in out


def test_bounds_warning_when_the_maxima_still_rise_in_the_second_half(tmp_path, capsys):
    """A bound reached before the run's last 1 % but more than 1 % above its maximum over the
    run's first half is still rising (e.g. r_i = 0.1 i (1 + 0.05 t) sin t: its maxima grow,
    the last one at 17.3 s of 19.6): flagged, with both figures; 1 % or less is not."""
    for rise, flagged in ((1.011, True), (1.009, False)):
        d = scenario(CASE2)
        d["bounds_t"]["r_bar"] = 17.3
        d["bounds_half"] = dict(d["bounds"], r_bar=d["bounds"]["r_bar"] / rise)
        rc, out, err = run(["--json", write(tmp_path, d)], capsys)
        assert rc == 0 and ("WARNING: r_bar" in out) == flagged, out
    b = scenario(CASE2)["bounds"]["r_bar"]
    assert (f"WARNING: r_bar = {b:.4g} over t = 0 .. 20 s is 1.1 % above its maximum over the run's first half "
            f"({b / 1.011:.4g}): the input's maxima still rose in the second half, so the sup over [0, inf) that "
            "the theorem needs may be larger") in run(["--json", write(tmp_path, dict(
                scenario(CASE2), bounds_t=dict(scenario(CASE2)["bounds_t"], r_bar=17.3),
                bounds_half=dict(scenario(CASE2)["bounds"], r_bar=b / 1.011)))], capsys)[1]
    # Algorithm 1 uses ard_bar only: a rising r_bar is not its concern
    d = scenario(CASE1)
    d["bounds_half"] = dict(d["bounds"], r_bar=d["bounds"]["r_bar"] / 2)
    rc, out, err = run(["--json", write(tmp_path, d)], capsys)
    assert "WARNING: ard_bar" not in out and "WARNING: r_bar" not in out
    d["bounds_half"]["ard_bar"] = d["bounds"]["ard_bar"] / 1.02
    rc, out, err = run(["--json", write(tmp_path, d)], capsys)
    assert "WARNING: ard_bar = " in out and "is 2 % above its maximum over the run's first half" in out
    # an input that is 0 over the whole first half (switched on later): flagged, not a ZeroDivisionError
    d["bounds_half"]["ard_bar"] = 0.0
    rc, out, err = run(["--json", write(tmp_path, d)], capsys)
    assert rc == 0 and (f"WARNING: ard_bar = {d['bounds']['ard_bar']:.4g} over t = 0 .. 20 s is above its maximum "
                        "over the run's first half (0): the input's maxima still rose") in out, err
    d["bounds_half"]["ard_bar"] = None
    rc, out, err = run(["--json", write(tmp_path, d)], capsys)
    assert rc == 2 and "bounds_half.ard_bar must be a finite number, got null" in err


@pytest.mark.skipif(not gains.DEFAULT_SCENARIO_BIN.exists(), reason="build/host-double/dat-scenario not built")
def test_case1_bounds_half_is_the_maximum_over_the_first_half():
    """The real dat-scenario's bounds and bounds_half for paper case 1 against a^r computed
    here from the paper's formula: ard_bar over the samples t_k = k dt of 0..20 s and of
    0..10 s. The maxima of the quasi-periodic a^r still rise after 10 s (3.401 -> 3.441),
    so dat-gains flags case 1's ard_bar. The test data (CASE1) is that output."""
    def ard(t):
        i = np.arange(1, 11)[:, None]
        m = np.mod(t, 2.0)
        a1, a2 = 0.1 * (np.sin(5 * t) + m) * i, 0.1 * (np.cos(5 * t) + m) * i
        # the largest ||a_i - a_j||_2 of the 10 agents is between agents 1 and 10
        return np.hypot(a1[-1] - a1[0], a2[-1] - a2[0])
    k = np.arange(0, 20001)
    full, half = ard(k * 1e-3), ard(k[:10001] * 1e-3)
    res = subprocess.run([str(gains.DEFAULT_SCENARIO_BIN), "--json", "--bounds",
                          str(gains.REPO_ROOT / "sil" / "scenarios" / "paper-case1.scn")],
                         capture_output=True, text=True, check=True)
    d = json.loads(res.stdout)
    assert d["bounds"]["ard_bar"] == pytest.approx(full.max(), rel=1e-12)
    assert d["bounds_half"]["ard_bar"] == pytest.approx(half.max(), rel=1e-12)
    assert d["bounds_half"]["ard_bar"] < d["bounds"]["ard_bar"] / 1.01
    assert d["bounds_half"]["r_bar"] < d["bounds"]["r_bar"]      # r_i grows: its half is lower
    assert scenario(CASE1)["bounds_half"] == d["bounds_half"]


def test_conditions_are_strict(tmp_path, capsys):
    # given == required is NOT met (the theorems' inequalities are strict)
    l2 = 2 - 2 * math.cos(math.pi / 5)
    c = gains.Condition("alpha", "", 1.0 / l2, 1.0 / l2)
    assert not c.met
    assert gains.Condition("alpha", "", 1.0 / l2, math.nextafter(1.0 / l2, math.inf)).met
    req = {c.name: c.required for c in gains.analyse(gains.validate(scenario(CASE1))).conds}
    d = scenario(CASE1, gamma=req["gamma"])
    rc, out, err = run(["--json", write(tmp_path, d)], capsys)
    assert f"required > {req['gamma']:.4g}, given {req['gamma']:.4g}: NOT met" in out
    d = scenario(CASE2, kappa=1.0)
    rc, out, err = run(["--json", write(tmp_path, d)], capsys)
    assert "kappa > 1: required > 1, given 1: NOT met" in out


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
    assert "WARNING (--force): the discretised loop's linear part (sgn removed) is unstable" in out


def test_largest_stable_period_is_the_boundary():
    for path in (CASE1, CASE2):
        s = gains.validate(scenario(path))
        lams = gains.relevant_lambdas(s["algorithm"], gains.laplacian_eigs(gains.laplacian(s["n"], s["edges"])))
        dtm = gains.largest_stable_dt(s["algorithm"], lams, s)
        assert gains.max_radius(s["algorithm"], lams, s, dtm * 0.999) < 1
        assert gains.max_radius(s["algorithm"], lams, s, dtm * 1.001) >= 1
        for f in (0.1, 0.5, 0.9):  # stable all the way below it
            assert gains.max_radius(s["algorithm"], lams, s, dtm * f) < 1


def test_near_minus_one_is_magnitude_and_angle():
    def mode(z):
        return gains.Mode(1.0, 1, np.array([z]), abs(z), True)
    for r, ang, near in ((0.95, 0.95, True), (0.95, 0.91, True), (0.95, 0.85, False), (0.95, 0.5, False),
                         (0.85, 1.0, False), (1.0, 1.0, False)):
        z = r * np.exp(1j * math.pi * ang)
        assert bool(mode(z).near_minus_one()) == near, (r, ang)


def test_average_mode_counted_for_algorithm_2_only():
    for path, counted in ((CASE1, False), (CASE2, True)):
        s = gains.validate(scenario(path))
        an = gains.analyse(s)
        zero = [m for m in an.modes if m.lam == 0.0]
        assert len(zero) == 1 and zero[0].counted == counted
        lams = gains.relevant_lambdas(s["algorithm"], an.eigs)
        assert (0.0 in lams) == counted
        assert an.radius_verdict == max(m.radius for m in an.modes if m.counted)
    # Algorithm 1's average mode is the open-loop double integrator of the sums: |z| = 1, never counted
    an = gains.analyse(gains.validate(scenario(CASE1)))
    assert [m for m in an.modes if m.lam == 0.0][0].radius == pytest.approx(1.0, abs=1e-6)
    assert an.stable


def test_boundary_layer(tmp_path, capsys):
    # case 1 with eps = 0.07: the layer's linear region is the loop with beta + gamma/eps; its edge on
    # the ring is dt (beta + gamma/eps) lambdan = 2, i.e. eps* = gamma dt ln / (2 - beta dt ln) = 0.05
    d = scenario(CASE1, boundary_eps=0.07, name="paper-case1-bl")
    rc, out, err = run(["--json", write(tmp_path, d)], capsys)
    assert rc == 0 and err == ""
    assert "boundary layer eps = 0.07 (sat(s/eps) for sgn): inside it the loop is linear with " \
           "beta + gamma/eps = 471.429 in place of beta:" in out
    an = gains.analyse(gains.validate(d))
    assert an.layer.stable and an.layer.gain == pytest.approx(400 + 5 / 0.07)
    assert an.layer.eps_star == pytest.approx(5 * 0.001 * 4 / (2 - 400 * 0.001 * 4), rel=1e-6)
    assert "smallest stable eps at dt = 0.001 s: eps* = 0.05;" in out
    # with this eps the largest stable period is where dt (beta + gamma/eps) ln reaches 2
    assert an.layer.dt_max == pytest.approx(2 / ((400 + 5 / 0.07) * 4), rel=1e-3)
    # eps = 0.02 < eps*: the layer's linear region is unstable -> an error, as an unstable loop is
    d = scenario(CASE1, boundary_eps=0.02)
    rc, out, err = run(["--json", write(tmp_path, d)], capsys)
    assert rc == 1 and "result: the discretised linear loop is stable" not in out
    assert "dat-gains: ERROR: the boundary layer's linear region is unstable: spectral radius" in err
    assert "eps must exceed eps* = 0.05 at this period" in err and "chatters as with sgn" in err
    assert "(UNSTABLE)" in out
    rc, out, err = run(["--json", write(tmp_path, d), "--force"], capsys)
    assert rc == 0 and "WARNING (--force): the boundary layer's linear region is unstable" in out
    # no stable eps when beta alone is at the edge: dt = 2 / (beta ln)
    d = scenario(CASE1, boundary_eps=0.5, dt=0.00125 * 0.999)
    an = gains.analyse(gains.validate(d))
    assert an.stable and an.layer.eps_star > 0.5 and not an.layer.stable
    # Algorithm 2: the same substitution (sgn(w_i) -> sat(w_i / eps))
    d = scenario(CASE2, boundary_eps=0.2)
    an = gains.analyse(gains.validate(d))
    ref = gains.max_radius(2, gains.relevant_lambdas(2, an.eigs), dict(d, beta=450 + 50 / 0.2), 0.001)
    assert an.layer.radius == ref and an.layer.stable
    rc, out, err = run(["--json", write(tmp_path, scenario(CASE1, boundary_eps=-1))], capsys)
    assert rc == 2 and "boundary_eps must be >= 0" in err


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
    d["bounds_half"] = dict(d["bounds"])  # bounds that no longer rise (case 1's ard_bar does: a WARNING)
    rc, out, err = run(["--json", write(tmp_path, d)], capsys)
    assert rc == 0
    assert "lambda2(L) = 4.000, lambdan(L) = 4.000" in out
    assert "NOT met" not in out and "WARNING: " not in out
    d = scenario(CASE1, alpha=0.5)
    rc, out, err = run(["--json", write(tmp_path, d)], capsys)
    assert "required > undefined" in out and "needs alpha > 1" in out


def test_alg2_beta_undefined_names_the_failing_condition(tmp_path, capsys):
    # alpha = 1.2 > 1, but alpha l2 + kappa - 1 = 0.458 + 0.5 - 1 < 0
    rc, out, err = run(["--json", write(tmp_path, scenario(CASE2, kappa=0.5, alpha=1.2))], capsys)
    beta_line = [ln for ln in out.splitlines() if ln.lstrip().startswith("beta")][0]
    assert "undefined: needs alpha l2 + kappa - 1 > 0" in beta_line and "alpha > 1" not in beta_line
    rc, out, err = run(["--json", write(tmp_path, scenario(CASE2, alpha=0.9))], capsys)
    beta_line = [ln for ln in out.splitlines() if ln.lstrip().startswith("beta")][0]
    assert "undefined: needs alpha > 1" in beta_line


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


def test_scenario_bin_output_that_is_not_utf8(tmp_path, capsys):
    """A dat-scenario message with a byte that is not UTF-8 (an older one echoed the
    file's bytes raw) is shown with U+FFFD, exit 2, not a UnicodeDecodeError traceback."""
    scn = tmp_path / "latin.scn"
    scn.write_bytes(b"alpha = 20\xe9\n")
    fake = tmp_path / "dat-scenario"
    fake.write_bytes(b"#!/bin/sh\nprintf 'latin.scn:1: alpha: bad number \\04720\\351\\047\\n' >&2; exit 2\n")
    fake.chmod(0o755)
    rc, out, err = run([scn, "--scenario-bin", fake], capsys)
    assert rc == 2 and "failed (exit 2): latin.scn:1: alpha: bad number '20\ufffd'" in err, err


def test_non_finite_bound_names_the_cause(tmp_path, capsys):
    d = scenario(CASE1)
    d["bounds"]["ard_bar"] = None  # how dat-scenario writes an Inf
    rc, out, err = run(["--json", write(tmp_path, d)], capsys)
    assert rc == 2 and "bounds.ard_bar is not a finite number (null): a norm of the scenario's input signals" in err
    assert "got None" not in err
    d = scenario(CASE1, alpha=None)
    rc, out, err = run(["--json", write(tmp_path, d)], capsys)
    assert rc == 2 and "alpha must be a finite number, got null" in err, err
    p = tmp_path / "latin.json"
    p.write_bytes(b'{"name": "\xe9"}')
    rc, out, err = run(["--json", p], capsys)
    assert rc == 2 and "latin.json: not UTF-8 text (byte 0xe9 at offset 10)" in err, err


@pytest.mark.skipif(not gains.DEFAULT_SCENARIO_BIN.exists(), reason="build/host-double/dat-scenario not built")
def test_real_dat_scenario_bad_bytes_and_non_finite_inputs(tmp_path):
    """Through the console script and the real dat-scenario: a Latin-1 byte and an a^r
    that is not finite at t > 0 both give dat-scenario's file:line message, exit 2."""
    head = b"algorithm = 1\nn = 3\np = 2\nalpha = 20\ngamma = 5\nbeta = 400\nduration = 2\n"
    latin = tmp_path / "latin.scn"
    latin.write_bytes(head.replace(b"alpha = 20", b"alpha = 20\xe9") + b"ar = 0, 0\n")
    pole = tmp_path / "pole.scn"
    pole.write_bytes(head + b"ar = 1/(t-1), 0\n")
    for f, msg in ((latin, f"{latin}:4: alpha: bad number '20\\xe9'"),
                   (pole, f"{pole}:8: ar: component 0 is not finite at t = 1 s (step 1000) for agent 0 (i = 1)")):
        r = subprocess.run([entry_point("dat-gains"), str(f)], capture_output=True)
        err = r.stderr.decode("utf-8")
        assert r.returncode == 2 and err.endswith(msg + "\n") and "Traceback" not in err, err


@pytest.mark.skipif(not gains.DEFAULT_SCENARIO_BIN.exists(), reason="build/host-double/dat-scenario not built")
def test_real_dat_scenario_huge_finite_inputs(tmp_path):
    """||a_i^r|| of 1e200 is a finite bound (its square overflows: dat-scenario scales it), and a
    bound beyond the double range (a_3^r - a_1^r = 2e308) is named, not 'got None'."""
    head = "algorithm = 1\nn = 3\np = 2\nalpha = 20\ngamma = 5\nbeta = 400\nduration = 1\n"
    big = tmp_path / "big.scn"
    big.write_text(head + "ar = 1e200*(i-2), 0\n")
    b = gains.load_scenario(big)["bounds"]
    assert b["ar_bar"] == pytest.approx(1e200) and b["ard_bar"] == pytest.approx(2e200), b
    over = tmp_path / "over.scn"
    over.write_text(head + "ar = 1e308*(i-2), 0\n")
    r = subprocess.run([entry_point("dat-gains"), str(over)], capture_output=True, text=True)
    assert r.returncode == 2 and "bounds.ard_bar is not a finite number (null): a norm" in r.stderr, r.stderr
    assert "None" not in r.stderr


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
    rc, out, err = run([tmp_path / "missing.scn"], capsys)
    assert rc == 2 and err.strip().endswith("missing.scn: no such scenario file")
    rc, out, err = run([tmp_path], capsys)
    assert rc == 2 and "is a directory, not a scenario file" in err
    # the paper's gains are in R+: a gain <= 0 is bad input, not an analysis
    for path, key, val in ((CASE1, "beta", -400.0), (CASE1, "alpha", 0.0), (CASE1, "gamma", -5.0),
                           (CASE2, "kappa", -1.0), (CASE2, "kappa", 0.0)):
        rc, out, err = run(["--json", write(tmp_path, scenario(path, **{key: val}))], capsys)
        assert rc == 2 and f"{key} must be > 0" in err, (key, val)
    # Algorithm 1 does not use kappa: 0 is fine there
    assert run(["--json", write(tmp_path, scenario(CASE1, kappa=0.0))], capsys)[0] == 0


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
        assert a.met == b.met and a.required == pytest.approx(b.required, rel=1e-12)


def reference_bounds(s):
    """Case 1's and case 2's input bounds computed here, independently of dat-scenario: a_i^r from the
    paper's formulas (agent i = 1..n), r and v^r integrated exactly per step (a zero-order hold of
    a^r, as sil/plant.c), maxima over the samples t = 0 .. duration."""
    n, dt, steps = s["n"], s["dt"], s["steps"]
    i = np.arange(1, n + 1)[:, None]
    if s["name"] == "paper-case1":
        b = (np.arange(1, n + 1) - 5)[:, None]
        r, vr = np.hstack([0.1 * b, -0.2 * b]), np.hstack([0.2 * b, 0.1 * b])

        def acc(t):
            m = math.fmod(t, 2.0)
            return np.hstack([0.1 * (math.sin(5 * t) + m) * i, 0.1 * (math.cos(5 * t) + m) * i])
    else:
        r, vr = np.zeros((n, 2)), np.hstack([-0.1 * i, -0.1 * i])

        def acc(t):
            return np.hstack([0.1 * math.sin(t) * i, 0.1 * math.cos(t) * i])
    out = dict.fromkeys(("r_bar", "vr_bar", "ar_bar", "ard_bar"), 0.0)
    for k in range(steps + 1):
        a = acc(k * dt)
        out["r_bar"] = max(out["r_bar"], float(np.max(np.linalg.norm(r, axis=1))))
        out["vr_bar"] = max(out["vr_bar"], float(np.max(np.linalg.norm(vr, axis=1))))
        out["ar_bar"] = max(out["ar_bar"], float(np.max(np.linalg.norm(a, axis=1))))
        out["ard_bar"] = max(out["ard_bar"], float(np.max(np.linalg.norm(a[:, None, :] - a[None, :, :], axis=2))))
        r, vr = r + dt * vr + 0.5 * dt * dt * a, vr + dt * a
    return out


@pytest.mark.skipif(not REAL_BIN.exists(), reason="build/host-double/dat-scenario not built")
@pytest.mark.parametrize("name", ["paper-case1", "paper-case2"])
def test_dat_scenario_bounds_match_an_independent_computation(name):
    real = gains.load_scenario(name)
    ref = reference_bounds(real)
    for k, v in ref.items():
        assert real["bounds"][k] == pytest.approx(v, rel=1e-12, abs=1e-12), k
    # and the fixtures are the real program's output
    assert scenario(CASE1 if name == "paper-case1" else CASE2)["bounds"] == real["bounds"]


def test_input_it_cannot_analyse_is_a_clear_error(tmp_path, capsys):
    """Inputs dat-scenario accepts that were a traceback with exit 1 (its
    'unstable'): a message, exit 2, with --force too; no 200-digit numbers."""
    cases = [(dict(beta=1e308), "the one-step map at lambda = 0.382 overflows the double range "
                                "(alpha = 20, beta = 1e+308, gamma = 5, dt = 0.001 s)"),
             (dict(alpha=1e300), "the sufficient conditions overflow the double range (alpha = 1e+300, "),
             (dict(n=100000), "n = 100000 agents: more than 1000")]
    for over, what in cases:
        for force in ([], ["--force"]):
            rc, out, err = run(["--json", write(tmp_path, scenario(CASE1, **over))] + force, capsys)
            assert rc == 2 and what in err and "Traceback" not in err, (over, err)
            assert err.startswith("dat-gains: error: ") and err.count("\n") == 1, err
    deep = tmp_path / "deep.json"
    deep.write_text("[" * 100_000)
    rc, out, err = run(["--json", deep], capsys)
    assert rc == 2 and err == f"dat-gains: error: {deep}: invalid JSON: nested too deeply\n", err
    rc, out, err = run(["--json", write(tmp_path, scenario(CASE1, beta=1e200))], capsys)
    assert rc == 1 and "spectral radius 4.16e+197 >= 1" in err, err
    import re
    assert max(len(d) for d in re.findall(r"\d+", out + err)) < 10, out  # %g style: no number of ~200 digits
    assert "|z|max = 4.16e+197" in out
    rc, out, err = run(["--json", CASE1], capsys)  # as before for good input
    assert "lambda = 0.382 (x2): |z|max = 0.99" in out and "lambda2(L) = 0.382, lambdan(L) = 4.000" in out


def test_stdout_that_cannot_be_written(tmp_path):
    """stdout on a full disk (a file size limit here: EFBIG, as ENOSPC) was a
    traceback: a message, exit 2 (1 is the verdict 'unstable')."""
    import resource
    import sys

    with open(tmp_path / "out.txt", "wb") as out:
        r = subprocess.run([sys.executable, "-B", "-m", "dat_tools.gains", "--json", str(CASE1)], stdout=out,
                           stderr=subprocess.PIPE, text=True,
                           preexec_fn=lambda: resource.setrlimit(resource.RLIMIT_FSIZE, (0, 0)))
    assert r.returncode == 2 and r.stderr == "dat-gains: error: cannot write stdout: [Errno 27] File too large\n", \
        r.stderr


SUMS_MET = {"x": [0.5, -1.0], "v": [1.0, 0.5], "r": [0.5, -1.0], "vr": [1.0, 0.5]}


def test_initial_sums_assumption_3_2(tmp_path, capsys):
    """Algorithm 1's Assumption 3.2 (initial): sum x(0) = sum r(0), sum v(0) =
    sum v^r(0), from dat-scenario's initial_sums; not met is a WARNING (exit 0)
    that says what the agents then track; Algorithm 2 needs no such thing; a
    JSON without the sums (older dat-scenario) has no line; malformed ones are
    bad input."""
    line = "Assumption 3.2 (initial) sum x(0) = sum r(0), sum v(0) = sum v^r(0): "
    rc, out, err = run([write(tmp_path, scenario(CASE1, initial_sums=SUMS_MET))], capsys)
    assert rc == 0 and line + "met (max |difference| 0 m, 0 m/s)" in out, out
    assert "Assumption 3.2 (initial) does not hold" not in out
    off = dict(SUMS_MET, r=[0.5 - 1e-12, -1.0], x=[0.5, -1.0])  # rounding of the sums: met
    rc, out, err = run([write(tmp_path, scenario(CASE1, initial_sums=off))], capsys)
    assert rc == 0 and line + "met" in out, out
    bad = dict(SUMS_MET, r=[0.0, 0.0], vr=[1.0, 0.3])  # r0 = 0: case 1 with the inputs' start moved
    rc, out, err = run([write(tmp_path, scenario(CASE1, initial_sums=bad))], capsys)
    assert rc == 0, err
    assert line + "NOT met (max |difference| 1 m, 0.2 m/s)" in out, out
    assert ("WARNING: Assumption 3.2 (initial) does not hold: max_k |sum_i x_i(0) - sum_i r_i(0)| = 1, "
            "max_k |sum_i v_i(0) - sum_i v_i^r(0)| = 0.2;") in out, out
    assert "offset by up to 0.1 + 0.02 t per component" in out, out
    rc, out, err = run([write(tmp_path, scenario(CASE1))], capsys)  # no initial_sums
    assert rc == 0 and "Assumption 3.2" not in out
    rc, out, err = run([write(tmp_path, scenario(CASE2, initial_sums=dict(SUMS_MET, r=[0.0, 0.0])))], capsys)
    assert rc == 0 and "Assumption 3.2" not in out  # Algorithm 2 is initialisation-free
    for broken, why in (({"x": [0.5], "v": [1.0, 0.5], "r": [0.5, -1.0], "vr": [1.0, 0.5]},
                         "initial_sums.v has 2 components, x has 1"),
                        ({"x": [0.5, -1.0]}, "initial_sums must be an object of lists x, v, r, vr"),
                        (dict(SUMS_MET, v=[True, 0.5]), "initial_sums.v[0] must be a finite number, got True"),
                        (dict(SUMS_MET, x=[0.5, "a"]), "initial_sums.x[1] must be a finite number, got 'a'"),
                        ([0.5], "initial_sums must be an object of lists x, v, r, vr")):
        rc, out, err = run([write(tmp_path, scenario(CASE1, initial_sums=broken))], capsys)
        assert rc == 2 and why in err, (broken, err)


def test_initial_sums_not_finite_in_double_are_not_checked(tmp_path, capsys):
    """x0 = 1e308 for 10 agents: dat-scenario --check accepts it, but the sum of x0 overflows
    and dat-scenario writes null; dat-gains refused the scenario with "initial_sums.x[0] must
    be a finite number, got null" (exit 2).  Now the gains analysis is reported, Assumption
    3.2 is NOT CHECKED (never met) with a WARNING naming the scenario file and the sum that is
    not finite; a component that can be checked and is off is still NOT met."""
    line = "Assumption 3.2 (initial) sum x(0) = sum r(0), sum v(0) = sum v^r(0): "
    d = scenario(CASE1, initial_sums=dict(SUMS_MET, x=[None, None]))
    rc, out, err = run([write(tmp_path, d)], capsys)
    assert rc == 0 and err == "", err
    assert (line + "NOT CHECKED: the sums of x0 (components 0, 1) over the 10 agents are not finite in double "
            "(max |difference| not checked, 0 m/s)") in out, out
    assert ("WARNING: Assumption 3.2 (initial) cannot be checked for sil/scenarios/paper-case1.scn: the sums of x0 "
            "(components 0, 1) over the 10 agents are not finite in double; dat-gains cannot check the initial-sum "
            "condition there (it is not taken as met)") in out, out
    assert "does not hold" not in out and "result: the discretised linear loop is stable" in out
    d = scenario(CASE1, initial_sums=dict(SUMS_MET, vr=[1.0, None]))  # x part met, v part half checked
    rc, out, err = run([write(tmp_path, d)], capsys)
    assert rc == 0 and line + "NOT CHECKED: the sum of vr0 (component 1) over the 10 agents is not finite" in out, out
    assert "max |difference| 0 m, at least 0 m/s (not every component checked))" in out, out
    d = scenario(CASE1, initial_sums=dict(SUMS_MET, x=[None, 0.0]))  # component 1 is off by 1: NOT met
    rc, out, err = run([write(tmp_path, d)], capsys)
    assert rc == 0 and line + "NOT met; the sum of x0 (component 0) over the 10 agents is not finite" in out, out
    assert "WARNING: Assumption 3.2 (initial) does not hold: max_k |sum_i x_i(0) - sum_i r_i(0)| = at least 1" in out
    assert "WARNING: Assumption 3.2 (initial) cannot be checked" in out


@pytest.mark.skipif(not REAL_BIN.exists(), reason="build/host-double/dat-scenario not built")
def test_a_scenario_whose_x0_sum_overflows_is_analysed_with_assumption_3_2_not_checked(tmp_path, capsys):
    """The reviewer's case through dat-scenario: paper-case1 with x0 = 1e308, 1e308."""
    text = (gains.SCENARIO_DIR / "paper-case1.scn").read_text()
    scn = tmp_path / "x0big.scn"
    scn.write_text(re.sub(r"(?m)^x0\s*=.*$", "x0 = 1e308, 1e308", text))
    rc, out, err = run([scn, "--scenario-bin", REAL_BIN], capsys)
    assert rc == 0 and err == "", err
    assert f"WARNING: Assumption 3.2 (initial) cannot be checked for {scn}: the sums of x0 (components 0, 1)" in out
    assert ": NOT CHECKED: " in out and "lambda2(L) = 0.382" in out, out


@pytest.mark.skipif(not REAL_BIN.exists(), reason="build/host-double/dat-scenario not built")
def test_dat_scenario_initial_sums_of_the_paper_cases():
    """dat-scenario's initial_sums against the paper's initial values summed
    here (b_i = i - 5, i = 1..10): case 1 has x_i(0) = r_i(0), v_i(0) = v_i^r(0)
    (Assumption 3.2 met); case 2 starts its inputs elsewhere."""
    c1 = gains.load_scenario("paper-case1")["initial_sums"]
    b = np.arange(1, 11) - 5
    for k, want in (("x", [0.1 * b.sum(), -0.2 * b.sum()]), ("v", [0.2 * b.sum(), 0.1 * b.sum()])):
        assert c1[k] == pytest.approx(want, abs=1e-12), k
    assert c1["r"] == pytest.approx(c1["x"], abs=1e-12) and c1["vr"] == pytest.approx(c1["v"], abs=1e-12)
    c2 = gains.load_scenario("paper-case2")["initial_sums"]
    assert c2["r"] == [0, 0] and c2["vr"] == pytest.approx([-5.5, -5.5], abs=1e-12)


def test_layer_window_when_the_loop_is_unstable_at_beta(tmp_path, capsys):
    """Case 1 with beta = 0.01: the loop's linear part is unstable at beta (a slow mode near
    z = +1), but beta + gamma/eps is stable for a window of eps.  The layer's line said "no eps
    is stable at this period" next to "(stable)" at eps = 0.05 itself."""
    d = scenario(CASE1, beta=0.01, boundary_eps=0.05)
    an = gains.analyse(gains.validate(d))
    ly = an.layer
    assert not an.stable and ly.stable
    assert ly.eps_star is not None and 0.0 < ly.eps_star < 0.05 < ly.eps_max < math.inf
    lams = gains.relevant_lambdas(1, an.eigs)

    def radius(eps):
        return gains.max_radius(1, lams, dict(d, beta=0.01 + 5 / eps), 0.001)
    # the window's ends, checked against the map itself: stable just inside, unstable just outside
    for e in (ly.eps_star, ly.eps_max, 0.05):
        assert radius(e) < 1.0
    assert radius(ly.eps_star * (1 - 1e-6)) >= 1.0 and radius(ly.eps_max * (1 + 1e-6)) >= 1.0
    rc, out, err = run(["--json", write(tmp_path, d)], capsys)
    assert rc == 1
    assert f"eps* = {ly.eps_star:.6g} <= eps <= {ly.eps_max:.6g}" in out and "none (no eps" not in out


def test_unstable_linear_part_error_says_what_was_checked_and_how_fast(tmp_path, capsys):
    """The error names the linear part (sgn removed), not "the closed loop", and gives the
    e-folding time; a radius that rounds to 1.000000 is printed with its distance from 1."""
    d = scenario(CASE1, beta=0.01)
    an = gains.analyse(gains.validate(d))
    rho = an.radius_verdict
    assert 1.0 < rho < 1.0 + 1e-4
    rc, out, err = run(["--json", write(tmp_path, d)], capsys)
    assert rc == 1
    assert "the discretised loop's linear part (sgn removed) is unstable" in err
    assert f"spectral radius 1.000019 >= 1" in err
    tau = 0.001 / math.log(rho)
    assert f"it grows e-fold every {tau:.3g} s ({tau / 0.001:.3g} periods)" in err
    assert gains._rfmt(1.0 + 3.6e-7) == "1.000000 (1 + 3.6e-07)"
    assert gains._rfmt(1.0 - 9.9e-8) == "1.000000 (1 - 9.9e-08)"
    assert gains._rfmt(1.0) == "1.000000" and gains._rfmt(0.583) == "0.583000"


@pytest.mark.parametrize("edit, msg", [
    (lambda d: d["bounds"].update(ard_bar=-1.0), "bounds.ard_bar must be >= 0 (a norm), got -1.0"),
    (lambda d: d["edges"].__setitem__(-1, [9, 9]), "edge [9, 9] joins agent 9 to itself"),
    (lambda d: d["edges"].append([1, 0]), "edge [1, 0] is listed twice (as [0, 1] or [1, 0])"),
    (lambda d: d.update(ard_bar_is_bound="yes"), "ard_bar_is_bound must be true or false, got 'yes'"),
])
def test_hand_written_json_that_dat_scenario_would_not_write(tmp_path, capsys, edit, msg):
    """A negative bound was accepted (gamma > -9: met); a self-loop or a repeated edge was
    dropped by the Laplacian while the edge count printed still had it."""
    d = scenario(CASE1)
    edit(d)
    rc, out, err = run(["--json", write(tmp_path, d)], capsys)
    assert rc == 2 and msg in err and out == "", err


def test_ard_bar_that_is_a_bound_is_said_so(tmp_path, capsys):
    d = scenario(CASE1, ard_bar_is_bound=True)
    rc, out, err = run(["--json", write(tmp_path, d)], capsys)
    assert rc == 0 and "(an upper bound for n > 64: the diagonal of the a_i^r's bounding box" in out
    rc, out, err = run(["--json", write(tmp_path, scenario(CASE1))], capsys)
    assert rc == 0 and "an upper bound" not in out


@pytest.mark.skipif(not gains.DEFAULT_SCENARIO_BIN.exists(), reason="build/host-double/dat-scenario not built")
@pytest.mark.parametrize("n, p, is_bound, ard", [(64, 2, False, 2.0), (65, 2, True, 2.0 * math.sqrt(2.0)),
                                                 (65, 1, False, 2.0)])
def test_dat_scenario_says_when_ard_bar_is_a_bound(tmp_path, n, p, is_bound, ard):
    """For n > 64 and p > 1 dat-scenario's ard_bar is the bounding box's diagonal, not the
    maximum: a^r on a circle of radius 1 (the true maximum is about the diameter, 2; the box's
    diagonal 2 sqrt 2), and dat-gains says so."""
    comp = "cos(6.283185307179586*i/N), sin(6.283185307179586*i/N)" if p == 2 else "cos(6.283185307179586*i/N)"
    zero = "0, 0" if p == 2 else "0"
    scn = tmp_path / "circle.scn"
    scn.write_text(f"name = circle\nalgorithm = 1\nn = {n}\np = {p}\ngraph = ring\nalpha = 20\ngamma = 500\n"
                   f"beta = 400\ndt = 0.001\nduration = 0.01\nx0 = {zero}\nv0 = {zero}\nr0 = {zero}\n"
                   f"vr0 = {zero}\nupsilon0 = {zero}\nar = {comp}\n".replace("/N", f"/{n}"))
    res = subprocess.run([str(gains.DEFAULT_SCENARIO_BIN), "--json", "--bounds", str(scn)],
                         capture_output=True, text=True)
    assert res.returncode == 0, res.stderr
    d = json.loads(res.stdout)
    assert d["ard_bar_is_bound"] is is_bound
    assert d["bounds"]["ard_bar"] == pytest.approx(ard, rel=2e-3)
    r = subprocess.run([sys.executable, "-m", "dat_tools.gains", str(scn)], capture_output=True, text=True,
                       env=dict(os.environ, PYTHONPATH=os.pathsep.join(sys.path)))
    assert ("an upper bound for n > 64" in r.stdout) is is_bound, r.stdout + r.stderr


def test_fixed_build_values_are_what_is_analysed(tmp_path, capsys):
    """A fixed build stores eps = 0.050002 as 1/eps = 20.0048828 (eps 0.0499878), below case 1's
    eps* = 0.05: the layer the firmware runs is unstable although the scenario's eps is not.
    With dat-scenario's "core" of a fixed build that is what is analysed and said."""
    inv = 655520 / 32768  # 20.0048828125: the Q16.15 1/eps of the fixed build for eps = 0.050002
    core = {"arith": "fixed", "alpha": 20.0, "beta": 400.0, "gamma": 5.0, "kappa": 0.0, "dt": 0.001,
            "inv_eps": inv}
    d = scenario(CASE1, boundary_eps=0.050002)
    rc, out, err = run(["--json", write(tmp_path, d)], capsys)
    assert rc == 0 and "as the fixed build's core" not in out
    rc, out, err = run(["--json", write(tmp_path, dict(d, core=core))], capsys)
    assert rc == 1 and "(UNSTABLE)" in out
    assert ("as the fixed build's core stores them (the scenario's in brackets), analysed below: "
            f"eps = {1 / inv:.9g} (0.050002; 1/eps = {inv:.9g})") in out
    an = gains.analyse(gains.validate(dict(scenario(CASE1, boundary_eps=0.050002), core=core)))
    assert an.layer.gain == 400.0 + 5.0 * inv
    # a double build's core is the scenario's doubles: nothing replaced, nothing printed
    rc, out, err = run(["--json", write(tmp_path, dict(d, core=dict(core, arith="double")))], capsys)
    assert rc == 0 and "core stores" not in out
    # a gain the fixed build rounds: analysed rounded
    rc, out, err = run(["--json", write(tmp_path, dict(scenario(CASE1), core=dict(core, beta=400.000030517578125,
                                                                                   inv_eps=0.0)))], capsys)
    assert rc == 0 and "beta = 400.000031 (400)" in out
    for bad, msg in ((dict(core, arith="q15"), "core must be an object with arith double, float or fixed"),
                     (dict(core, gamma=None), "core.gamma must be a finite number >= 0, got None"),
                     ({k: v for k, v in core.items() if k != "beta"}, "core.beta missing")):
        rc, out, err = run(["--json", write(tmp_path, dict(d, core=bad))], capsys)
        assert rc == 2 and msg in err, err


FIXED_SCENARIO_BIN = gains.REPO_ROOT / "build" / "host-fixed" / "dat-scenario"


@pytest.mark.skipif(not FIXED_SCENARIO_BIN.exists(), reason="build/host-fixed/dat-scenario not built")
def test_real_fixed_dat_scenario_core_values(tmp_path):
    scn = tmp_path / "blq.scn"
    src = (gains.REPO_ROOT / "sil" / "scenarios" / "paper-case1-bl.scn").read_text()
    scn.write_text(re.sub(r"(?m)^boundary_eps\s*=.*$", "boundary_eps = 0.050002", src))
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(sys.path))
    for exe, rc_want in ((gains.DEFAULT_SCENARIO_BIN, 0), (FIXED_SCENARIO_BIN, 1)):
        r = subprocess.run([sys.executable, "-m", "dat_tools.gains", str(scn), "--scenario-bin", str(exe)],
                           capture_output=True, text=True, env=env)
        assert r.returncode == rc_want, r.stdout + r.stderr
    assert "eps = 0.0499877959 (0.050002; 1/eps = 20.0048828)" in r.stdout
    d = json.loads(subprocess.run([str(FIXED_SCENARIO_BIN), "--json", str(scn)], capture_output=True,
                                  text=True).stdout)
    assert d["core"] == {"arith": "fixed", "alpha": 20, "beta": 400, "gamma": 5, "kappa": 0,
                         "dt": round(0.001 * 2**31) / 2**31, "inv_eps": 655520 / 32768}


def test_radius_exactly_1_is_an_error_not_a_crash(tmp_path, capsys):
    """Algorithm 1 with alpha = 1 has an exact z = 1 mode: the e-folding time (1 / ln 1) divided
    by zero, exit 2 'cannot analyse', which --force (FORCE=1) could not get past."""
    d = scenario(CASE1, alpha=1.0)
    assert gains.analyse(gains.validate(scenario(CASE1, alpha=1.0))).radius_verdict == 1.0
    rc, out, err = run(["--json", write(tmp_path, d)], capsys)
    assert rc == 1 and "is unstable: spectral radius 1.000000 >= 1" in err and "e-fold" not in err, err
    rc, out, err = run(["--json", write(tmp_path, d), "--force"], capsys)
    assert rc == 0 and "WARNING (--force)" in out, err


def test_a_number_past_the_double_range_is_refused_naming_its_key(tmp_path, capsys):
    """--json FILE with alpha = 1e999 said "alpha must be a finite number, got inf" (json.loads
    made it inf), and a NaN bound was taken for an overflowed norm; now the key and the number
    as written are named: bad input, exit 2."""
    text = json.dumps(scenario(CASE1, alpha=0.5, bounds=dict(scenario(CASE1)["bounds"], r_bar=0.25)))
    for old, lit, key, why in (('"alpha": 0.5', "1e999", "alpha", "is beyond the double range"),
                               ('"r_bar": 0.25', "-1e400", "bounds.r_bar", "is beyond the double range"),
                               ('"r_bar": 0.25', "NaN", "bounds.r_bar", "is not JSON")):
        p = tmp_path / "s.json"
        p.write_text(text.replace(old, old.split(":")[0] + ": " + lit))
        assert lit in p.read_text()
        rc, out, err = run(["--json", p], capsys)
        assert rc == 2 and out == "", err
        assert err.startswith(f"dat-gains: error: {p}: invalid JSON: '{key}': {lit} {why}"), err


def test_scenario_bin_with_a_json_file_is_a_usage_error(tmp_path, capsys):
    """A .json scenario is read as it is (no dat-scenario runs), so --scenario-bin with it was
    ignored without a word (the analysis printed, exit 0): a usage error now, exit 2."""
    for args in (["--json", CASE1, "--scenario-bin", "/nonexistent/dat-scenario"],
                 [CASE1, "--scenario-bin", "/nonexistent/dat-scenario"]):
        with pytest.raises(SystemExit) as e:
            run(args, capsys)
        out, err = capsys.readouterr()
        assert e.value.code == 2 and out == "", args
        assert "dat-gains: error: --scenario-bin applies only to a .scn scenario (or a name), not to a .json file" \
            in err, (args, err)


# ---------------------------------------------------------------- from a hand mutation audit
# The paper cases have kappa = 2 (where (k-1)^2 = k-1 and k^2 = 2k) and a ring (whose lambda2 is
# double, so lambda2 = lambda3): a wrong exponent there, or lambda3 taken for lambda2, did not show.
PATH4 = [[0, 1], [1, 2], [2, 3]]  # path graph P4: lambda_k = 2 - 2 cos(k pi / 4), all simple


@pytest.mark.parametrize("alg", [1, 2])
def test_conditions_on_a_graph_with_simple_lambda2_and_kappa_not_2(alg, capsys, tmp_path):
    l2, ln, n = 2 - math.sqrt(2), 2 + math.sqrt(2), 4  # lambda3 = 2
    base = CASE1 if alg == 1 else CASE2
    d = scenario(base, n=4, edges=PATH4, graph="path", alpha=5.0, beta=300.0, gamma=40.0, kappa=3.0)
    b = d["bounds"]
    a, k = 5.0, 3.0
    if alg == 1:
        want = {"alpha": 1 / l2, "gamma": 3 * b["ard_bar"],
                "beta": (1 + a ** 4 * ln ** 2) / (4 * l2 * (a * l2 - 1) * (a - 1))}
    else:
        want = {"kappa": 1.0, "alpha": 2.0,
                "gamma": (a + 1) / (a - 2) * (k * b["r_bar"] + k * b["vr_bar"] + b["ar_bar"]),
                "beta": (k ** 2 / (k + (a - 1) * l2)
                         + ((k - 1) ** 2 + 2 * a ** 2 * (k - 1) * ln + a ** 4 * ln ** 2) / (a * l2 + k - 1))
                        / (4 * (a - 1))}
    an = gains.analyse(gains.validate(d))
    assert an.lam2 == pytest.approx(l2, rel=1e-12) and an.lamn == pytest.approx(ln, rel=1e-12)
    got = {c.name: c.required for c in an.conds}
    assert got == {key: pytest.approx(v, rel=1e-12) for key, v in want.items()}
    rc, out, err = run(["--json", write(tmp_path, d)], capsys)
    assert "lambda2(L) = 0.586, lambdan(L) = 3.414" in out


def test_alg1_beta_undefined_when_alpha_l2_is_at_most_1(tmp_path, capsys):
    """alpha = 2 > 1 on the ring (l2 = 0.382): alpha l2 = 0.76 < 1 makes the bound's denominator
    negative: the bound is undefined (NOT met), not a negative number any beta 'meets'."""
    rc, out, err = run(["--json", write(tmp_path, scenario(CASE1, alpha=2.0))], capsys)
    beta_line = [ln for ln in out.splitlines() if ln.lstrip().startswith("beta")][0]
    assert "required > undefined" in beta_line and "NOT met" in beta_line, beta_line
    assert "needs alpha > 1 and alpha l2 > 1" in beta_line


def test_alg1_beta_undefined_at_alpha_1_with_alpha_l2_above_1(tmp_path, capsys):
    """K4 (l2 = 4) with alpha = 1: alpha l2 = 4 > 1 but (alpha - 1) = 0 in the denominator: the
    bound is undefined, not a ZeroDivisionError (exit 2). alpha = 1 conserves v + ups exactly
    (u = -dups/dt), a z = 1 mode: unstable, exit 1."""
    edges = [[a, b] for a in range(4) for b in range(a + 1, 4)]
    d = scenario(CASE1, n=4, edges=edges, graph="complete", alpha=1.0)
    rc, out, err = run(["--json", write(tmp_path, d)], capsys)
    assert rc == 1, err
    beta_line = [ln for ln in out.splitlines() if ln.lstrip().startswith("beta")][0]
    assert "required > undefined" in beta_line and "needs alpha > 1" in beta_line, beta_line


def test_alg2_gamma_undefined_when_alpha_is_at_most_sqrt_n(tmp_path, capsys):
    """1 < alpha = 2 < sqrt(10): (alpha + 1)/(alpha - sqrt n) < 0; the gamma bound is undefined,
    NOT met (the beta bound is defined here)."""
    rc, out, err = run(["--json", write(tmp_path, scenario(CASE2, alpha=2.0))], capsys)
    gamma_line = [ln for ln in out.splitlines() if ln.lstrip().startswith("gamma")][0]
    assert "required > undefined" in gamma_line and "NOT met" in gamma_line, gamma_line
    assert "undefined: needs alpha > sqrt(n)" in gamma_line


def test_radius_exactly_1_is_unstable_everywhere(monkeypatch):
    """A spectral radius of exactly 1 is unstable (as the verdict), for the boundary layer and
    for the largest-stable-period scan (whose period is where the radius reaches 1, not passes it)."""
    assert not gains.Layer(0.1, 1.0, 1.0, None, None).stable
    assert gains.Layer(0.1, 1.0, math.nextafter(1.0, 0.0), None, None).stable
    # a radius 0.5 below dt = 0.002, exactly 1 on [0.002, 0.004), 2 above: the boundary is 0.002
    fake = lambda alg, lams, g, dt: 0.5 if dt < 0.002 else 1.0 if dt < 0.004 else 2.0
    with monkeypatch.context() as m:
        m.setattr(gains, "max_radius", fake)
        dtm = gains.largest_stable_dt(1, [1.0], {})
    assert dtm == pytest.approx(0.002, rel=1e-9) and dtm < 0.002
    # end to end: alpha = 1 conserves v + ups (z = 1 exactly at every period), with the layer too
    d = scenario(CASE1, alpha=1.0, boundary_eps=0.07)
    an = gains.analyse(gains.validate(d))
    assert not an.layer.stable and an.dt_max is None


def test_bound_reached_exactly_at_99_percent_is_flagged(tmp_path, capsys):
    """The last 1 % of a 20 s run starts at 19.8 s (0.99 * 20 == 19.8 in double): included."""
    d = scenario(CASE2)
    d["bounds_half"] = dict(d["bounds"])
    d["bounds_t"]["r_bar"] = 19.8
    rc, out, err = run(["--json", write(tmp_path, d)], capsys)
    assert rc == 0 and "WARNING: r_bar = " in out and "reached at t = 19.8 s" in out


def test_one_warning_per_bound(capsys):
    """Case 2's r_bar is both reached at the end and far above its first-half maximum: one warning."""
    rc, out, err = run(["--json", CASE2], capsys)
    assert out.count("WARNING: r_bar") == 1, out


@pytest.mark.parametrize("key", ["r_bar", "vr_bar", "ar_bar"])
def test_alg2_warns_for_every_bound_its_gamma_uses(key, tmp_path, capsys):
    """Theorem 4.2's gamma bound uses r_bar, vr_bar and ar_bar: each one reached late, or still
    rising, is flagged."""
    d = scenario(CASE2)
    d["bounds_half"] = dict(d["bounds"])
    d["bounds_t"] = {k: 1.0 for k in d["bounds_t"]}
    d["bounds_t"][key] = 20.0
    rc, out, err = run(["--json", write(tmp_path, d)], capsys)
    assert f"WARNING: {key} = " in out and "reached at t = 20 s" in out, out
    d["bounds_t"][key] = 1.0
    d["bounds_half"][key] = d["bounds"][key] / 1.02
    rc, out, err = run(["--json", write(tmp_path, d)], capsys)
    assert f"WARNING: {key} = " in out and "2 % above its maximum" in out, out


def test_initial_sums_tolerance(tmp_path, capsys):
    """Met within 1e-9 (1 + the largest |sum|): an absolute 1e-9 for sums near 0, relative above."""
    line = "Assumption 3.2 (initial) sum x(0) = sum r(0), sum v(0) = sum v^r(0): "
    zero = {"x": [1e-16, 0.0], "v": [0.0, 0.0], "r": [0.0, 0.0], "vr": [0.0, -1e-16]}  # rounding of 0
    for sums, verdict in ((zero, "met"),
                          (dict(SUMS_MET, r=[0.5, -1.0 + 1e-9]), "met"),       # 1e-9 < 1e-9 (1 + 1)
                          (dict(SUMS_MET, r=[0.5, -1.0 + 1e-8]), "NOT met")):  # 1e-8 > 2e-9
        rc, out, err = run([write(tmp_path, scenario(CASE1, initial_sums=sums))], capsys)
        assert rc == 0 and line + verdict + " (" in out, (sums, out)


def test_alg2_gamma_undefined_when_alpha_is_exactly_sqrt_n(tmp_path, capsys):
    """alpha = sqrt(n) exactly (n = 4, alpha = 2; n = 9, alpha = 3): alpha - sqrt(n) = 0 in the gamma
    bound's denominator: undefined, NOT met, not a ZeroDivisionError ('cannot analyse', exit 2)."""
    for n, alpha in ((4, 2.0), (9, 3.0)):
        edges = [[i, i + 1] for i in range(n - 1)]
        d = scenario(CASE2, n=n, edges=edges, graph="path", alpha=alpha)
        rc, out, err = run(["--json", write(tmp_path, d)], capsys)
        assert rc in (0, 1) and "cannot analyse" not in err, (n, err)
        gamma_line = [ln for ln in out.splitlines() if ln.lstrip().startswith("gamma")][0]
        assert "required > undefined" in gamma_line and "NOT met" in gamma_line, gamma_line
        assert "undefined: needs alpha > sqrt(n)" in gamma_line
        alpha_line = [ln for ln in out.splitlines() if ln.lstrip().startswith("alpha")][0]
        assert f"required > {math.sqrt(n):.4g}, given {alpha:.4g}: NOT met" in alpha_line, alpha_line


def test_a_fixed_build_gain_that_rounds_to_0_is_refused(tmp_path, capsys):
    """beta = 1e-5 is 0 in the fixed build's Q16.15 (1/32768 = 3.05e-5 is its step): the loop the
    firmware runs has no beta, outside the paper's R+ gains, and is refused naming it (exit 2), not
    analysed as beta = 0; Algorithm 1's kappa, unused, may be 0."""
    core = {"arith": "fixed", "alpha": 20.0, "beta": 0.0, "gamma": 5.0, "kappa": 0.0, "dt": 0.001, "inv_eps": 0.0}
    rc, out, err = run(["--json", write(tmp_path, scenario(CASE1, beta=1e-5, core=core))], capsys)
    assert rc == 2 and out == "" and "core.beta must be > 0, got 0.0" in err, err
    rc, out, err = run(["--json", write(tmp_path, scenario(CASE1, beta=400.0, core=dict(core, beta=400.0)))], capsys)
    assert rc == 0 and "core.kappa" not in err, err


def test_the_agent_limit_is_dat_scenario_s_1000(tmp_path, capsys):
    """n = 1000 (SCN_MAX_AGENTS) is a scenario; 1001 is refused, exit 2."""
    ring = lambda n: [[i, (i + 1) % n] for i in range(n)]
    assert gains.validate(scenario(CASE1, n=1000, edges=ring(1000)))["n"] == 1000
    rc, out, err = run(["--json", write(tmp_path, scenario(CASE1, n=1001, edges=ring(1001)))], capsys)
    assert rc == 2 and "n = 1001 agents: more than 1000, the most a scenario has" in err, err


def test_initial_sums_with_no_components_are_refused(tmp_path, capsys):
    """initial_sums of empty lists has nothing to check: refused (exit 2), not Assumption 3.2 'met'
    over no component."""
    empty = {"x": [], "v": [], "r": [], "vr": []}
    rc, out, err = run(["--json", write(tmp_path, scenario(CASE1, initial_sums=empty))], capsys)
    assert rc == 2 and "initial_sums must be an object of lists x, v, r, vr" in err and "met" not in out, err


def test_distinct_eigenvalues_are_kept_apart_to_1e_9(capsys):
    """Eigenvalues 1e-4 apart are two modes (the path P200's two largest are 7.4e-4 apart), equal
    ones within rounding (1e-9 relative) one; each is listed with its own multiplicity."""
    assert gains.distinct([0.0, 1.0, 1.0 + 1e-4, 1.0 + 1e-4 + 1e-13, 2.0]) == [0.0, 1.0, 1.0 + 1e-4, 2.0]
    L = gains.laplacian(200, [[i, i + 1] for i in range(199)])
    assert len(gains.distinct(gains.laplacian_eigs(L))) == 200
