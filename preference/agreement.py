#!/usr/bin/env python3
"""A person's ranking of the preference kit against each view metric
(docs/preference.md). Standard library only.

    python3 preference/agreement.py preference/kit/key.csv RANKINGS.csv [RANKINGS2.csv ...]

RANKINGS.csv has a header `folder,view,rank` and one row per picture the
person ranked: the volume's folder (as in key.csv), the picture's letter
(view_A.png is A) and its rank, 1 the best. Ties are allowed (equal ranks).
Every file is one person; a volume a person left out is skipped for them.

For each metric it prints, over every (person, volume):
  - pairs: the fraction of the picture pairs the person ordered that the
    metric orders the same way (ties on either side count half), which is
    the figure the published studies report (66 %, 68 %);
  - tau: Kendall's tau-a between the two orders, the mean;
  - top-1: how often the person's best picture is the metric's best of the
    kit's views;
  - n: how many (person, volume) rankings went in.
"""
import csv
import sys


def read_key(path):
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    if not rows:
        raise SystemExit(f"{path}: no views")
    metrics = [c for c in rows[0] if ":" in c]  # "dds:max", "vmi:min"
    key = {}
    for r in rows:
        key.setdefault(r["folder"], {})[r["view"]] = {m: float(r[m]) for m in metrics}
    return metrics, key


def read_ranking(path, key):
    with open(path, newline="") as f:
        reader = csv.DictReader(f)
        need = {"folder", "view", "rank"}
        if reader.fieldnames is None or not need <= set(reader.fieldnames):
            raise SystemExit(f"{path}: header must name folder, view, rank (got {reader.fieldnames})")
        out = {}
        for n, r in enumerate(reader, start=2):
            folder, view = r["folder"].strip(), r["view"].strip().upper()
            if folder not in key or view not in key[folder]:
                raise SystemExit(f"{path}:{n}: no picture {folder}/view_{view}.png in the kit's key")
            try:
                rank = float(r["rank"])
            except ValueError:
                raise SystemExit(f"{path}:{n}: rank {r['rank']!r} is not a number")
            if view in out.get(folder, {}):
                raise SystemExit(f"{path}:{n}: {folder}/{view} ranked twice")
            out.setdefault(folder, {})[view] = rank
    return out


def sign(x):
    return (x > 0) - (x < 0)


def compare(person, scores, metric):
    """(pair agreement, tau, top-1 hit) of one volume: the person's ranks
    (lower better) against the metric's scores (higher better unless :min)."""
    better = -1.0 if metric.endswith(":min") else 1.0
    views = sorted(person)
    agree = concordant = pairs = 0
    for i, a in enumerate(views):
        for b in views[i + 1:]:
            p = sign(person[b] - person[a])                       # +1: the person prefers a
            m = sign(better * (scores[a][metric] - scores[b][metric]))  # +1: the metric prefers a
            concordant += p * m
            agree += 1.0 if p == m else 0.5 if (p == 0 or m == 0) else 0.0
            pairs += 1
    top_person = min(views, key=lambda v: person[v])
    top_metric = max(scores, key=lambda v: better * scores[v][metric])
    return agree / pairs, concordant / pairs, top_person == top_metric


def main(argv):
    if len(argv) < 3:
        raise SystemExit(__doc__)
    metrics, key = read_key(argv[1])
    totals = {m: [0.0, 0.0, 0, 0] for m in metrics}
    for path in argv[2:]:
        ranking = read_ranking(path, key)
        for folder, person in ranking.items():
            if len(person) < 2:
                continue
            for m in metrics:
                a, t, hit = compare(person, key[folder], m)
                s = totals[m]
                s[0] += a
                s[1] += t
                s[2] += hit
                s[3] += 1
    print("| metric | pairs agreeing | tau | top-1 | n |\n|---|---|---|---|---|")
    for m in metrics:
        a, t, hits, n = totals[m]
        if n == 0:
            print(f"| {m} | - | - | - | 0 |")
        else:
            print(f"| {m} | {100 * a / n:.1f} % | {t / n:.2f} | {hits}/{n} | {n} |")


if __name__ == "__main__":
    main(sys.argv)
