#!/usr/bin/env python3
"""bl.py - the boundary layer (sat(s/eps) instead of sgn) on a scenario, with
tests/numerics/dat_numerics.c in every arithmetic (docs/boundary-layer.md).

    bl.py sweep BIN_DIR SCENARIO.scn EPS[,EPS...]    table: eps -> max_pos_err, max_vel_err,
                                                    the sgn run's max_vel_err / this one
    bl.py check BIN_DIR BASE.scn BL.scn             issue 3, acceptance 4: in every arithmetic
                                                    BL's max_vel_err <= BASE's / 10 and BL's
                                                    max_pos_err <= 1e-3; exit 1 if not met

    bl.py variants BIN_DIR VAR_BIN SCENARIO.scn EPS[,EPS...] [--check-only]
                                                    the filter's discretisation (VAR_BIN =
                                                    dat-filter-variants): first checks that its
                                                    "explicit" filter gives dat-numerics' double
                                                    figures exactly (exit 1 if not), then the
                                                    table explicit / semi-implicit per eps, and
                                                    the boundary layer in the control law only
                                                    or in the filter only (--where), and with M
                                                    exchanges of w per control period
                                                    (--exchanges, M = 1..4), u from the first
                                                    sub-step or their mean (--u first|mean)

    bl.py dt BIN_DIR SCENARIO_BIN SCENARIO.scn N[,N...]
                                                    the ratio against the control period: the
                                                    scenario in N periods (dt = duration / N),
                                                    sgn and the layer at eps = f eps*(dt), f in
                                                    EPS_FACTORS, every arithmetic; eps*(dt) the
                                                    linear region's stability edge (needs the
                                                    venv's dat_tools; SCENARIO_BIN = dat-scenario,
                                                    for the graph)

BIN_DIR holds <arith>/dat-numerics (make numerics-build: build/numerics).
BASE must be the scenario with exact sgn (boundary_eps 0).
"""
import json
import os
import subprocess
import sys

ARITHS = ("double", "float", "fixed")
VEL_FACTOR = 10.0
POS_LIMIT = 1e-3


def run_json(cmd, build_hint, ok_codes=(0,)):
    """Runs cmd, returns its stdout as JSON; exits naming cmd if it is missing, fails
    (an exit code outside ok_codes) or times out."""
    try:
        out = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    except FileNotFoundError:
        raise SystemExit(f"bl.py: {cmd[0]} not found ({build_hint})")
    except subprocess.TimeoutExpired:
        raise SystemExit(f"bl.py: {' '.join(cmd)} timed out")
    if out.returncode not in ok_codes:
        raise SystemExit(f"bl.py: {' '.join(cmd)} failed ({out.returncode}): {out.stderr.strip()}")
    if out.returncode != 0 and not out.stdout.strip():
        return {"error": out.stderr.strip()}  # an accepted failure that printed no JSON (dat-numerics' exit 2)
    return json.loads(out.stdout)


def run(bin_dir, arith, scn, eps=None, periods=None, ok_codes=(0,)):
    exe = os.path.join(bin_dir, arith, "dat-numerics")
    extra = ([] if eps is None else ["--eps", repr(eps)]) + ([] if periods is None else ["--periods", str(periods)])
    return run_json([exe, scn] + extra, "make numerics-build", ok_codes)


def sweep(bin_dir, scn, eps_list):
    print(f"boundary-layer sweep of {scn} (max over the scenario's final error window)")
    print("| eps | " + " | ".join(f"{a} max_pos_err | {a} max_vel_err | {a} sgn/eps" for a in ARITHS) + " |")
    print("|---|" + "---|---|---|" * len(ARITHS))
    base = {a: run(bin_dir, a, scn, 0.0) for a in ARITHS}
    for e in eps_list:
        row = f"| {e:g} |"
        for a in ARITHS:
            r = base[a] if e == 0 else run(bin_dir, a, scn, e)
            sat = f", {r['saturations']} sat" if r["saturations"] else ""
            row += (f" {r['max_pos_err']:.3e} | {r['max_vel_err']:.3e} |"
                    f" {base[a]['max_vel_err'] / r['max_vel_err']:.2f}{sat} |")
        print(row, flush=True)
    return 0


def check(bin_dir, base_scn, bl_scn):
    ok = True
    for a in ARITHS:
        b = run(bin_dir, a, base_scn)
        r = run(bin_dir, a, bl_scn)
        if b["eps"] != 0:
            raise SystemExit(f"bl.py: {base_scn} has boundary_eps {b['eps']}, not the sgn version")
        if r["eps"] <= 0:
            raise SystemExit(f"bl.py: {bl_scn} has no boundary layer (boundary_eps 0)")
        factor = b["max_vel_err"] / r["max_vel_err"]
        good = factor >= VEL_FACTOR and r["max_pos_err"] <= POS_LIMIT
        ok = ok and good
        print(f"{a:6s}: sgn max_pos_err {b['max_pos_err']:.3e} max_vel_err {b['max_vel_err']:.3e} | "
              f"eps {r['eps']:g}: max_pos_err {r['max_pos_err']:.3e} max_vel_err {r['max_vel_err']:.3e} | "
              f"velocity error {factor:.2f}x lower (target >= {VEL_FACTOR:g}x), "
              f"position {'<=' if r['max_pos_err'] <= POS_LIMIT else '>'} {POS_LIMIT:g}: "
              f"{'met' if good else 'NOT MET'}")
    print("boundary layer acceptance (issue 3, 4): " + ("met" if ok else "NOT MET"))
    return 0 if ok else 1


