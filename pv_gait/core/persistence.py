"""Checkpoints of what a learner has learned: numpy .npz, never pickle.

A checkpoint is one ``.npz`` file (loaded with ``allow_pickle=False``, so
loading never executes code) holding the learner's arrays and a JSON document
``meta`` with the format version, the learner kind, its parameters, counters
and the state of its random generator. Files are written atomically
(temporary file in the same directory, fsync, rename), so a crash leaves
either the old or the new checkpoint, never half of one.

Everything is validated on load; any problem raises :class:`CheckpointError`
naming the file and the problem.
"""

from __future__ import annotations

import io
import json
import math
import os
import zipfile
from dataclasses import asdict, fields
from pathlib import Path
from typing import Any

import numpy as np

from pv_gait.core.learners import (
    HandCodedGait,
    PartialRuleLearner,
    PartialViewLearner,
    PRConfig,
    PVConfig,
    QConfig,
    QLearner,
)
from pv_gait.core.learners.base import Learner

FORMAT = "pv_gait-checkpoint"
VERSION = 1


class CheckpointError(ValueError):
    """A checkpoint that cannot be used."""


def _rng_state(rng: np.random.Generator) -> dict:
    state = rng.bit_generator.state
    return json.loads(json.dumps(state, default=int))


def _restore_rng(state: dict) -> np.random.Generator:
    name = state.get("bit_generator")
    if name != "PCG64":
        raise ValueError(f"unsupported bit generator {name!r}")
    bit = np.random.PCG64()
    bit.state = state
    return np.random.Generator(bit)


def learner_state(learner: Learner) -> tuple[dict, dict[str, np.ndarray]]:
    """(meta, arrays) describing ``learner`` completely."""
    meta: dict[str, Any] = {"format": FORMAT, "version": VERSION, "n_features": learner.n_features,
                            "n_actions": learner.n_actions}
    arrays: dict[str, np.ndarray] = {}
    if isinstance(learner, PartialViewLearner):
        meta.update(kind="pv", config=asdict(learner.config), steps=learner.steps, q_min=learner.q_min, q_max=learner.q_max,
                    views_generated=learner.views_generated, views_removed=learner.views_removed, rng=_rng_state(learner.rng))
        arrays = {"masks": learner.masks, "in_use": learner.in_use, "parents": learner.parents,
                  "creation_error": learner.creation_error, "records": learner._records, "score": learner.score,
                  "judged": learner._judged}
    elif isinstance(learner, QLearner):
        keys = sorted(learner.table)
        meta.update(kind="qlearning", config=asdict(learner.config), n_situations=learner.n_situations, rng=_rng_state(learner.rng))
        width = len(np.packbits(np.zeros(learner.n_features, dtype=bool)))
        arrays = {"keys": np.frombuffer(b"".join(keys), dtype=np.uint8).reshape(len(keys), width),
                  "values": np.array([learner.table[k] for k in keys]).reshape(len(keys), learner.n_actions)}
    elif isinstance(learner, PartialRuleLearner):
        meta.update(kind="pr", config=asdict(learner.config), n_legs=learner.n_legs, steps=learner.steps,
                    q_min=learner.q_min, q_max=learner.q_max, rules_generated=learner.rules_generated,
                    rules_removed=learner.rules_removed, erring=learner.erring, settled_at=learner.settled_at,
                    recent_reward=learner.recent_reward, retries=learner.retries,
                    credit_from=learner.credit_from, retry_erring=learner.retry_erring, transitions=learner.transitions,
                    rng=_rng_state(learner.rng))
        arrays = {name: getattr(learner, name) for name in PR_ARRAYS}
    elif isinstance(learner, HandCodedGait):
        meta.update(kind="handcoded", exploration=learner.exploration,
                    rng=None if learner.rng is None else _rng_state(learner.rng))
    else:
        raise TypeError(f"cannot checkpoint a {type(learner).__name__}")
    return meta, arrays


