#!/usr/bin/python3
"""Writes docs/benchmarks.md, docs/bench_ns_per_spring.png and docs/bench_rounds.png (with the
memory plot) from one run of the benchmarks.

   bench/report.py --results DIR --docs DIR --commands FILE

DIR holds what scripts/bench.sh wrote: step.json (Google Benchmark JSON of mss_bench_step),
step.txt (its console output, with the checks and the ratios), rounds.csv (its interleaved
rounds, --rounds_out), alloc.txt, memory.txt, machine.txt. The ratios are recomputed here from
step.json, i.e. from the same run.
"""
import argparse
import json
import math
import os
import re


# Benchmarks that failed (SkipWithError), by name: their message instead of a figure.
FAILED = {}


def load_runs(path):
    with open(path) as f:
        data = json.load(f)
    runs = {}
    for b in data["benchmarks"]:
        name = b["name"].replace("/real_time", "")
        if b.get("error_occurred"):
            FAILED[name] = b.get("error_message", "failed")
            continue
        if b.get("run_type", "iteration") != "iteration":
            continue
        runs[name] = b
    return data.get("context", {}), runs


def ns(runs, name):
    b = runs.get(name)
    return b["ns_per_spring_step"] if b else math.nan


def med(v):
    v = sorted(v)
    return v[len(v) // 2] if len(v) % 2 else 0.5 * (v[len(v) // 2 - 1] + v[len(v) // 2])


def spread3(v):
    return f"{fmt(med(v))} ({fmt(min(v))}-{fmt(max(v))})" if v else "-"


def dispatch_rows(results):
    """(scene, dispatched, native, baseline) ns per spring-step of every round of scripts/bench.sh's
    dispatch comparison (dispatch_<side>_<round>.json), or [] without them."""
    sides = {"dispatched": {}, "native": {}, "baseline": {}}
    for f in sorted(os.listdir(results)):
        m = re.match(r"dispatch_(dispatched|native|baseline)_\d+\.json$", f)
        if not m:
            continue
        for name, b in load_runs(os.path.join(results, f))[1].items():
            sides[m.group(1)].setdefault(name.split("/", 1)[1], []).append(b["ns_per_spring_step"])
    names = sorted(sides["dispatched"], key=lambda n: (n[:5], int(re.sub(r"\D", "", n) or 0)))
    return [(n, sides["dispatched"][n], sides["native"].get(n, []), sides["baseline"].get(n, []))
            for n in names]


def fmt(x, digits=2):
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return "-"
    if abs(x) >= 1000:
        return f"{x:,.0f}"
    return f"{x:.{digits}f}"


def section(text, start, end=None):
    """Lines of the console output between a line starting with `start` and one with `end`."""
    out, inside = [], False
    for line in text.splitlines():
        if line.startswith(start):
            inside = True
            continue
        if inside and end and line.startswith(end):
            break
        if inside:
            out.append(line)
    return out


def memory_curve(path):
    """Runs of mss_bench_memory, one per size: rows, springs, nodes, start and final peak MB."""
    if not os.path.exists(path):
        return []
    out, cur = [], None
    for line in open(path):
        m = re.match(r"start\s+peak RSS \(VmHWM\)\s+([\d.]+) MB", line)
        if m:
            cur = {"start": float(m.group(1))}
        m = re.match(r"cloth (\d+)x\d+: (\d+) nodes, (\d+) springs", line)
        if m and cur is not None:
            cur.update(rows=int(m.group(1)), nodes=int(m.group(2)), springs=int(m.group(3)))
        m = re.match(r"after steps\s+peak RSS \(VmHWM\)\s+([\d.]+) MB", line)
        if m and cur is not None and "springs" in cur:
            cur["peak"] = float(m.group(1))
            out.append(cur)
            cur = None
    return out


def plot_memory(curve, path, title):
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(7.5, 4.2))
    xs = [c["springs"] for c in curve]
    ax.plot(xs, [c["peak"] for c in curve], "o-", label="peak RSS (VmHWM)")
    # The straight line through the largest run and the process's starting size.
    big = curve[-1]
    slope = (big["peak"] - big["start"]) / big["springs"]
    ax.plot(xs, [big["start"] + slope * x for x in xs], "k:",
            label=f"linear: {big['start']:.1f} MB + {slope * 1048576:.0f} B per spring")
    ax.axhline(200.0, color="r", alpha=0.4, label="200 MB target at 10^6 springs")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("springs")
    ax.set_ylabel("MB")
    ax.set_title(title)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def load_rounds(path):
    """mss_bench_step --rounds_out: {cloth: [row, ...]}, each row a dict of floats."""
    if not os.path.exists(path):
        return {}
    import csv
    out = {}
    with open(path) as f:
        for r in csv.DictReader(f):
            out.setdefault(int(r["cloth"]), []).append({k: float(v) for k, v in r.items()})
    return out


