#!/usr/bin/env python3
"""Paired comparison of two sweeps' cases.csv on shared piles (same case, same seed).

    python3 docs/sweeps/paired.py A/cases.csv[+MORE.csv] B/cases.csv[+MORE.csv] [--metric packing_density]
        [--where-a COL=VAL]... [--where-b COL=VAL]... [--contrast COL=X,Y]

A side given as several files joined by + is their rows together; a --where on a column
that a file lacks keeps that file's rows. Two rows of one side on the same case and seed
are an error (narrow them with --where). Rows are matched on every
axis column that every file has (numbers compared as numbers)
and the seed. For each case: B - A per seed, mean +- SE, SD, n, the paired t and its
two-sided p (Student t, n - 1 degrees of freedom). With --contrast COL=X,Y the statistic is
the contrast (X - Y in COL) within each file first, then B's contrast - A's, per seed.
"""
import argparse
import csv
import math
import statistics as st

AXIS_PREFIXES = ("roller.", "physics.", "active_region.", "domain.", "powder.", "substrate.")


def student_p(t, dof):
    """Two-sided p of Student's t with dof degrees of freedom (Simpson on the density)."""
    if math.isinf(t):
        return 0.0
    c = math.gamma((dof + 1) / 2) / (math.sqrt(dof * math.pi) * math.gamma(dof / 2))
    f = lambda x: c * (1 + x * x / dof) ** (-(dof + 1) / 2)
    a, n = abs(t), 4000
    h = a / n
    s = f(0) + f(a) + sum((4 if k % 2 else 2) * f(k * h) for k in range(1, n))
    return max(0.0, 1.0 - 2.0 * s * h / 3.0)


def load(paths, where):
    rows = [r for path in paths.split("+") for r in csv.DictReader(open(path))]
    for cond in where:
        col, val = cond.split("=", 1)
        # A file without the column (a sweep that did not vary it) passes the condition.
        rows = [r for r in rows if col not in r or same(r[col], val)]
    return rows


def same(a, b):
    if a is None:
        return False
    try:
        return abs(float(a) - float(b)) <= 1e-6 * max(1.0, abs(float(b)))
    except ValueError:
        return a == b


def key(r, cols):
    out = []
    for c in cols:
        v = r[c]
        try:
            out.append(("%.6g" % float(v)))
        except ValueError:
            out.append(v)
    return tuple(out)


def table(rows, cols, metric):
    out = {}
    for r in rows:
        k = (key(r, cols), int(r["seed"]))
        if k in out:
            raise SystemExit(f"two rows for {dict(zip(cols, k[0]))}, seed {k[1]}: narrow them with --where")
        out[k] = float(r[metric])
    return out


def report(label, d):
    n = len(d)
    if n < 2:
        print(f"{label}: n = {n}, no spread")
        return
    m, sd = st.mean(d), st.stdev(d)
    se = sd / math.sqrt(n)
    # No spread: no difference is t = 0 (p 1), a constant one is infinitely sure.
    t = m / se if se > 0 else (0.0 if m == 0 else math.copysign(math.inf, m))
    print(f"{label}: {m:+.4f} ± {se:.4f} (SE), SD {sd:.4f}, n {n}, t {t:+.2f}, p {student_p(t, n - 1):.3f}"
          f"   per seed: {' '.join(f'{x:+.4f}' for x in d)}")


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("a")
    ap.add_argument("b")
    ap.add_argument("--metric", default="packing_density")
    ap.add_argument("--where-a", action="append", default=[])
    ap.add_argument("--where-b", action="append", default=[])
    ap.add_argument("--contrast")
    o = ap.parse_args()
    A, B = load(o.a, o.where_a), load(o.b, o.where_b)
    if not A or not B:
        raise SystemExit("no rows left in one of the files (check --where-a / --where-b)")
    cols = [c for c in A[0] if c.startswith(AXIS_PREFIXES) and all(c in r for r in A + B)]
    if o.contrast:
        ccol, pair = o.contrast.split("=", 1)
        x, y = pair.split(",")
        cols = [c for c in cols if c != ccol]

        def contrasts(rows):
            by = table(rows, cols + [ccol], o.metric)
            by = {(k[:-1], s, k[-1]): v for (k, s), v in by.items()}
            return {(k, s): v - by[(k, s, y)] for (k, s, c), v in by.items() if c == x and (k, s, y) in by}

        ca, cb = contrasts(A), contrasts(B)
        groups = sorted({k for k, _ in cb})
        for g in groups:
            seeds = sorted(s for k, s in cb if k == g and (k, s) in ca)
            report(f"{dict(zip(cols, g))} ({x} - {y}): B - A", [cb[(g, s)] - ca[(g, s)] for s in seeds])
            report(f"{dict(zip(cols, g))} ({x} - {y}) in A", [ca[(g, s)] for s in seeds])
            report(f"{dict(zip(cols, g))} ({x} - {y}) in B", [cb[(g, s)] for s in seeds])
        return
    a, b = table(A, cols, o.metric), table(B, cols, o.metric)
    for g in sorted({k for k, _ in b}):
        seeds = sorted(s for k, s in b if k == g and (k, s) in a)
        report(f"{dict(zip(cols, g))}: B - A in {o.metric}", [b[(g, s)] - a[(g, s)] for s in seeds])


if __name__ == "__main__":
    main()
