#!/usr/bin/python3
"""A package that builds on ours: test/downstream/mass_spring_sim_consumer, copied into a fresh
catkin workspace and built there with catkin_make over the install space alone (only
.ws/install/setup.bash sourced; `catkin_make install` first if there is none), with the flags a
user's workspace has by default, after catkin_lint -W2 found nothing in it. Then its programs run:
the core alone (a scene built in code, stepped, checked against closed forms and across threads
and instruction-set levels), and the C++ and Python clients of the messages and services against
the node started from the install space. One JUnit case per check:

    test/install/test_downstream.py OUTDIR

Writes OUTDIR/downstream.xml and the logs beside it. Uses its own ROS master on port 11398 and
ROS_HOME in OUTDIR. The workspace is a temporary directory, removed at the end.
"""
import json
import os
import re
import shutil
import signal
import sys
import tempfile
import time

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
sys.path.insert(0, os.path.join(ROOT, 'scripts', 'lib'))
from install_space import (INSTALL, WS, Cases, catkin_make_install,  # noqa: E402
                           clean_env, shell)

PACKAGE = 'mass_spring_sim_consumer'
SOURCE = os.path.join(ROOT, 'test', 'downstream', PACKAGE)
PORT = 11398
# Instruction-set flags: what a package that uses ours must not be made to compile with.
ISA_FLAG = re.compile(r'(?:^|\s)(-march=\S+|-mtune=\S+|-mavx\S*|-msse\S*|-mfma|-mbmi\S*|'
                      r'-mpopcnt|-mf16c|-mlzcnt)')


def tail(text, n=1500):
    return text if len(text) <= n else '...' + text[-n:]


def program_problem(name, rc, output):
    """None if `name` exited with 0, else what went wrong: its failed checks first (the first line
    is what the summary of a run shows), then its output."""
    if rc == 0:
        return None
    failed = [l for l in output.splitlines() if l.startswith('FAIL')]
    if rc is None:
        how = 'did not run (no exit code)'
    elif rc == 124:
        how = 'timed out'
    elif rc < 0 or rc > 128:  # a signal, as Python or as bash reports it
        sig = -rc if rc < 0 else rc - 128
        try:
            how = 'was killed by %s' % signal.Signals(sig).name
        except ValueError:
            how = 'was killed by signal %d' % sig
    else:
        how = 'exited with %s' % rc
    return '%s %s%s\n%s' % (name, how, ': ' + '; '.join(failed) if failed else '', tail(output))


def main_workspace_ignores_it():
    """The packages catkin_make finds in the main workspace (catkin_pkg's crawl, the one catkin
    runs): mass_spring_sim only, although .ws/src/mass_spring_sim/test/downstream holds a
    package.xml. None if so, else the problem."""
    from catkin_pkg.packages import find_packages
    src = os.path.join(WS, 'src')
    if not os.path.isdir(src):
        return 'no %s: run scripts/setup.sh first' % src
    found = sorted(p.name for p in find_packages(src).values())
    return None if found == ['mass_spring_sim'] else 'catkin finds %s in .ws/src' % found


def flags_problems(build):
    """What is wrong with the flags the consumer was compiled with: an instruction-set flag, a
    build type set, mass_spring_sim found elsewhere than in the install space."""
    problems = []
    try:
        with open(os.path.join(build, 'compile_commands.json')) as f:
            commands = json.load(f)
    except (OSError, ValueError) as e:
        return ['no compile_commands.json: %s' % e]
    sources = sorted(os.path.basename(c['file']) for c in commands)
    if sources != ['free_fall.cpp', 'service_client.cpp']:
        problems.append('compiled %s, expected free_fall.cpp and service_client.cpp' % sources)
    for c in commands:
        flags = ISA_FLAG.findall(c.get('command', ' '.join(c.get('arguments', []))))
        if flags:
            problems.append('%s compiled with %s' % (os.path.basename(c['file']), ' '.join(flags)))
    cache = {}
    with open(os.path.join(build, 'CMakeCache.txt')) as f:
        for line in f:
            m = re.match(r'([A-Za-z_0-9]+):[A-Z]+=(.*)', line.strip())
            if m:
                cache[m.group(1)] = m.group(2)
    if cache.get('CMAKE_BUILD_TYPE', ''):
        problems.append('CMAKE_BUILD_TYPE is %r, not the default (empty)'
                        % cache['CMAKE_BUILD_TYPE'])
    found = cache.get('mass_spring_sim_DIR', '')
    if not os.path.realpath(found).startswith(os.path.realpath(INSTALL) + os.sep):
        problems.append('mass_spring_sim found in %r, not in .ws/install' % found)
    return problems