def save_checkpoint(learner: Learner, path: str | Path, extra: dict | None = None) -> Path:
    """Write ``learner`` to ``path`` atomically; ``extra`` (JSON-able) is stored in meta."""
    path = Path(path)
    meta, arrays = learner_state(learner)
    meta["extra"] = extra or {}
    buffer = io.BytesIO()
    np.savez(buffer, meta=np.frombuffer(json.dumps(meta).encode(), dtype=np.uint8), **arrays)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    with tmp.open("wb") as fh:
        fh.write(buffer.getvalue())
        fh.flush()
        os.fsync(fh.fileno())
    tmp.replace(path)
    return path


def _need(cond: bool, problem: str) -> None:
    if not cond:
        raise ValueError(problem)


def _dataclass_from(cls: type, values: Any) -> Any:
    _need(isinstance(values, dict), f"{cls.__name__} parameters missing")
    known = {f.name for f in fields(cls)}
    _need(set(values) == known, f"{cls.__name__} parameters {sorted(values)} do not match {sorted(known)}")
    return cls(**values)


def _build_pv(meta: dict, arrays: dict) -> PartialViewLearner:
    config = _dataclass_from(PVConfig, meta["config"])
    n, a = int(meta["n_features"]), int(meta["n_actions"])
    learner = PartialViewLearner(n, a, _restore_rng(meta["rng"]), config)
    cap = learner.capacity
    shapes = {"masks": (cap, n), "in_use": (cap,), "parents": (cap, 2), "creation_error": (cap,),
              "records": (cap + 1, a, 6), "score": (cap, a), "judged": (cap, a)}
    for name, shape in shapes.items():
        _need(name in arrays, f"array {name!r} missing")
        _need(arrays[name].shape == shape, f"array {name!r} has shape {arrays[name].shape}, expected {shape}")
    masks, in_use, parents = arrays["masks"].astype(bool), arrays["in_use"].astype(bool), arrays["parents"].astype(np.int64)
    records = arrays["records"].astype(float)
    _need(bool(in_use[:n].all()) and bool((masks[np.arange(n), np.arange(n)]).all()), "order-1 views are missing")
    _need(bool(np.all((parents >= -1) & (parents < cap))), "component indices out of range")
    stats = records[:cap]
    _need(bool(np.all(np.isfinite(stats[..., :4]))), "statistics contain NaN or infinity")
    i = stats[..., 2]
    _need(bool(np.all((i >= 0) & (i <= config.eta) & (i == np.round(i)))), "confidence indices outside [0, eta]")
    _need(bool(np.allclose(stats[..., 3], learner._c_table[i.astype(np.int64)])), "confidences disagree with their indices")
    _need(bool(np.all(stats[..., 1] >= 0)), "negative error estimates")
    q, e = stats[..., 0], stats[..., 1]
    _need(bool(np.allclose(stats[..., 4], q - 2 * e) and np.allclose(stats[..., 5], q + 2 * e)),
          "intervals disagree with q and e")
    _need(bool(np.allclose(arrays["score"], stats[..., 3] / (1 + e))), "winner scores disagree with c and e")
    _need(bool(np.array_equal(records[cap], learner._records[cap])), "the missing-component record is damaged")
    keys = [np.packbits(m).tobytes() for m in masks[in_use]]
    _need(len(keys) == len(set(keys)), "duplicate views")
    learner.masks[:] = masks
    learner.in_use[:] = in_use
    learner.parents[:] = parents
    learner.creation_error[:] = arrays["creation_error"]
    learner._records[:] = records
    learner.score[:] = arrays["score"]
    learner._judged[:] = arrays["judged"]
    learner._mask_f[:] = masks
    learner._keys = {np.packbits(masks[s]).tobytes(): int(s) for s in np.flatnonzero(in_use)}
    learner._n_views = int(in_use.sum())
    learner._structure += 1
    learner.q_min, learner.q_max = float(meta["q_min"]), float(meta["q_max"])
    learner.steps, learner.views_generated, learner.views_removed = (
        int(meta["steps"]), int(meta["views_generated"]), int(meta["views_removed"]))
    return learner


#: The arrays that are a partial-rule learner's whole state.
PR_ARRAYS = ("view", "support", "care", "val", "in_use", "q", "e", "i", "uses", "r", "seen_step", "seen_descend",
             "wins", "last_win", "created", "idle", "replay_features", "replay_next", "replay_action",
             "replay_next_action", "replay_reward", "replay_erred")


