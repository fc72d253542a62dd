#!/usr/bin/python3
"""Turns the trade study of mass_spring_trade (TRADE.csv with TRADE.problems.csv and
TRADE.orders.csv beside it) into diagrams, one PNG per problem (left: error against CPU seconds
per simulated second, the work-precision diagram; right: error against dt with the observed
orders), and a markdown summary whose recommendation is computed from the measurements, over
the problems that are not labelled chaotic.

    plot_trade.py TRADE.csv OUT_DIR SUMMARY.md [--command "how it was made"] [--commit HASH]
"""
import csv
import math
import os
import sys
from collections import OrderedDict, defaultdict

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

TARGETS = (1e-2, 1e-3, 1e-4)
STYLE = {
    "central_difference": ("#1f77b4", "o"),
    "symplectic_euler": ("#ff7f0e", "s"),
    "velocity_verlet": ("#2ca02c", "^"),
    "rk4": ("#d62728", "D"),
    "implicit_euler": ("#9467bd", "v"),
    "projective_dynamics": ("#8c564b", "P"),
    "vbd": ("#e377c2", "X"),
    "bdf2": ("#7f7f7f", "P"),
}


def stem(path):
    return path[:-4] if path.endswith(".csv") else path


def read_runs(path):
    rows = []
    with open(path) as f:
        for r in csv.DictReader(f):
            for k in ("time_step", "dt_over_dt_cr", "end_time", "error", "cpu_per_sim_second"):
                r[k] = float(r[k])
            r["cpu"] = r["cpu_per_sim_second"]
            r["steps"] = int(r["steps"])
            r["stable"] = r["stable"] == "1"
            rows.append(r)
    return rows


def read_table(path):
    with open(path) as f:
        return list(csv.DictReader(f))


def fmt(x):
    if x is None or (isinstance(x, float) and (math.isinf(x) or math.isnan(x))):
        return "-"
    return "%.3g" % x


def cheapest(rows, target):
    """The stable run with error <= target and the least CPU per simulated second."""
    ok = [r for r in rows if r["stable"] and r["error"] <= target]
    return min(ok, key=lambda r: r["cpu"]) if ok else None


def plot(problem, rows, info, orders, out_png):
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(11, 4.6), dpi=100)
    by_method = OrderedDict()
    for r in rows:
        by_method.setdefault(r["integrator"], []).append(r)
    for method, rs in by_method.items():
        color, marker = STYLE.get(method, ("k", "o"))
        good = [r for r in rs if r["stable"] and 0 < r["error"] < float("inf")]
        o = orders.get(method)
        label = method
        if o and o["observed"] not in ("nan", "-nan") and info["smooth"] == "1":
            label += " (order %.2f)" % float(o["observed"])
        if good:
            g = sorted(good, key=lambda r: r["cpu"])
            ax.plot([r["cpu"] for r in g], [r["error"] for r in g], marker=marker, color=color,
                    label=method, linewidth=1.5, markersize=5)
            g = sorted(good, key=lambda r: r["time_step"])
            bx.plot([r["time_step"] for r in g], [r["error"] for r in g], marker=marker,
                    color=color, label=label, linewidth=1.5, markersize=5)
    ref = float(info["reference_error"])
    if ref > 0:
        for a in (ax, bx):
            a.axhline(ref, color="k", linestyle=":", linewidth=1)
        bx.text(0.99, ref, " reference error", transform=bx.get_yaxis_transform(), ha="right",
                va="bottom", fontsize=7)
    for a in (ax, bx):
        a.set_xscale("log")
        a.set_yscale("log")
        a.grid(True, which="both", alpha=0.3)
    ax.set_xlabel("CPU seconds per simulated second (one core)")
    ax.set_ylabel("error")
    bx.set_xlabel("time step dt = T / n [s]")
    title = problem + ("  (CHAOTIC: not in the recommendation)" if info["chaotic"] == "1" else "")
    fig.suptitle(title, fontsize=11)
    fig.text(0.01, 0.005, info["description"], fontsize=7, va="bottom")
    bx.legend(fontsize=7, loc="best")
    fig.tight_layout(rect=(0, 0.04, 1, 0.96))
    fig.savefig(out_png)
    plt.close(fig)