def plot_rounds(rounds, sizes, path, title):
    """Step time of every interleaved round: one thread unpinned and on each vCPU, two threads,
    and what two threads would take at the speeds of the two vCPUs busy at once."""
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(1, len(sizes), figsize=(5.0 * len(sizes), 4.2), squeeze=False)
    for ax, n in zip(axes[0], sizes):
        rs = rounds[n]
        x = [r["round"] for r in rs]
        ax.plot(x, [r["one_thread_us"] for r in rs], ".-", color="0.6", label="1 thread, unpinned")
        ax.plot(x, [r["cpu0_us"] for r in rs], "v-", ms=3, label="1 thread on vCPU 0")
        ax.plot(x, [r["cpu1_us"] for r in rs], "^-", ms=3, label="1 thread on vCPU 1")
        ax.plot(x, [1.0 / (1.0 / r["pair_cpu0_us"] + 1.0 / r["pair_cpu1_us"]) for r in rs], "k:",
                label="2 threads at the vCPUs' speeds, both busy (no barrier)")
        ax.plot(x, [r["two_threads_us"] for r in rs], "D-", ms=3, label="2 threads (ours)")
        if "probe_two_threads_us" in rs[0]:
            ax.plot(x, [r["probe_two_threads_us"] for r in rs], "s--", ms=3, color="0.35",
                    label="2 threads (limit probe f32, its own split)")
        ax.set_xlabel("round (each point: a block of about 10 ms of steps, at least 8)")
        ax.set_ylabel("us per step")
        ax.set_ylim(bottom=0)
        ax.set_title(f"cloth {n}^2")
        ax.grid(True, alpha=0.3)
    axes[0][0].legend(fontsize=7)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--results", required=True)
    ap.add_argument("--docs", required=True)
    ap.add_argument("--commands", required=True)
    a = ap.parse_args()

    context, runs = load_runs(os.path.join(a.results, "step.json"))
    read = lambda n: open(os.path.join(a.results, n)).read()
    step_txt, alloc_txt, memory_txt = read("step.txt"), read("alloc.txt"), read("memory.txt")
    machine = dict(l.split("=", 1) for l in read("machine.txt").splitlines() if "=" in l)
    commands = open(a.commands).read().strip()

    sizes = [32, 64, 128, 256, 512]
    rows = []
    for n in sizes:
        c = f"/cloth{n}"
        ours, f32, f64 = ns(runs, "ours_cd" + c), ns(runs, "probe_f32" + c), ns(runs, "probe_f64" + c)
        f32w, f32t2 = ns(runs, "probe_f32_1t_wall" + c), ns(runs, "probe_f32_2t" + c)
        f64w, f64t2 = ns(runs, "probe_f64_1t_wall" + c), ns(runs, "probe_f64_2t" + c)
        bex = ns(runs, "bullet_deformable_explicit" + c)
        b = runs.get("ours_cd" + c, {})
        rows.append((n, int(b.get("springs", 0)), ours, b.get("steps_per_s", math.nan), f32, f64,
                     ours / f32, ours / f64, f32w / f32t2, f64w / f64t2, bex / ours,
                     ns(runs, "ours_cd_general" + c), ns(runs, "ours_cd_1t_wall" + c),
                     ns(runs, "ours_cd_2t" + c),
                     2.0 * ns(runs, "ours_cd_1t_wall" + c) / ns(runs, "ours_cd_beside" + c),
                     2.0 * f32w / ns(runs, "probe_f32_beside" + c)))

    # The interleaved two-thread gain (bench_step.cpp, interleaved_gain): median, p10, p90.
    interleaved = {}
    for l in step_txt.splitlines():
        m = re.match(r"cloth (\d+)\^2: ours 2-thread gain, interleaved: median ([\d.]+) "
                     r"\(p10 ([\d.]+), p90 ([\d.]+)", l)
        if m:
            interleaved[int(m.group(1))] = tuple(float(m.group(k)) for k in (2, 3, 4))

    # The same rounds against the faster vCPU (pinned), the bound the two vCPUs allow and the
    # share of it kept: median (p10, p90) each.
    against_faster = {}
    num = r"([\d.]+) \(p10 ([\d.]+), p90 ([\d.]+)\)"
    for l in step_txt.splitlines():
        m = re.match(r"cloth (\d+)\^2: ours 2-thread gain over the faster vCPU, interleaved: median "
                     + num + r"; the vCPUs alone allow " + num + r", both busy " + num + r"; kept "
                     + num, l)
        if m:
            v = [float(m.group(k)) for k in range(2, 14)]
            against_faster[int(m.group(1))] = [tuple(v[i:i + 3]) for i in (0, 3, 6, 9)]
    rounds = load_rounds(os.path.join(a.results, "rounds.csv"))

    by_cpu = re.search(r"one-thread step of the 128\^2 cloth by vCPU: cpu 0 ([\d.]+) us, "
                       r"cpu 1 ([\d.]+) us", step_txt)
    vcpus = (f"; one thread's step of the 128^2 cloth took {by_cpu.group(1)} us on vCPU 0 and "
             f"{by_cpu.group(2)} us on vCPU 1 (a split waits for its slower thread; RowBalance "
             "gives that one fewer rows)" if by_cpu else "")
    trip = [l for l in step_txt.splitlines() if l.startswith("core-to-core round trip:")]
    round_trip = ("a cache line's round trip between the two cores took "
                  + trip[0].split(":", 1)[1].split("(")[0].strip() + " in this run"
                  if trip else "the core-to-core round trip was not measured in this run")

    md = []
    md.append("# Benchmarks\n")
    md.append("Written by `scripts/bench.sh` (do not edit by hand). One run of `mss_bench_step`: our "
              "`World::step`, the limit probe and Bullet, measured in the same process, so the "
              "ratios below come from the same run. Benchmarks are not tests: nothing here is "
              "run by `scripts/test.sh`.\n")
    md.append("## Machine and run\n")
    md.append(f"- CPU: {machine.get('cpu', '?')}, {machine.get('cores', '?')} cores "
              f"({machine.get('threads_per_core', '?')} thread per core), "
              f"{machine.get('flags', '')}")
    md.append(f"- Commit: `{machine.get('commit', '?')}`, date {machine.get('date', '?')}")
    md.append(f"- Compiler: {machine.get('compiler', '?')}; core built with the package's "
              "Release flags (`-O3 -DNDEBUG -fno-math-errno -ffp-contract=off`, no `-march`), "
              "its kernels dispatched at run time to the CPU's best level "
              "(`include/mass_spring_sim/core/isa.h`); the limit probe's kernel "
              "(`bench/probe_kernel.cpp`) with `-O3 -march=native` "
              "(`MASS_SPRING_SIM_BENCH_NATIVE`)")
    md.append(f"- Load average before / after: {machine.get('load_before', '?')} / "
              f"{machine.get('load_after', '?')} (other jobs on the machine inflate wall-clock "
              "figures; single-thread benchmarks are timed in thread CPU time, the two-thread "
              "ones and their one-thread twins `*_1t_wall` in wall-clock time)")
    md.append(f"- Google Benchmark {context.get('library_version', '') or '1.7 (Debian)'} "
              f"(library build: {context.get('library_build_type', '?')}), Bullet 3.24 (Debian, "
              "float)\n")
    md.append("Commands:\n\n```\n" + commands + "\n```\n")

    md.append("## Scenes\n")
    md.append("Cloth n x n nodes, 1 m x 1 m, 0.2 kg, edge and shear springs all 500 N/m and "
              "0.05 N s/m (uniform, because Bullet's mass-spring force has one stiffness), two "
              "corners pinned, gravity 9.81 m/s^2, no environmental damping, automatic time step "
              "(0.9 of the critical step). Cube n^3 cells as `config/cube.yaml` (edges, face and "
              "space diagonals). Bullet gets the same nodes, masses, links, stiffness, damping, "
              "pins and time step (`bench/bullet_peer.cpp`).\n")

    md.append("## Central difference against the limit probe and Bullet (one core)\n")
    md.append("ns per spring-step (lower is better); ratios > 1 mean ours is slower than the probe, "
              "or Bullet slower than ours.\n")
    md.append("| cloth | springs | ours ns | ours steps/s | probe f32 ns | probe f64 ns | ours / probe f32 "
              "| ours / probe f64 | probe f32 2-thread gain | probe f64 2-thread gain | Bullet explicit / ours |")
    md.append("|---|---|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        md.append(f"| {r[0]}^2 | {r[1]:,} | {fmt(r[2])} | {fmt(r[3], 0)} | {fmt(r[4])} | {fmt(r[5])} | "
                  f"{fmt(r[6])} | {fmt(r[7])} | {fmt(r[8])} | {fmt(r[9])} | {fmt(r[10], 1)} |")
    md.append("")
    md.append("Our cloths run the grid fast path (`fast_path` counter 1 in `step.json`); the general "
              "double-precision path on the same cloths, and our step on two threads (wall clock, "
              "against its one-thread twin in wall clock, same run). The last two columns say what "
              "the two cores give two copies of the work: an independent copy of the same step "
              "(its own data, no barrier) runs on the other core while one copy is timed "
              "(`*_beside`), and the pair does 2 x (alone) / (beside) times the work of one "
              "thread; a split of one step gains less (it adds barriers and moves data between the "
              "cores) except where halving the working set fits the caches better. Moving data "
              "between the cores is slow here: "
              + round_trip + ", paid for the lines of the rows at each block boundary, read by "
              "the neighbouring block and then overwritten by their owner" + vcpus + ":\n")
    md.append("| cloth | fast path ns | general path ns | general / fast | 1 thread (wall) ns | "
              "2 threads (wall) ns | 2-thread gain | 2-thread gain, interleaved (p10-p90) | "
              "independent pair, ours | independent pair, probe f32 |")
    md.append("|---|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        gain = interleaved.get(r[0])
        cell = f"{fmt(gain[0])} ({fmt(gain[1])}-{fmt(gain[2])})" if gain else "-"
        md.append(f"| {r[0]}^2 | {fmt(r[2])} | {fmt(r[11])} | {fmt(r[11] / r[2])} | {fmt(r[12])} | "
                  f"{fmt(r[13])} | {fmt(r[12] / r[13])} | {cell} | {fmt(r[14])} | {fmt(r[15])} |")
    md.append("")
    md.append("The 2-thread gain column divides two benchmarks that ran seconds apart; on a shared "
              "host the one-thread step alone moved by 20 % between repetitions a few seconds "
              "apart. The interleaved column alternates blocks of about 10 ms of steps (at least "
              "8) on one thread and on two, 41 rounds, and gives the median of the rounds' ratios (and its "
              "10th-90th percentiles): both sides see the same moment of the host.\n")
    if against_faster:
        md.append("Which vCPU the one thread lands on matters as much, so every round also steps one "
                  "thread pinned to vCPU 0, one pinned to vCPU 1, and both at once (each its own "
                  "copy of the cloth, no barrier). Against the faster vCPU of each round, the gain "
                  "is the conservative one; the two vCPUs' own speeds bound it (alone: 1 + t_fast / "
                  "t_slow; both busy: t_fast (1 / p0 + 1 / p1), with p0, p1 their step times while "
                  "the other one runs); kept is the gain over that second bound, i.e. how much of "
                  "what the machine gave at that moment the split of one step keeps (medians of the "
                  "rounds, 10th-90th percentile):\n")
        md.append("| cloth | 2-thread gain over the faster vCPU | vCPUs alone allow | both busy allow "
                  "| kept |")
        md.append("|---|---|---|---|---|")
        for n in sizes:
            if n not in against_faster:
                continue
            md.append(f"| {n}^2 | " + " | ".join(f"{fmt(c[0])} ({fmt(c[1])}-{fmt(c[2])})"
                                                   for c in against_faster[n]) + " |")
        md.append("")
        if rounds:
            md.append("Every round's step times are plotted at the end (`bench_rounds.png`).\n")
        def spread(v, digits=2):
            """Median of the rounds (10th-90th percentile), as bench_step.cpp's spread()."""
            q = sorted(v)
            return (f"{fmt(q[len(q) // 2], digits)} ({fmt(q[len(q) // 10], digits)}-"
                    f"{fmt(q[len(q) - 1 - len(q) // 10], digits)})")
        batch_rows = []
        for n in sizes:
            rows = [r for r in rounds.get(n, []) if "two_threads_single_steps_us" in r]
            if rows:
                batch_rows.append(f"| {n}^2 | " + spread([r["two_threads_us"] /
                                                          r["two_threads_single_steps_us"]
                                                          for r in rows], 3) + " |")
        probe_rows = []
        for n in sizes:
            rows = [r for r in rounds.get(n, []) if "probe_two_threads_us" in r]
            if rows:
                ours = [r["one_thread_us"] / r["two_threads_us"] for r in rows]
                lean = [r["probe_one_thread_us"] / r["probe_two_threads_us"] for r in rows]
                probe_rows.append(f"| {n}^2 | {spread(ours)} | {spread(lean)} | "
                                  f"{spread([o / p for o, p in zip(ours, lean)])} |")
        if probe_rows:
            md.append("What a split of one step can keep here: the same rounds also step the limit "
                      "probe (float) on one thread and split into its two row blocks (a spin "
                      "barrier a step), right after its own one-thread block as ours. Two-thread "
                      "gain over one unpinned thread, ours and the probe's, and their ratio per "
                      "round, median of the rounds (10th-90th percentile); above 1 means our split "
                      "kept more of the second core than the leanest split of the same cloth:\n")
            md.append("| cloth | ours | limit probe f32 | ours / probe |")
            md.append("|---|---|---|---|")
            md.extend(probe_rows)
            md.append("")
        if batch_rows:
            md.append("The same rounds also step the two-thread world one `step()` at a time (a phase "
                      "of the team and the caller's checks for every step) right after its batches "
                      "of `World::step_n` (the steps up to each blow-up check in one phase): time of "
                      "the batches over that of single steps, median of the rounds (10th-90th "
                      "percentile); below 1 means the batches are faster:\n")
            md.append("| cloth | 2 threads: batches / single steps |")
            md.append("|---|---|")
            md.extend(batch_rows)
            md.append("")
    md.append("Bullet on the same cloth (ns per spring-step, and Bullet / ours):\n")
    md.append("| cloth | ours | deformable explicit | deformable implicit | classic btSoftBody |")
    md.append("|---|---|---|---|---|")
    for n in [32, 64, 128]:
        c = f"/cloth{n}"
        o = ns(runs, "ours_cd" + c)
        cells = []
        for m in ["bullet_deformable_explicit", "bullet_deformable_implicit", "bullet_softbody"]:
            v = ns(runs, m + c)
            cells.append(f"{fmt(v)} ({fmt(v / o, 1)}x)")
        md.append(f"| {n}^2 | {fmt(o)} | " + " | ".join(cells) + " |")
    md.append("")
    md.append("The classic btSoftBody is not the same physics: its links are position constraints "
              "with a stiffness coefficient in [0, 1] (kLST = 1, one iteration), not springs in N/m.\n")

    md.append("## The integrator ladder (one core)\n")
    md.append("| scene | " + " | ".join(["central_difference", "symplectic_euler", "velocity_verlet",
                                           "rk4", "implicit_euler", "projective_dynamics",
                                           "vbd", "bdf2"]) + " |")
    md.append("|---|---|---|---|---|---|---|---|---|")
    for scene in ["cloth32", "cloth64", "cloth128", "cube8", "cube16"]:
        cells = []
        for integ in ["cd", "symplectic_euler", "velocity_verlet", "rk4", "implicit_euler",
                      "projective_dynamics", "vbd", "bdf2"]:
            name = f"ours_{integ}/{scene}"
            b = runs.get(name)
            cells.append(f"{fmt(b['ns_per_spring_step'])} ns, dt {b['dt_s'] * 1e6:.3g} us"
                         if b else FAILED.get(name, "-"))
        md.append(f"| {scene} | " + " | ".join(cells) + " |")
    md.append("")
    md.append("ns per spring-step at each method's own automatic time step (dt); simulated time per "
              "wall second is dt x steps/s. Central difference runs the grid fast path on the "
              "cloths and the lattice fast path on the cubes; the cubes on the general "
              "double-precision path, in the same run:\n")
    md.append("### The large-step rung on the 128^2 cloth\n")
    md.append("vbd at 10x and 100x the central-difference critical step, by iterations (a multigrid "
              "correction and a sweep) per step, against "
              "central difference at its automatic step in the same run (ns per spring-step; "
              "simulated seconds per CPU second = dt / (ns x springs); how close each count "
              "gets to backward Euler: docs/large_step.md):\n")
    md.append("| iterations | 10x: ns | 10x: sim s per CPU s | 100x: ns | 100x: sim s per CPU s |")
    md.append("|---|---|---|---|---|")
    cd128 = runs.get("ours_cd/cloth128")
    for sweeps in [1, 2, 3, 4, 10, "plain_4"]:
        cells = []
        for factor in [10, 100]:
            b = runs.get(f"ours_vbd_{sweeps}sw/cloth128_{factor}x")
            if not b:
                cells += ["-", "-"]
                continue
            rate = b["dt_s"] / (b["ns_per_spring_step"] * 1e-9 * b["springs"])
            cells += [fmt(b["ns_per_spring_step"]), fmt(rate)]
        label = "4, sweeps alone" if sweeps == "plain_4" else str(sweeps)
        md.append(f"| {label} | " + " | ".join(cells) + " |")
    if cd128:
        rate = cd128["dt_s"] / (cd128["ns_per_spring_step"] * 1e-9 * cd128["springs"])
        md.append(f"| central difference | {fmt(cd128['ns_per_spring_step'])} ns at dt "
                  f"{cd128['dt_s'] * 1e6:.3g} us | {fmt(rate)} | | |")
    md.append("")
    for scene in ["cube8", "cube16"]:
        fast, general = ns(runs, "ours_cd/" + scene), ns(runs, "ours_cd_general/" + scene)
        ratio = general / fast
        md.append(f"- {scene}: lattice fast path {fmt(fast)} ns, general path {fmt(general)} ns "
                  f"(general / lattice {ratio:.2f})")
    md.append("")
    md.append("The lattice fast path on two threads against its one-thread twin (wall clock, ns per "
              "spring-step, same run; bit-identical, checked before the benchmarks):\n")
    md.append("| cube | springs | 1 thread (wall) ns | 2 threads (wall) ns | 2-thread gain |")
    md.append("|---|---|---|---|---|")
    for n in [8, 16, 32]:
        one, two = ns(runs, f"ours_cd_1t_wall/cube{n}"), ns(runs, f"ours_cd_2t/cube{n}")
        springs = int(runs.get(f"ours_cd_2t/cube{n}", {}).get("springs", 0))
        md.append(f"| {n}^3 | {springs:,} | {fmt(one)} | {fmt(two)} | {one / two:.2f} |")
    md.append("")

    rtf_path = os.path.join(a.results, "node_rtf.txt")
    if os.path.exists(rtf_path):
        md.append("## The node in real time (`scripts/node_rtf.sh`, its own run)\n")
        md.append("`mass_spring_node` on the same cloths at its automatic time step, markers at 30 Hz "
                  "and state at 100 Hz, with subscribers on `~markers`, `~state` and `/diagnostics` "
                  "(the messages are sent in full and taken as raw bytes). The real-time factor is "
                  "the node's own (`State.real_time_factor`); sim/wall is measured by the "
                  "subscriber. Target: at least 1.0.\n")
        md.append("```\n" + open(rtf_path).read().strip() + "\n```\n")
    dispatch = dispatch_rows(a.results)
    if dispatch:
        md.append("## The dispatch's cost (one core)\n")
        md.append("The central-difference rows of this build (its kernels dispatched at run time, "
                  "the rest for x86-64-v2) beside the same sources built for this CPU alone "
                  "(`-march=native` on everything, the kernels too) and beside this build forced "
                  "to the baseline level (`MASS_SPRING_SIM_ISA=baseline`: x86-64-v2, the C "
                  "library's exact `fma` for the fused multiply-adds), alternated in rounds in "
                  "this run; ns per spring-step, median of the rounds (min-max).\n")
        md.append("| scene | dispatched ns | native build ns | dispatched / native | baseline "
                  "ns | baseline / dispatched |")
        md.append("|---|---|---|---|---|---|")
        for name, d, n, b in dispatch:
            ratio = lambda x, y: med(x) / med(y) if x and y else math.nan
            md.append(f"| {name} | {spread3(d)} | {spread3(n)} | {fmt(ratio(d, n))} | "
                      f"{spread3(b)} | {fmt(ratio(b, d))} |")
        md.append("")
    md.append("## Checks from the same run\n")
    md.append("```\n" + "\n".join(section(step_txt, "== checks", "---")).strip() + "\n```\n")
    md.append("## Heap allocations per step (`mss_bench_alloc`)\n")
    md.append("```\n" + alloc_txt.strip() + "\n```\n")
    md.append("## Peak memory of a 10^6-spring scene (`mss_bench_memory`)\n")
    md.append("```\n" + memory_txt.strip() + "\n```\n")
    curve = memory_curve(os.path.join(a.results, "memory_curve.txt"))
    if curve:
        md.append("Peak memory against size (`mss_bench_memory ROWS 10`, one process per size; "
                  "the process starts at about 4 MB, which the last column leaves out):\n")
        md.append("| cloth | springs | nodes | peak RSS MB | (peak - start) bytes per spring |")
        md.append("|---|---|---|---|---|")
        for c in curve:
            md.append(f"| {c['rows']}^2 | {c['springs']:,} | {c['nodes']:,} | {c['peak']:.1f} | "
                      f"{(c['peak'] - c['start']) * 1048576 / c['springs']:.0f} |")
        md.append("")

    # Plot: ns per spring-step against springs.
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        fig, ax = plt.subplots(figsize=(7.5, 4.8))
        def series(prefix, names, label, style):
            xs, ys = [], []
            for nm in names:
                b = runs.get(prefix + nm)
                if b:
                    xs.append(b["springs"])
                    ys.append(b["ns_per_spring_step"])
            if xs:
                ax.plot(xs, ys, style, label=label)
        cl = [f"/cloth{n}" for n in sizes]
        series("ours_cd", cl, "ours, central difference, fast path (cloth)", "o-")
        series("ours_cd_general", cl, "ours, central difference, general path (cloth)", "o:")
        series("ours_cd_2t", cl, "ours, fast path, 2 threads (wall)", "D-")
        series("ours_cd", ["/cube8", "/cube16"], "ours, central difference (cube)", "s")
        series("probe_f64", cl, "limit probe, double", "^--")
        series("probe_f32", cl, "limit probe, float", "v--")
        series("probe_f32_2t", cl, "limit probe, float, 2 threads (wall)", "v:")
        series("bullet_deformable_explicit", cl, "Bullet deformable, explicit", "x-")
        series("bullet_softbody", cl, "Bullet classic btSoftBody", "+-")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("springs")
        ax.set_ylabel("ns per spring-step")
        ax.set_title(f"Step cost per spring, {machine.get('cpu', '')}, commit {machine.get('commit', '')[:10]}")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8)
        fig.tight_layout()
        fig.savefig(os.path.join(a.docs, "bench_ns_per_spring.png"), dpi=110)
        md.append("## Plot\n")
        md.append("![ns per spring-step against the number of springs](bench_ns_per_spring.png)\n")
        plotted = [n for n in (128, 256) if n in rounds]
        if plotted:
            plot_rounds(rounds, plotted, os.path.join(a.docs, "bench_rounds.png"),
                        f"Interleaved rounds, commit {machine.get('commit', '')[:10]}")
            md.append("![step time of every interleaved round](bench_rounds.png)\n")
        if curve:
            plot_memory(curve, os.path.join(a.docs, "bench_memory.png"),
                        f"Peak memory of the cloth, commit {machine.get('commit', '')[:10]}")
            md.append("![peak memory against the number of springs](bench_memory.png)\n")
    except ImportError:
        md.append("(No plot: python3-matplotlib is not installed.)\n")

    with open(os.path.join(a.docs, "benchmarks.md"), "w") as f:
        f.write("\n".join(md) + "\n")


if __name__ == "__main__":
    main()
