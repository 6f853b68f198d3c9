"""Summarise a py-spy raw profile (``py-spy record -f raw -o FILE --pid PID``) as text.

    python benchmarks/profiles/summarize.py FILE [TOP] [--callees FUNC ...]

Self (leaf) and inclusive shares per function, then for each FUNC (e.g. ``_on_state``) the
share of samples under each of its lines -> callee.
"""
from __future__ import annotations

import collections
import os
import re
import sys

#: the repository root, stripped from paths in the summaries
_ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))) + os.sep


def load(path: str) -> list[tuple[list[str], int]]:
    stacks = []
    for line in open(path):
        stack, _, n = line.rstrip().rpartition(" ")
        if stack:
            stacks.append((stack.split(";"), int(n)))
    return stacks


def short(frame: str) -> str:
    m = re.match(r"(.*) \((.*?):(\d+)\)$", frame)
    if not m:
        return frame
    func, path, _ = m.groups()
    path = re.sub(r".*/site-packages/", "", path).replace(_ROOT, "")
    return f"{func} ({path})"


def main(argv: list[str]) -> None:
    path, rest = argv[0], argv[1:]
    callees = rest[rest.index("--callees") + 1:] if "--callees" in rest else []
    top = int(rest[0]) if rest and rest[0].isdigit() else 25
    stacks = load(path)
    total = sum(n for _, n in stacks)
    own, incl = collections.Counter(), collections.Counter()
    for frames, n in stacks:
        names = [short(f) for f in frames]
        own[names[-1]] += n
        for f in set(names):
            incl[f] += n
    print(f"# {path}: {total} samples")
    for title, counter in (("self (leaf) share", own), ("inclusive share", incl)):
        print(f"## {title}")
        for f, n in counter.most_common(top):
            print(f"{100 * n / total:5.1f}%  {f}")
    for func in callees:
        print(f"## under {func}: line -> callee")
        c = collections.Counter()
        for frames, n in stacks:
            for i, f in enumerate(frames):
                if f"{func} (" in f:
                    nxt = frames[i + 1].split(" (")[0] if i + 1 < len(frames) else "<self>"
                    c[(f.rsplit(":", 1)[-1].rstrip(")"), nxt)] += n
                    break
        for (line, callee), n in c.most_common(12):
            print(f"{100 * n / total:5.1f}%  line {line} -> {callee}")


if __name__ == "__main__":
    main(sys.argv[1:])
