#!/usr/bin/python3
"""mass_spring_sweep (src/tools/mass_spring_sweep), as a user runs it: the devel space's batch
runner under it, on this machine and on a Dask cluster on loopback (a scheduler and two workers,
Debian's python3-distributed). One JUnit case per check:

    test/tools/test_sweep.py OUTDIR

Writes OUTDIR/sweep.xml. About 30 s, most of it the cluster's start.
"""
import csv
import json
import math
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
sys.path.insert(0, os.path.join(ROOT, 'scripts'))
import headless_rviz as hr  # noqa: E402  (report_cases only)

SWEEP = os.path.join(ROOT, 'src', 'tools', 'mass_spring_sweep')
RUNNER = os.path.join(ROOT, '.ws', 'devel', 'lib', 'mass_spring_sim', 'mass_spring_run')
PYTHON = '/usr/bin/python3'
# Two masses m on one spring k, no gravity: the critical step is 2 / omega = sqrt(2 m / k).
ROPE = """gravity: [0, 0, 0]
bodies:
  - {name: r, type: rope, nodes: 2, start: [0, 0, 0], end: [1, 0, 0], node_mass: 0.5,
     stiffness: 200, velocity: [0.1, 0, 0]}
"""
# Runs long enough (about 0.2 s each) to stop a sweep, or kill a worker, in the middle.
CLOTH = """bodies:
  - {name: c, type: cloth, rows: 48, cols: 48, size: [1, 1], origin: [0, 0, 1], mass: 0.2,
     stiffness: 500, damping: 0.05, pinned: [0, 47],
     shear: {stiffness: 200, damping: 0.02}}
"""
SLOW_SWEEP = """scene: cloth.yaml
duration: %g
parameters:
  bodies.c.stiffness: {from: 300, to: 900, count: %d}
record: [max_strain, state_hash]
final_nodes: {c: [2303]}
"""


def sweep(args, timeout=300, **kw):
    return subprocess.run([PYTHON, SWEEP, '--runner', RUNNER] + args, stdout=subprocess.PIPE,
                          stderr=subprocess.PIPE, universal_newlines=True, timeout=timeout, **kw)


def table(out):
    with open(os.path.join(out, 'results.csv')) as f:
        return list(csv.DictReader(f))


def without_wall(rows):
    return [{k: v for k, v in r.items() if k != 'wall_seconds'} for r in rows]


def write(path, text):
    with open(path, 'w') as f:
        f.write(text)
    return path


def check_product(tmp):
    """3 stiffnesses x 2 masses: 6 runs in order, each scene as asked (its critical step)."""
    write(os.path.join(tmp, 'rope.yaml'), ROPE)
    s = write(os.path.join(tmp, 'rope_sweep.yaml'), """scene: rope.yaml
duration: 0.05
parameters:
  bodies.r.stiffness: [100, 400, 1600]
  bodies.0.node_mass: {from: 0.1, to: 10, count: 2, scale: log}
""")
    out = os.path.join(tmp, 'product')
    p = sweep([s, '--out', out, '-j', '2'])
    if p.returncode != 0:
        return 'exit %d: %s' % (p.returncode, p.stderr[-500:])
    rows = table(out)
    want = [(k, m) for k in ('100', '400', '1600') for m in ('0.1', '10')]
    got = [(r['bodies.r.stiffness'], r['bodies.0.node_mass']) for r in rows]
    if got != want:
        return 'parameter columns %s, expected %s' % (got, want)
    if [r['run'] for r in rows] != ['run_%04d' % k for k in range(6)]:
        return 'runs %s' % [r['run'] for r in rows]
    for r in rows:
        k, m = float(r['bodies.r.stiffness']), float(r['bodies.0.node_mass'])
        dt = float(r['critical_time_step'])
        if r['status'] != 'ok' or abs(dt - math.sqrt(2 * m / k)) > 1e-12 * dt:
            return '%s: status %s, critical step %r, sqrt(2 m / k) = %r' % (
                r['run'], r['status'], dt, math.sqrt(2 * m / k))
    # A run's JSON is the runner's own on the scene the sweep wrote for it.
    direct = subprocess.run([RUNNER, os.path.join(out, 'runs', 'run_0003.yaml'), '--quiet',
                             '--duration', '0.05'], stdout=subprocess.PIPE,
                            universal_newlines=True)
    with open(os.path.join(out, 'runs', 'run_0003.json')) as f:
        record = json.load(f)
    if json.loads(direct.stdout)['state_hash'] != record['result']['state_hash']:
        return 'run_0003: the sweep\'s hash %s, a direct run\'s %s' % (
            record['result']['state_hash'], json.loads(direct.stdout)['state_hash'])
    if record['parameters'] != {'bodies.r.stiffness': 400, 'bodies.0.node_mass': 10}:
        return 'run_0003 parameters %r' % record['parameters']
    return ''


