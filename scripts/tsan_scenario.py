#!/usr/bin/python3
"""The node's threads under ThreadSanitizer (run by scripts/tsan.sh): a private roscore, the
instrumented mass_spring_node on test/tsan/tsan_cloth.yaml (two step threads; the client's
~load_scene alternates it with tsan_cloth_rope.yaml, two OpenMP threads), the load of
test/tsan/tsan_client.py for SECONDS seconds, then SIGINT. Writes JUnit cases to
RESULTS/tsan-node.xml:

  node_under_load   every service answered during the load and the node still answers after it
  no_tsan_reports   the node printed no "WARNING: ThreadSanitizer" (suppressions: scripts/tsan.supp)
  clean_exit        after SIGINT the node exits with 0 within the time limit (TSan's exit code
                    is 66 when it reported anything)
  archer_active     (with --archer) libarcher announced itself: the OpenMP runtime ran, with
                    the annotations TSan needs for it

    tsan_scenario.py --node BIN --work DIR --results DIR [--seconds 20]

The caller has sourced the catkin devel space (the client imports this package's messages).
"""
import argparse
import json
import os
import re
import signal
import socket
import subprocess
import sys
import time
from xml.sax.saxutils import escape, quoteattr

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SCENE = os.path.join(ROOT, 'test', 'tsan', 'tsan_cloth.yaml')  # fast path, its own threads
SCENE_GENERAL = os.path.join(ROOT, 'test', 'tsan', 'tsan_cloth_rope.yaml')  # OpenMP
CLIENT = os.path.join(ROOT, 'test', 'tsan', 'tsan_client.py')
SUPPRESSIONS = os.path.join(ROOT, 'scripts', 'tsan.supp')
REPORT = 'WARNING: ThreadSanitizer'


def free_port():
    with socket.socket() as s:
        s.bind(('127.0.0.1', 0))
        return s.getsockname()[1]


def wait_for_master(env, timeout):
    deadline = time.time() + timeout
    while time.time() < deadline:
        rc = subprocess.call(['/usr/bin/python3', '-c',
                              'import rosgraph, sys; sys.exit(0 if rosgraph.is_master_online() '
                              'else 1)'], env=env, stdout=subprocess.DEVNULL,
                             stderr=subprocess.DEVNULL)
        if rc == 0:
            return True
        time.sleep(0.5)
    return False


def stop(proc, sig, timeout):
    """Sends `sig` to the process group of `proc`; waits; kills it if still there. Returns
    (exit code or None if it had to be killed, seconds it took)."""
    t0 = time.time()
    if proc.poll() is None:
        try:
            os.killpg(proc.pid, sig)
        except ProcessLookupError:
            pass
    try:
        rc = proc.wait(timeout=timeout)
        return rc, time.time() - t0
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()
        return None, time.time() - t0


def reports_in(log_text):
    """The TSan reports of a log, each as its first lines (the kind and the two stacks' tops)."""
    blocks = log_text.split('==================\n')
    found = []
    for b in blocks:
        if REPORT in b:
            lines = [ln for ln in b.splitlines() if ln.strip()]
            found.append('\n'.join(lines[:24]))
    return found


def junit(path, suite, cases, system_out):
    failures = sum(1 for _, msg, _ in cases if msg)
    with open(path, 'w') as f:
        f.write('<?xml version="1.0" encoding="UTF-8"?>\n')
        f.write('<testsuite name=%s tests="%d" failures="%d" errors="0">\n'
                % (quoteattr(suite), len(cases), failures))
        for name, msg, detail in cases:
            f.write('  <testcase classname="mass_spring_sim.tsan" name=%s>' % quoteattr(name))
            if msg:
                f.write('<failure message=%s>%s</failure>' % (quoteattr(msg), escape(detail)))
            f.write('</testcase>\n')
        f.write('  <system-out>%s</system-out>\n</testsuite>\n' % escape(system_out))


