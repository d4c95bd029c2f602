"""dat-gains: check a scenario's gains against the paper and the discretisation.

    dat-gains SCENARIO [--scenario-bin PATH] [--force]
    dat-gains --json FILE.json [--force]

SCENARIO is a scenario file (.scn), a scenario name (sil/scenarios/NAME.scn),
or a .json file.  For .scn, the scenario is read from
`dat-scenario --json --bounds FILE` (default binary build/host-double/dat-scenario):

  {"path","name","algorithm","n","p","graph","edges":[[a,b],...],
   "alpha","beta","gamma","kappa","dt","duration","steps","truth_every",
   "error_window","pos_tol","vel_tol","boundary_eps",
   "initial_sums":{"x","v","r","vr"}   (sums over i per component; optional),
   "bounds":{"r_bar","vr_bar","ar_bar","ard_bar"},
   "bounds_t":{...: the first time each bound is reached},
   "bounds_half":{...: the bounds over the run's first half},
   "ard_bar_is_bound": true for n > 64 and p > 1, where ard_bar is an upper bound,
   "core":{"arith","alpha","beta","gamma","kappa","dt","inv_eps"}: as agent 0's core
          stores them in the build's arithmetic; in a fixed or float build the
          gains and eps = 1/inv_eps analysed are these (printed when they differ)}
                                   (bounds_t, bounds_half, ard_bar_is_bound, core optional)

It prints

1. lambda2(L) and lambdan(L) of the graph Laplacian;
2. the sufficient gain conditions of Theorem 3.3 (thm:DAC-vel-dynamic,
   Algorithm 1) or Theorem 4.2 (thm:ini-free-DAC, Algorithm 2), numbered as the
   paper's .tex numbers them (per section, shared with assumptions and remarks),
   each as required vs given, met / NOT met.  The input bounds are the maxima
   over the run's samples (dat-scenario --bounds), not the sup over [0, inf) that
   Assumptions 3.1 (bounded-a) and 4.1 (bounded-v-a) ask for: a bound the run
   reaches in its last 1 % may be exceeded later (it is still growing; case 2's
   r_i grows without bound), and so may one more than GROWTH (1 %) above its
   maximum over the run's first half (bounds_half; case 1's ard_bar), each a
   WARNING.  For Algorithm 2 a WARNING always says that the proof of Theorem 4.2
   does not hold as printed (README, the finding on Algorithm 2): its conditions
   met do not give tracking;
3. the discrete-time stability of the linear part of the closed loop (sgn
   terms removed), discretised exactly as firmware and plant do it.  Per step
   k, per component, with y = L x and w = ups - alpha y:
     Alg 1: u = -alpha y + beta L w + a,   ups' = ups + dt (y - beta L w - a)
     Alg 2: u = -kappa (x - r) - kappa (v - vr) - alpha y + beta w + a,
            ups' = ups + dt (y - beta w - kappa r - kappa vr - a)
     plant: x' = x + dt v + dt^2/2 u,   v' = v + dt u.
   On an eigenvector of L with eigenvalue lambda this is a 3x3 linear map of
   (x, v, ups) (a, r, vr are inputs and drop out).  Reported: its spectral
   radius for every distinct eigenvalue, the maximum over the disagreement
   modes lambda2..lambdan, lightly damped modes near z = -1 (|z| > 0.9, angle
   within 0.1 pi of pi: sgn's period-2 chattering excites them), and the
   largest stable period (the first dt, scanning upwards, at which the
   spectral radius reaches 1, refined by bisection).  A radius that prints
   as 1.000000 but is not 1 is followed by its distance from 1.
   This is the linear part only: exact for what the period does to the
   linear gains (an instability near z = -1 at too long a period diverges),
   but it can be conservative for a slow mode near z = +1, which the sgn
   term may hold (README, Tools: case 1 with beta = 0.01 is "unstable", e-fold
   every 52 s, and tracks over 300 s); the error gives the e-folding time.
   For Algorithm 2 the lambda = 0 (average) mode is fed back as well (the sums
   S1, S2 in the proof of Theorem 4.2 obey it), so it is reported and counted
   in the verdict too; for Algorithm 1 that mode is the open-loop double
   integrator of the sums (kept on the input average by initialisation), not
   a disagreement mode, and is left out.
   For Algorithm 1 with initial_sums: Assumption 3.2 (initial), sum x(0) =
   sum r(0) and sum v(0) = sum v^r(0), met or NOT met (a WARNING, with the
   offset the agents will then track), or NOT CHECKED where a sum is not
   finite in double (null in initial_sums: x0 = 1e308 over 10 agents; a
   WARNING naming it; the rest is analysed and never taken as met);
4. with boundary_eps = eps > 0 (sat(s/eps) instead of sgn): inside the layer
   the switching term is linear, gamma/eps times its argument, so the loop there
   is the map of 3. with beta + gamma/eps in place of beta (both algorithms).
   Reported: its spectral radius, the smallest stable eps at this period (eps*)
   and the largest stable period with this eps.  When the loop is unstable at
   beta itself (eps -> inf), the stable eps, if any, are a window
   eps* <= eps <= eps_max (the gains beta + gamma/eps at which the loop is
   stable; a window narrower than the 5 % scan step is not seen).  Below eps* the layer's linear
   region is unstable and the loop chatters as with sgn (docs/boundary-layer.md).

Verdict and exit status: unmet sufficient conditions -> WARNING, exit 0 (the
paper's own simulations violate some); spectral radius >= 1, of the loop or of
the boundary layer's linear region -> ERROR, exit 1, unless --force (then the
error is printed as a warning, exit 0).  Bad input (missing file, invalid JSON,
a gain <= 0, disconnected graph, more than 1000 agents, ...), input it cannot
analyse (gains so large that the one-step map or the conditions overflow the
double range) or a stdout that cannot be written -> a message, exit 2.
Numbers of magnitude 1e6 or more are printed in %g style.
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ._common import REPO_ROOT, JSONNumberError, ToolError, loads_json, not_regular, parser, run_main

DEFAULT_SCENARIO_BIN = REPO_ROOT / "build" / "host-double" / "dat-scenario"
SCENARIO_DIR = REPO_ROOT / "sil" / "scenarios"
MAX_AGENTS = 1000  # SCN_MAX_AGENTS in sil/scenario.h: the most agents a scenario has
NEAR_M1_ABS = 0.9          # |z| above this ...
NEAR_M1_ANGLE = 0.9 * math.pi  # ... and |arg z| above this: lightly damped near z = -1


# ---------------------------------------------------------------- graph
def laplacian(n: int, edges) -> np.ndarray:
    L = np.zeros((n, n))
    for a, b in edges:
        if a == b:
            continue
        if L[a, b] != 0:
            continue  # duplicate edge
        L[a, b] = L[b, a] = -1.0
        L[a, a] += 1.0
        L[b, b] += 1.0
    return L


def laplacian_eigs(L: np.ndarray) -> np.ndarray:
    ev = np.linalg.eigvalsh(L)
    ev[np.abs(ev) < 1e-12] = 0.0
    return np.sort(ev)


def distinct(vals, tol=1e-9):
    out = []
    for v in sorted(vals):
        if not out or v - out[-1] > tol * max(1.0, abs(v)):
            out.append(float(v))
    return out


# an input bound more than this (relative) above its maximum over the run's first half is still rising
GROWTH = 0.01

# ---------------------------------------------------------------- theorems
@dataclass
class Condition:
    name: str        # gain
    formula: str
    required: float  # the bound (strict: given > required); nan if undefined
    given: float
    note: str = ""

    @property
    def met(self) -> bool:
        return math.isfinite(self.required) and self.given > self.required


def conditions(scn: dict, lam2: float, lamn: float):
    alg, n = scn["algorithm"], scn["n"]
    al, be, ga = scn["alpha"], scn["beta"], scn["gamma"]
    b = scn["bounds"]
    nan = float("nan")
    out = []
    if alg == 1:
        out.append(Condition("alpha", "max{1, 1/l2, (l2+1)/(2 l2)}",
                             max(1.0, 1.0 / lam2, (lam2 + 1.0) / (2.0 * lam2)), al))
        # dat-scenario's ard_bar for n > 64 agents and p > 1: the diagonal of the a_i^r's bounding
        # box, an upper bound (at most sqrt(p) times max_ij ||a_i^r - a_j^r||), said so
        bound = (" (an upper bound for n > 64: the diagonal of the a_i^r's bounding box, at most "
                 "sqrt(p) times the maximum)" if scn.get("ard_bar_is_bound") else "")
        out.append(Condition("gamma", "(n-1) ard_bar", (n - 1) * b["ard_bar"], ga,
                             f"ard_bar = {b['ard_bar']:.4g}{bound}"))
        # Theorem 3.3's beta bound as the theorem states it. Its proof prints Q_23 = I - alpha^2 L
        # without the 1/2 that the bound's 4 implies (Section IV's P_23 has it); with Q_23 as
        # printed the bound would be 4 times this one. The theorem's statement is checked.
        den = 4.0 * lam2 * (al * lam2 - 1.0) * (al - 1.0)
        if al > 1.0 and al * lam2 > 1.0:
            req, note = (1.0 + al ** 4 * lamn ** 2) / den, ""
        else:
            req, note = nan, "undefined: needs alpha > 1 and alpha l2 > 1"
        out.append(Condition("beta", "(1 + alpha^4 ln^2) / (4 l2 (alpha l2 - 1)(alpha - 1))", req, be, note))
    else:
        ka = scn["kappa"]
        out.append(Condition("kappa", "1", 1.0, ka))
        out.append(Condition("alpha", "sqrt(n)", math.sqrt(n), al))
        s = ka * b["r_bar"] + ka * b["vr_bar"] + b["ar_bar"]
        if al > math.sqrt(n):
            req, note = (al + 1.0) / (al - math.sqrt(n)) * s, ""
        else:
            req, note = nan, "undefined: needs alpha > sqrt(n)"
        note = (note + "; " if note else "") + (
            f"r_bar = {b['r_bar']:.4g}, vr_bar = {b['vr_bar']:.4g}, ar_bar = {b['ar_bar']:.4g}")
        out.append(Condition("gamma", "(alpha+1)/(alpha-sqrt n) (kappa r_bar + kappa vr_bar + ar_bar)",
                             req, ga, note))
        needs = [what for ok, what in ((al > 1.0, "alpha > 1"),
                                       (ka + (al - 1.0) * lam2 > 0, "kappa + (alpha - 1) l2 > 0"),
                                       (al * lam2 + ka - 1.0 > 0, "alpha l2 + kappa - 1 > 0")) if not ok]
        if not needs:
            req = (ka ** 2 / (ka + (al - 1.0) * lam2)
                   + ((ka - 1.0) ** 2 + 2.0 * al ** 2 * (ka - 1.0) * lamn + al ** 4 * lamn ** 2)
                   / (al * lam2 + ka - 1.0)) / (4.0 * (al - 1.0))
            note = ""
        else:
            req, note = nan, "undefined: needs " + " and ".join(needs)
        out.append(Condition("beta", "[k^2/(k+(alpha-1) l2) + ((k-1)^2 + 2 alpha^2 (k-1) ln + alpha^4 ln^2)"
                                     "/(alpha l2 + k - 1)] / (4 (alpha - 1))", req, be, note))
    return out


# ---------------------------------------------------------------- discrete-time analysis
def mode_matrix(alg: int, lam: float, alpha: float, beta: float, kappa: float, dt: float) -> np.ndarray:
    """The one-step map of (x, v, ups) on a Laplacian eigenvector with eigenvalue
    lam, sgn terms and inputs removed (see module doc)."""
    # (the alpha beta lam terms are 0 at lam = 0 also where alpha beta overflows: not inf * 0 = nan)
    if alg == 1:
        # u = -alpha lam x + beta lam (ups - alpha lam x);  ups' = ups + dt (lam x - beta lam w)
        abl = alpha * beta * lam * lam if lam != 0.0 else 0.0
        ax, av, au = -(alpha * lam + abl), 0.0, beta * lam
        bx, bu = lam + abl, -beta * lam
    elif alg == 2:
        # u = -kappa x - kappa v - alpha lam x + beta (ups - alpha lam x);  ups' = ups + dt (lam x - beta w)
        abl = alpha * beta * lam if lam != 0.0 else 0.0
        ax, av, au = -(kappa + alpha * lam + abl), -kappa, beta
        bx, bu = lam + abl, -beta
    else:
        raise ValueError(f"algorithm must be 1 or 2, got {alg}")
    h, h2 = dt, 0.5 * dt * dt
    return np.array([
        [1.0 + h2 * ax, h + h2 * av, h2 * au],
        [h * ax, 1.0 + h * av, h * au],
        [h * bx, 0.0, 1.0 + h * bu],
    ])


def spectral_radius(A: np.ndarray) -> float:
    """The spectral radius; inf for a map whose entries overflow the double
    range (huge gains at a long period in the scans: unstable)."""
    if not np.all(np.isfinite(A)):
        return math.inf
    return float(np.max(np.abs(np.linalg.eigvals(A))))


def relevant_lambdas(alg: int, eigs):
    """The eigenvalues whose modes the verdict is about (see module doc)."""
    d = distinct(eigs)
    return d if alg == 2 else [l for l in d if l > 0.0]


def max_radius(alg, lams, g, dt) -> float:
    return max(spectral_radius(mode_matrix(alg, l, g["alpha"], g["beta"], g["kappa"], dt)) for l in lams)


def _bracket(flipped, lo, hi_max, factor=1.05, rtol=1e-10):
    """For flipped() false at lo: scan upwards by factor to the first x where flipped(x)
    holds, then bisect; (last x where it does not, first x where it does), within rtol,
    or None if it does not flip up to hi_max."""
    while True:
        hi = lo * factor
        if hi > hi_max:
            return None
        if flipped(hi):
            break
        lo = hi
    while hi - lo > rtol * hi:
        mid = 0.5 * (lo + hi)
        if flipped(mid):
            hi = mid
        else:
            lo = mid
    return lo, hi


def _first_unstable(unstable, lo, hi_max):
    """The smallest x >= lo at which unstable(x) holds, for unstable() false below it: scan
    upwards, then bisection (_bracket; the value returned is on the stable side); None if
    unstable at lo already, inf if stable up to hi_max."""
    if unstable(lo):
        return None
    b = _bracket(unstable, lo, hi_max)
    return math.inf if b is None else b[0]


def largest_stable_dt(alg, lams, g, dt_min=1e-9, dt_max=100.0):
    """The smallest dt > 0 at which the spectral radius reaches 1 (scan, then
    bisection); None if unstable already at dt_min, inf if stable up to dt_max."""
    return _first_unstable(lambda dt: max_radius(alg, lams, g, dt) >= 1.0, dt_min, dt_max)


def largest_stable_gain(alg, lams, g, dt, k_max=1e12):
    """The smallest filter gain K >= g["beta"] (beta's place in the map) at which the spectral
    radius at period dt reaches 1 (scan, then bisection); None if unstable already at beta,
    inf if stable up to k_max."""
    return _first_unstable(lambda k: max_radius(alg, lams, dict(g, beta=k), dt) >= 1.0, g["beta"], k_max)


def smallest_stable_gain(alg, lams, g, dt, k_max=1e12):
    """For a loop unstable at K = g["beta"]: the smallest stable K above it at period dt (scan
    upwards, then bisection: _bracket; the value returned is on the stable side), or None if
    no K up to k_max is stable.  A stable window narrower than one scan step (5 %) is not seen."""
    b = _bracket(lambda k: not max_radius(alg, lams, dict(g, beta=k), dt) >= 1.0, g["beta"], k_max)
    return None if b is None else b[1]


@dataclass
class Layer:
    """The boundary layer's linear region: the loop with beta + gamma/eps in place of beta.
    The stable eps at this period are eps_star < eps < eps_max (K = beta + gamma/eps in the
    stable window of K): eps_max is inf when the loop is stable at K = beta (eps -> inf)."""
    eps: float
    gain: float              # beta + gamma / eps
    radius: float            # over the modes the verdict counts
    eps_star: float | None   # smallest stable eps at this period; None: none is; 0.0: every eps is
    dt_max: float | None     # largest stable period with this eps
    eps_max: float = math.inf  # largest stable eps at this period (inf: every eps above eps_star)

    @property
    def stable(self) -> bool:
        return self.radius < 1.0


def analyse_layer(scn, lams, g) -> Layer | None:
    eps = scn.get("boundary_eps") or 0.0
    if eps <= 0.0:
        return None
    alg, dt, gamma = scn["algorithm"], scn["dt"], scn["gamma"]
    k = g["beta"] + gamma / eps
    gl = dict(g, beta=k)
    eps_max = math.inf
    k_star = largest_stable_gain(alg, lams, g, dt)
    if k_star is None:
        # unstable at beta itself (eps -> inf): a stable window of K above beta, if any, is a
        # window of eps, eps_star < eps < eps_max
        k_lo = smallest_stable_gain(alg, lams, g, dt)
        if k_lo is not None:
            eps_max = gamma / (k_lo - g["beta"])
            k_star = largest_stable_gain(alg, lams, dict(g, beta=k_lo), dt)
    if k_star is None or k_star <= g["beta"]:  # no stable K, or stable just at beta
        eps_star = None
    elif math.isinf(k_star):
        eps_star = 0.0
    else:
        eps_star = gamma / (k_star - g["beta"])
    return Layer(eps, k, max_radius(alg, lams, gl, dt), eps_star, largest_stable_dt(alg, lams, gl),
                 eps_max if eps_star is not None else math.inf)


@dataclass
class Mode:
    lam: float
    multiplicity: int
    eigenvalues: np.ndarray
    radius: float
    counted: bool

    def near_minus_one(self):
        """Stable but lightly damped eigenvalues near z = -1."""
        return [z for z in self.eigenvalues
                if NEAR_M1_ABS < abs(z) < 1.0 and abs(np.angle(z)) >= NEAR_M1_ANGLE]

    def dominant(self) -> complex:
        return complex(max(self.eigenvalues, key=abs))


@dataclass
class Analysis:
    scn: dict
    eigs: np.ndarray
    lam2: float
    lamn: float
    conds: list
    modes: list
    radius: float            # max over the disagreement modes lambda2..lambdan
    radius_verdict: float    # max over the modes the verdict counts
    dt_max: float | None
    layer: Layer | None = None
    warnings: list = field(default_factory=list)
    initial: "Initial | None" = None  # Algorithm 1's Assumption 3.2, with initial_sums

    @property
    def stable(self) -> bool:
        return self.radius_verdict < 1.0


def _gains_text(scn) -> str:
    keys = ("kappa", "alpha", "beta", "gamma") if scn["algorithm"] == 2 else ("alpha", "beta", "gamma")
    return ", ".join(f"{k} = {scn[k]:g}" for k in keys)


# initial_sums' keys as the scenario file names what is summed
SUM_NAMES = {"x": "x0", "v": "v0", "r": "r0", "vr": "vr0"}


@dataclass
class Initial:
    """Algorithm 1's Assumption 3.2 (initial).  dx, dv: max over the components of
    |sum x(0) - sum r(0)| and of |sum v(0) - sum v^r(0)|, over the components whose two
    sums are finite (None: none is; inf: a difference beyond the double range);
    dx_all, dv_all: whether that was every component; met: True, False, or None when
    no component was found off but some could not be checked; not_finite: the sums
    that are not finite in double, [(key of initial_sums, component)]."""
    dx: float | None
    dv: float | None
    dx_all: bool
    dv_all: bool
    met: bool | None
    not_finite: list


def initial_condition(scn: dict):
    """Algorithm 1's Assumption 3.2 (initial): sum x(0) = sum r(0) and
    sum v(0) = sum v^r(0), from dat-scenario's "initial_sums" (None for
    Algorithm 2, which needs no such thing, or a JSON without them): an
    Initial.  Met within rounding: 1e-9 of the sums' magnitude (the scenario's
    expressions are summed in double).  A sum that is not finite in double
    (null in the JSON: x0 = 1e308 for 10 agents overflows) leaves its
    components not checked: never met, NOT met only where a component that
    could be checked is off."""
    sums = scn.get("initial_sums")
    if scn["algorithm"] != 1 or sums is None:
        return None
    not_finite = [(k, j) for k in ("x", "v", "r", "vr") for j, c in enumerate(sums[k]) if c is None]
    finite = [c for k in ("x", "v", "r", "vr") for c in sums[k] if c is not None]
    tol = 1e-9 * (1.0 + max((abs(c) for c in finite), default=0.0))

    def offset(a, b):  # (max |a_j - b_j| over the components with both finite, every one?, any off?)
        d = [abs(p - q) for p, q in zip(a, b) if p is not None and q is not None]
        return (max(d) if d else None), len(d) == len(a), any(not e <= tol for e in d)

    dx, dx_all, x_off = offset(sums["x"], sums["r"])
    dv, dv_all, v_off = offset(sums["v"], sums["vr"])
    met = False if (x_off or v_off) else (True if dx_all and dv_all else None)
    return Initial(dx, dv, dx_all, dv_all, met, not_finite)


def _not_finite_text(scn, ini) -> str:
    """'the sum of x0 over the 10 agents (component 0) is not finite in double' (or the like)."""
    by = {}
    for k, j in ini.not_finite:
        by.setdefault(SUM_NAMES[k], []).append(j)
    parts = [f"{name} (component{'s' if len(js) > 1 else ''} {', '.join(map(str, js))})" for name, js in by.items()]
    what = parts[0] if len(parts) == 1 else ", ".join(parts[:-1]) + " and " + parts[-1]
    return (f"the sum{'s' if len(ini.not_finite) > 1 else ''} of {what} over the {scn['n']} agents "
            f"{'are' if len(ini.not_finite) > 1 else 'is'} not finite in double")


def _offset_text(d, complete, unit) -> str:
    if d is None:
        return "not checked"
    text = "beyond the double range" if math.isinf(d) else f"{d:.4g}{unit}"
    return text if complete else f"at least {text} (not every component checked)"


def analyse(scn: dict) -> Analysis:
    n, alg = scn["n"], scn["algorithm"]
    L = laplacian(n, scn["edges"])
    eigs = laplacian_eigs(L)
    lam2, lamn = float(eigs[1]), float(eigs[-1])
    if lam2 <= 1e-9:
        raise ToolError(f"the graph is not connected (lambda2(L) = {lam2:.3g}); Assumption 2.1 (conn-graph) fails")
    g = {"alpha": scn["alpha"], "beta": scn["beta"], "kappa": scn.get("kappa") or 0.0}
    dt = scn["dt"]
    modes = []
    for lam in distinct(eigs):
        mult = int(np.sum(np.abs(eigs - lam) <= 1e-9 * max(1.0, lam)))
        A = mode_matrix(alg, lam, g["alpha"], g["beta"], g["kappa"], dt)
        if not np.all(np.isfinite(A)):
            raise ToolError(f"cannot analyse these gains: the one-step map at lambda = {lam:.4g} overflows the "
                            f"double range ({_gains_text(scn)}, dt = {dt:g} s): the gains are too large")
        z = np.linalg.eigvals(A)
        modes.append(Mode(lam, mult, z, float(np.max(np.abs(z))), alg == 2 or lam > 0.0))
    radius = max(m.radius for m in modes if m.lam > 0.0)
    radius_verdict = max(m.radius for m in modes if m.counted)
    lams = relevant_lambdas(alg, eigs)
    dt_max = largest_stable_dt(alg, lams, g)
    try:
        conds = conditions(scn, lam2, lamn)
    except OverflowError as e:  # alpha ** 4 of alpha = 1e300
        raise ToolError(f"cannot analyse these gains: the sufficient conditions overflow the double range "
                        f"({_gains_text(scn)}): the gains are too large") from e
    a = Analysis(scn, eigs, lam2, lamn, conds, modes, radius, radius_verdict, dt_max,
                 analyse_layer(scn, lams, g))
    # the input bounds are maxima over the run (dat-scenario --bounds), and the theorem needs the sup
    # over [0, inf): one reached in the run's last 1 %, or more than GROWTH above its maximum over the
    # run's first half (bounds_half), may still be growing
    used = ("ard_bar",) if alg == 1 else ("r_bar", "vr_bar", "ar_bar")
    t_of, half, dur = scn.get("bounds_t") or {}, scn.get("bounds_half") or {}, scn.get("duration")
    for key in used:
        t, h, bar = t_of.get(key), half.get(key), scn["bounds"][key]
        if t is not None and dur and t >= 0.99 * dur:
            a.warnings.append(
                f"{key} = {bar:.4g} is reached at t = {t:g} s, in the run's last 1 % "
                f"(duration {dur:g} s): the input may still be growing, and the theorem needs the sup "
                "over [0, inf); the conditions that use it hold for this run's horizon at most")
        elif h is not None and dur and bar > (1.0 + GROWTH) * h:
            above = f"{100.0 * (bar / h - 1.0):.2g} % above" if h > 0 else "above"  # h = 0: an input that starts late
            a.warnings.append(
                f"{key} = {bar:.4g} over t = 0 .. {dur:g} s is {above} its maximum "
                f"over the run's first half ({h:.4g}): the input's maxima still rose in the second half, so the "
                "sup over [0, inf) that the theorem needs may be larger; the conditions that use it hold for "
                "this run's horizon at most")
    if alg == 2:
        a.warnings.append(
            "Theorem 4.2's proof does not hold as printed, whatever the gains: the r, v^r and a^r terms of "
            "(ini-free-control) and (ini-free-fil-in) cancel, so sum x follows "
            "d2/dt2 sum x = -kappa sum x - kappa d/dt sum x - d/dt sum w and, once the agents agree, their centroid "
            "goes to the origin, not to the input average (README, 'Finding: Algorithm 2 as printed reaches consensus but "
            "does not track the average'); expect tracking only where the input average itself goes to 0")
    a.initial = ini = initial_condition(scn)
    if ini is not None and ini.met is False:
        n = scn["n"]
        track = (f"by up to {ini.dx / n:.4g} + {ini.dv / n:.4g} t per component"
                 if ini.dx_all and ini.dv_all and math.isfinite(ini.dx + ini.dv) else "by the offsets over n")
        a.warnings.append(
            f"Assumption 3.2 (initial) does not hold: max_k |sum_i x_i(0) - sum_i r_i(0)| = "
            f"{_offset_text(ini.dx, ini.dx_all, '')}, max_k |sum_i v_i(0) - sum_i v_i^r(0)| = "
            f"{_offset_text(ini.dv, ini.dv_all, '')}; Algorithm 1 keeps sum x - sum r on its initial "
            "value plus t times the velocity offset (its sum dynamics are a double integrator), so the agents "
            f"track the average offset {track}")
    if ini is not None and ini.not_finite:
        src = scn.get("path")
        a.warnings.append(
            f"Assumption 3.2 (initial) cannot be checked{f' for {src}' if isinstance(src, str) else ''}: "
            f"{_not_finite_text(scn, ini)}; dat-gains cannot check the initial-sum condition there "
            "(it is not taken as met)")
    for m in modes:
        if not m.counted:
            continue
        for z in m.near_minus_one():
            if z.imag < 0:
                continue  # report a conjugate pair once
            a.warnings.append(
                f"lightly damped mode near z = -1 at lambda = {_fx(m.lam, 3)}: z = {_zfmt(z)} "
                f"(|z| = {_fx(abs(z), 4)}, angle = {math.degrees(abs(np.angle(z))):.1f} deg); "
                "sgn's period-2 chattering excites it")
    return a


# ---------------------------------------------------------------- report
def _g(x: float) -> str:
    if not math.isfinite(x):
        return "undefined"
    return f"{x:.4g}"


def _fx(x: float, digits: int, sign: str = "") -> str:
    """x with `digits` decimals, as before, up to 1e6 in magnitude; past that
    (huge gains) in %g style, not a number of hundreds of digits."""
    if math.isfinite(x) and abs(x) < 1e6:
        return f"{x:{sign}.{digits}f}"
    return f"{x:{sign}.{digits + 1}g}"


def _rfmt(r: float) -> str:
    """A spectral radius with 6 decimals; one that rounds to 1.000000 but is
    not 1 also gets its distance from 1 (1 + 3.6e-07 is unstable, 1 - 9.9e-08
    stable, and both print as 1.000000)."""
    t = _fx(r, 6)
    if t == "1.000000" and r != 1.0:
        t += f" (1 {'+' if r > 1.0 else '-'} {abs(r - 1.0):.2g})"
    return t


def _efold(r: float, dt: float) -> str:
    """How fast a mode of spectral radius r > 1 grows: its e-folding time."""
    if not math.isfinite(r) or r <= 1.0:  # r = 1 exactly (alpha = 1 in Algorithm 1): no growth rate
        return ""
    k = 1.0 / math.log(r)
    return f"; it grows e-fold every {k * dt:.3g} s ({k:.3g} periods)"


def _zfmt(z: complex) -> str:
    if abs(z.imag) < 1e-12:
        return _fx(z.real, 4, "+")
    return f"{_fx(z.real, 4, '+')}{_fx(z.imag, 4, '+')}j"


def _dtfmt(dt) -> str:
    if dt is None:
        return "none (unstable for every period)"
    if math.isinf(dt):
        return "> 100 s"
    return f"{dt:.6g} s"


def report(a: Analysis):
    """(lines, error or None).  error is the instability message."""
    s = a.scn
    alg = s["algorithm"]
    thm = "Theorem 3.3" if alg == 1 else "Theorem 4.2"
    out = []
    src = f" ({s['path']})" if s.get("path") else ""
    out.append(f"scenario {s.get('name', '?')}{src}: algorithm {alg}, n = {s['n']}, p = {s.get('p', '?')}, "
               f"graph {s.get('graph', '?')} ({len(s['edges'])} edges), dt = {s['dt']:g} s")
    gains = f"alpha = {s['alpha']:g}, beta = {s['beta']:g}, gamma = {s['gamma']:g}"
    if alg == 2:
        gains = f"kappa = {s['kappa']:g}, " + gains
    out.append(f"gains: {gains}")
    if s.get("nominal"):
        nom = s["nominal"]
        keys = [k for k in ("kappa", "alpha", "beta", "gamma") if k in nom]
        diff = [f"{k} = {s[k]:.9g} ({nom[k]:g})" for k in keys if s[k] != nom[k]]
        if nom["boundary_eps"] > 0 and s["boundary_eps"] != nom["boundary_eps"]:
            diff.append(f"eps = {s['boundary_eps']:.9g} ({nom['boundary_eps']:g}; 1/eps = {1.0 / s['boundary_eps']:.9g})")
        out.append(f"  as the {s['core']['arith']} build's core stores them (the scenario's in brackets), "
                   f"analysed below: {', '.join(diff)}")
    out.append(f"graph Laplacian: lambda2(L) = {_fx(a.lam2, 3)}, lambdan(L) = {_fx(a.lamn, 3)}")
    out.append(f"{thm} sufficient conditions (Algorithm {alg}):")
    w = max(len(c.name) for c in a.conds)
    for c in a.conds:
        line = (f"  {c.name.ljust(w)} > {c.formula}: required > {_g(c.required)}, given {_g(c.given)}: "
                f"{'met' if c.met else 'NOT met'}")
        if c.note:
            line += f"  ({c.note})"
        out.append(line)
    dur = s.get("duration")
    between = ("; with inputs = continuous, a^r between the sample instants is not seen"
               if s.get("inputs") == "continuous" else "")
    out.append(f"  (input bounds: maxima over the run's samples{f', t = 0 .. {dur:g} s' if dur else ''}{between}; "
               f"Assumption {'3.1' if alg == 1 else '4.1'} takes the sup over [0, inf): a condition met here "
               "is met for this run's bounds)")
    ini = a.initial
    if ini is not None:
        verdict = {True: "met", False: "NOT met", None: "NOT CHECKED"}[ini.met]
        if ini.not_finite:
            verdict += f"{':' if ini.met is None else ';'} {_not_finite_text(s, ini)}"
        out.append(f"Assumption 3.2 (initial) sum x(0) = sum r(0), sum v(0) = sum v^r(0): "
                   f"{verdict} (max |difference| {_offset_text(ini.dx, ini.dx_all, ' m')}, "
                   f"{_offset_text(ini.dv, ini.dv_all, ' m/s')})")
    out.append(f"discrete-time closed loop, linear part (sgn removed), dt = {s['dt']:g} s:")
    for m in a.modes:
        zs = ", ".join(_zfmt(z) for z in sorted(m.eigenvalues, key=lambda z: (-abs(z), z.imag)))
        tag = "" if m.counted else "  (average mode, not counted)"
        if alg == 2 and m.lam == 0.0:
            tag = "  (average mode)"
        out.append(f"  lambda = {_fx(m.lam, 3)} (x{m.multiplicity}): |z|max = {_rfmt(m.radius)}   z = {zs}{tag}")
    out.append(f"  spectral radius on the disagreement subspace (lambda2..lambdan): {_rfmt(a.radius)}")
    if alg == 2:
        out.append(f"  spectral radius including the average mode (lambda = 0): {_rfmt(a.radius_verdict)}")
    out.append(f"  largest stable period: {_dtfmt(a.dt_max)}")
    ly = a.layer
    if ly is not None:
        if ly.eps_star is None:
            es = "none (no eps is stable at this period)"
        elif math.isfinite(ly.eps_max):
            es = (f"{'every eps' if ly.eps_star == 0.0 else f'eps* = {ly.eps_star:.6g} <= eps'} <= "
                  f"{ly.eps_max:.6g} (a larger eps leaves beta + gamma/eps in the gains at which the loop "
                  "is unstable)")
        elif ly.eps_star == 0.0:
            es = "every eps > 0"
        else:
            es = f"eps* = {ly.eps_star:.6g}"
        out.append(f"boundary layer eps = {ly.eps:g} (sat(s/eps) for sgn): inside it the loop is linear with "
                   f"beta + gamma/eps = {ly.gain:.6g} in place of beta:")
        out.append(f"  spectral radius: {_rfmt(ly.radius)} ({'stable' if ly.stable else 'UNSTABLE'}); smallest stable "
                   f"eps at dt = {s['dt']:g} s: {es}; largest stable period with this eps: {_dtfmt(ly.dt_max)}")
    warns = list(a.warnings)
    unmet = [c.name for c in a.conds if not c.met]
    if unmet:
        warns.insert(0, f"{len(unmet)} sufficient condition(s) of {thm} not met ({', '.join(unmet)}); "
                        "DAT is not guaranteed by the theorem (it may still be achieved)")
    for wmsg in warns:
        out.append(f"WARNING: {wmsg}")
    err = None
    if not a.stable:
        worst = max((m for m in a.modes if m.counted), key=lambda m: m.radius)
        z = worst.dominant()
        kind = (", a period-2 oscillation" if abs(np.angle(z)) >= NEAR_M1_ANGLE
                else ", a growing oscillation" if abs(z.imag) > 1e-12 else "")
        err = (f"the discretised loop's linear part (sgn removed) is unstable: spectral radius "
               f"{_rfmt(a.radius_verdict)} >= 1 (z = {_zfmt(z)} at lambda = {_fx(worst.lam, 3)}{kind}{_efold(a.radius_verdict, s['dt'])}) "
               f"at the period dt = {s['dt']:g} s; largest stable period {_dtfmt(a.dt_max)}")
    elif ly is not None and not ly.stable:
        # (an eps above eps_max leaves K = beta + gamma/eps where the loop is unstable at beta
        # already: that is the error above)
        below = (f"eps must exceed eps* = {ly.eps_star:.6g} at this period" if ly.eps_star
                 else "no eps is stable at this period")
        err = (f"the boundary layer's linear region is unstable: spectral radius {_rfmt(ly.radius)} >= 1 with "
               f"beta + gamma/eps = {ly.gain:.6g} (eps = {ly.eps:g}) at the period dt = {s['dt']:g} s; {below}, "
               f"or the period at most {_dtfmt(ly.dt_max)}; with this eps the loop chatters as with sgn")
    return out, err


# ---------------------------------------------------------------- input
_REQ_KEYS = ("algorithm", "n", "edges", "alpha", "beta", "gamma", "dt", "bounds")
_BOUND_KEYS = ("r_bar", "vr_bar", "ar_bar", "ard_bar")


def validate(scn, where="scenario JSON") -> dict:
    if not isinstance(scn, dict):
        raise ToolError(f"{where}: not a JSON object")
    missing = [k for k in _REQ_KEYS if k not in scn]
    if scn.get("algorithm") == 2 and "kappa" not in scn:
        missing.append("kappa")
    if missing:
        raise ToolError(f"{where}: missing key(s) {', '.join(missing)}")
    if scn["algorithm"] not in (1, 2):
        raise ToolError(f"{where}: algorithm must be 1 or 2, got {scn['algorithm']!r}")
    n = scn["n"]
    if not isinstance(n, int) or isinstance(n, bool) or n < 2:
        raise ToolError(f"{where}: n must be an integer >= 2, got {n!r}")
    if n > MAX_AGENTS:  # an n x n Laplacian of n = 100000 does not fit in memory
        raise ToolError(f"{where}: n = {n} agents: more than {MAX_AGENTS}, the most a scenario has "
                        "(dat-scenario's limit)")

    def num(key, d=scn, positive=False):
        v = d[key]
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise ToolError(f"{where}: {key} must be a finite number, got {'null' if v is None else repr(v)}")
        if positive and v <= 0:
            raise ToolError(f"{where}: {key} must be > 0, got {v!r}")
        return float(v)

    # the paper's gains are in R+ (alpha, beta, gamma; kappa for Algorithm 2), as the firmware requires
    for k in ("alpha", "beta", "gamma"):
        scn[k] = num(k, positive=True)
    scn["dt"] = num("dt", positive=True)
    if scn["algorithm"] == 2:
        scn["kappa"] = num("kappa", positive=True)
    if "boundary_eps" in scn:
        scn["boundary_eps"] = num("boundary_eps")
        if scn["boundary_eps"] < 0:
            raise ToolError(f"{where}: boundary_eps must be >= 0, got {scn['boundary_eps']!r}")
    if "duration" in scn:
        scn["duration"] = num("duration", positive=True)
    if "initial_sums" in scn:  # dat-scenario's sums of x0, v0, r0, vr0 (optional: older JSON has none)
        sums = scn["initial_sums"]
        if not isinstance(sums, dict) or any(
                not isinstance(sums.get(k), list) or not sums[k] for k in ("x", "v", "r", "vr")):
            raise ToolError(f"{where}: initial_sums must be an object of lists x, v, r, vr")
        for k in ("x", "v", "r", "vr"):
            vals = sums[k]
            if len(vals) != len(sums["x"]):
                raise ToolError(f"{where}: initial_sums.{k} has {len(vals)} components, x has {len(sums['x'])}")
            # null: dat-scenario's sum that is not finite in double (x0 = 1e308 for 10 agents); kept
            # as None: that part of Assumption 3.2 is reported as not checked, the rest analysed
            sums[k] = [None if v is None or (isinstance(v, float) and not math.isfinite(v))
                       else num(f"initial_sums.{k}[{j}]", {f"initial_sums.{k}[{j}]": v}) for j, v in enumerate(vals)]
    b = scn["bounds"]
    if not isinstance(b, dict):
        raise ToolError(f"{where}: bounds must be an object")
    for k in _BOUND_KEYS:
        if k not in b:
            raise ToolError(f"{where}: bounds.{k} missing")
        v = b[k]
        if v is None or (isinstance(v, float) and not math.isfinite(v)):
            # dat-scenario writes a NaN or Inf as null; it refuses a scenario whose
            # inputs are not finite (--check), so here a norm or difference overflowed
            raise ToolError(f"{where}: bounds.{k} is not a finite number ({'null' if v is None else v}): "
                            "a norm of the scenario's input signals (||r_i||, ||v_i^r||, ||a_i^r|| or "
                            "||a_i^r - a_j^r||) exceeds the double range, or the JSON is not dat-scenario's "
                            "(which refuses a scenario whose inputs are NaN or Inf, naming the step and line)")
        b[k] = num(k, b)
        if b[k] < 0:
            raise ToolError(f"{where}: bounds.{k} must be >= 0 (a norm), got {b[k]!r}")
    if not isinstance(scn.get("ard_bar_is_bound", False), bool):
        raise ToolError(f"{where}: ard_bar_is_bound must be true or false, got {scn['ard_bar_is_bound']!r}")
    for extra in ("bounds_t", "bounds_half"):  # optional: older JSON has neither
        if extra in scn:
            d = scn[extra]
            if not isinstance(d, dict):
                raise ToolError(f"{where}: {extra} must be an object")
            for k in list(d):
                d[k] = num(f"{extra}.{k}", {f"{extra}.{k}": d[k]})
    if "core" in scn:
        core_values(scn, where)
    edges = scn["edges"]
    if not isinstance(edges, list):
        raise ToolError(f"{where}: edges must be a list of [a, b]")
    for e in edges:
        if (not isinstance(e, list) or len(e) != 2 or not all(isinstance(x, int) for x in e)
                or not all(0 <= x < n for x in e)):
            raise ToolError(f"{where}: bad edge {e!r} (need [a, b] with 0 <= a, b < n = {n})")
    # as dat-scenario refuses them: a self-loop or a repeated edge would be dropped by the
    # Laplacian, so the graph analysed would not be the graph listed (nor the edge count printed)
    seen = set()
    for e in edges:
        if e[0] == e[1]:
            raise ToolError(f"{where}: edge {e!r} joins agent {e[0]} to itself")
        key = (min(e), max(e))
        if key in seen:
            raise ToolError(f"{where}: edge {e!r} is listed twice (as [{key[0]}, {key[1]}] or [{key[1]}, {key[0]}])")
        seen.add(key)
    return scn


def core_values(scn, where):
    """dat-scenario's "core" (the gains and 1/eps as agent 0's core stores them in the
    build's arithmetic): in a fixed or float build they replace the scenario's, which
    are kept in scn["nominal"], so that what is analysed is what the firmware runs (a
    fixed build's eps = 0.050002 is 1/eps = 20.0049 -> eps 0.0499878, below case 1's
    eps* = 0.05).  The period stays the scenario's: the plant integrates with it, and
    the filter's dt in Q0.31 is within 2.3e-7 of it."""
    c = scn["core"]
    if not isinstance(c, dict) or c.get("arith") not in ("double", "float", "fixed"):
        raise ToolError(f"{where}: core must be an object with arith double, float or fixed")
    keys = ("alpha", "beta", "gamma", "kappa", "inv_eps")
    for k in keys:
        if k not in c:
            raise ToolError(f"{where}: core.{k} missing")
        v = c[k]
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v < 0:
            raise ToolError(f"{where}: core.{k} must be a finite number >= 0, got {v!r}")
    if c["arith"] == "double":
        return  # the doubles given: nothing rounded
    gains = ("alpha", "beta", "gamma") + (("kappa",) if scn["algorithm"] == 2 else ())
    eps = scn.get("boundary_eps") or 0.0
    core_eps = 1.0 / c["inv_eps"] if c["inv_eps"] > 0 else 0.0
    if all(float(c[k]) == scn[k] for k in gains) and core_eps == eps:
        return
    scn["nominal"] = {k: scn[k] for k in gains}
    scn["nominal"]["boundary_eps"] = eps
    for k in gains:
        if c[k] <= 0:
            raise ToolError(f"{where}: core.{k} must be > 0, got {c[k]!r}")
        scn[k] = float(c[k])
    if eps > 0:
        scn["boundary_eps"] = core_eps