def check_runner_keys(tmp):
    """The keys the sweep accepts in `record` are the runner's JSON's (and no more)."""
    sys.path.insert(0, os.path.dirname(SWEEP))
    import importlib.machinery
    import importlib.util
    loader = importlib.machinery.SourceFileLoader('mass_spring_sweep', SWEEP)
    spec = importlib.util.spec_from_loader('mass_spring_sweep', loader)
    mod = importlib.util.module_from_spec(spec)
    loader.exec_module(mod)
    p = subprocess.run([RUNNER, write(os.path.join(tmp, 'keys.yaml'), ROPE), '--quiet',
                        '--duration', '0.01'], stdout=subprocess.PIPE, universal_newlines=True)
    keys = tuple(json.loads(p.stdout))
    return '' if keys == mod.RUNNER_KEYS else 'the runner prints %s, the sweep knows %s' % (
        keys, mod.RUNNER_KEYS)


def check_ranges(tmp):
    """Ranges (linear, log), zip, and random draws that repeat with their seed."""
    write(os.path.join(tmp, 'rope.yaml'), ROPE)
    s = write(os.path.join(tmp, 'zip.yaml'), """scene: rope.yaml
duration: 0
parameters:
  bodies.r.stiffness: {from: 1, to: 100, count: 3, scale: log}
  environment_damping: {from: 0, to: 1, count: 3}
combine: zip
""")
    p = sweep([s, '--out', os.path.join(tmp, 'zip'), '--quiet'])
    rows = table(os.path.join(tmp, 'zip'))
    got = [(float(r['bodies.r.stiffness']), float(r['environment_damping'])) for r in rows]
    if p.returncode != 0 or got != [(1, 0), (10, 0.5), (100, 1)]:
        return 'zip of a log and a linear range: exit %d, %s' % (p.returncode, got)
    r = write(os.path.join(tmp, 'random.yaml'), """scene: rope.yaml
duration: 0
parameters:
  bodies.r.stiffness: {from: 10, to: 1000, scale: log}
  bodies.r.node_mass: [0.1, 0.2]
combine: random
samples: 20
seed: 7
""")
    draws = []
    for k in range(2):
        out = os.path.join(tmp, 'random%d' % k)
        p = sweep([r, '--out', out, '--quiet'])
        draws.append([(r_['bodies.r.stiffness'], r_['bodies.r.node_mass']) for r_ in table(out)])
    ks = [float(k) for k, _ in draws[0]]
    if p.returncode != 0 or draws[0] != draws[1] or len(ks) != 20 or len(set(ks)) != 20:
        return 'random: exit %d, draws %s and %s' % (p.returncode, draws[0], draws[1])
    if not all(10 <= k <= 1000 for k in ks) or {m for _, m in draws[0]} != {'0.1', '0.2'}:
        return 'random draws outside their range: %s' % draws[0]
    return ''