# eps = f * eps*(dt); 1.4 is the rule that chose paper-case1-bl's eps = 0.07 at dt = 1 ms
EPS_FACTORS = (1.01, 1.02, 1.05, 1.1, 1.2, 1.4, 2.0, 4.0)


def edge_eps(scn, dt):
    """eps*(dt) = gamma dt lmax / (2 - beta dt lmax): below it the layer's linear region (filter gain
    K = beta + gamma/eps on L w, forward Euler) is unstable (docs/boundary-layer.md, Analysis);
    None where beta dt lmax >= 2 (no eps is stable). Returns (eps*, beta dt lmax)."""
    from dat_tools.gains import laplacian, laplacian_eigs  # only this subcommand needs them (the venv's python)
    lmax = float(laplacian_eigs(laplacian(scn["n"], scn["edges"]))[-1])
    bdl = scn["beta"] * dt * lmax
    return (scn["gamma"] * dt * lmax / (2.0 - bdl) if bdl < 2.0 - 1e-9 else None), bdl


def dt_sweep(bin_dir, scenario_bin, scn_path, periods):
    info = run_json([scenario_bin, "--json", scn_path], "make build")
    if info["algorithm"] != 1:
        raise SystemExit(f"bl.py: {scn_path}: eps* is derived for Algorithm 1 only")
    print(f"the boundary layer's ratio against dt on {scn_path} ({info['duration']:g} s in N periods; "
          f"maxima over the final {info['error_window']:g} s; best = the largest sgn/eps with "
          f"max_pos_err <= {POS_LIMIT:g} over eps = f eps*, f in {{{', '.join(f'{f:g}' for f in EPS_FACTORS)}}}; "
          f"1.4 eps* is the rule of paper-case1-bl)")
    print("| N | dt (ms) | beta dt lmax | eps* | arith | sgn max_pos_err | sgn max_vel_err "
          "| 1.4 eps*: max_vel_err | sgn/eps | best: f | max_pos_err | max_vel_err | sgn/eps |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for n_per in periods:
        dt = info["duration"] / n_per
        es, bdl = edge_eps(info, dt)
        for a in ARITHS:
            # exit 2: the loop became non-finite (a core error), a result here, not a failure
            base = run(bin_dir, a, scn_path, 0.0, n_per, (0, 2))
            head = f"| {n_per} | {dt * 1e3:.4g} | {bdl:.3f} | " + (f"{es:.4g}" if es else "none") + f" | {a} |"
            if "max_vel_err" not in base or es is None:
                what = "non-finite" if "max_vel_err" not in base else \
                    f"{base['max_pos_err']:.3e} | {base['max_vel_err']:.3e}"
                print(head + f" {what} | no stable layer | | | | | |", flush=True)
                continue
            rows = []
            for f in EPS_FACTORS:
                r = run(bin_dir, a, scn_path, es * f, n_per, (0, 2))
                if "max_vel_err" in r:
                    rows.append((f, r))
            rule = [r for f, r in rows if f == 1.4]
            rule_cells = (f" {rule[0]['max_vel_err']:.3e} | {base['max_vel_err'] / rule[0]['max_vel_err']:.2f} |"
                          if rule else " non-finite | |")
            good = [(base["max_vel_err"] / r["max_vel_err"], f, r) for f, r in rows
                    if r["max_pos_err"] <= POS_LIMIT]
            if good:
                q, f, r = max(good, key=lambda t: t[0])
                best = f" {f:g} | {r['max_pos_err']:.3e} | {r['max_vel_err']:.3e} | {q:.2f} |"
            else:
                best = " none | | | |"
            print(head + f" {base['max_pos_err']:.3e} | {base['max_vel_err']:.3e} |" + rule_cells + best,
                  flush=True)
    return 0


def run_variant(var_bin, scn, filt, eps, where="both", exchanges=None, u=None):
    # exit 2: the run became non-finite (reported in its JSON, not an error);
    # exchanges / u None: no --exchanges / --u option (the program's defaults)
    extra = [] if exchanges is None else ["--exchanges", str(exchanges)]
    extra += [] if u is None else ["--u", u]
    return run_json([var_bin, scn, "--filter", filt, "--eps", repr(eps), "--where", where, *extra],
                    "make numerics-filter-variants", (0, 2))


def variants(bin_dir, var_bin, scn, eps_list, check_only):
    # The experiment is only worth its figures if its explicit filter is the core's Algorithm 1:
    # the same maxima to the last bit as the real core (dat-numerics, double).
    bad = 0
    checked = sorted(set([0.0] + eps_list))
    for e in checked:
        core = run(bin_dir, "double", scn, e)
        # --exchanges 1 (the default), with either --u, must be the same explicit filter too, bit for bit
        for m, u in ((None, None), (1, None), (1, "mean")):
            mine = run_variant(var_bin, scn, "explicit", e, exchanges=m, u=u)
            opts = ("" if m is None else f" --exchanges {m}") + ("" if u is None else f" --u {u}")
            for key in ("max_pos_err", "max_vel_err", "max_sum_drift", "final_pos_err", "final_vel_err"):
                if core[key] != mine[key]:
                    print(f"bl.py: eps {e:g}: {key}: dat-filter-variants explicit{opts} {mine[key]!r} "
                          f"!= dat-numerics double {core[key]!r}")
                    bad += 1
    if bad:
        print("bl.py: dat-filter-variants' explicit filter is not the core's Algorithm 1")
        return 1
    print(f"dat-filter-variants --filter explicit (and with --exchanges 1, --u first|mean) = dat-numerics (double) "
          f"exactly, eps in "
          f"{{{', '.join(f'{e:g}' for e in checked)}}}")
    if check_only:
        return 0
    base = run_variant(var_bin, scn, "explicit", 0.0)["max_vel_err"]

    def cells(r):
        # max_pos_err | max_vel_err | sgn/eps of one run, as table cells
        nf = " (non-finite)" if r["nonfinite"] else ""
        return f" {r['max_pos_err']:.3e} | {r['max_vel_err']:.3e} | {base / r['max_vel_err']:.2f}{nf} |"

    print(f"filter discretisation on {scn} (double; sgn/eps = explicit sgn max_vel_err {base:.4e} "
          f"over this one)")
    print("| eps | explicit max_pos_err | explicit max_vel_err | explicit sgn/eps "
          "| semi-implicit max_pos_err | semi-implicit max_vel_err | semi-implicit sgn/eps |")
    print("|---|---|---|---|---|---|---|")
    for e in eps_list:
        row = f"| {e:g} |"
        for filt in ("explicit", "semi-implicit"):
            row += cells(run_variant(var_bin, scn, filt, e))
        print(row, flush=True)
    print()
    print("the boundary layer in one place only (explicit filter; the other switching term keeps sgn)")
    print("| eps | control law only: max_pos_err | max_vel_err | sgn/eps "
          "| filter only: max_pos_err | max_vel_err | sgn/eps |")
    print("|---|---|---|---|---|---|---|")
    for e in eps_list:
        if e == 0:
            continue  # sgn everywhere, the base
        row = f"| {e:g} |"
        for where in ("control", "filter"):
            row += cells(run_variant(var_bin, scn, "explicit", e, where))
        print(row, flush=True)
    print()
    ms = (1, 2, 3, 4)
    for u, what in (("first", "u from the first sub-step's w"),
                     ("mean", "u's w terms averaged over the M sub-steps")):
        print()
        print(f"M exchanges of w per control period (explicit filter stepped M times with dt/M; sensor and u "
              f"once per dt; --u {u}: {what}); sgn/eps against the paper's explicit sgn run (M = 1) above")
        print("| eps |" + "".join(f" M = {m}: max_pos_err | max_vel_err | sgn/eps |" for m in ms))
        print("|---|" + "---|---|---|" * len(ms))
        own = {}
        for e in eps_list:
            row = f"| {e:g} |"
            for m in ms:
                r = run_variant(var_bin, scn, "explicit", e, exchanges=m, u=u)
                own.setdefault(m, r["max_vel_err"])  # the first eps of the list: 0 is each M's own sgn run
                row += cells(r)
            print(row, flush=True)
        if eps_list and eps_list[0] == 0:
            print(f"each M's own sgn run (eps = 0, --u {u}): " +
                  ", ".join(f"M = {m}: max_vel_err {own[m]:.3e}" for m in ms))
    return 0


def parse_eps(text):
    try:
        return [float(x) for x in text.split(",")]
    except ValueError:
        raise SystemExit(f"bl.py: bad eps list '{text}'")


def main(argv):
    if len(argv) in (5, 6) and argv[0] == "variants" and (len(argv) == 5 or argv[5] == "--check-only"):
        return variants(argv[1], argv[2], argv[3], parse_eps(argv[4]), len(argv) == 6)
    if len(argv) == 5 and argv[0] == "dt":
        try:
            periods = [int(x) for x in argv[4].split(",")]
        except ValueError:
            raise SystemExit(f"bl.py: bad period count list '{argv[4]}'")
        return dt_sweep(argv[1], argv[2], argv[3], periods)
    if len(argv) == 4 and argv[0] == "sweep":
        return sweep(argv[1], argv[2], parse_eps(argv[3]))
    if len(argv) == 4 and argv[0] == "check":
        return check(argv[1], argv[2], argv[3])
    print(__doc__)
    return 2


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
