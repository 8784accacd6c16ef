#!/usr/bin/env python3
"""Function lengths outside the tests (issue 24): no function over 80 lines, no program's main over 60.

Usage: check_functions.py SOURCE_DIR        checks the C++ sources git tracks (every file when not
                                            a git checkout) outside tests/ and the modules' tests/
                                            folders (where the fuzz targets and benchmarks are too)
       check_functions.py --self-test       checks that a synthetic tree's long function and long
                                            main are caught and its braces in strings, comments
                                            and raw strings are not counted

A function is a brace block whose head ends in ')' (with const, override, noexcept, a trailing
return type or a constructor's initialiser list) outside any other function; lambdas and blocks
inside a function count towards it. Its length is the lines from the opening brace's line to the
closing one's. The parser is a scanner, not a compiler: it strips comments, string, character and
raw-string literals before it counts braces, which is what the project's code needs.
"""
import os
import re
import subprocess
import sys
import tempfile

MAX_FUNCTION_LINES = 80
MAX_MAIN_LINES = 60
SOURCE_SUFFIXES = (".cpp", ".hpp", ".h", ".cc")


def strip_literals(src):
    """src with comments and literals emptied, newlines kept (so that line numbers stay)."""
    out, i, n = [], 0, len(src)
    while i < n:
        c = src[i]
        if src.startswith("//", i):
            j = src.find("\n", i)
            i = n if j < 0 else j
            continue
        if src.startswith("/*", i):
            j = src.find("*/", i + 2)
            j = n if j < 0 else j + 2
            out.append("\n" * src.count("\n", i, j))
            i = j
            continue
        if c == "R" and (i == 0 or not (src[i - 1].isalnum() or src[i - 1] == "_")):
            m = re.match(r'R"([^(\s"]*)\(', src[i:i + 24])
            if m:
                end = ")" + m.group(1) + '"'
                j = src.find(end, i + m.end())
                j = n if j < 0 else j + len(end)
                out.append('""' + "\n" * src.count("\n", i, j))
                i = j
                continue
        # a quote; a ' after a digit is a digit separator (1'000), not a character literal
        if c == '"' or (c == "'" and not (i > 0 and src[i - 1].isalnum())):
            j = i + 1
            while j < n and src[j] != c and src[j] != "\n":
                j += 2 if src[j] == "\\" else 1
            out.append(c + c)
            i = j + 1
            continue
        out.append(c)
        i += 1
    return "".join(out)


FUNCTION_HEAD = re.compile(r"\)\s*(const|override|noexcept|final|mutable|->[^;{}]*|\s)*$")
INITIALISER_HEAD = re.compile(r"\)\s*:[^;{}]*$")
SCOPE_HEAD = re.compile(r"\b(namespace|class|struct|enum|union)\b[^;{}()]*$")
NAME = re.compile(r"([A-Za-z_][\w:~]*)\s*\([^()]*(\([^()]*\)[^()]*)*\)[^()]*$")


def functions(src):
    """(first line, lines, name) of every function in src (stripped of literals)."""
    found, stack, line = [], [], 1
    for i, ch in enumerate(src):
        if ch == "\n":
            line += 1
        elif ch == "{":
            head = src[max(0, i - 400):i]
            kind = "block"
            if not any(k == "function" for k, _, _ in stack):
                if SCOPE_HEAD.search(head):
                    kind = "scope"
                elif FUNCTION_HEAD.search(head.rstrip()) or INITIALISER_HEAD.search(head.rstrip()):
                    kind = "function"
            name = ""
            if kind == "function":
                m = NAME.search(head.rstrip().split(";")[-1].split("}")[-1])
                name = m.group(1) if m else "?"
            stack.append((kind, line, name))
        elif ch == "}" and stack:
            kind, first, name = stack.pop()
            if kind == "function":
                found.append((first, line - first + 1, name))
    return found


def source_files(root):
    try:
        listed = subprocess.run(["git", "ls-files"], cwd=root, capture_output=True, text=True, check=True).stdout.split()
    except (OSError, subprocess.CalledProcessError):
        listed = [os.path.relpath(os.path.join(d, f), root) for d, _, fs in os.walk(root) for f in fs]
    for rel in sorted(listed):
        parts = rel.split(os.sep)
        if not rel.endswith(SOURCE_SUFFIXES) or "tests" in parts:
            continue
        if any(p.startswith("build") or p.startswith(".") for p in parts[:-1]):  # outside git: build trees
            continue
        yield rel


def check(root):
    problems, count, longest = [], 0, (0, "", "")
    for rel in source_files(root):
        with open(os.path.join(root, rel), errors="replace") as f:
            src = strip_literals(f.read())
        for first, lines, name in functions(src):
            count += 1
            where = f"{rel}:{first}"
            if lines > longest[0]:
                longest = (lines, where, name)
            if name == "main" and lines > MAX_MAIN_LINES:
                problems.append(f"FAIL: {where} main is {lines} lines (at most {MAX_MAIN_LINES}: a main reads options and runs an application)")
            elif lines > MAX_FUNCTION_LINES:
                problems.append(f"FAIL: {where} {name} is {lines} lines (at most {MAX_FUNCTION_LINES})")
    return problems, count, longest


def self_test():
    body = lambda n: "".join(f"  x += {k};\n" for k in range(n))
    sample = (
        "#include <string>\n"
        "namespace a { namespace {\n"
        "struct S {\n  int f() const {\n" + body(3) + "    return 1;\n  }\n};\n"
        "}  // namespace\n"
        "// a comment with { braces { that must not count\n"
        "int long_one(int x) {\n" + body(80) + "  return x;\n}\n"
        "std::string quoted(int x) {\n  const char* s = \"}}}{\"; char c = '{'; (void)c;\n"
        "  std::string r = R\"js(function() { return 1; } }})js\";\n  auto l = [&]() { return x; };\n" + body(70) +
        "  return s + r + std::to_string(l() + 1'000);\n}\n"
        "S::S(int v) : v_(v) {\n" + body(5) + "}\n"
        "}  // namespace a\n"
        "int main(int argc, char** argv) {\n" + body(60) + "  return argc;\n}\n")
    with tempfile.TemporaryDirectory() as d:
        with open(os.path.join(d, "sample.cpp"), "w") as f:
            f.write(sample)
        problems, count, _ = check(d)
    for p in problems:
        print(p)
    expected = [("long_one", 83), ("main", 63)]
    caught = [(e, n) for e, n in expected if any(f" {e} is {n} lines" in p for p in problems)]
    ok = len(caught) == len(expected) and len(problems) == len(expected) and count == 5
    print(f"check_functions --self-test: {len(caught)} of {len(expected)} long functions caught, "
          f"{len(problems)} reported, {count} functions found (5 expected)")
    return 0 if ok else 1


def main(argv):
    if argv[1:] == ["--self-test"]:
        return self_test()
    if len(argv) != 2 or not os.path.isdir(argv[1]):
        print(__doc__, file=sys.stderr)
        return 2
    problems, count, longest = check(argv[1])
    for p in problems:
        print(p)
    print(f"check_functions: {count} functions checked outside the tests, the longest {longest[0]} lines "
          f"({longest[2]}, {longest[1]}); {len(problems)} problem(s)")
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