def _build_pr(meta: dict, arrays: dict) -> PartialRuleLearner:
    config = _dataclass_from(PRConfig, meta["config"])
    n, legs = int(meta["n_features"]), int(meta["n_legs"])
    learner = PartialRuleLearner(n, legs, _restore_rng(meta["rng"]), config)
    _need(int(meta["n_actions"]) == learner.n_actions, "n_actions is not 2^n_legs")
    for name in PR_ARRAYS:
        _need(name in arrays, f"array {name!r} missing")
        current = getattr(learner, name)
        _need(arrays[name].shape == current.shape, f"array {name!r} has shape {arrays[name].shape}, expected {current.shape}")
        _need(arrays[name].dtype == current.dtype, f"array {name!r} has dtype {arrays[name].dtype}, expected {current.dtype}")
    in_use, care, val = arrays["in_use"], arrays["care"], arrays["val"]
    _need(bool(in_use[0]) and not arrays["view"][0].any() and care[0] == 0, "the empty rule is missing")
    _need(not arrays["support"][0].any(), "the empty rule has a support")
    _need(not (arrays["view"] & ~arrays["support"])[in_use].any(), "a rule's support lacks a feature of its view")
    _need(bool(np.all((care >= 0) & (care <= learner._all_legs) & ((val & ~care) == 0))), "commands outside the legs")
    stats = np.stack([arrays[k] for k in ("q", "e", "i", "uses", "r", "wins", "last_win", "created", "idle")])
    _need(bool(np.all(np.isfinite(stats))), "statistics contain NaN or infinity")
    i = arrays["i"]
    _need(bool(np.all((i >= 0) & (i <= config.eta) & (i == np.round(i)))), "confidence indices outside [0, eta]")
    _need(bool(np.all(arrays["e"] >= 0)), "negative error estimates")
    _need(bool(np.all(arrays["wins"] >= 0)), "negative usefulness counts")  # the eviction's scan relies on it
    _need(bool(np.all((arrays["replay_action"] >= 0) & (arrays["replay_action"] < learner.n_actions))
               and np.all((arrays["replay_next_action"] >= -1) & (arrays["replay_next_action"] < learner.n_actions))),
          "remembered actions outside the actions")
    _need(bool(np.all(np.isfinite(arrays["replay_reward"]))), "remembered rewards contain NaN or infinity")
    for name in PR_ARRAYS:
        getattr(learner, name)[:] = arrays[name]
    learner._rebuild_index()
    _need(len(learner._keys) == int(in_use.sum()), "duplicate rules")
    learner.q_min, learner.q_max = float(meta["q_min"]), float(meta["q_max"])
    learner.steps, learner.rules_generated, learner.rules_removed = (
        int(meta["steps"]), int(meta["rules_generated"]), int(meta["rules_removed"]))
    erring, settled_at = meta.get("erring"), meta.get("settled_at", "missing")
    _need(isinstance(erring, (int, float)) and 0.0 <= erring <= 1.0, "erring missing or outside [0, 1]")
    _need(settled_at is None or (isinstance(settled_at, int) and 0 < settled_at <= learner.steps),
          "settled_at missing or not a step of the run")
    learner.erring, learner.settled_at = float(erring), settled_at
    recent, retries = meta.get("recent_reward"), meta.get("retries")
    _need(isinstance(recent, (int, float)) and math.isfinite(recent), "recent_reward missing or not finite")
    _need(isinstance(retries, int) and retries >= 0, "retries missing or negative")
    _need(retries <= config.retry_limit, "more retries than retry_limit")
    learner.recent_reward, learner.retries = float(recent), retries
    credit_from, retry_erring = meta.get("credit_from"), meta.get("retry_erring")
    _need(isinstance(credit_from, int) and not isinstance(credit_from, bool), "credit_from missing or not a step")
    _need(retries > 0 or credit_from == learner.turnover_steps, "credit_from moved without a renewal")
    earliest = learner.turnover_steps + retries * (config.retry_check + learner.renewal_steps)  # a check per phase
    _need(retries == 0 or (config.retry_check > 0 and earliest <= credit_from <= learner.steps + learner.renewal_steps),
          "more retries than the run's steps allow")  # credit_from - renewal_steps: the last renewal's step
    _need(isinstance(retry_erring, (int, float)) and 0.0 <= retry_erring <= 1.0, "retry_erring missing or outside [0, 1]")
    learner.credit_from, learner.retry_erring = credit_from, float(retry_erring)
    transitions = meta.get("transitions")
    _need(isinstance(transitions, int) and not isinstance(transitions, bool) and 0 <= transitions <= learner.steps,
          "transitions missing or more than the updates")  # every transition is an update, a replay one more
    learner.transitions = transitions
    return learner