# The node from the install space, paused on the shipped cloth, then each client against it.
# Each client's output and exit code go to files in ROS_HOME; the node's executable is printed.
RUN_CLIENTS = r'''
cd "$ROS_HOME"
trap 'kill -INT $node $core 2>/dev/null; wait' EXIT
roscore -p %(port)d > roscore.log 2>&1 &
core=$!
for i in $(seq 1 60); do rostopic list > /dev/null 2>&1 && break; sleep 0.25; done
rosrun mass_spring_sim mass_spring_node _start_paused:=true > node.log 2>&1 &
node=$!
for i in $(seq 1 80); do
  rosservice list 2>/dev/null | grep -q /mass_spring_node/step && break; sleep 0.25
done
echo "exe: $(readlink -f /proc/$node/exe)"
echo "up: $(date +%%s.%%N)"
for client in "cpp_client service_client" "py_client service_client.py"; do
  set -- $client
  start=$(date +%%s.%%N)
  timeout 60 rosrun %(pkg)s $2 > $1.log 2>&1; echo $? > $1.rc
  echo "$start $(date +%%s.%%N)" > $1.time
done
'''


def read(path):
    try:
        with open(path) as f:
            return f.read()
    except OSError:
        return ''


def client_case(case, home, name, case_name):
    """The case of one client: its exit code, output and time, as RUN_CLIENTS left them."""
    rc = read(os.path.join(home, name + '.rc')).strip()
    rc = int(rc) if re.match(r'-?[0-9]+$', rc) else None
    try:
        start, end = (float(t) for t in read(os.path.join(home, name + '.time')).split())
        seconds = end - start
    except ValueError:
        seconds = 0.0
    case(case_name, program_problem(name, rc, read(os.path.join(home, name + '.log'))),
         time.time() - seconds)


def catkin_make(ws, env, log, args):
    """catkin_make in `ws` with Debian's python and `args`; (rc, output), the output in `log`."""
    rc, text = shell('cd %s && catkin_make -j2 %s -DPYTHON_EXECUTABLE=/usr/bin/python3 '
                     '-DPython3_EXECUTABLE=/usr/bin/python3' % (ws, args), env, timeout=600)
    with open(log, 'w') as f:
        f.write(text)
    return rc, text


def build_and_check(ws, out, case):
    """The consumer copied into `ws` and built there; False if it did not build."""
    t0 = time.time()
    copy = os.path.join(ws, 'src', PACKAGE)
    shutil.copytree(SOURCE, copy, symlinks=True)
    env = clean_env(os.path.join(out, 'downstream-home'), PORT)
    # Like scripts/catkin_lint.py for ours: errors, warnings and notices.
    rc, text = shell('catkin_lint --offline -W2 %s' % copy, env)
    case('consumer_catkin_lint', None if rc == 0 else 'catkin_lint -W2 on %s: %s'
         % (PACKAGE, '; '.join(l for l in text.splitlines() if PACKAGE + ':' in l) or tail(text)),
         t0)

    t0 = time.time()
    log = os.path.join(out, 'downstream-build.log')
    rc, text = catkin_make(ws, env, log, '-DCMAKE_EXPORT_COMPILE_COMMANDS=ON')
    case('consumer_builds', None if rc == 0 else 'catkin_make of %s failed (%s):\n%s'
         % (PACKAGE, log, tail(text)), t0)
    if rc != 0:
        return False
    t0 = time.time()
    problems = flags_problems(os.path.join(ws, 'build'))
    case('default_flags_from_install_space', '\n'.join(problems) or None, t0)
    return True


