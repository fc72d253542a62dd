#!/usr/bin/python3
"""The code's shape, checked (docs/architecture.md, "The code's shape"), as JUnit test cases:

    scripts/check_shape.py [--junit FILE] [--list]

- line_limit: no line of C++ in src/, include/, test/, bench/, fuzz/ longer than 100 columns
  (.clang-format formats to it: `clang-format -i --lines=N:N FILE` mends one line).
- cited_files: every file a C++ comment names (a .md, .h, .cpp, .py, .sh or .cmake) is in the
  repository, so that a reader can follow each citation.
- file_length: no source file in src/ longer than 800 lines.
- function_length: no function in src/ longer than 80 lines, except those listed in LONG below,
  none of which may grow; an entry that is longer than its function, or whose function is gone
  or within the limit, fails too, so that the list shrinks with the code. --list prints the
  lengths as the check measures them.

A function, as measured: a definition that starts in column 0 and ends at the next line that is
'}' alone in column 0 (the project's layout, Google style: namespaces are not indented), from
its first line to its last.
"""
import argparse
import os
import re
import subprocess
import sys
from xml.sax.saxutils import escape, quoteattr

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
CODE_DIRS = ("src", "include", "test", "bench", "fuzz")
MAX_COLUMNS = 100
MAX_FUNCTION_LINES = 80
MAX_FILE_LINES = 800
# The functions over the limit, at their lengths: they may shrink, not grow. None is left; a new
# one needs a reason written beside its entry.
LONG = {}
CITED = re.compile(r"(?<![\w/.-])([\w./-]*[\w-]\.(?:md|h|cpp|py|sh|cmake))\b")
DEFINITION_EXCLUDED = re.compile(
    r"(//|#|namespace|struct|class|enum|union|\}|using|extern|static_assert|typedef)")


def repository_files():
    out = subprocess.run(["git", "ls-files", "--cached", "--others", "--exclude-standard"],
                         cwd=ROOT, stdout=subprocess.PIPE, universal_newlines=True, check=True)
    return [f for f in out.stdout.split("\n") if f and os.path.exists(os.path.join(ROOT, f))]


def code_files(files):
    return [f for f in files
            if f.split("/")[0] in CODE_DIRS and re.search(r"\.(h|cpp)$", f)]


def read_lines(path):
    with open(os.path.join(ROOT, path), encoding="utf-8") as f:
        return f.read().split("\n")


def long_lines(files):
    return ["%s:%d: %d columns" % (f, n, len(line))
            for f in code_files(files)
            for n, line in enumerate(read_lines(f), 1) if len(line) > MAX_COLUMNS]


def missing_citations(files):
    known = set(files)
    out = []
    for f in code_files(files):
        for n, line in enumerate(read_lines(f), 1):
            comment = line.find("//")
            if comment < 0:
                continue
            for cited in CITED.findall(line[comment:]):
                if "/" in cited:
                    found = any(k == cited or k.endswith("/" + cited) for k in known)
                else:
                    found = any(os.path.basename(k) == cited for k in known)
                if not found:
                    out.append("%s:%d: cites %s, which is not in the repository" % (f, n, cited))
    return out


def long_files(files):
    out = []
    for f in code_files(files):
        if f.startswith("src/"):
            n = len(read_lines(f)) - 1  # the text ends with a newline
            if n > MAX_FILE_LINES:
                out.append("%s: %d lines (at most %d)" % (f, n, MAX_FILE_LINES))
    return out


def functions(path):
    """[(name, first line, length)] of the definitions in `path`, measured as the docstring says."""
    lines = read_lines(path)
    out = []
    i = 0
    while i < len(lines):
        line = lines[i]
        if line and not line[0].isspace() and "(" in line and not DEFINITION_EXCLUDED.match(line):
            j = i
            while (j + 1 < len(lines) and j < i + 8 and not lines[j].rstrip().endswith("{")
                   and not lines[j].rstrip().endswith(";")):
                j += 1
            if lines[j].rstrip().endswith("{") and not re.search(r"=\s*\{$", lines[j]):
                k = j + 1
                while k < len(lines) and not lines[k].startswith("}"):
                    k += 1
                name = re.search(r"([\w:~]+)\s*\(", line)
                out.append((name.group(1) if name else line.strip(), i + 1, k - i + 1))
                i = k + 1
                continue
        i += 1
    return out


def long_functions(files):
    out = []
    seen = {}
    for f in code_files(files):
        if not f.startswith("src/") or not f.endswith(".cpp"):
            continue
        for name, first, length in functions(f):
            seen[(f, name)] = max(length, seen.get((f, name), 0))
            allowed = LONG.get((f, name), MAX_FUNCTION_LINES)
            if length > allowed:
                out.append("%s:%d: %s is %d lines (at most %d)" % (f, first, name, length, allowed))
    # The list shrinks with the code: an entry whose function is gone or now within the limit,
    # or shorter than listed, is reported so that the entry is lowered or removed.
    for (f, name), allowed in sorted(LONG.items()):
        length = seen.get((f, name))
        if length is None or length <= MAX_FUNCTION_LINES:
            out.append("%s: %s is listed in LONG (%d) but is %s: remove the entry"
                       % (f, name, allowed, "gone" if length is None else "%d lines" % length))
        elif length < allowed:
            out.append("%s: %s is listed in LONG at %d but is %d lines: lower the entry"
                       % (f, name, allowed, length))
    return out


def junit(cases):
    failed = sum(1 for _, problems in cases if problems)
    body = ['<testsuite name="code_shape" tests="%d" failures="%d">' % (len(cases), failed)]
    for name, problems in cases:
        body.append('  <testcase classname="code_shape" name=%s>' % quoteattr(name))
        if problems:
            body.append('    <failure message=%s>%s</failure>' % (
                quoteattr("%d found" % len(problems)), escape("\n".join(problems))))
        body.append("  </testcase>")
    body.append("</testsuite>")
    return "\n".join(body) + "\n"


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--junit", help="write the result as JUnit XML")
    parser.add_argument("--list", action="store_true", help="print every function's length")
    args = parser.parse_args()
    files = repository_files()
    if args.list:
        rows = [(length, f, name) for f in code_files(files) if f.startswith("src/")
                and f.endswith(".cpp") for name, _, length in functions(f)]
        for length, f, name in sorted(rows, reverse=True):
            print("%4d  %s  %s" % (length, f, name))
        return 0
    cases = [("line_limit", long_lines(files)), ("cited_files", missing_citations(files)),
             ("file_length", long_files(files)), ("function_length", long_functions(files))]
    for name, problems in cases:
        print("[shape] %s: %s" % (name, "ok" if not problems else "%d found" % len(problems)))
        for p in problems[:20]:
            print("  " + p)
    if args.junit:
        os.makedirs(os.path.dirname(os.path.abspath(args.junit)), exist_ok=True)
        with open(args.junit, "w", encoding="utf-8") as f:
            f.write(junit(cases))
    return 1 if any(problems for _, problems in cases) else 0


if __name__ == "__main__":
    sys.exit(main())