def check_refusals(tmp):
    """Bad sweep files: exit 2, the key named, nothing written."""
    write(os.path.join(tmp, 'rope.yaml'), ROPE)
    cases = [
        ('parameters: {bodies.rope.stiffness: [1, 2]}',
         "parameters.bodies.rope.stiffness: bodies has no entry named 'rope' (names: r)"),
        ('parameters: {bodies.r.stiffness: {from: 1, to: 2, count: 0}}',
         'parameters.bodies.r.stiffness.count: expected an integer >= 1, got 0'),
        ('parameters: {gravity.0.x: [1]}', "parameters.gravity.0.x: gravity.0 is a value (0)"),
        ('parameters: {bodies.r.stiffness: [1, 2], bodies.r.damping: [0]}\ncombine: zip',
         'combine: zip needs the same number of values for every parameter'),
        ('parameters: {bodies.r.stiffness: [1]}\nrecord: [max_stress]',
         "record: 'max_stress' is not a value the runner prints"),
        ('parameters: {bodies.r.stiffness: [1]}\nduration: -1',
         'duration: expected seconds >= 0, got -1'),
        ('parameters: {bodies.r.stiffness: [1]}\nsteps: 4', "unknown key 'steps'"),
        ('parameters: {bodies.r.stiffness: {from: 0, to: 1, count: 2, scale: log}}',
         'a log range needs from and to > 0'),
    ]
    for k, (text, message) in enumerate(cases):
        s = write(os.path.join(tmp, 'bad%d.yaml' % k), 'scene: rope.yaml\n' + text + '\n')
        out = os.path.join(tmp, 'bad%d_out' % k)
        p = sweep([s, '--out', out])
        if p.returncode != 2 or message not in p.stderr or os.path.exists(out):
            return '%r: exit %d, stderr %r, wrote %s; expected exit 2 and %r' % (
                text, p.returncode, p.stderr[-300:], os.path.exists(out), message)
    p = sweep([os.path.join(tmp, 'bad0.yaml'), '--scheduler', 'tcp://127.0.0.1:1',
               '--out', os.path.join(tmp, 'nosched')], timeout=120)
    if p.returncode != 2 or os.path.exists(os.path.join(tmp, 'nosched')):
        return 'a bad sweep with an unreachable scheduler: exit %d' % p.returncode
    return ''


def check_refused_run(tmp):
    """A value the scene refuses: that run fails with the runner's message, the others run."""
    write(os.path.join(tmp, 'rope.yaml'), ROPE)
    s = write(os.path.join(tmp, 'neg.yaml'), """scene: rope.yaml
duration: 0.01
parameters:
  bodies.r.stiffness: [100, -5]
""")
    out = os.path.join(tmp, 'neg')
    p = sweep([s, '--out', out])
    rows = table(out)
    message = 'bodies[0].stiffness: must be >= 0 N/m, got -5'
    if p.returncode != 1 or [r['status'] for r in rows] != ['ok', 'refused'] or \
            'run_0001 refused: mass_spring_run: run_0001.yaml:' not in p.stderr or \
            message not in p.stderr:
        return 'exit %d, statuses %s, stderr %r; expected exit 1, ok and refused, %r' % (
            p.returncode, [r['status'] for r in rows], p.stderr[-300:], message)
    return ''


def slow_sweep(tmp, count=8, duration=2.0):
    write(os.path.join(tmp, 'cloth.yaml'), CLOTH)
    return write(os.path.join(tmp, 'slow.yaml'), SLOW_SWEEP % (duration, count))


def reference(tmp):
    """The slow sweep run whole, locally: the results every other way must give."""
    out = os.path.join(tmp, 'reference')
    if not os.path.exists(out):
        p = sweep([slow_sweep(tmp), '--out', out, '-j', '2', '--quiet'])
        if p.returncode != 0:
            raise RuntimeError('the reference sweep: exit %d: %s' % (p.returncode, p.stderr))
    rows = without_wall(table(out))
    if [r['status'] for r in rows] != ['ok'] * 8:
        raise RuntimeError('the reference sweep: statuses %s' % [r['status'] for r in rows])
    return rows


