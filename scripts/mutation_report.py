"""Write docs/results/mutation.md from the results of a `mutmut run` (`make mutate`).

Usage: ``python scripts/mutation_report.py [--reasons FILE] [--out FILE] [--note TEXT]`` from the checkout, after
``mutmut run``. Reads mutmut's own result files (mutants/**/*.meta) through mutmut's API, counts
the mutants per module, and lists every survivor with its changed lines and the reason it survives,
taken from the reasons file (``<mutant name>: <one line>``; a name with ``*`` is an fnmatch pattern,
used for the survivors no exact line names). Exit status 1 when a survivor has no reason or a
mutant is unchecked, so that a new weak spot cannot go unnoticed.

The score is killed / mutants: a survivor, a mutant no test runs, a timeout and a mutant not
checked yet all count against it.
"""

from __future__ import annotations

import argparse
import fnmatch
import sys
from collections import Counter
from pathlib import Path

from mutmut import __version__ as mutmut_version
from mutmut.configuration import config
from mutmut.mutation.data import SourceFileMutationData
from mutmut.mutation.diff_apply import get_diff_for_mutant
from mutmut.stats import status_by_exit_code
from mutmut.utils.file_utils import walk_mutatable_files

REASONS = Path("docs/results/mutation_reasons.txt")
OUT = Path("docs/results/mutation.md")


def read_reasons(path: Path) -> dict[str, str]:
    """``{mutant name: reason}`` from lines ``name: reason`` (``#`` starts a comment line)."""
    reasons: dict[str, str] = {}
    if not path.exists():
        return reasons
    for number, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1):
        if not line.strip() or line.lstrip().startswith("#"):
            continue
        name, sep, reason = line.partition(": ")
        if not sep or not reason.strip():
            raise SystemExit(f"error: {path}:{number}: expected '<mutant name>: <reason>'")
        reasons[name.strip()] = reason.strip()
    return reasons


def changed_lines(name: str, path: Path) -> str:
    """The mutant's removed and added lines, joined into one short text."""
    diff = get_diff_for_mutant(name, path=path).splitlines()
    lines = [d for d in diff if d[:1] in "+-" and not d.startswith(("+++", "---"))]
    return " / ".join(" ".join(d.split()) for d in lines)[:240]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--reasons", type=Path, default=REASONS, help="reasons file (default: %(default)s)")
    parser.add_argument("--out", type=Path, default=OUT, help="report to write (default: %(default)s)")
    parser.add_argument("--note", default="", help="a paragraph on how this run was made, put under the title")
    args = parser.parse_args(argv)
    reasons = read_reasons(args.reasons)
    counts: dict[str, Counter[str]] = {}
    survivors: list[tuple[str, str, str]] = []
    for path in walk_mutatable_files():
        data = SourceFileMutationData(path=path)
        data.load()
        if not data.exit_code_by_key:
            continue
        module = str(path)
        counts[module] = Counter()
        for name, code in sorted(data.exit_code_by_key.items(), key=lambda kv: _natural(kv[0])):
            status = status_by_exit_code[code]
            counts[module][status] += 1
            if status not in ("killed", "not checked"):
                survivors.append((name, status, changed_lines(name, path)))
    if not counts:
        print("error: no mutmut results found; run `mutmut run` first", file=sys.stderr)
        return 2
    not_checked = sum(c["not checked"] for c in counts.values())
    total = Counter[str]()
    for c in counts.values():
        total.update(c)
    lines = ["# Mutation testing of the ROS-free core", "",
             f"Written by `make mutate` (mutmut {mutmut_version}, then `scripts/mutation_report.py`): every "
             "mutant of the modules below is run against the ROS-free tests (`pytest -m 'not ros'`) that "
             "cover the mutated function. Score = killed / mutants.", "",
             *([args.note, ""] if args.note else []),
             "Modules mutated (setup.cfg, `[mutmut] only_mutate`): " + ", ".join(f"`{p}`" for p in
                                                                            config().only_mutate) + ".", "",
             "| module | mutants | killed | survived | no tests | timeout | score |",
             "|---|---:|---:|---:|---:|---:|---:|"]
    for module, c in [*counts.items(), ("**all**", total)]:
        n = sum(c.values())
        lines.append(f"| {module} | {n} | {c['killed']} | {c['survived']} | {c['no tests']} | "
                     f"{c['timeout']} | {100.0 * c['killed'] / n:.1f}% |")
    if not_checked:
        lines += ["", f"**{not_checked} mutants were not checked (the run was cut short).**"]
    lines += ["", f"## The {len(survivors)} mutants no test kills, and why", "",
              "| mutant | status | change | why it survives |", "|---|---|---|---|"]
    unexplained = 0
    for name, status, change in survivors:
        reason = reasons.get(name) or next((r for pattern, r in reasons.items()
                                            if "*" in pattern and fnmatch.fnmatchcase(name, pattern)), None)
        if reason is None:
            unexplained += 1
            reason = "**not explained yet**"
        change = change.replace("|", "\\|")
        lines.append(f"| `{name}` | {status} | `{change}` | {reason} |")
    stale = sorted(set(r for r in reasons if "*" not in r) - {name for name, _, _ in survivors})
    args.out.write_text("\n".join(lines) + "\n", encoding="utf-8")
    n_all = sum(total.values())
    print(f"mutation score {100.0 * total['killed'] / n_all:.1f}% ({total['killed']} of {n_all} killed); "
          f"{len(survivors)} survivors, {unexplained} without a reason; wrote {args.out}")
    if stale:
        print(f"{len(stale)} reasons name mutants that are now killed or gone: {', '.join(stale[:5])} ...")
    return 1 if unexplained or not_checked else 0


def _natural(name: str) -> tuple[str, int]:
    stem, _, number = name.rpartition("__mutmut_")
    return stem, int(number) if number.isdigit() else 0


if __name__ == "__main__":
    sys.exit(main())