def run_programs(ws, out, case):
    env = clean_env(os.path.join(out, 'downstream-home'), PORT)
    setup = os.path.join(ws, 'devel', 'setup.bash')
    t0 = time.time()
    exe = os.path.join(ws, 'devel', 'lib', PACKAGE, 'free_fall')
    rc, text = shell('ldd %s' % exe, env, setup=setup)
    core = [l for l in text.splitlines() if 'libmass_spring_core' in l]
    where = core[0].split('=>')[-1].split('(')[0].strip() if core else ''
    case('links_the_core_from_install',
         None if rc == 0 and where.startswith(os.path.realpath(INSTALL) + os.sep)
         else 'free_fall does not link libmass_spring_core from .ws/install: ' + tail(text), t0)

    t0 = time.time()
    rc, text = shell('rosrun %s free_fall' % PACKAGE, env, setup=setup, timeout=120)
    with open(os.path.join(out, 'downstream-free_fall.log'), 'w') as f:
        f.write(text)
    case('core_scene_in_code', program_problem('free_fall', rc, text), t0)

    t0 = time.time()
    home = env['ROS_HOME']
    for name in ('cpp_client', 'py_client'):
        for suffix in ('.rc', '.log', '.time'):
            if os.path.exists(os.path.join(home, name + suffix)):
                os.remove(os.path.join(home, name + suffix))
    rc, text = shell(RUN_CLIENTS % {'port': PORT, 'pkg': PACKAGE}, env, setup=setup,
                     timeout=240)
    exe = [l[5:] for l in text.splitlines() if l.startswith('exe: ')]
    up = [float(l[4:]) for l in text.splitlines() if re.match(r'up: [0-9.]+$', l)]
    if up:  # the node's case lasts until its services are up, the clients' cases after
        t0 += time.time() - up[0]
    case('node_from_install',
         None if exe and exe[0].startswith(os.path.realpath(INSTALL) + os.sep)
         else 'the node did not run from .ws/install (%s):\n%s'
         % (exe[0] if exe else 'none', tail(text + read(os.path.join(home, 'node.log')))), t0)
    client_case(case, home, 'cpp_client', 'cpp_messages_and_services')
    client_case(case, home, 'py_client', 'python_messages_and_services')

    # A rostest from the install space: the consumer's test/clients.test starts the installed
    # node and runs the Python client's checks as a unittest case (rostest's own master).
    t0 = time.time()
    rc, text = shell('rostest %s clients.test' % PACKAGE, env, setup=setup, timeout=240)
    with open(os.path.join(out, 'downstream-rostest.log'), 'w') as f:
        f.write(text)
    case('rostest_from_install', None if rc == 0 and 'RESULT: SUCCESS' in text
         else 'rostest %s clients.test: exit %d:\n%s' % (PACKAGE, rc, tail(text)), t0)


def native_build(out, case):
    """free_fall built again for this CPU (-march=native: Eigen's AVX-512 alignment) and run:
    the arrays it copies and frees came from the core and the other way round; before the core's
    3 x N arrays were Eigen::DontAlign (unaligned.h) this aborted in World::~World."""
    t0 = time.time()
    ws = tempfile.mkdtemp(prefix='mss_downstream_native_')
    try:
        shutil.copytree(SOURCE, os.path.join(ws, 'src', PACKAGE), symlinks=True)
        env = clean_env(os.path.join(out, 'downstream-home'), PORT)
        log = os.path.join(out, 'downstream-native-build.log')
        rc, text = catkin_make(ws, env, log, 'free_fall -DCMAKE_CXX_FLAGS=-march=native')
        if rc != 0:
            case('core_scene_in_code_built_for_this_cpu', 'catkin_make with -march=native failed '
                 '(%s):\n%s' % (log, tail(text)), t0)
            return
        rc, text = shell('rosrun %s free_fall' % PACKAGE, env,
                         setup=os.path.join(ws, 'devel', 'setup.bash'), timeout=120)
        with open(os.path.join(out, 'downstream-native-free_fall.log'), 'w') as f:
            f.write(text)
        case('core_scene_in_code_built_for_this_cpu', program_problem('free_fall', rc, text), t0)
    finally:
        shutil.rmtree(ws, ignore_errors=True)


def main():
    out = os.path.abspath(sys.argv[1]) if len(sys.argv) > 1 else ''
    if not out:
        print('usage: test/install/test_downstream.py OUTDIR')
        return 2
    os.makedirs(out, exist_ok=True)
    cases = Cases()
    case = cases.add
    xml = os.path.join(out, 'downstream.xml')

    t0 = time.time()
    case('main_workspace_ignores_it', main_workspace_ignores_it(), t0)

    # test_install_space.py, just before in scripts/test.sh, makes the install space afresh.
    t0 = time.time()
    if os.path.exists(os.path.join(INSTALL, 'setup.bash')):
        case('main_install_space', None, t0)
    else:
        log = os.path.join(out, 'downstream-install.log')
        rc = catkin_make_install(log)
        case('main_install_space', None if rc == 0 else 'catkin_make install failed (%s)' % log,
             t0)
        if rc != 0:
            return cases.report(xml, 'downstream')

    ws = tempfile.mkdtemp(prefix='mss_downstream_ws_')
    try:
        if build_and_check(ws, out, case):
            run_programs(ws, out, case)
            native_build(out, case)
    finally:
        shutil.rmtree(ws, ignore_errors=True)
    return cases.report(xml, 'downstream')


if __name__ == '__main__':
    sys.exit(main())