def check_restart(tmp):
    """Stopped (SIGINT) after two runs and started again: it runs only what had not finished
    and the table equals an uninterrupted sweep's; a changed value reruns that run only."""
    want = reference(tmp)
    s = slow_sweep(tmp)
    out = os.path.join(tmp, 'restart')
    proc = subprocess.Popen([PYTHON, SWEEP, '--runner', RUNNER, s, '--out', out, '-j', '1'],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            universal_newlines=True)
    runs = os.path.join(out, 'runs')
    deadline = time.time() + 120
    while time.time() < deadline and proc.poll() is None and (
            not os.path.isdir(runs) or len([f for f in os.listdir(runs) if f.endswith('.json')]) < 2):
        time.sleep(0.02)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    done = len([f for f in os.listdir(runs) if f.endswith('.json')])
    if proc.returncode != 130 or not 2 <= done < 8 or 'stopped: %d of 8 runs finished' % done \
            not in err:
        return 'stopped: exit %d, %d runs kept, stderr %r' % (proc.returncode, done, err[-300:])
    p = sweep([s, '--out', out, '-j', '2'])
    line = '8 runs: %d to run (2 at once), %d finished before' % (8 - done, done)
    if p.returncode != 0 or line not in p.stderr:
        return 'started again: exit %d, stderr %r; expected %r' % (p.returncode, p.stderr[-300:],
                                                                   line)
    if without_wall(table(out)) != want:
        return 'after the restart the table differs from an uninterrupted sweep\'s'
    write(s, (SLOW_SWEEP % (2.0, 8)).replace('count: 8}', 'count: 8}\n  bodies.c.mass: [0.25]'))
    p = sweep([s, '--out', out, '--quiet'])
    with open(os.path.join(out, 'runs', 'run_0000.json')) as f:
        changed = json.load(f)['parameters']
    if p.returncode != 0 or changed != {'bodies.c.stiffness': 300, 'bodies.c.mass': 0.25}:
        return 'a changed sweep: exit %d, run_0000 parameters %s' % (p.returncode, changed)
    slow_sweep(tmp)
    return ''


