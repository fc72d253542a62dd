#!/usr/bin/python3
"""Counts the test cases in the JUnit XML files under a folder and prints
'N passed, N failed' (and ', N skipped'). Exits 1 if any failed or none ran.

catkin_make run_tests exits 0 even when tests fail, so this is what judges a run. A step that
dies before writing its result must not vanish from the count: `--expect FILE...` names the
result files (relative to the folder) that every run writes, and a missing one is a failed
case; so is a result file with no test case in it (a gtest filter that matched nothing).

  count_results.py FOLDER [--build-failed RC] [--expect FILE...]
"""
import os
import re
import sys
import xml.etree.ElementTree as ET


def reason(problem):
    """What a failed case said, so that a CI log shows why without the XML: gtest puts it in the
    'message' attribute; rosunit puts the message in the element's text, followed by the
    traceback, of which only the innermost place is kept. At most 600 characters."""
    text = (problem.get("message") or problem.text or "").strip()
    lines = [l.strip() for l in text.splitlines() if l.strip()]
    places = [l for l in lines if l.startswith('File "')]
    said = []
    for l in lines:
        if l.startswith('File "'):
            break
        said.append(l)
    out = " | ".join(said[:4])
    if places:  # 'File "/a/b/test_x.py", line 48, in record' -> test_x.py:48
        m = re.match(r'File "([^"]*)", line (\d+)', places[-1])
        if m:
            out += " (at %s:%s)" % (os.path.basename(m.group(1)), m.group(2))
    if not out:
        return ""
    return ": " + (out[:600] + " ..." if len(out) > 600 else out)


def main(folder, build_failed, expected):
    passed = failed = skipped = 0
    failures = []
    for rel in expected:
        if not os.path.isfile(os.path.join(folder, rel)):
            failed += 1
            failures.append("%s: no result file (the step that writes it did not finish)" % rel)
    for root, _dirs, files in os.walk(folder):
        for name in sorted(files):
            if not name.endswith(".xml"):
                continue
            path = os.path.join(root, name)
            try:
                tree = ET.parse(path)
            except ET.ParseError as exc:
                failed += 1
                failures.append("%s: unreadable result file (%s)" % (name, exc))
                continue
            # rostest writes a wrapper file (rostest-*.xml) with one case for the whole launch
            # beside the test's own results (rosunit-*.xml): the wrapper counts only if it failed
            # (the launch itself broke), so that no test is counted twice.
            wrapper = name.startswith("rostest-")
            if next(tree.iter("testcase"), None) is None:
                failed += 1
                failures.append("%s: no test case in it (nothing ran)" % name)
                continue
            for case in tree.iter("testcase"):
                label = "%s.%s" % (case.get("classname", "?"), case.get("name", "?"))
                problem = case.find("failure")
                if problem is None:
                    problem = case.find("error")
                if problem is not None:
                    failed += 1
                    failures.append(label + " (" + name + ")" + reason(problem))
                elif wrapper:
                    continue
                elif case.find("skipped") is not None or case.get("status") == "notrun":
                    skipped += 1
                else:
                    passed += 1
    if build_failed:
        # The build or the test run itself failed: count it, so the run cannot look green.
        failed += 1
        failures.append("building or running the tests (catkin_make run_tests)")
    for f in failures:
        print("FAILED: " + f)
    line = "%d passed, %d failed" % (passed, failed)
    if skipped:
        line += ", %d skipped" % skipped
    print(line)
    return 1 if failed or passed == 0 else 0


if __name__ == "__main__":
    args = sys.argv[1:]
    expected = []
    if "--expect" in args:
        k = args.index("--expect")
        expected = args[k + 1:]
        del args[k:]
    build_rc = 0
    if "--build-failed" in args:
        k = args.index("--build-failed")
        build_rc = int(args[k + 1])
        del args[k:k + 2]
    sys.exit(main(args[0], build_rc != 0, expected))
