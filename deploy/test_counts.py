"""The README's test command's two CI runs, counted (.ci/run): without the Python oracles and then
with them. Reads <logs>/test-bare.log, skips-bare.txt, test-installed.log, skips-installed.txt.
Fails when a test failed, when the bare run's output and its skip file disagree, or when a test
that skipped for a missing tool skips again once the tools are installed."""
import pathlib
import re
import sys

RESULT = re.compile(r"test result: (\w+)\. (\d+) passed; (\d+) failed; (\d+) ignored")
NEEDS = re.compile(r"^SKIPPED: (\S+) (\([^)]*\) )?needs (.*)$")


def counts(log: pathlib.Path):
    passed = failed = ignored = 0
    for m in RESULT.finditer(log.read_text(errors="replace") if log.exists() else ""):
        passed, failed, ignored = passed + int(m[2]), failed + int(m[3]), ignored + int(m[4])
    return passed, failed, ignored


def skips(path: pathlib.Path):
    lines = path.read_text().splitlines() if path.exists() else []
    return sorted(set(lines))


def main(logs: pathlib.Path) -> int:
    bare_log = (logs / "test-bare.log").read_text(errors="replace")
    p, f, i = counts(logs / "test-bare.log")
    bare = skips(logs / "skips-bare.txt")
    needs = [l for l in bare if NEEDS.match(l)]
    others = [l for l in bare if not NEEDS.match(l)]
    print(f"tests, bare python3: {p} passed ({f} failed, {i} ignored); of the passed, {len(needs)} skipped for a missing tool, {len(others)} not judged for another reason")
    for l in bare:
        print("  " + l)
        assert l in bare_log, f"the skip is not in the test command's output: {l}"
    ok = f == 0 and p > 0
    names = sorted({NEEDS.match(l)[1] for l in needs})
    if names:
        p2, f2, i2 = counts(logs / "test-installed.log")
        again = [l for l in skips(logs / "skips-installed.txt") if NEEDS.match(l)]
        print(f"tests, oracles installed: the {len(names)} skipped tests again: {p2} passed ({f2} failed), {len(again)} skipped")
        for l in again:
            print("  still skipped: " + l)
        ok = ok and f2 == 0 and p2 >= len(names) and not again
    print("test counts:", "ok" if ok else "FAILED")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main(pathlib.Path(sys.argv[1])))
