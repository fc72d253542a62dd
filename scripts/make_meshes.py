#!/usr/bin/python3
"""Writes the small meshes shipped in config/meshes/ (used by the tests and the demo scene):

  icosphere.obj          unit-radius icosahedron subdivided once: 42 vertices, 80 triangles
  disc.obj               disc of radius 1 in the x-y plane, 3 rings of 6, 12, 18 vertices around
                         a centre: 37 vertices, 54 triangles
  tissue_block.node/.ele block 0.12 x 0.08 x 0.04 m, 6 x 4 x 2 cubic cells, each split into 5
                         tetrahedra (alternating between neighbours): 105 nodes, 240 tetrahedra

Usage: scripts/make_meshes.py [output_dir]   (default: config/meshes next to this script)
The scenes scale and place the meshes (scene keys `scale` and `origin`).
"""
import math
import os
import sys


def icosphere():
    t = (1.0 + math.sqrt(5.0)) / 2.0
    v = [(-1, t, 0), (1, t, 0), (-1, -t, 0), (1, -t, 0), (0, -1, t), (0, 1, t), (0, -1, -t),
         (0, 1, -t), (t, 0, -1), (t, 0, 1), (-t, 0, -1), (-t, 0, 1)]
    v = [tuple(c / math.sqrt(sum(x * x for x in p)) for c in p) for p in v]
    f = [(0, 11, 5), (0, 5, 1), (0, 1, 7), (0, 7, 10), (0, 10, 11), (1, 5, 9), (5, 11, 4),
         (11, 10, 2), (10, 7, 6), (7, 1, 8), (3, 9, 4), (3, 4, 2), (3, 2, 6), (3, 6, 8),
         (3, 8, 9), (4, 9, 5), (2, 4, 11), (6, 2, 10), (8, 6, 7), (9, 8, 1)]
    mid = {}

    def midpoint(a, b):
        key = (min(a, b), max(a, b))
        if key not in mid:
            p = [(x + y) / 2 for x, y in zip(v[a], v[b])]
            n = math.sqrt(sum(x * x for x in p))
            v.append(tuple(x / n for x in p))
            mid[key] = len(v) - 1
        return mid[key]

    faces = []
    for a, b, c in f:  # each triangle into four, wound like its parent (outward)
        ab, bc, ca = midpoint(a, b), midpoint(b, c), midpoint(c, a)
        faces += [(a, ab, ca), (b, bc, ab), (c, ca, bc), (ab, bc, ca)]
    return v, faces


def disc(rings=3):
    v = [(0.0, 0.0, 0.0)]
    start = [0]  # index of the first vertex of each ring (ring 0 is the centre)
    for r in range(1, rings + 1):
        start.append(len(v))
        for k in range(6 * r):
            a = 2 * math.pi * k / (6 * r)
            v.append((r / rings * math.cos(a), r / rings * math.sin(a), 0.0))
    faces = []
    for r in range(1, rings + 1):
        inner_n = max(1, 6 * (r - 1))
        outer_n = 6 * r
        # Walk both rings by angle, always advancing the one that stays behind: 6 (2r - 1)
        # counter-clockwise triangles between ring r - 1 and ring r.
        i = o = 0
        while i < (inner_n if r > 1 else 0) or o < outer_n:
            inner = start[r - 1] + (i % inner_n)
            a = start[r] + (o % outer_n)
            b = start[r] + ((o + 1) % outer_n)
            if r == 1 or (o + 1) / outer_n <= (i + 0.5) / inner_n:
                faces.append((inner, a, b))
                o += 1
            else:
                faces.append((inner, a, start[r - 1] + ((i + 1) % inner_n)))
                i += 1
    return v, faces


def five_tet_block(cells=(6, 4, 2), h=0.02):
    """Each cubic cell into 5 tetrahedra: a central one on four alternate corners and the four
    corner tetrahedra around it. Cells alternate between the two choices of corners (by the
    parity of i + j + k), so neighbouring cells cut their shared face along the same diagonal."""
    nx, ny, nz = cells

    def node(i, j, k):
        return (k * (ny + 1) + j) * (nx + 1) + i

    v = [(i * h, j * h, k * h) for k in range(nz + 1) for j in range(ny + 1) for i in range(nx + 1)]
    even = [(0, 0, 0), (1, 1, 0), (1, 0, 1), (0, 1, 1)]  # the central tetrahedron's corners
    tets = []
    for k in range(nz):
        for j in range(ny):
            for i in range(nx):
                # Odd cells: the same split mirrored in x.
                centre = even if (i + j + k) % 2 == 0 else [(1 - a, b, c) for a, b, c in even]
                corners = [(a, b, c) for c in (0, 1) for b in (0, 1) for a in (0, 1)]
                cell = [centre]
                for q in corners:
                    if q in centre:
                        continue
                    # The corner q and its three neighbours along the axes (all in `centre`).
                    cell.append([q] + [tuple(q[d] ^ (d == ax) for d in range(3)) for ax in range(3)])
                for t in cell:
                    tets.append([node(i + a, j + b, k + c) for a, b, c in t])
    return v, tets


def write_obj(path, v, faces, comment):
    with open(path, 'w') as out:
        out.write('# %s\n# written by scripts/make_meshes.py\n' % comment)
        for p in v:
            out.write('v %.9f %.9f %.9f\n' % p)
        for f in faces:
            out.write('f %d %d %d\n' % tuple(i + 1 for i in f))


def write_tetgen(stem, v, tets, comment):
    with open(stem + '.node', 'w') as out:
        out.write('# %s\n# written by scripts/make_meshes.py\n%d 3 0 0\n' % (comment, len(v)))
        for n, p in enumerate(v):
            out.write('%d %.9f %.9f %.9f\n' % ((n + 1,) + p))
    with open(stem + '.ele', 'w') as out:
        out.write('# %s\n%d 4 0\n' % (comment, len(tets)))
        for n, t in enumerate(tets):
            out.write('%d %d %d %d %d\n' % ((n + 1,) + tuple(i + 1 for i in t)))


def main():
    here = os.path.dirname(os.path.abspath(__file__))
    out = sys.argv[1] if len(sys.argv) > 1 else os.path.join(here, '..', 'config', 'meshes')
    os.makedirs(out, exist_ok=True)
    v, f = icosphere()
    write_obj(os.path.join(out, 'icosphere.obj'), v, f, 'unit icosphere, 42 vertices, 80 triangles')
    v, f = disc()
    write_obj(os.path.join(out, 'disc.obj'), v, f, 'unit disc, 37 vertices, 54 triangles')
    v, t = five_tet_block()
    write_tetgen(os.path.join(out, 'tissue_block'), v, t,
                 'block 0.12 x 0.08 x 0.04 m, 105 nodes (numbered from 1), 240 tetrahedra')


if __name__ == '__main__':
    main()