def main():
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--node', required=True, help='the instrumented mass_spring_node')
    ap.add_argument('--work', required=True, help='directory for logs, ROS_HOME and state files')
    ap.add_argument('--results', required=True, help='directory of the JUnit file')
    ap.add_argument('--seconds', type=float, default=20.0, help='length of the load')
    ap.add_argument('--archer', default='', help='libarcher.so (OpenMP annotations for TSan)')
    ap.add_argument('--wrapper', default='', help='command the node runs under (e.g. setarch)')
    args = ap.parse_args()

    os.makedirs(args.work, exist_ok=True)
    os.makedirs(args.results, exist_ok=True)
    env = dict(os.environ)
    env['PATH'] = '/usr/bin:/bin:' + env.get('PATH', '')
    env['ROS_MASTER_URI'] = 'http://127.0.0.1:%d' % free_port()
    env['ROS_HOME'] = os.path.join(args.work, 'ros_home')
    env['ROS_LOG_DIR'] = os.path.join(args.work, 'ros_home', 'log')
    env.pop('ROS_IP', None)
    env['ROS_HOSTNAME'] = '127.0.0.1'
    os.makedirs(env['ROS_HOME'], exist_ok=True)
    node_log = os.path.join(args.work, 'node.log')
    client_log = os.path.join(args.work, 'client.log')
    summary_file = os.path.join(args.work, 'client_summary.json')
    if os.path.exists(summary_file):
        os.remove(summary_file)

    node_env = dict(env)
    # scripts/tsan.sh sets TSAN_OPTIONS (the same for every run); alone, this script uses its
    # own: every report printed (halt_on_error=0), exit code 66 when there was one, reports on
    # the node's stderr (node.log); ignore_noninstrumented_modules: see scripts/tsan.supp.
    node_env['TSAN_OPTIONS'] = os.environ.get('TSAN_OPTIONS') or (
        'suppressions=%s:print_suppressions=1:halt_on_error=0:exitcode=66:'
        'ignore_noninstrumented_modules=1:second_deadlock_stack=1:history_size=4' % SUPPRESSIONS)
    if args.archer:
        node_env['OMP_TOOL_LIBRARIES'] = args.archer
        node_env['ARCHER_OPTIONS'] = 'verbose=1'

    cases = []
    out = []
    roscore = subprocess.Popen(['roscore', '-p', env['ROS_MASTER_URI'].rsplit(':', 1)[1]],
                               env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                               stdin=subprocess.DEVNULL, start_new_session=True)
    node = None
    client = None
    try:
        if not wait_for_master(env, 60.0):
            junit(os.path.join(args.results, 'tsan-node.xml'), 'tsan_node',
                  [('roscore', 'the private roscore did not start', '')], '')
            return 1
        with open(node_log, 'w') as log:
            node = subprocess.Popen(
                args.wrapper.split() + [
                    args.node, '__name:=mass_spring_node', '_scene:=' + SCENE, '_outer_step:=0.01',
                    '_state_rate:=50', '_markers_rate:=10', '_interaction_rate:=10',
                    '_state_dir:=' + env['ROS_HOME']],
                env=node_env, stdout=log, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                start_new_session=True)
        t0 = time.time()
        with open(client_log, 'w') as log:
            client = subprocess.Popen(['/usr/bin/python3', CLIENT, str(args.seconds),
                                       summary_file, SCENE, SCENE_GENERAL],
                                      env=env, stdout=log, stderr=subprocess.STDOUT,
                                      stdin=subprocess.DEVNULL, start_new_session=True)
            client_rc = client.wait(timeout=args.seconds + 240.0)
        load_s = time.time() - t0
        summary = {}
        if os.path.exists(summary_file):
            with open(summary_file) as f:
                summary = json.load(f)
        out.append('client: exit %s after %.1f s (load %.0f s): %s'
                   % (client_rc, load_s, args.seconds, json.dumps(summary, sort_keys=True)))
        if node.poll() is not None:
            msg = 'the node ended during the load (exit %s)' % node.returncode
        elif client_rc != 0:
            msg = ('the client failed (exit %s): never answered %s, never succeeded %s, step '
                   'paths not seen %s, alive after: %s' % (
                       client_rc, summary.get('never_answered'), summary.get('never_succeeded'),
                       summary.get('step_paths_missing'), summary.get('alive_after')))
        else:
            msg = ''
        with open(client_log, errors='replace') as f:
            client_tail = ''.join(f.readlines()[-40:])
        cases.append(('node_under_load', msg, client_tail))

        rc, took = stop(node, signal.SIGINT, 90.0)
        out.append('node: exit %s, %.1f s after SIGINT' % (rc, took))
        if rc is None:
            msg = 'the node was still running %.0f s after SIGINT (killed)' % took
        elif rc == 66:
            msg = 'the node exited with 66: ThreadSanitizer reported races'
        elif rc != 0:
            msg = 'the node exited with %s after SIGINT' % rc
        else:
            msg = ''
        cases.append(('clean_exit', msg, ''))
    except subprocess.TimeoutExpired:
        cases.append(('node_under_load', 'the client did not finish in time', ''))
    finally:
        if client is not None and client.poll() is None:
            stop(client, signal.SIGKILL, 10.0)
        if node is not None and node.poll() is None:
            stop(node, signal.SIGKILL, 10.0)
        stop(roscore, signal.SIGINT, 30.0)

    with open(node_log, errors='replace') as f:
        text = f.read()
    reports = reports_in(text)
    matched = re.findall(r'^ThreadSanitizer: Matched \d+ suppressions.*?(?=\n\n|\Z)', text,
                         re.M | re.S)
    if matched:
        out.append('suppressed: ' + ' | '.join(m.replace('\n', '; ') for m in matched))
    cases.append(('no_tsan_reports',
                  '%d ThreadSanitizer reports' % len(reports) if reports else '',
                  '\n\n'.join(reports[:10])))
    if args.archer:
        # The OpenMP runtime is not instrumented: without archer's annotations TSan cannot see
        # its barriers, and the threads: 2 step would not be checked honestly.
        cases.append(('archer_active',
                      '' if 'Archer detected OpenMP application with TSan' in text else
                      'libarcher.so was not loaded by the OpenMP runtime', ''))
    junit(os.path.join(args.results, 'tsan-node.xml'), 'tsan_node', cases, '\n'.join(out))
    for line in out:
        print('[tsan] ' + line)
    for name, msg, _ in cases:
        print('[tsan] %s: %s' % (name, msg or 'ok'))
    return 1 if any(msg for _, msg, _ in cases) else 0


if __name__ == '__main__':
    sys.exit(main())
