"""``pv-gait bag {info,recover}`` and ``pv-gait analyze``: command-line access to recorded runs."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from pv_gait.ros.bag.rosbag import bag_info, check_bag, recover


def cmd_bag(args: argparse.Namespace) -> int:
    """``pv-gait bag info|recover``."""
    if args.action == "info":
        info = bag_info(args.bag)
        print(f"{args.bag}: {info['message_count']} messages, {info['duration']['nanoseconds'] / 1e9:.1f} s, "
              f"storage {info['storage_identifier']}, rosbag2 metadata version {info['version']}")
        for t in info["topics_with_message_count"]:
            print(f"  {t['topic_metadata']['name']:28s} {t['topic_metadata']['type']:40s} {t['message_count']}")
        problems = check_bag(args.bag)
        for line in problems:
            print(f"pv-gait bag info: {line}", file=sys.stderr)
        print("check: " + (f"{len(problems)} problem(s); the bag is NOT complete" if problems else
                           "the file is complete (footer, every CRC) and holds what metadata.yaml says"))
        return 1 if problems else 0
    report = recover(args.bag, args.out)
    print("\n".join(report.lines()))
    return 0


def cmd_analyze(args: argparse.Namespace) -> int:
    """``pv-gait analyze``."""
    from pv_gait.tools.analyze import analyze

    summary = analyze(args.bag, args.out, args.window, args.gait_window, args.animation_steps)
    print((Path(args.out) / "summary.md").read_text().split("\n![")[0].strip())
    gif = f"gait.gif ({summary['animation_frames']} frames), " if summary["animation_frames"] else ""
    print(f"wrote {args.out}/ (learning_curve.png, learning_curve.csv, gait.png, {gif}summary.json, summary.md); "
          f"tripod gait: {'yes' if summary['tripod_gait'] else 'no'}")
    return 0


def add_parsers(sub: "argparse._SubParsersAction[argparse.ArgumentParser]") -> None:
    """Register ``bag`` and ``analyze`` on the pv-gait command line."""
    from pv_gait.tools.args import nonnegative_int, positive_int

    p = sub.add_parser("bag", help="inspect or recover a recorded bag")
    p.add_argument("action", choices=("info", "recover"))
    p.add_argument("bag", help="bag directory (or its .mcap file for recover)")
    p.add_argument("--out", help="recover: directory of the recovered bag (default <bag>_recovered)")
    p.set_defaults(func=cmd_bag)

    a = sub.add_parser("analyze", help="learning curve, gait diagram and summary of a recorded run")
    a.add_argument("bag", help="bag directory")
    a.add_argument("--out", required=True, help="output directory")
    a.add_argument("--window", type=positive_int, help="steps per averaging window (default: about 1/20 of the run)")
    a.add_argument("--gait-window", type=positive_int, default=60, help="steps shown in each gait diagram (default 60)")
    a.add_argument("--animation-steps", type=nonnegative_int, default=40,
                   help="last steps drawn into gait.gif, a top view of the robot (0: no animation; default 40)")
    a.set_defaults(func=cmd_analyze)
