#!/usr/bin/python3
"""Draws a trajectory CSV of mass_spring_run (time,body,node,x,y,z,vx,vy,vz) as a strip of 3-D
snapshots at four moments, coloured by speed.

    render_trajectory.py TRAJECTORY.csv OUT.png [--title TEXT]
"""
import csv
import sys
from collections import OrderedDict

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def main(argv):
    if len(argv) < 3:
        print(__doc__)
        return 2
    title = argv[argv.index("--title") + 1] if "--title" in argv else argv[1]
    frames = OrderedDict()
    with open(argv[1]) as f:
        for r in csv.DictReader(f):
            frames.setdefault(r["time"], []).append(r)
    times = list(frames)
    if not times:
        print("render_trajectory.py: no rows in " + argv[1])
        return 1
    picks = [times[round(k * (len(times) - 1) / 3)] for k in range(4)]
    xs = [float(r["x"]) for t in picks for r in frames[t]]
    ys = [float(r["y"]) for t in picks for r in frames[t]]
    zs = [float(r["z"]) for t in picks for r in frames[t]]
    fig = plt.figure(figsize=(14, 4), dpi=100)
    for k, t in enumerate(picks):
        ax = fig.add_subplot(1, 4, k + 1, projection="3d")
        rows = frames[t]
        speed = [(float(r["vx"]) ** 2 + float(r["vy"]) ** 2 + float(r["vz"]) ** 2) ** 0.5 for r in rows]
        ax.scatter([float(r["x"]) for r in rows], [float(r["y"]) for r in rows],
                   [float(r["z"]) for r in rows], c=speed, cmap="viridis", s=6)
        ax.set_xlim(min(xs), max(xs))
        ax.set_ylim(min(ys), max(ys))
        ax.set_zlim(min(zs), max(zs))
        ax.set_title("t = %.2f s" % float(t), fontsize=10)
        ax.set_xlabel("x [m]", fontsize=8)
        ax.set_ylabel("y [m]", fontsize=8)
        ax.set_zlabel("z [m]", fontsize=8)
        ax.tick_params(labelsize=6)
    fig.suptitle(title + "  (colour: speed)", fontsize=11)
    fig.tight_layout()
    fig.savefig(argv[2])
    print("render_trajectory.py: wrote " + argv[2])
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
