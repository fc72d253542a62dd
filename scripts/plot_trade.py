#!/usr/bin/python3
"""Turns the trade-study CSV of mass_spring_trade into work-precision diagrams (one PNG per
problem: error against CPU seconds per simulated second, log-log, one curve per integrator)
and a markdown summary whose recommendation is computed from the measurements.

    plot_trade.py TRADE.csv OUT_DIR SUMMARY.md [--command "how the CSV was made"]
"""
import csv
import math
import os
import sys
from collections import OrderedDict, defaultdict

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

TARGETS = (1e-1, 1e-2, 1e-3)
STYLE = {
    "central_difference": ("#1f77b4", "o"),
    "symplectic_euler": ("#ff7f0e", "s"),
    "velocity_verlet": ("#2ca02c", "^"),
    "rk4": ("#d62728", "D"),
    "implicit_euler": ("#9467bd", "v"),
    "projective_dynamics": ("#8c564b", "P"),
}


def read(path):
    rows = []
    with open(path) as f:
        for r in csv.DictReader(f):
            r["time_step"] = float(r["time_step"])
            r["dt_over_dt_cr"] = float(r["dt_over_dt_cr"])
            r["error"] = float(r["error"])
            r["cpu"] = float(r["cpu_per_sim_second"])
            r["stable"] = r["stable"] == "1"
            rows.append(r)
    return rows


def cheapest(rows, target):
    """The stable run with error <= target and the least CPU per simulated second."""
    ok = [r for r in rows if r["stable"] and r["error"] <= target]
    return min(ok, key=lambda r: r["cpu"]) if ok else None


def plot(problem, rows, description, out_png):
    fig, ax = plt.subplots(figsize=(7, 4.6), dpi=110)
    by_method = OrderedDict()
    for r in rows:
        by_method.setdefault(r["integrator"], []).append(r)
    for method, rs in by_method.items():
        color, marker = STYLE.get(method, ("k", "o"))
        good = sorted([r for r in rs if r["stable"] and r["error"] > 0], key=lambda r: r["cpu"])
        if good:
            ax.plot([r["cpu"] for r in good], [r["error"] for r in good], marker=marker,
                    color=color, label=method, linewidth=1.5, markersize=5)
        bad = [r for r in rs if not r["stable"]]
        if bad:
            ax.plot([r["cpu"] for r in bad], [1.0] * len(bad), "x", color=color, markersize=8)
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("CPU seconds per simulated second (one core)")
    ax.set_ylabel("error")
    ax.set_title(problem, fontsize=11)
    ax.text(0.01, 0.01, description, transform=ax.transAxes, fontsize=7, va="bottom", wrap=True)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8, loc="best")
    fig.tight_layout()
    fig.savefig(out_png)
    plt.close(fig)


def fmt(x):
    if x is None or (isinstance(x, float) and (math.isinf(x) or math.isnan(x))):
        return "-"
    return "%.3g" % x


def main(argv):
    if len(argv) < 4:
        print(__doc__)
        return 2
    path, out_dir, summary = argv[1], argv[2], argv[3]
    command = ""
    if "--command" in argv:
        command = argv[argv.index("--command") + 1]
    descriptions = {}
    rows = read(path)
    desc_path = path + ".descriptions"
    if os.path.exists(desc_path):
        with open(desc_path) as f:
            for line in f:
                name, _, text = line.rstrip("\n").partition("\t")
                descriptions[name] = text
    os.makedirs(out_dir, exist_ok=True)
    problems = OrderedDict()
    for r in rows:
        problems.setdefault(r["problem"], []).append(r)

    lines = ["# Trade study: speed against accuracy", ""]
    if command:
        lines += ["Produced by `%s`; the raw runs are in `%s`." % (command, os.path.basename(path)), ""]
    lines += ["Each problem runs under every integrator at several time steps. Explicit methods "
              "step at fractions of their own critical step; the implicit ones at multiples of "
              "the central-difference critical step. Error is problem-specific and "
              "dimensionless; cost is CPU seconds per simulated second on one core.", ""]
    wins = defaultdict(lambda: defaultdict(int))
    for problem, rs in problems.items():
        png = os.path.join(out_dir, problem + ".png")
        plot(problem, rs, descriptions.get(problem, ""), png)
        lines += ["## %s" % problem, ""]
        if problem in descriptions:
            lines += [descriptions[problem], ""]
        lines += ["![%s](%s)" % (problem, os.path.relpath(png, os.path.dirname(summary) or ".")), ""]
        lines += ["| integrator | dt / dt_cr(CD) | error | CPU s per sim s | stable |",
                  "|---|---|---|---|---|"]
        for r in rs:
            lines.append("| %s | %s | %s | %s | %s |" % (r["integrator"], fmt(r["dt_over_dt_cr"]),
                                                     fmt(r["error"]), fmt(r["cpu"]),
                                                     "yes" if r["stable"] else "**no**"))
        lines.append("")
        picks = []
        for t in TARGETS:
            best = cheapest(rs, t)
            if best:
                wins[t][best["integrator"]] += 1
                picks.append("error <= %g: **%s** at dt = %s s (%s CPU s per sim s)" %
                             (t, best["integrator"], fmt(best["time_step"]), fmt(best["cpu"])))
            else:
                picks.append("error <= %g: no run reached it" % t)
        lines += ["Cheapest run per accuracy: " + "; ".join(picks) + ".", ""]

    lines += ["## Recommendation", "",
              "Counted over the problems above, the integrator that reached each accuracy at the "
              "least cost:", ""]
    for t in TARGETS:
        if wins[t]:
            ranked = sorted(wins[t].items(), key=lambda kv: -kv[1])
            lines.append("- error <= %g: %s" % (t, ", ".join("%s (%d of %d problems)" % (m, n, len(problems))
                                                           for m, n in ranked)))
    # What the measurements say about the implicit methods, stated only as far as they say it.
    implicit = ("implicit_euler", "projective_dynamics")
    implicit_wins = sum(n for t in TARGETS for m, n in wins[t].items() if m in implicit)
    largest = max((r["dt_over_dt_cr"] for r in rows if r["integrator"] in implicit and r["stable"]),
                  default=None)
    energy = [r for r in problems.get("cloth_energy", []) if r["integrator"] in implicit]
    lines.append("")
    if largest is not None:
        lines.append("- The implicit methods ran stable up to %s times the central-difference "
                     "critical step." % fmt(largest))
    if energy:
        lines.append("- Their smallest energy error on the undamped cloth was %s: they are "
                     "numerically dissipative." % fmt(min(r["error"] for r in energy)))
    lines.append("- They were the cheapest way to an accuracy target %d times in this run; the "
                 "explicit methods at their own automatic step were the cheapest %d times." %
                 (implicit_wins, sum(n for t in TARGETS for m, n in wins[t].items()) - implicit_wins))
    with open(summary, "w") as f:
        f.write("\n".join(lines) + "\n")
    print("wrote %s and %d diagrams in %s" % (summary, len(problems), out_dir))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