def load_json(path) -> dict:
    p = Path(path)
    why = not_regular(p, allow_pipe=True)
    if why:  # /dev/null read as invalid JSON, /dev/zero without end
        raise ToolError(f"{p}: {why}, not a scenario JSON file")
    try:
        text = p.read_text(encoding="utf-8")
    except OSError as e:
        raise ToolError(f"{p}: {e.strerror or e}") from e
    except UnicodeDecodeError as e:
        raise ToolError(f"{p}: not UTF-8 text (byte {e.object[e.start]:#04x} at offset {e.start})") from e
    try:
        # (1e999, NaN, Infinity: refused naming the key; json.loads made 1e999 inf)
        return validate(loads_json(text), str(p))
    except JSONNumberError as e:
        raise ToolError(f"{p}: invalid JSON: {e} (dat-scenario writes null for a number that is not finite)") from e
    except json.JSONDecodeError as e:
        raise ToolError(f"{p}: invalid JSON: {e}") from e
    except RecursionError as e:
        raise ToolError(f"{p}: invalid JSON: nested too deeply") from e


def load_scenario(scenario, scenario_bin=None) -> dict:
    p = Path(scenario)
    if p.suffix == ".json":
        return load_json(p)
    if p.is_dir():
        raise ToolError(f"{scenario}: is a directory, not a scenario file")
    why = not_regular(p)  # (dat-scenario opens it by name: a pipe of this process is not its)
    if why:  # /dev/null: it said "no such scenario file"
        raise ToolError(f"{scenario}: {why}, not a scenario file")
    if not p.exists():
        cand = SCENARIO_DIR / f"{scenario}.scn"
        if cand.is_file():
            p = cand
        elif p.suffix == ".scn" or len(p.parts) > 1:
            raise ToolError(f"{scenario}: no such scenario file")
        else:
            raise ToolError(f"{scenario}: no such scenario file (nor {cand})")
    exe = Path(scenario_bin) if scenario_bin else DEFAULT_SCENARIO_BIN
    if not (exe.is_file() and os.access(exe, os.X_OK)):
        raise ToolError(f"scenario program {exe} not found or not executable; "
                        "build it (make build) or pass --scenario-bin PATH or --json FILE.json")
    try:
        # errors="replace": a message that quotes a byte of the file that is not
        # UTF-8 (dat-scenario writes such bytes as \xNN, an older one raw) is shown, not a traceback
        r = subprocess.run([str(exe), "--json", "--bounds", str(p)], capture_output=True, text=True,
                           encoding="utf-8", errors="replace", timeout=120)
    except (OSError, subprocess.TimeoutExpired) as e:
        raise ToolError(f"running {exe}: {e}") from e
    if r.returncode != 0:
        raise ToolError(f"{exe} --json --bounds {p} failed (exit {r.returncode}): {r.stderr.strip()}")
    try:
        d = loads_json(r.stdout)
    except (JSONNumberError, json.JSONDecodeError) as e:
        raise ToolError(f"{exe} printed invalid JSON: {e}") from e
    except RecursionError as e:
        raise ToolError(f"{exe} printed invalid JSON: nested too deeply") from e
    return validate(d, f"{exe} --json --bounds {p}")