def main(argv):
    if len(argv) < 4:
        print(__doc__)
        return 2
    path, out_dir, summary = argv[1], argv[2], argv[3]
    command = argv[argv.index("--command") + 1] if "--command" in argv else ""
    commit = argv[argv.index("--commit") + 1] if "--commit" in argv else ""
    rows = read_runs(path)
    infos = OrderedDict((p["problem"], p) for p in read_table(stem(path) + ".problems.csv"))
    orders = defaultdict(dict)
    for o in read_table(stem(path) + ".orders.csv"):
        orders[o["problem"]][o["integrator"]] = o
    os.makedirs(out_dir, exist_ok=True)
    problems = OrderedDict((name, []) for name in infos)
    for r in rows:
        problems.setdefault(r["problem"], []).append(r)

    lines = ["# Trade study: speed against accuracy", ""]
    if command:
        made = "Produced by `%s`" % command
        if commit:
            made += " at commit %s" % commit
        lines += [made + "; the raw runs are in `%s` (with `%s` and `%s`)." % (
            os.path.basename(path), os.path.basename(stem(path)) + ".problems.csv",
            os.path.basename(stem(path)) + ".orders.csv"), ""]
    lines += [
        "Every run of a problem ends at exactly its time T: dt = T / n, and the steps of one "
        "method halve exactly. Explicit methods start at 0.9 of their own critical step, the "
        "implicit ones at 16 times the central-difference critical step. Every reference states "
        "its own error (a closed form, two RK4 runs at h and h/2 with the Richardson estimate "
        "|x_h - x_h/2| 16/15, or for the drape two long implicit-Euler runs to the static "
        "equilibrium); a problem whose reference error is not 100 times below the smallest error "
        "quoted for it is refused by the tool. On the problems with a smooth solution each "
        "method's observed order (least-squares slope over its three smallest steps) must lie "
        "within 0.3 of its nominal order; the quick form of this check runs in the tests "
        "(test/core/test_trade_study.cpp). Error is problem-specific and dimensionless; cost is "
        "CPU seconds of stepping per simulated second on one core.", ""]

    refused = [n for n, p in infos.items() if p["refused"] == "1"]
    if refused:
        lines += ["**Refused (reference not accurate enough): %s.**" % ", ".join(refused), ""]

    wins = defaultdict(lambda: defaultdict(int))
    counted = 0
    stiffness_picks = []
    for problem, rs in problems.items():
        info = infos[problem]
        if info["refused"] == "1":
            continue
        png = os.path.join(out_dir, problem + ".png")
        plot(problem, rs, info, orders[problem], png)
        lines += ["## %s%s" % (problem, " (chaotic)" if info["chaotic"] == "1" else ""), ""]
        lines += [info["description"] + ".", ""]
        lines += ["Reference: %s; its error %s, the smallest error quoted %s (%s times above)." % (
            info["reference"], fmt(float(info["reference_error"])),
            fmt(float(info["smallest_error"])),
            fmt(float(info["smallest_error"]) / float(info["reference_error"]))
            if float(info["reference_error"]) > 0 else "inf"), ""]
        lines += ["![%s](%s)" % (problem, os.path.relpath(png, os.path.dirname(summary) or ".")),
                  ""]
        if info["smooth"] == "1":
            lines += ["| integrator | nominal order | observed (three smallest steps) | check |",
                      "|---|---|---|---|"]
            for m, o in orders[problem].items():
                nominal = float(o["nominal"])
                lines.append("| %s | %s | %s | %s |" % (
                    m, fmt(nominal) if nominal > 0 else "none claimed", o["observed"],
                    ("ok" if o["ok"] == "1" else "**fails**") if o["checked"] == "1" else "-"))
            lines.append("")
        else:
            lines += ["Not order-checked: the error left at T is the settling of the drape, the "
                      "same for every method that converges to the equilibrium.", ""]
        lines += ["| integrator | dt [s] | dt / dt_cr(CD) | steps | error | CPU s per sim s |",
                  "|---|---|---|---|---|---|"]
        for r in rs:
            lines.append("| %s | %s | %s | %d | %s | %s |" % (
                r["integrator"], fmt(r["time_step"]), fmt(r["dt_over_dt_cr"]), r["steps"],
                fmt(r["error"]) if r["stable"] else "**unstable**", fmt(r["cpu"])))
        lines.append("")
        picks = []
        for t in TARGETS:
            best = cheapest(rs, t)
            if best and info["chaotic"] != "1":
                wins[t][best["integrator"]] += 1
            if best:
                picks.append("error <= %g: **%s** at dt = %s s (%s CPU s per sim s)" %
                             (t, best["integrator"], fmt(best["time_step"]), fmt(best["cpu"])))
            else:
                picks.append("error <= %g: no run reached it" % t)
        if info["chaotic"] != "1":
            counted += 1
        if problem.startswith("drag_"):
            best = cheapest(rs, 1e-3)
            stiffness_picks.append((problem, best))
        lines += ["Cheapest run per accuracy: " + "; ".join(picks) + ".", ""]

    lines += ["## Recommendation", "",
              "Counted over the %d problems above that are not chaotic, the integrator that "
              "reached each accuracy at the least cost:" % counted, ""]
    for t in TARGETS:
        if wins[t]:
            ranked = sorted(wins[t].items(), key=lambda kv: -kv[1])
            lines.append("- error <= %g: %s" % (t, ", ".join(
                "%s (%d of %d problems)" % (m, n, counted) for m, n in ranked)))
    if stiffness_picks:
        lines += ["", "With stiffness (the dragged corner, error <= 1e-3):", ""]
        for name, best in stiffness_picks:
            lines.append("- %s: %s" % (name, "%s at dt = %s s, %s CPU s per sim s" % (
                best["integrator"], fmt(best["time_step"]), fmt(best["cpu"])) if best
                else "no run reached it"))
    with open(summary, "w") as f:
        f.write("\n".join(lines) + "\n")
    print("wrote %s and %d diagrams in %s" % (summary, len(problems) - len(refused), out_dir))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
