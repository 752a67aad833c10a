"""``pv-gait replay BAG``: republish a recorded run (:func:`pv_gait.ros.bag.replay.replay`)."""

from __future__ import annotations

import argparse

from pv_gait.ros.bag.replay import replay


def cmd_replay(args: argparse.Namespace) -> int:
    """``pv-gait replay``."""
    replay(args.bag, args.rate, set(args.topics) if args.topics else None, args.loop)
    return 0


def add_parser(sub: "argparse._SubParsersAction[argparse.ArgumentParser]") -> None:
    """Register ``replay`` on the pv-gait command line."""
    p = sub.add_parser("replay", help="republish a recorded bag with its original timing")
    p.add_argument("bag", help="bag directory")
    p.add_argument("--rate", type=float, default=1.0, help="speed factor (default 1.0)")
    p.add_argument("--topics", nargs="+", help="only these topics")
    p.add_argument("--loop", action="store_true", help="start again at the end (Ctrl-C stops)")
    p.set_defaults(func=cmd_replay)