class Cluster:
    """A Dask scheduler and two workers on loopback, one thread each, no nanny (a killed worker
    stays dead)."""

    def __init__(self, tmp):
        self.dir = tempfile.mkdtemp(prefix='dask-', dir=tmp)
        self.file = os.path.join(self.dir, 'scheduler.json')
        self.procs = []
        self.start('dask-scheduler', '--host', '127.0.0.1', '--port', '0', '--no-dashboard',
                   '--scheduler-file', self.file)
        deadline = time.time() + 60
        while not os.path.exists(self.file) and time.time() < deadline:
            time.sleep(0.1)
        time.sleep(0.3)
        with open(self.file) as f:
            self.address = json.load(f)['address']
        self.workers = [self.start('dask-worker', '--scheduler-file', self.file, '--nthreads', '1',
                                   '--no-nanny', '--no-dashboard', '--host', '127.0.0.1')
                        for _ in range(2)]
        from distributed import Client
        with Client(self.address, timeout=60) as c:
            c.wait_for_workers(2, timeout=60)

    def start(self, *cmd):
        log = open(os.path.join(self.dir, '%s-%d.log' % (cmd[0], len(self.procs))), 'w')
        p = subprocess.Popen(['/usr/bin/' + cmd[0]] + list(cmd[1:]), stdout=log,
                             stderr=subprocess.STDOUT, start_new_session=True)
        self.procs.append(p)
        return p

    def stop(self):
        for p in self.procs:
            try:
                os.killpg(p.pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
            p.wait()


def children(pid):
    """The processes `pid` started, from any of its threads (a worker runs a run in a thread)."""
    found = []
    try:
        for t in os.listdir('/proc/%d/task' % pid):
            with open('/proc/%d/task/%s/children' % (pid, t)) as f:
                found += [int(c) for c in f.read().split()]
    except OSError:
        pass
    return found


def check_dask(tmp, cluster):
    """The slow sweep on the cluster: the local run's results, bit for bit, from both workers."""
    want = reference(tmp)
    out = os.path.join(tmp, 'dask')
    p = sweep([slow_sweep(tmp), '--out', out, '--scheduler', cluster.address])
    if p.returncode != 0:
        return 'exit %d: %s' % (p.returncode, p.stderr[-500:])
    if without_wall(table(out)) != want:
        return 'the cluster\'s table differs from the local run\'s'
    workers = set()
    for f in os.listdir(os.path.join(out, 'runs')):
        if f.endswith('.json'):
            with open(os.path.join(out, 'runs', f)) as j:
                workers.add(json.load(j)['worker'])
    return '' if len(workers) == 2 else 'the runs came from %s, not both workers' % workers


def check_dead_worker(tmp, cluster):
    """A worker killed (SIGKILL, its run too) while it runs one: no result lost, the same table."""
    want = reference(tmp)
    out = os.path.join(tmp, 'dead')
    proc = subprocess.Popen([PYTHON, SWEEP, '--runner', RUNNER, slow_sweep(tmp), '--out', out,
                             '--scheduler', cluster.address], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, universal_newlines=True)
    victim = cluster.workers[0]
    deadline = time.time() + 120
    while time.time() < deadline and proc.poll() is None and not children(victim.pid):
        time.sleep(0.01)
    running = children(victim.pid)
    if not running:
        proc.kill()
        return 'the worker never ran a run'
    os.killpg(victim.pid, signal.SIGKILL)
    for c in running:
        try:
            os.kill(c, signal.SIGKILL)
        except ProcessLookupError:
            pass
    _, err = proc.communicate(timeout=300)
    if proc.returncode != 0:
        return 'exit %d: %s' % (proc.returncode, err[-500:])
    if without_wall(table(out)) != want:
        return 'with a worker killed the table differs from the local run\'s'
    return ''


def main():
    out = os.path.abspath(sys.argv[1]) if len(sys.argv) > 1 else ''
    if not out:
        print('usage: test/tools/test_sweep.py OUTDIR')
        return 2
    os.makedirs(out, exist_ok=True)
    cases = []

    def case(name, check, *args):
        t0 = time.time()
        try:
            problem = check(*args)
        except Exception as e:  # a check that crashed is a failed case, with its reason
            problem = '%s: %s' % (type(e).__name__, e)
        cases.append((name, time.time() - t0, problem))
        print('%s %s%s' % ('FAIL' if problem else 'ok  ', name,
                           ('\n     ' + problem) if problem else ''), flush=True)

    tmp = tempfile.mkdtemp(prefix='mss-sweep-')
    cluster = None
    try:
        case('a product of two parameters: the runs in order, each scene as asked',
             check_product, tmp)
        case('record takes the keys the runner prints', check_runner_keys, tmp)
        case('ranges, zip, and random draws repeated by their seed', check_ranges, tmp)
        case('bad sweep files are refused naming the key, nothing written', check_refusals, tmp)
        case('a value the scene refuses fails its run with the runner\'s message',
             check_refused_run, tmp)
        case('stopped and started again it runs only what had not finished', check_restart, tmp)
        try:
            cluster = Cluster(tmp)
            problem = ''
        except Exception as e:
            problem = 'the loopback cluster did not start: %s: %s' % (type(e).__name__, e)
        if problem:
            cases.append(('a Dask cluster on loopback', 0.0, problem))
            print('FAIL ' + problem)
        else:
            case('on a Dask cluster: the local run\'s results bit for bit', check_dask, tmp,
                 cluster)
            case('on a Dask cluster: a worker killed mid-run loses no result',
                 check_dead_worker, tmp, cluster)
    finally:
        if cluster is not None:
            cluster.stop()
        shutil.rmtree(tmp, ignore_errors=True)
    return hr.report_cases(os.path.join(out, 'sweep.xml'), 'sweep', cases)


if __name__ == '__main__':
    sys.exit(main())
