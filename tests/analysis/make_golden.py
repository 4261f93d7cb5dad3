#!/usr/bin/python3
"""Writes mannwhitney_golden.json: Mann-Whitney U test vectors from SciPy, for trust_stats_test.

Run with Debian's python3-scipy (the interpreter at /usr/bin/python3):
    /usr/bin/python3 tests/analysis/make_golden.py
Every vector is scipy.stats.mannwhitneyu(x, y) with its defaults (two-sided, use_continuity=True,
method='auto'). 'method' records which p-value computation 'auto' picked, by the rule of
scipy/stats/_mannwhitneyu.py::_mwu_choose_method (exact iff min(n1, n2) <= 8 and no ties).
"""
import json
import os

import numpy as np
import scipy
from scipy.stats import mannwhitneyu


def levels(rng, n, probs):
    """n draws from the five-level scale 1..5 with the given probabilities."""
    return [int(v) for v in rng.choice([1, 2, 3, 4, 5], size=n, p=probs)]


def study_analysis(rng, before_k, before_f, after):
    """A small study (40 participants, cases 0..4, both phases) and its Table I, computed here
    with numpy and scipy the way trust_stats.h defines it."""
    rows = []
    for i in range(40):
        who = f"p{i:02d}"
        for case in range(5):
            scenario = "kitchen" if case <= 2 else "factory"
            if case == 0:
                b = a = [0.0, 0.02, 0.1, 0.5, 0.38]
            else:
                b, a = (before_k if case <= 2 else before_f), after
            rows.append([who, scenario, case, "before", levels(rng, 1, b)[0]])
            rows.append([who, scenario, case, "after", levels(rng, 1, a)[0]])

    def lv(cases, phase):
        return [float(r[4]) for r in rows if r[2] in cases and r[3] == phase]

    cases = []
    for c in range(5):
        b, a = lv([c], "before"), lv([c], "after")
        res = mannwhitneyu(b, a)
        cases.append({"case": c, "n_before": len(b), "n_after": len(a),
                      "median_before": float(np.median(b)), "median_after": float(np.median(a)),
                      "mean_before": float(np.mean(b)), "mean_after": float(np.mean(a)),
                      "U": float(res.statistic), "p": float(res.pvalue)})
    between = []
    for phase in ("before", "after"):
        for ca, cb in (([1], [2]), ([3], [4]), ([1, 2], [3, 4])):
            va, vb = lv(ca, phase), lv(cb, phase)
            res = mannwhitneyu(va, vb)
            between.append({"phase": phase, "a": "+".join(map(str, ca)),
                            "b": "+".join(map(str, cb)), "mean_a": float(np.mean(va)),
                            "mean_b": float(np.mean(vb)), "U": float(res.statistic),
                            "p": float(res.pvalue)})
    basis = np.mean(lv([0], "before") + lv([0], "after"))
    ratio = float(np.mean(lv([1, 2, 3, 4], "after")) / basis)
    return {"rows": rows, "expected": {"cases": cases, "between": between,
                                       "restoration_ratio": ratio,
                                       "restoration_basis": "no_mistake_mean"}}


def main():
    rng = np.random.default_rng(20211)
    vectors = []

    def add(name, x, y):
        x = [float(v) for v in x]
        y = [float(v) for v in y]
        res = mannwhitneyu(x, y)
        n1, n2 = len(x), len(y)
        ties = len(set(x + y)) != n1 + n2
        method = "exact" if (n1 <= 8 or n2 <= 8) and not ties else "asymptotic"
        vectors.append({"name": name, "x": x, "y": y, "U": float(res.statistic),
                        "p": float(res.pvalue), "method": method})

    # Tiny groups (exact, no ties).
    add("n1_vs_n1", [1], [2])
    add("n1_vs_n2", [3], [1, 2])
    add("n2_vs_n3", [1.5, 4.0], [2.0, 3.0, 5.0])
    add("n3_vs_n3_separated", [1, 2, 3], [4, 5, 6])
    add("n3_vs_n3_reversed", [4, 5, 6], [1, 2, 3])
    add("u_at_centre_clipped", [1, 4], [2, 3])
    add("scipy_doc_example", [19, 22, 16, 29, 24], [20, 11, 17, 12])
    # Tiny groups with ties (asymptotic).
    add("n1_vs_n1_equal", [3], [3])
    add("n2_vs_n2_ties", [1, 2], [2, 3])
    add("n4_vs_n4_ties", [1, 2, 2, 3], [2, 3, 3, 4])
    # Every level equal.
    add("all_equal_small", [3, 3, 3], [3, 3, 3, 3])
    add("all_equal_large", [5] * 50, [5] * 60)
    add("all_equal_one_each_level1", [1], [1, 1])
    # No ties, sizes around the exact/asymptotic boundary.
    c = rng.normal(size=400)
    add("no_ties_8_vs_8", c[0:8], c[8:16])
    add("no_ties_8_vs_9", c[16:24], c[24:33])
    add("no_ties_9_vs_8", c[33:42], c[42:50])
    add("no_ties_9_vs_9", c[50:59], c[59:68])
    add("no_ties_7_vs_30_shifted", c[68:75] + 1.0, c[75:105])
    add("no_ties_2_vs_150", c[105:107], c[107:257])
    add("no_ties_8_vs_120_shifted", c[257:265] - 0.7, c[265:385])
    # Unequal sizes, continuous, large.
    d = rng.normal(size=1100)
    add("no_ties_300_vs_250", d[:300], d[300:550] + 0.15)
    add("no_ties_500_vs_500_null", d[550:1050], rng.normal(size=500))
    # Ties with 5-level data like the study's (252 participants).
    before_k = [0.72, 0.22, 0.04, 0.01, 0.01]
    before_f = [0.58, 0.33, 0.06, 0.02, 0.01]
    after = [0.01, 0.03, 0.08, 0.53, 0.35]
    b1, b2 = levels(rng, 252, before_k), levels(rng, 252, before_k)
    b3, b4 = levels(rng, 252, before_f), levels(rng, 252, before_f)
    a1, a2 = levels(rng, 252, after), levels(rng, 252, after)
    add("study_case1_before_vs_after", b1, a1)
    add("study_before_case1_vs_case2", b1, b2)
    add("study_before_kitchen_vs_factory", b1 + b2, b3 + b4)
    add("study_after_case1_vs_case2", a1, a2)
    add("study_small_5level_6_vs_7", levels(rng, 6, after), levels(rng, 7, before_f))
    add("study_5level_40_vs_25", levels(rng, 40, after), levels(rng, 25, after))
    add("ties_unequal_3_vs_200", [2, 2, 5], levels(rng, 200, after))

    out = {"scipy_version": scipy.__version__, "numpy_version": np.__version__,
           "generator": "tests/analysis/make_golden.py", "vectors": vectors,
           "analysis": study_analysis(rng, before_k, before_f, after)}
    path = os.path.join(os.path.dirname(os.path.abspath(__file__)), "mannwhitney_golden.json")
    with open(path, "w") as f:
        json.dump(out, f, indent=1)
        f.write("\n")
    print(f"wrote {len(vectors)} vectors to {path}")


if __name__ == "__main__":
    main()
