"""``pv-gait replay BAG``: republish a recorded run (:func:`pv_gait.ros.bag.replay.replay`)."""

from __future__ import annotations

import argparse
import os

from pv_gait.ros.bag.replay import replay


def cmd_replay(args: argparse.Namespace) -> int:
    """``pv-gait replay``."""
    os.environ["ROS_DOMAIN_ID"] = str(args.domain_id)
    where = f"under {args.namespace}/..." if args.namespace.strip("/") else "on the recorded topic names"
    print(f"pv-gait replay: {args.bag} at rate {args.rate}, {where}, ROS_DOMAIN_ID={args.domain_id}"
          + (" (a live graph on this domain sees nothing of it; --namespace '' replays onto it)"
             if args.namespace.strip("/") else ""))
    replay(args.bag, args.rate, set(args.topics) if args.topics else None, args.loop,
           wait_for_subscribers=args.wait_for_subscribers, namespace=args.namespace, delay=args.delay)
    return 0


def add_parser(sub: "argparse._SubParsersAction[argparse.ArgumentParser]") -> None:
    """Register ``replay`` on the pv-gait command line."""
    from pv_gait.tools.args import add_domain_id_argument, nonnegative_seconds, positive_number, positive_seconds

    p = sub.add_parser("replay", help="republish a recorded bag with its original timing")
    p.add_argument("bag", help="bag directory")
    p.add_argument("--rate", type=positive_number, default=1.0, help="speed factor (default 1.0)")
    p.add_argument("--namespace", default="/replay",
                   help="publish every topic under this namespace (default /replay, so that a live graph on the "
                        "same domain is not disturbed); '' for the recorded names, e.g. to feed a node")
    add_domain_id_argument(p, " of the replay")
    p.add_argument("--topics", nargs="+", help="only these topics")
    p.add_argument("--wait-for-subscribers", type=positive_seconds, default=2.0, metavar="SECONDS",
                   help="wait up to this long for every topic to have a subscriber before the first message "
                        "(default 2.0)")
    p.add_argument("--delay", type=nonnegative_seconds, default=0.25, metavar="SECONDS",
                   help="then sleep this long before the first message, so that the subscribers have matched "
                        "the replay's publishers too (default 0.25)")
    p.add_argument("--loop", action="store_true", help="start again at the end (Ctrl-C stops)")
    p.set_defaults(func=cmd_replay)
