"""Parameter files: one YAML format for the ROS nodes and the in-process commands.

Files in config/ are ROS 2 parameter files (``/**: ros__parameters: {...}``).
:func:`load_params` reads one, checks every name and type, and builds the
core's configuration dataclasses from it, so a typo fails loudly instead of
silently running with a default.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any

import yaml

from pv_gait.core.learners import PVConfig, QConfig
from pv_gait.core.task import TaskConfig

PACKAGE = "pv_gait"


def config_dir() -> Path:
    """Directory of the shipped parameter files.

    Looks in the ament share directory of an installed package (colcon or
    ``pip install .``) and falls back to the source tree, because editable
    installs do not install data files.
    """
    candidates: list[Path] = []
    for prefix in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep):
        if prefix:
            candidates.append(Path(prefix) / "share" / PACKAGE / "config")
    import sys

    candidates.append(Path(sys.prefix) / "share" / PACKAGE / "config")
    candidates.append(Path(__file__).resolve().parents[2] / "config")  # the source tree (pv_gait/core/params.py)
    for path in candidates:
        if (path / "paper.yaml").is_file():
            return path
    raise FileNotFoundError(f"no {PACKAGE} config directory found; looked in {[str(p) for p in candidates]}")


@dataclass
class RunParams:
    """Everything a run needs, as read from a parameter file."""

    algorithm: str = "pv"
    seed: int = 0
    task: TaskConfig = field(default_factory=TaskConfig)
    pv: PVConfig = field(default_factory=PVConfig)
    q: QConfig = field(default_factory=QConfig)
    handcoded_exploration: float = 0.0


# Flat parameter names -> (section, field) of RunParams.
_TASK = {f.name: f.name for f in fields(TaskConfig)}
_PV = {f.name: f.name for f in fields(PVConfig)}
_Q = {"q_alpha": "alpha", "q_epsilon": "epsilon"}  # gamma is shared with PV


@dataclass(frozen=True)
class ParamSpec:
    """A learner-side parameter: default, description and admissible range."""

    default: Any
    description: str
    low: "float | int | None" = None
    high: "float | int | None" = None
    choices: "tuple[str, ...] | None" = None


def _specs() -> dict[str, ParamSpec]:
    from pv_gait.core.learners import ALGORITHMS

    task, pv, q = TaskConfig(), PVConfig(), QConfig()
    return {
        "algorithm": ParamSpec("pv", "Learner.", choices=ALGORITHMS),
        "seed": ParamSpec(0, "Seed of the learner's random stream.", 0, 2**31 - 1),
        "n_irrelevant": ParamSpec(task.n_irrelevant, "Number K of irrelevant random features.", 0, 100000),
        "irrelevant_rate": ParamSpec(task.irrelevant_rate, "Probability that an irrelevant feature is active.", 0.0, 1.0),
        "reset_every": ParamSpec(task.reset_every, "New random posture after every this many steps (0: never).", 0, 10**9),
        "gamma": ParamSpec(pv.gamma, "Discount factor gamma (PV and Q-learning).", 0.0, 0.999999),
        "beta": ParamSpec(pv.beta, "PV: top confidence beta.", 1e-6, 0.999999),
        "eta": ParamSpec(pv.eta, "PV: confidence index eta at which the confidence reaches beta.", 1, 10000),
        "delta": ParamSpec(pv.delta, "PV: prediction error delta that triggers view generation.", 0.0, 1e9),
        "tau": ParamSpec(pv.tau, "PV: views generated or removed per wrong prediction, tau.", 1, 10000),
        "mu": ParamSpec(pv.mu, "PV: maximum number of partial views mu (order-1 views included).", 1, 10**7),
        "lam": ParamSpec(pv.lam, "PV: redundancy lambda above which a generated view is eliminated.", 0.0, 1.0),
        "generate_views": ParamSpec(pv.generate_views, "PV: generate higher-order views (false: order-1 views only)."),
        "q_alpha": ParamSpec(q.alpha, "Q-learning: learning rate alpha.", 1e-9, 1.0),
        "q_epsilon": ParamSpec(q.epsilon, "Q-learning: exploration probability epsilon.", 0.0, 1.0),
        "handcoded_exploration": ParamSpec(0.0, "Hand-coded gait: probability of a random command instead of the rule's.", 0.0, 1.0),
    }


PARAMETER_SPECS: dict[str, ParamSpec] = {}
PARAMETER_NAMES: tuple[str, ...] = ("algorithm", "seed", *_TASK, *_PV, *_Q, "handcoded_exploration")


def parameter_specs() -> dict[str, ParamSpec]:
    """Every learner-side parameter with its spec (built once)."""
    if not PARAMETER_SPECS:
        PARAMETER_SPECS.update(_specs())
    return PARAMETER_SPECS


def _check_type(name: str, value: Any, expected: type) -> Any:
    if expected is float and isinstance(value, int) and not isinstance(value, bool):
        return float(value)
    if expected is int and isinstance(value, bool):
        raise ValueError(f"parameter {name!r} must be an integer, got {value!r}")
    if not isinstance(value, expected):
        raise ValueError(f"parameter {name!r} must be of type {expected.__name__}, got {value!r}")
    return value


def params_from_dict(values: dict[str, Any]) -> RunParams:
    """Build RunParams from flat parameter values; unknown names or bad values raise ValueError."""
    unknown = sorted(set(values) - set(PARAMETER_NAMES))
    if unknown:
        raise ValueError(f"unknown parameters {unknown}; known: {', '.join(PARAMETER_NAMES)}")
    specs = parameter_specs()
    checked = {name: _check_type(name, value, type(specs[name].default)) for name, value in values.items()}
    for name, value in checked.items():
        spec = specs[name]
        if spec.choices is not None and value not in spec.choices:
            raise ValueError(f"parameter {name!r} must be one of {spec.choices}, got {value!r}")
        if spec.low is not None and not isinstance(value, bool) and not spec.low <= value <= spec.high:
            raise ValueError(f"parameter {name!r} must be in [{spec.low}, {spec.high}], got {value!r}")
    task = TaskConfig(**{k: v for k, v in checked.items() if k in _TASK})
    pv = PVConfig(**{k: v for k, v in checked.items() if k in _PV})
    q_values = {attr: checked[name] for name, attr in _Q.items() if name in checked}
    if "gamma" in checked:
        q_values["gamma"] = checked["gamma"]
    return RunParams(checked.get("algorithm", "pv"), checked.get("seed", 0), task, pv, QConfig(**q_values),
                     checked.get("handcoded_exploration", 0.0))


#: Parameters of the nodes that a run in process has no use for (the robot node's stepping
#: and markers, the recorder's, the learner node's checkpointing): a parameter file may set
#: them for the graph, and load_params passes over them. Together with PARAMETER_NAMES they
#: are the names some pv_gait node declares (test_cli_and_params keeps the two in sync).
NODE_ONLY_PARAMETERS = frozenset({
    "mode", "control_rate", "resend_timeout", "max_steps", "state_file", "state_every", "marker_rate", "marker_frame",
    "friction", "stability_margin", "swing_time", "veto", "output", "chunk_size",
    "checkpoint", "checkpoint_every", "resume", "learn", "warm_start_bag", "wait_for_readers",
})


def load_params(path: "str | Path") -> RunParams:
    """Read a ROS 2 parameter file (``/**`` or any node name) into RunParams; the parameters
    only nodes use (NODE_ONLY_PARAMETERS) are passed over, any other unknown name refused."""
    path = Path(path)
    try:
        document = yaml.safe_load(path.read_text())
    except OSError as exc:
        raise ValueError(f"cannot read parameter file {path}: {exc.strerror}") from None
    except yaml.YAMLError as exc:
        raise ValueError(f"parameter file {path} is not valid YAML: {exc}") from None
    if not isinstance(document, dict) or not document:
        raise ValueError(f"parameter file {path} must map node names to {{ros__parameters: ...}}")
    merged: dict[str, Any] = {}
    for node, section in document.items():
        if not isinstance(section, dict) or not isinstance(section.get("ros__parameters"), dict):
            raise ValueError(f"parameter file {path}: entry {node!r} has no 'ros__parameters' mapping")
        merged.update({k: v for k, v in section["ros__parameters"].items() if k not in NODE_ONLY_PARAMETERS})
    try:
        return params_from_dict(merged)
    except ValueError as exc:
        raise ValueError(f"parameter file {path}: {exc}") from None