def _build_q(meta: dict, arrays: dict) -> QLearner:
    config = _dataclass_from(QConfig, meta["config"])
    n, a = int(meta["n_features"]), int(meta["n_actions"])
    learner = QLearner(n, a, _restore_rng(meta["rng"]), config, n_situations=int(meta["n_situations"]))
    keys, values = arrays.get("keys"), arrays.get("values")
    _need(keys is not None and values is not None, "Q table missing")
    width = len(np.packbits(np.zeros(n, dtype=bool)))
    _need(keys.ndim == 2 and keys.shape[1] == width and values.shape == (keys.shape[0], a), "Q table has the wrong shape")
    _need(bool(np.all(np.isfinite(values))), "Q values contain NaN or infinity")
    learner.table = {bytes(k.astype(np.uint8)): values[j].astype(float).copy() for j, k in enumerate(keys)}
    _need(len(learner.table) == keys.shape[0], "duplicate situations in the Q table")
    return learner


def load_checkpoint(path: str | Path) -> tuple[Learner, dict]:
    """(learner, extra) from a checkpoint; CheckpointError naming the file and the problem."""
    path = Path(path)
    try:
        with np.load(path, allow_pickle=False) as data:
            arrays = {name: data[name] for name in data.files}
    except FileNotFoundError:
        raise CheckpointError(f"checkpoint {path}: no such file") from None
    except (OSError, ValueError, zipfile.BadZipFile, EOFError, KeyError) as exc:
        raise CheckpointError(f"checkpoint {path}: not a readable .npz file ({type(exc).__name__}: {exc})") from None
    try:
        _need("meta" in arrays, "no 'meta' entry (not a pv_gait checkpoint)")
        meta = json.loads(arrays.pop("meta").astype(np.uint8).tobytes().decode())
        _need(isinstance(meta, dict) and meta.get("format") == FORMAT, "not a pv_gait checkpoint")
        _need(meta.get("version") == VERSION, f"format version {meta.get('version')!r}, this pv_gait reads {VERSION}")
        kind = meta.get("kind")
        if kind == "pv":
            learner: Learner = _build_pv(meta, arrays)
        elif kind == "qlearning":
            learner = _build_q(meta, arrays)
        elif kind == "pr":
            learner = _build_pr(meta, arrays)
        elif kind == "handcoded":
            exploration, rng = float(meta.get("exploration", 0.0)), meta.get("rng")
            _need(0.0 <= exploration <= 1.0, f"exploration {exploration} outside [0, 1]")
            learner = HandCodedGait(int(meta["n_features"]), int(meta["n_actions"]), exploration,
                                    None if rng is None else _restore_rng(rng))
        else:
            raise ValueError(f"unknown learner kind {kind!r}")
        return learner, meta.get("extra", {})
    except CheckpointError:
        raise
    except (ValueError, KeyError, TypeError, UnicodeDecodeError, json.JSONDecodeError, OverflowError) as exc:
        raise CheckpointError(f"checkpoint {path}: {exc}") from None


def set_aside(path: str | Path) -> Path:
    """Move a refused checkpoint out of the way (never overwrite it): ``<name>.rejected-<n>``."""
    path = Path(path)
    for n in range(1, 10000):
        target = path.with_name(f"{path.name}.rejected-{n}")
        if not target.exists():
            path.replace(target)
            return target
    raise CheckpointError(f"checkpoint {path}: too many rejected copies beside it")
