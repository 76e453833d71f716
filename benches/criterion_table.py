#!/usr/bin/env python3
"""Prints the criterion results under target/criterion as a table (median ns per call), and,
with Pinocchio's figures of the same run, the README's table of rmc against Pinocchio.

    cargo bench -p rmc-benches --bench dynamics && python3 benches/criterion_table.py [GROUP...]
    python3 benches/criterion_table.py --pinocchio out/pinocchio/pinocchio.json [--readme README.md]

``--pinocchio FILE``: ``benches/pinocchio/run.sh``'s ``pinocchio.json``; prints the dynamics
table with Pinocchio's time in brackets and the ratio rmc / Pinocchio per algorithm, and checks
the target (every ratio ≤ 0.8). ``--readme FILE``: also writes that table into FILE between the
lines ``<!-- rmc-vs-pinocchio:start -->`` and ``<!-- rmc-vs-pinocchio:end -->``.
``--since EPOCH``: refuse criterion results older than that (the same run, not an old one).
``--started``, ``--load-start``, ``--command``: the run's start (UTC), load average and command,
for the note under the table. ``benches/dynamics_vs_pinocchio.sh`` runs both benchmarks back
to back and then this with all of them.
"""
import argparse
import json
import os
import platform
import subprocess
import sys
import textwrap

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.join(HERE, "..", "target", "criterion")
START, END = "<!-- rmc-vs-pinocchio:start -->", "<!-- rmc-vs-pinocchio:end -->"
TARGET = 0.8
MODELS = [("slotine-li-2link", "2-link"), ("ur5", "UR5"), ("panda", "Panda")]
# README columns: (title, rmc's criterion bench, Pinocchio's key or None).
COLUMNS = [
    ("RNEA", "rnea", "rnea"),
    ("mod. RNEA", "modified_rnea", None),
    ("CRBA", "crba", "crba"),
    ("Coriolis", "coriolis_matrix", "coriolis_matrix"),
    ("gravity", "gravity", "gravity"),
    ("ABA", "forward_aba", "forward_aba"),
    ("CRBA + Cholesky", "forward_cholesky", None),
]


def criterion(groups, since=None):
    rows, cols = {}, []
    if not os.path.isdir(ROOT):
        sys.exit(f"criterion_table.py: {ROOT} not found: run `cargo bench -p rmc-benches --bench dynamics` first")
    for group in sorted(os.listdir(ROOT)):
        if group == "report" or (groups and group not in groups):
            continue
        for bench in sorted(os.listdir(os.path.join(ROOT, group))):
            path = os.path.join(ROOT, group, bench)
            if not os.path.isdir(path):
                continue
            for param in os.listdir(path):
                est = os.path.join(path, param, "new", "estimates.json")
                if not os.path.exists(est):
                    continue
                if since is not None and os.path.getmtime(est) < since:
                    sys.exit(f"criterion_table.py: {est} is older than this run (--since): not the same run")
                with open(est) as f:
                    rows.setdefault(group, {})[bench] = json.load(f)["median"]["point_estimate"]
                if bench not in cols:
                    cols.append(bench)
    return rows, cols


def cpu_model():
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "?"


def rustc():
    try:
        return subprocess.run(["rustc", "--version"], capture_output=True, text=True, check=True).stdout.split(" (")[0]
    except (OSError, subprocess.CalledProcessError):
        return "rustc ?"


def loaded(load_start, load_end):
    """Whether the 1-minute load average exceeded the vCPU count at the start or the end."""
    try:
        ones = [float(load_end[0])] + ([float(load_start.split()[0])] if load_start else [])
    except (ValueError, IndexError):
        return False
    return max(ones) > (os.cpu_count() or 1)


def missed(ratios):
    return [f"{m} {b} ×{q:.2f}" for m, r in ratios.items() for b, q in r.items() if q > TARGET]


