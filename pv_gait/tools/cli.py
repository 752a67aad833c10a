"""The ``pv-gait`` command line: one entry point, one subcommand per job.

Every subcommand validates its arguments and input files and reports a
problem in one line on stderr with exit status 2, never a traceback.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable, Sequence

from pv_gait.core.features import N_LEG_FEATURES
from pv_gait.core.params import RunParams, config_dir, load_params
from pv_gait.tools.args import nonnegative_int, positive_int


def _run_params(args: argparse.Namespace) -> RunParams:
    params = load_params(args.params_file or config_dir() / "paper.yaml")
    if getattr(args, "algorithm", None):
        params.algorithm = args.algorithm
    if getattr(args, "seed", None) is not None:
        params.seed = args.seed
    return params


def cmd_demo(args: argparse.Namespace) -> int:
    """In-process learning walk: the hexapod model, the features and a learner."""
    from tqdm import tqdm

    from pv_gait.core.gait import describe_pattern, dominant_pattern
    from pv_gait.core.inspection import describe_views
    from pv_gait.core.runner import run

    params = _run_params(args)
    print(f"pv-gait demo: {params.algorithm} learner, seed {params.seed}, {args.steps} steps, "
          f"K = {params.task.n_irrelevant} irrelevant features, new posture every {params.task.reset_every} steps")
    with tqdm(total=args.steps, unit="step", disable=args.quiet) as bar:

        def progress(done: int, chunk_mean: float) -> None:
            bar.update(done - bar.n)
            bar.set_postfix(avg_reward=f"{chunk_mean:6.2f}")

        result = run(params.algorithm, params.seed, args.steps, params.task, params.pv, params.q,
                     on_progress=progress)
    window = max(1, args.steps // 10)
    means = [float(result.rewards[k : k + window].mean()) for k in range(0, args.steps, window)]
    print(f"average reward per {window}-step window: " + " ".join(f"{m:.1f}" for m in means))
    print(f"final average reward (last {window} steps): {means[-1]:.2f} (optimum 25)")
    print(f"commands vetoed as unstable: {result.vetoes}")
    print(f"speed: {args.steps / result.seconds:,.0f} steps/s; values stored: {result.values_stored:,}")
    tail = result.actions[-window:]
    pattern = describe_pattern(dominant_pattern(tail))
    print(f"gait over the last {window} steps (stepping sets): {pattern or 'none'}")
    if params.algorithm == "pv":
        views = describe_views(result.learner, top=args.views)
        if views:
            print(f"most relevant learned views (of {result.learner.n_views - result.learner.n_features} generated):")
            for line in views:
                print("  " + line)
    elif params.algorithm == "pr":
        from pv_gait.core.inspection import describe_rules

        print("rules that decide the tripod cycle, then the most relevant ones:")
        for line in describe_rules(result.learner, top=args.views):
            print("  " + line)
    return 0


def cmd_inspect(args: argparse.Namespace) -> int:
    """What a checkpoint holds: for PV, the learned views and the actions they win; for PR, the rules
    that decide the tripod cycle and the most relevant ones, in words."""
    from pv_gait.core.features import feature_names
    from pv_gait.core.inspection import describe_rules, describe_views
    from pv_gait.core.learners import PartialRuleLearner, PartialViewLearner, QLearner
    from pv_gait.core.persistence import load_checkpoint

    learner, extra = load_checkpoint(args.checkpoint)
    print(f"{args.checkpoint}: {type(learner).__name__}, {learner.n_features} features, {learner.values_stored:,} values stored, "
          f"{extra.get('learned', '?')} transitions learned")
    if isinstance(learner, PartialViewLearner):
        print(f"{learner.n_views} views ({learner.n_views - learner.n_features} generated, "
              f"{learner.views_generated} generated and {learner.views_removed} removed in all)")
        for line in describe_views(learner, feature_names(learner.n_features - N_LEG_FEATURES), top=args.top):
            print("  " + line)
    elif isinstance(learner, PartialRuleLearner):
        print(f"{learner.n_rules} rules ({learner.rules_generated} created and {learner.rules_removed} removed in all)")
        for line in describe_rules(learner, feature_names(learner.n_features - N_LEG_FEATURES), top=args.top):
            print("  " + line)
    elif isinstance(learner, QLearner):
        print(f"{len(learner.table)} situations seen of {learner.n_situations:,}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``pv-gait``."""
    from pv_gait.core.learners import ALGORITHMS as algorithms

    parser = argparse.ArgumentParser(prog="pv-gait", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)

    demo = sub.add_parser("demo", help="learn to walk in process and print what happened")
    demo.add_argument("--steps", type=positive_int, default=20000, help="control steps (default 20000)")
    demo.add_argument("--algorithm", choices=algorithms, help="learner (default: from params)")
    demo.add_argument("--seed", type=nonnegative_int, help="seed (default: from params)")
    demo.add_argument("--params-file", help="ROS 2 parameter file (default: config/paper.yaml)")
    demo.add_argument("--views", type=nonnegative_int, default=8, help="learned views to print (default 8)")
    demo.add_argument("--quiet", action="store_true", help="no progress bar")
    demo.set_defaults(func=cmd_demo)

    inspect = sub.add_parser("inspect", help="print what a learner checkpoint has learned")
    inspect.add_argument("checkpoint", help="checkpoint file (.npz) written by the learner node")
    inspect.add_argument("--top", type=positive_int, default=20, help="views to print (default 20)")
    inspect.set_defaults(func=cmd_inspect)

    from pv_gait.tools import bag as bag_cli
    from pv_gait.tools import bench, bringup, compare, experiments, faults, paramdoc, probe, replay, soak, tuning

    experiments.add_parser(sub)
    bench.add_parser(sub)
    compare.add_parser(sub)
    faults.add_parser(sub)
    bringup.add_parser(sub)
    bag_cli.add_parsers(sub)
    replay.add_parser(sub)
    soak.add_parser(sub)
    tuning.add_parser(sub)
    probe.add_parser(sub)
    paramdoc.add_parser(sub)
    return parser


def main(argv: "Sequence[str] | None" = None) -> int:
    """Entry point of the ``pv-gait`` console script."""
    parser = build_parser()
    args = parser.parse_args(argv)
    func: Callable[[argparse.Namespace], int] = args.func
    try:
        return func(args)
    except (ValueError, OSError) as exc:
        print(f"pv-gait {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"pv-gait {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
