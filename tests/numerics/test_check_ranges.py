#!/usr/bin/env python3
"""test_check_ranges.py - check_ranges.py must fail when docs/fixed-point.md
no longer matches the code or the measurements.

    test_check_ranges.py DOC.md RESULT.json...   (the arguments of check_ranges.py)

Runs check_ranges.check() on the real document and results (it must pass),
then on altered copies of them, each of which it must refuse: a core built
with another DAT_FIXED_FRAC, a changed table cell or integer-bits cell, a
stale t >= 0.5 s figure, a changed gain / dt / 1/eps, a missing row, a changed
figure of the Measured table (case 1's errors, ratios, saturations), case 1's
x_i documented as stored although Algorithm 1 does not read it, no fixed
result.  Exit 0 if every case behaves, 1 otherwise.
"""
import contextlib
import io
import json
import os
import sys
import tempfile

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import check_ranges  # noqa: E402


def run(tmp, doc_text, results, name):
    dp = os.path.join(tmp, f"{name}.md")
    with open(dp, "w", encoding="utf-8") as f:
        f.write(doc_text)
    paths = []
    for i, r in enumerate(results):
        rp = os.path.join(tmp, f"{name}-{i}.json")
        with open(rp, "w", encoding="utf-8") as f:
            json.dump({k: v for k, v in r.items() if k != "path"}, f)
        paths.append(rp)
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        rc = check_ranges.check(dp, paths)
    return rc, out.getvalue()


def replace_once(text, old, new):
    if text.count(old) != 1:
        raise SystemExit(f"test_check_ranges: the document no longer has exactly one {old!r}")
    return text.replace(old, new)


def main(argv):
    if len(argv) < 2:
        print(__doc__)
        return 2
    with open(argv[0], encoding="utf-8") as f:
        doc = f.read()
    results = [check_ranges.load_result(p) for p in argv[1:]]

    def alter_fixed(fn):
        out = json.loads(json.dumps(results))
        for r in out:
            if r["arith"] == "fixed":
                fn(r)
        return out

    def frac12(r):  # what dat-numerics of a -DDAT_FIXED_FRAC=12 build writes
        r["fixed_format"].update(fraction_bits=12, lsb=2.0 ** -12, max_representable=(2 ** 31 - 1) / 2 ** 12,
                                 relpos_fraction_bits=17, relpos_lsb=2.0 ** -17,
                                 relpos_max_representable=(2 ** 31 - 1) / 2 ** 17)

    def relpos_frac23(r):
        r["fixed_format"].update(relpos_fraction_bits=23, relpos_lsb=2.0 ** -23,
                                 relpos_max_representable=(2 ** 31 - 1) / 2 ** 23)

    row_u = "| control u_i (`u`) | **48051** (51.7) |"
    cases = [
        ("u cell 48051 -> 4805 (5.41)", replace_once(doc, row_u, "| control u_i (`u`) | **4805** (5.41) |"), results),
        ("stale tail 54.1", replace_once(doc, row_u, "| control u_i (`u`) | **48051** (54.1) |"), results),
        ("beta_dw tail 43.4", replace_once(doc, "| **48000** (41.4) |", "| **48000** (43.4) |"), results),
        ("integer bits of u 16 -> 15", replace_once(doc, "| **9071** (92.3) | 16 |", "| **9071** (92.3) | 15 |"),
         results),
        ("gain cell 400 -> 40", replace_once(doc, "| 400 (400) |", "| 40 (40) |"), results),
        ("gain range 450 -> 4500 in the block", replace_once(doc, '"gain": 450.0', '"gain": 4500.0'), results),
        ("dt cell 0.001 -> 0.002", replace_once(doc, "| 0.001 (0.001) | 0.001 (0.001) | 0 |",
                                               "| 0.002 (0.001) | 0.001 (0.001) | 0 |"), results),
        ("1/eps measured 20.0049 but documented 0", doc,
         alter_fixed(lambda r: (r["max"].update(inv_eps=20.0049), r["max_tail"].update(inv_eps=20.0049)))),
        ("the pos row removed", "\n".join(l for l in doc.split("\n") if not l.startswith("| own position x_i")),
         results),
        ("case 1 pos documented as stored", replace_once(doc, '"rel_pos": 1.81, "ar": 2.97,',
                                                         '"rel_pos": 1.81, "pos": 111.0, "ar": 2.97,'), results),
        ("a fixed build with DAT_FIXED_FRAC=12", doc, alter_fixed(frac12)),
        ("a fixed build with DAT_FIXED_RELPOS_FRAC=23", doc, alter_fixed(relpos_frac23)),
        ("the block says Q16.15, fraction_bits 12", replace_once(doc, '"fraction_bits": 15', '"fraction_bits": 12'),
         results),
        ("the first paragraph says Q17.14", replace_once(doc, "a signed 32-bit\n**Q16.15** number",
                                                          "a signed 32-bit\n**Q17.14** number"), results),
        ("no fixed result", doc, [r for r in results if r["arith"] != "fixed"]),
        # the Measured table of case 1 (acceptance 2's figures)
        ("Measured: fixed max_pos_err 4.884e-4 -> 9.999e-4", replace_once(doc, "| 4.884e-4 (1.01x float) |",
                                                                           "| 9.999e-4 (1.01x float) |"), results),
        ("Measured: fixed max_pos_err ratio 1.01x -> 2.07x", replace_once(doc, "| 4.884e-4 (1.01x float) |",
                                                                           "| 4.884e-4 (2.07x float) |"), results),
        ("Measured: float max_vel_err 0.02989 -> 0.09996", replace_once(doc, "| float | 4.835e-4 | 0.02989 | 0 |",
                                                                         "| float | 4.835e-4 | 0.09996 | 0 |"), results),
        ("Measured: fixed saturations 0 -> 7", replace_once(doc, "| 0.02996 (1.00x float) | 0 |",
                                                             "| 0.02996 (1.00x float) | 7 |"), results),
        ("Measured: the double row removed", "\n".join(l for l in doc.split("\n") if not l.startswith("| double |")),
         results),
    ]
    bad = 0
    with tempfile.TemporaryDirectory() as tmp:
        rc, out = run(tmp, doc, results, "unchanged")
        if rc != 0:
            print("test_check_ranges: FAILED: the unchanged document does not pass:\n" + out)
            return 1
        for i, (name, text, res) in enumerate(cases):
            rc, out = run(tmp, text, res, f"case{i}")
            if rc == 0:
                print(f"test_check_ranges: FAILED: '{name}' was not refused")
                bad += 1
            else:
                first = next((l for l in out.splitlines() if not l.endswith("problem(s))")), "")
                print(f"test_check_ranges: refused as it must: {name}: {first[len('check_ranges: '):]}")
    if bad:
        print(f"test_check_ranges: FAILED ({bad} of {len(cases)} altered documents passed)")
        return 1
    print(f"test_check_ranges: the document passes, and all {len(cases)} altered ones are refused")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