# ---------------------------------------------------------------- main
def _main(argv):
    ap = parser("dat-gains", __doc__)
    ap.add_argument("scenario", nargs="?", help="scenario file (.scn), name, or .json")
    ap.add_argument("--scenario-bin", metavar="PATH", help=f"dat-scenario program (default {DEFAULT_SCENARIO_BIN})")
    ap.add_argument("--json", metavar="FILE", help="read the scenario JSON from FILE instead (the output of dat-scenario --json --bounds)")
    ap.add_argument("--force", action="store_true", help="instability is a warning, exit 0")
    a = ap.parse_args(argv)
    if (a.scenario is None) == (a.json is None):
        ap.error("give either SCENARIO or --json FILE")
    if a.scenario_bin is not None and (a.json is not None or Path(a.scenario).suffix == ".json"):
        # it was ignored without a word: a .json is read as it is, no dat-scenario runs
        ap.error("--scenario-bin applies only to a .scn scenario (or a name), not to a .json file")
    scn = load_json(a.json) if a.json else load_scenario(a.scenario, a.scenario_bin)
    try:
        an = analyse(scn)
        lines, err = report(an)
    except (ArithmeticError, np.linalg.LinAlgError, MemoryError) as e:  # any case the checks above miss
        raise ToolError(f"cannot analyse this scenario ({_gains_text(scn)}, n = {scn['n']}, dt = {scn['dt']:g} s): "
                        f"{type(e).__name__}: {e}") from e
    print("\n".join(lines))
    if err is None:
        print("result: the discretised linear loop is stable")
        return 0
    if a.force:
        print(f"WARNING (--force): {err}")
        return 0
    sys.stdout.flush()
    print(f"dat-gains: ERROR: {err} (use --force, FORCE=1 for make, to run anyway)", file=sys.stderr)
    return 1


def main(argv=None):
    # errors (bad input, input it cannot analyse, a stdout that cannot be written): exit 2, as
    # 1 is its verdict "unstable"; a closed pipe is not an error
    return run_main("dat-gains", _main, argv, error_status=2)


if __name__ == "__main__":
    sys.exit(main())
