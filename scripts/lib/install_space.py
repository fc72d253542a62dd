"""What the tests of the install space share (test/install/test_install_space.py and
test/install/test_downstream.py): the workspace's paths, `catkin_make install` of the package, an
environment like a fresh login's, bash with one setup.bash sourced, and the JUnit cases.
"""
import os
import signal
import subprocess
import sys
import time

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
sys.path.insert(0, os.path.join(ROOT, 'scripts'))
import headless_rviz as hr  # noqa: E402  (report_cases only)

WS = os.path.join(ROOT, '.ws')
INSTALL = os.path.join(WS, 'install')
SHARE = os.path.join(INSTALL, 'share', 'mass_spring_sim')
# Debian's interpreter for catkin: a pyenv python3 first on PATH has no catkin_pkg.
PYTHON_ARGS = ['-DPYTHON_EXECUTABLE=/usr/bin/python3', '-DPython3_EXECUTABLE=/usr/bin/python3']


def catkin_make_install(log):
    """`catkin_make install` in .ws (the install space .ws/install), output to `log`; its code."""
    env = dict(os.environ, PATH='/usr/bin:/bin:' + os.environ.get('PATH', ''), PWD=WS)
    with open(log, 'w') as f:
        return subprocess.call(['catkin_make', 'install', '-j2'] + PYTHON_ARGS, cwd=WS, stdout=f,
                               stderr=subprocess.STDOUT, env=env)


def clean_env(home, port):
    """What a fresh login has: no ROS variables, no devel space; ROS_HOME `home`, a master on
    `port`."""
    os.makedirs(home, exist_ok=True)
    return {'PATH': '/usr/bin:/bin', 'HOME': os.environ.get('HOME', home), 'ROS_HOME': home,
            'ROS_MASTER_URI': 'http://localhost:%d' % port, 'LANG': 'C.UTF-8'}


def shell(script, env, timeout=60, setup=os.path.join(INSTALL, 'setup.bash')):
    """Runs `script` in bash after sourcing `setup` only (the install space's by default);
    returns (rc, stdout+stderr). Past `timeout` s, everything the script started (its own
    process group) is stopped and rc is 124, as timeout(1) gives."""
    full = 'source %s\n%s' % (setup, script)
    proc = subprocess.Popen(['bash', '-c', full], stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, universal_newlines=True, env=env,
                            start_new_session=True)
    try:
        text, _ = proc.communicate(timeout=timeout)
        return proc.returncode, text
    except subprocess.TimeoutExpired:
        pass
    text = ''
    for sig in (signal.SIGTERM, signal.SIGKILL):
        try:
            os.killpg(proc.pid, sig)
        except ProcessLookupError:
            pass
        try:
            text, _ = proc.communicate(timeout=10)
            break
        except subprocess.TimeoutExpired:
            continue
    return 124, (text or '') + '\n[timed out after %d s]' % timeout


class Cases:
    """JUnit cases, each printed as it is recorded: add(name, problem or None, start time)."""

    def __init__(self):
        self.cases = []

    def add(self, name, problem, t0):
        self.cases.append((name, time.time() - t0, problem))
        print('%s %s%s' % ('FAIL' if problem else 'ok  ', name,
                           ('\n     ' + problem) if problem else ''))
        sys.stdout.flush()

    def report(self, path, suite):
        """Writes them to `path`, prints 'N passed, N failed; ...', returns 1 if any failed."""
        return hr.report_cases(path, suite, self.cases)
