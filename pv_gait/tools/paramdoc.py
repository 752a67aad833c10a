"""``pv-gait params-doc``: the node parameter tables of docs/interfaces.md, from the nodes' own lists.

Every node class lists its parameters once (``parameters()``, pv_gait.ros.node_support.Param):
its constructor declares them with their descriptors, ``<node> --help`` prints them, and this
command writes the same table into docs/interfaces.md between two markers (``--check`` only
compares, for the test that keeps the two in sync).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

BEGIN, END = "<!-- parameters: begin (pv-gait params-doc --write) -->", "<!-- parameters: end -->"


def parameter_tables() -> str:
    """One markdown table per node: name, type, default, range, description."""
    from pv_gait.ros.container import COMPONENTS, component
    from pv_gait.tools.report import markdown_table

    lines: list[str] = []
    for name in COMPONENTS:
        params = component(name).parameters()
        lines += [f"### `{name}`", ""]
        lines += markdown_table(("parameter", "type", "default", "range", "description"),
                                [(f"`{p.name}`", p.type_name, f"`{p.default_text}`", p.range_text, p.description)
                                 for p in params], "lllll")
        lines.append("")
    return "\n".join(lines).rstrip() + "\n"


def with_tables(text: str) -> str:
    """``text`` (docs/interfaces.md) with the block between the markers replaced by the tables."""
    if BEGIN not in text or END not in text:
        raise ValueError(f"the markers {BEGIN!r} and {END!r} are missing")
    head, rest = text.split(BEGIN, 1)
    _, tail = rest.split(END, 1)
    return f"{head}{BEGIN}\n\n{parameter_tables()}\n{END}{tail}"


def cmd_params_doc(args: argparse.Namespace) -> int:
    """``pv-gait params-doc``."""
    path = Path(args.file)
    text = path.read_text()
    updated = with_tables(text)
    if args.write:
        path.write_text(updated)
        print(f"wrote the parameter tables of {path}")
        return 0
    if args.check:
        if updated != text:
            print(f"{path}: the parameter tables differ from the nodes' (run pv-gait params-doc --write)",
                  file=sys.stderr)
            return 1
        print(f"{path}: the parameter tables match the nodes'")
        return 0
    print(parameter_tables(), end="")
    return 0


def add_parser(sub: "argparse._SubParsersAction[argparse.ArgumentParser]") -> None:
    """Register ``params-doc`` on the pv-gait command line."""
    p = sub.add_parser("params-doc", help="print, check or write the node parameter tables of docs/interfaces.md")
    p.add_argument("--file", default="docs/interfaces.md", help="the document (default docs/interfaces.md)")
    mode = p.add_mutually_exclusive_group()
    mode.add_argument("--write", action="store_true", help="write the tables into the document")
    mode.add_argument("--check", action="store_true", help="exit 1 if the document's tables differ")
    p.set_defaults(func=cmd_params_doc)