def comparison(rows, pin):
    """The README table (markdown lines), the worst ratio, and the ratios as a dict."""
    out = [
        "| model | " + " | ".join(c[0] for c in COLUMNS) + " |",
        "|---" * (len(COLUMNS) + 1) + "|",
    ]
    worst, ratios = 0.0, {}
    for key, title in MODELS:
        r, p = rows.get(key, {}), pin["models"].get(key, {})
        cells = []
        for _, bench, pkey in COLUMNS:
            if bench not in r:
                cells.append("–")
                continue
            cell = f"{r[bench]:.0f}"
            if pkey and pkey in p:
                q = r[bench] / p[pkey]
                worst = max(worst, q)
                ratios.setdefault(key, {})[bench] = q
                cell += f" ({p[pkey]:.0f}, ×{q:.2f})"
            cells.append(cell)
        out.append(f"| {title} | " + " | ".join(cells) + " |")
    return out, worst, ratios


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("groups", nargs="*", help="criterion groups to print (default: all)")
    ap.add_argument("--pinocchio", help="pinocchio.json of benches/pinocchio/run.sh (the same run)")
    ap.add_argument("--readme", help="write the rmc-vs-Pinocchio table into this file between its markers")
    ap.add_argument("--since", type=float, help="epoch seconds: criterion results must be newer")
    ap.add_argument("--started", help="the run's start, for the note")
    ap.add_argument("--load-start", help="the load average when the run started, for the note")
    ap.add_argument("--command", help="the command of the run, for the note")
    a = ap.parse_args()
    rows, cols = criterion(a.groups, a.since)
    print("| model | " + " | ".join(cols) + " |")
    print("|---" * (len(cols) + 1) + "|")
    for group, vals in rows.items():
        print(f"| {group} | " + " | ".join(f"{vals[c]:.0f}" if c in vals else "" for c in cols) + " |")
    print("\nmedian ns per call")
    if not a.pinocchio:
        if a.readme:
            sys.exit("criterion_table.py: --readme needs --pinocchio")
        return
    with open(a.pinocchio) as f:
        pin = json.load(f)
    table, worst, ratios = comparison(rows, pin)
    met = worst <= TARGET
    load_end = open("/proc/loadavg").read().split()[:3] if os.path.exists("/proc/loadavg") else ["?"]
    note = (
        f"Median ns per call, rmc (criterion) and, in brackets, Pinocchio {pin.get('pinocchio', '?')} with the "
        f"ratio rmc / Pinocchio; worst ratio ×{worst:.2f}, target ≤ ×{TARGET} {'met' if met else 'MISSED'}"
        + ("" if met else f" ({', '.join(missed(ratios))})")
        + ". One run"
        + (f" started {a.started}" if a.started else "")
        + f" on {cpu_model()}, {os.cpu_count()} vCPUs, load average {a.load_start or '?'} at the start and "
        f"{' '.join(load_end)} at the end"
        + (
            " — more runnable work than vCPUs: other jobs shared the CPUs, and the figures vary far more "
            "than the 10–20 % of an idle guest (both sides are timed the same way, so equally exposed, "
            "but not at the same moment). "
            if loaded(a.load_start, load_end)
            else " (expect 10–20 % from run to run on this guest). "
        )
        + f"rmc: {rustc()}, cargo's bench profile (opt-level 3, thin LTO, 4 codegen units; no target-cpu, "
        f"CRBA picks its AVX2 + FMA kernel at run time). Pinocchio: header-only, {pin.get('compiler', '?')} "
        f"`{pin.get('flags', '?')}`, the wheel's headers (benches/pinocchio/). Both at the same state "
        f"(`rmc_benches::bench_state`) on the same arms (checked equal in M, C, g, RNEA and ABA to 1e-9 first); "
        f"Pinocchio's CRBA fills M's upper triangle, rmc's both."
        + (f" Command: `{a.command}`." if a.command else "")
    )
    print("\nrmc against Pinocchio, same run\n")
    print("\n".join(table))
    print("\n" + note)
    if a.readme:
        with open(a.readme) as f:
            text = f.read()
        if START not in text or END not in text:
            sys.exit(f"criterion_table.py: {a.readme} has no {START} … {END} markers")
        head, rest = text.split(START, 1)
        _, tail = rest.split(END, 1)
        with open(a.readme, "w") as f:
            f.write(head + START + "\n" + "\n".join(table) + "\n\n" + textwrap.fill(note, 96, break_on_hyphens=False) + "\n" + END + tail)
        print(f"\nwrote the table into {a.readme}")
    with open(os.path.join(os.path.dirname(os.path.abspath(a.pinocchio)), "rmc-vs-pinocchio.json"), "w") as f:
        json.dump({"ratios": ratios, "worst": worst, "target": TARGET, "met": met}, f, indent=1)
    if not met:
        sys.exit(1)


if __name__ == "__main__":
    main()
