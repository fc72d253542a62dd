#!/usr/bin/python3
"""One binary on every x86-64 (include/mass_spring_sim/core/isa.h): the batch runner of the
devel space runs a small cloth and a small cube natively at every level this CPU has (forced by
MASS_SPRING_SIM_ISA) and under Debian's qemu-user as CPUs without AVX-512 (-cpu Haswell: AVX2
and FMA) and without AVX (-cpu Nehalem: x86-64-v2). Each run must pick the right level (the
JSON's "isa") and give the native run's state hash; a level the CPU lacks must be refused, the
variable and the value named. One JUnit case per check:

    test/isa/test_emulated_cpus.py OUTDIR

Writes OUTDIR/emulated-cpus.xml. Emulation is 10-50 times slower: the runs are short.
"""
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
sys.path.insert(0, os.path.join(ROOT, 'scripts'))
import headless_rviz as hr  # noqa: E402  (report_cases only)

DEVEL_LIB = os.path.join(ROOT, '.ws', 'devel', 'lib')
RUNNER = os.path.join(DEVEL_LIB, 'mass_spring_sim', 'mass_spring_run')
SCENES = {
    # The grid fast path (grid_kernel.h), damped, two pins.
    'cloth': """bodies:
  - {name: c, type: cloth, rows: 12, cols: 12, size: [0.5, 0.5], origin: [0, 0, 1], mass: 0.1,
     stiffness: 300, damping: 0.02, shear: {stiffness: 100, damping: 0.01}, pinned: [0, 11]}
""",
    # The lattice fast path (lattice_kernel.h).
    'cube': """environment_damping: 0.5
bodies:
  - {name: b, type: cube, cells: [3, 3, 3], size: [0.3, 0.3, 0.3], origin: [0, 0, 1], mass: 1.0,
     stiffness: 2000, damping: 0.1, edges: true, face_diagonals: true,
     space_diagonals: {stiffness: 1000}, pinned: [0, 3]}
""",
}
# The emulated CPUs and the level each must run at.
CPUS = [('Haswell', 'avx2'), ('Nehalem', 'baseline')]
LEVELS = ['baseline', 'avx2', 'avx512']


def run(scene, cpu=None, isa=None):
    """Runs the batch runner on `scene` (natively, or under qemu as `cpu`); returns
    (exit code, the JSON object or None, stderr)."""
    env = dict(os.environ, LD_LIBRARY_PATH=DEVEL_LIB)
    env.pop('MASS_SPRING_SIM_ISA', None)
    if isa is not None:
        env['MASS_SPRING_SIM_ISA'] = isa
    cmd = [RUNNER, scene, '--duration', '0.2', '--quiet']
    if cpu is not None:
        cmd = ['qemu-x86_64', '-cpu', cpu] + cmd
    proc = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                          universal_newlines=True, env=env, timeout=120)
    try:
        result = json.loads(proc.stdout)
    except ValueError:
        result = None
    # qemu warns about CPUID bits its emulator lacks; only the runner's own lines matter.
    err = '\n'.join(l for l in proc.stderr.splitlines() if not l.startswith('qemu-x86_64:'))
    return proc.returncode, result, err


def check_run(rc, result, err, want_isa, want_hash):
    """The problem with one run, or '' if it has the level and the hash it should."""
    if rc != 0 or result is None:
        return 'exit %d, stdout not JSON; stderr: %s' % (rc, err[-300:])
    for key in ('isa', 'state_hash'):
        if key not in result:
            return 'no %r in the JSON' % key
    if want_isa is not None and result.get('isa') != want_isa:
        return 'isa %r, expected %r' % (result.get('isa'), want_isa)
    if want_hash is not None and result.get('state_hash') != want_hash:
        return 'state_hash %s, the native run\'s %s' % (result.get('state_hash'), want_hash)
    return ''


def main():
    out = os.path.abspath(sys.argv[1]) if len(sys.argv) > 1 else ''
    if not out:
        print('usage: test/isa/test_emulated_cpus.py OUTDIR')
        return 2
    os.makedirs(out, exist_ok=True)
    cases = []

    def case(name, problem, t0):
        cases.append((name, time.time() - t0, problem))
        print('%s %s%s' % ('FAIL' if problem else 'ok  ', name,
                           ('\n     ' + problem) if problem else ''))

    tmp = tempfile.mkdtemp(prefix='mss-isa-')
    try:
        have_qemu = shutil.which('qemu-x86_64') is not None
        for name, text in SCENES.items():
            scene = os.path.join(tmp, name + '.yaml')
            with open(scene, 'w') as f:
                f.write(text)
            t0 = time.time()
            rc, native, err = run(scene)
            problem = check_run(rc, native, err, None, None)
            case('%s: native run' % name, problem, t0)
            if problem:
                continue
            best = native['isa']
            reference = native['state_hash']
            for level in LEVELS[:LEVELS.index(best) + 1]:
                t0 = time.time()
                case('%s: native, MASS_SPRING_SIM_ISA=%s, same hash' % (name, level),
                     check_run(*run(scene, isa=level), level, reference), t0)
            for cpu, level in CPUS:
                t0 = time.time()
                if not have_qemu:
                    case('%s: qemu -cpu %s' % (name, cpu),
                         'qemu-x86_64 not found (Debian package qemu-user, scripts/setup.sh)', t0)
                    continue
                case('%s: qemu -cpu %s runs at %s, same hash' % (name, cpu, level),
                     check_run(*run(scene, cpu=cpu), level, reference), t0)
        # A level the (emulated) CPU lacks, and a name that is no level: refused by name.
        scene = os.path.join(tmp, 'cloth.yaml')
        refusals = [('Haswell', 'avx512', 'MASS_SPRING_SIM_ISA=avx512: this CPU lacks avx512'),
                    ('Nehalem', 'avx2', 'MASS_SPRING_SIM_ISA=avx2: this CPU lacks avx2'),
                    (None, 'sse9', 'MASS_SPRING_SIM_ISA=sse9: no such level')]
        for cpu, level, message in refusals:
            t0 = time.time()
            name = 'MASS_SPRING_SIM_ISA=%s %s is refused' % (
                level, 'under qemu -cpu ' + cpu if cpu else 'natively')
            if cpu is not None and not have_qemu:
                case(name, 'qemu-x86_64 not found (Debian package qemu-user)', t0)
                continue
            rc, result, err = run(scene, cpu=cpu, isa=level)
            problem = ''
            if rc != 2 or result is not None or message not in err:
                problem = 'exit %d, stderr %r; expected exit 2 and %r' % (rc, err[-200:], message)
            case(name, problem, t0)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return hr.report_cases(os.path.join(out, 'emulated-cpus.xml'), 'emulated_cpus', cases)


if __name__ == '__main__':
    sys.exit(main())
