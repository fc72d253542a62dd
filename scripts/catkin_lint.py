#!/usr/bin/python3
"""catkin_lint on this package at its strictest level (-W2: errors, warnings and notices), as one
JUnit test case, so that CI fails when catkin_lint reports anything.

    scripts/catkin_lint.py [--junit FILE]

The package is checked through a symlink named mass_spring_sim in a scratch directory: catkin_lint
wants the package's directory to carry the package's name (a checkout may be called anything),
and the workspace .ws/ inside the checkout, which links the package again, is skipped so that the
package is checked once.

CMakeLists.txt ignores UNINSTALLED_SCRIPT for the whole package (catkin_lint offers no narrower
pragma for it). To keep that precise, this script also asks catkin_lint for the messages it
ignored and fails if an ignored uninstalled script lies outside scripts/ and bench/, where the
checkout's tools live.
"""
import argparse
import os
import re
import shutil
import subprocess
import sys
import tempfile
import xml.etree.ElementTree as ET
from xml.sax.saxutils import escape, quoteattr

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
PACKAGE = "mass_spring_sim"
TOOL_DIRS = ("scripts/", "bench/")
LEVELS = ("error", "warning", "notice")


def lint(path, show_ignored):
    """Runs catkin_lint and returns (exit code, [(level, id, location, text)], stderr)."""
    cmd = ["catkin_lint", "--offline", "-W2", "--xml", "--skip-path", "/.ws/", path]
    if show_ignored:
        cmd.insert(1, "--show-ignored")
    env = dict(os.environ)
    env["PATH"] = "/usr/bin:/bin:" + env.get("PATH", "")
    proc = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                          universal_newlines=True, env=env)
    messages = []
    try:
        root = ET.fromstring(proc.stdout)
    except ET.ParseError:
        return proc.returncode, None, proc.stderr + proc.stdout
    for elem in root:
        if elem.tag not in LEVELS:
            continue
        loc = elem.find("location")
        where = ""
        if loc is not None and loc.findtext("file"):
            where = loc.findtext("file")
            if loc.findtext("line"):
                where += "(%s)" % loc.findtext("line")
        messages.append((elem.tag, elem.findtext("id", ""), where, elem.findtext("text", "")))
    return proc.returncode, messages, proc.stderr


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--junit", help="write the result as a one-case JUnit XML file")
    args = parser.parse_args()

    scratch = tempfile.mkdtemp(prefix="mss_catkin_lint_")
    problems = []
    try:
        link = os.path.join(scratch, PACKAGE)
        os.symlink(ROOT, link)
        rc, reported, err = lint(link, show_ignored=False)
        if reported is None:
            problems.append("catkin_lint failed (exit %d): %s" % (rc, err.strip()))
        else:
            problems += ["%s: %s%s: %s" % (lvl, where + ": " if where else "", mid, text)
                         for lvl, mid, where, text in reported]
            if rc != 0 and not reported:
                problems.append("catkin_lint exited with %d: %s" % (rc, err.strip()))
            _, everything, err2 = lint(link, show_ignored=True)
            if everything is None:
                problems.append("catkin_lint --show-ignored failed: %s" % err2.strip())
            else:
                ignored = [m for m in everything if m not in reported]
                for _lvl, mid, _where, text in ignored:
                    if mid != "UNINSTALLED_SCRIPT":
                        continue  # an ignore_once pragma, next to the line it concerns
                    m = re.search(r"file '([^']+)'", text)
                    name = m.group(1) if m else text
                    if not name.startswith(TOOL_DIRS):
                        problems.append("UNINSTALLED_SCRIPT (ignored in CMakeLists.txt, but not a "
                                        "checkout tool under %s): %s"
                                        % (" or ".join(TOOL_DIRS), text))
                print("[catkin_lint] %d problems; %d ignored by the pragmas in CMakeLists.txt "
                      "and cmake/" % (len(reported), len(ignored)))
    finally:
        shutil.rmtree(scratch, ignore_errors=True)

    for p in problems:
        print("[catkin_lint] " + p)
    if args.junit:
        os.makedirs(os.path.dirname(os.path.abspath(args.junit)), exist_ok=True)
        body = ""
        if problems:
            body = '<failure message=%s>%s</failure>' % (
                quoteattr("catkin_lint -W2 reported %d problems" % len(problems)),
                escape("\n".join(problems)))
        with open(args.junit, "w") as f:
            f.write('<?xml version="1.0" encoding="UTF-8"?>\n'
                    '<testsuite name="catkin_lint" tests="1" failures="%d" errors="0">'
                    '<testcase classname="mass_spring_sim.lint" name="catkin_lint">%s</testcase>'
                    '</testsuite>\n' % (1 if problems else 0, body))
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
