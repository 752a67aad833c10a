"""Checkpoints: exact round trip, atomic writes, and clear refusal of anything damaged or foreign."""

from __future__ import annotations

import io
import json
import re
import zipfile

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from pv_gait.core.learners import PRConfig, PVConfig, QConfig, make_learner
from pv_gait.core.persistence import CheckpointError, load_checkpoint, save_checkpoint, set_aside
from pv_gait.core.runner import run
from pv_gait.core.seeding import spawn_rngs
from pv_gait.core.task import GaitTask


def continue_run(learner, seed: int, steps: int) -> np.ndarray:
    return run("pv", seed, steps, learner=learner).rewards


@pytest.mark.parametrize("algorithm", ["pv", "qlearning", "handcoded", "pr"])
def test_a_loaded_checkpoint_continues_exactly_like_the_original(tmp_path, algorithm):
    trained = run(algorithm, 1, 3000).learner
    path = save_checkpoint(trained, tmp_path / "ckpt.npz", extra={"step": 3000})
    loaded, extra = load_checkpoint(path)
    assert extra == {"step": 3000} and type(loaded) is type(trained)
    assert np.array_equal(continue_run(trained, 7, 1500), continue_run(loaded, 7, 1500))


#: Attributes that are caches of other state, rebuilt on demand (never saved).
# Derived state a loaded learner rebuilds: pr's relevance order of its rules is made again at its first ranking.
CACHES = {"_structure", "_observed_cache", "_version", "_cache", "_order", "_order_score", "_order_i", "_order_e",
          "_ordered"}


def _same(a, b) -> bool:
    if isinstance(a, np.ndarray):
        return isinstance(b, np.ndarray) and a.shape == b.shape and a.dtype == b.dtype and np.array_equal(a, b,
                                                                                                          equal_nan=True)
    if isinstance(a, np.random.Generator):
        return isinstance(b, np.random.Generator) and a.bit_generator.state == b.bit_generator.state
    if isinstance(a, dict):
        return isinstance(b, dict) and a.keys() == b.keys() and all(_same(a[k], b[k]) for k in a)
    return type(a) is type(b) and a == b


@pytest.mark.parametrize("algorithm, steps, kwargs", [
    ("pv", 4000, {}), ("pr", 1200, {}), ("qlearning", 2000, {}), ("handcoded", 300, {"handcoded_exploration": 0.3}),
    # Parameters other than the defaults must come back too (a loader that drops them builds a default learner).
    ("pv", 1500, {"pv_config": PVConfig(gamma=0.8, beta=0.95, eta=8, delta=7.0, tau=2, mu=150, lam=0.9)}),
    ("pr", 800, {"pr_config": PRConfig(gamma=0.8, beta=0.95, eta=8, delta=20.0, tau=2, mu=900, protect=50,
                                       horizon=900.0, leg_rules=True, claim_tried=False)}),
    ("pr", 800, {"pr_config": PRConfig(forget=5, guard_early=True, new_rule_credit=0.1)}),  # idle and r learned
    ("pr", 800, {"pr_config": PRConfig(credit_per_slot=0.5)}),  # the credit from step 750 (1,500 slots)
    ("pr", 800, {"pr_config": PRConfig(replay=1, replay_window=300)}),  # remembered transitions, the window wrapped
    # A renewal that emptied the pool (at update 300) and renews for as long as the first phase.
    ("pr", 800, {"pr_config": PRConfig(credit_after=200, credit_per_slot=0.0, retry_check=100, retry_below=1000.0,
                                       retry_turnover=0, retry_restart=True)}),
    ("qlearning", 800, {"q_config": QConfig(alpha=0.3, epsilon=0.2, gamma=0.8)})])
def test_a_checkpoint_restores_every_attribute_of_the_learner(tmp_path, algorithm, steps, kwargs):
    """Every attribute -- statistics, parents, creation errors, scores, the redundancy cache,
    the generated/removed counters, the random state, the configuration -- but the caches."""
    learner = make_learner(algorithm, 0, spawn_rngs(2)["learner"], **kwargs)
    trained = run(algorithm, 2, steps, learner=learner).learner
    loaded, _ = load_checkpoint(save_checkpoint(trained, tmp_path / "c.npz"))
    assert type(loaded) is type(trained)
    differ = [name for name, value in vars(trained).items()
              if name not in CACHES and not _same(value, vars(loaded).get(name, "<missing>"))]
    assert differ == []
    assert set(vars(loaded)) == set(vars(trained))
    assert np.array_equal(continue_run(trained, 7, 500), continue_run(loaded, 7, 500))


def test_pv_checkpoint_restores_views_statistics_and_counters(tmp_path):
    pv = run("pv", 2, 4000).learner
    loaded, _ = load_checkpoint(save_checkpoint(pv, tmp_path / "pv.npz"))
    assert np.array_equal(loaded.masks, pv.masks) and np.array_equal(loaded.stats, pv.stats)
    assert (loaded.steps, loaded.n_views, loaded.q_min, loaded.q_max) == (pv.steps, pv.n_views, pv.q_min, pv.q_max)
    assert loaded.rng.bit_generator.state == pv.rng.bit_generator.state


def test_pr_checkpoint_restores_rules_statistics_and_counters(tmp_path):
    pr = run("pr", 9, 1200).learner
    loaded, _ = load_checkpoint(save_checkpoint(pr, tmp_path / "pr.npz"))
    assert loaded.config == pr.config and loaded.rng.bit_generator.state == pr.rng.bit_generator.state
    for name in ("view", "care", "val", "in_use", "q", "e", "i", "uses", "seen_step", "seen_descend", "wins"):
        assert np.array_equal(getattr(loaded, name), getattr(pr, name)), name
    assert (loaded.steps, loaded.rules_generated, loaded.q_min, loaded.q_max) == (
        pr.steps, pr.rules_generated, pr.q_min, pr.q_max)
    with np.load(tmp_path / "pr.npz") as d:
        arrays = {k: d[k] for k in d.files}
    for name, change, message in [("q", np.nan, "NaN"), ("i", 99.0, "confidence indices"), ("care", 64, "commands")]:
        damaged = arrays[name].copy()
        damaged[1] = change
        np.savez(tmp_path / "bad.npz", **dict(arrays, **{name: damaged}))
        with pytest.raises(CheckpointError, match=message):
            load_checkpoint(tmp_path / "bad.npz")


def test_save_is_atomic_and_never_leaves_a_partial_file(tmp_path):
    pv = run("pv", 0, 500).learner
    path = save_checkpoint(pv, tmp_path / "a.npz")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.npz"]  # the temporary file was renamed
    first = path.read_bytes()
    save_checkpoint(run("pv", 0, 800).learner, path)
    assert path.read_bytes() != first
    assert load_checkpoint(path)[0].steps == 800 - 4  # four episode ends are not learned from


def test_damaged_foreign_and_incompatible_checkpoints_are_refused_clearly(tmp_path):
    good = save_checkpoint(run("pv", 0, 500).learner, tmp_path / "good.npz").read_bytes()
    cases = {
        "missing.npz": None,
        "truncated.npz": good[: len(good) // 2],
        "text.npz": b"hello, I am not a checkpoint",
    }
    foreign = io.BytesIO()
    np.savez(foreign, weights=np.zeros(3))
    cases["foreign.npz"] = foreign.getvalue()
    for name, data in cases.items():
        if data is not None:
            (tmp_path / name).write_bytes(data)
        with pytest.raises(CheckpointError, match=name):
            load_checkpoint(tmp_path / name)
    # Incompatible: a future format version, and statistics tampered out of range.
    with zipfile.ZipFile(io.BytesIO(good)) as z:
        entries = {n: z.read(n) for n in z.namelist()}
    with np.load(io.BytesIO(good)) as d:
        arrays = {k: d[k] for k in d.files}

    meta = json.loads(arrays["meta"].tobytes())
    for change, message in [({"version": 99}, "format version 99"), ({"kind": "sarsa"}, "unknown learner kind")]:
        bad = dict(arrays, meta=meta_bytes({**meta, **change}))
        np.savez(tmp_path / "bad.npz", **bad)
        with pytest.raises(CheckpointError, match=message):
            load_checkpoint(tmp_path / "bad.npz")
    records = arrays["records"].copy()
    records[30, 5, 2] = 99  # confidence index beyond eta
    np.savez(tmp_path / "bad.npz", **dict(arrays, records=records))
    with pytest.raises(CheckpointError, match="confidence indices"):
        load_checkpoint(tmp_path / "bad.npz")
    assert "meta.npy" in entries and "records.npy" in entries  # the good file was a real archive of the arrays


def test_a_refused_checkpoint_is_kept_aside_not_overwritten(tmp_path):
    path = tmp_path / "c.npz"
    path.write_bytes(b"garbage")
    moved = set_aside(path)
    assert not path.exists() and moved.read_bytes() == b"garbage" and moved.name == "c.npz.rejected-1"
    path.write_bytes(b"more garbage")
    assert set_aside(path).name == "c.npz.rejected-2"


@pytest.fixture(scope="module")
def good_bytes(tmp_path_factory) -> bytes:
    """A good checkpoint (a fixture, not a module-level cache, which mutation testing's forks would inherit)."""
    return save_checkpoint(run("pv", 0, 300).learner, tmp_path_factory.mktemp("g") / "g.npz").read_bytes()


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=st.data())
def test_fuzzed_checkpoints_give_a_clear_error_or_a_valid_learner(tmp_path_factory, good_bytes, data):
    good = good_bytes
    mode = data.draw(st.sampled_from(["random", "truncate", "flip"]))
    if mode == "random":
        blob = data.draw(st.binary(max_size=4096))
    elif mode == "truncate":
        blob = good[: data.draw(st.integers(0, len(good) - 1))]
    else:
        blob = bytearray(good)
        for pos in data.draw(st.lists(st.integers(0, len(good) - 1), min_size=1, max_size=8)):
            blob[pos] ^= 1 << data.draw(st.integers(0, 7))
        blob = bytes(blob)
    path = tmp_path_factory.mktemp("f") / "fuzz.npz"
    path.write_bytes(blob)
    try:
        learner, _ = load_checkpoint(path)
    except CheckpointError as exc:
        assert "fuzz.npz" in str(exc)
        return
    # A flip that survived validation (e.g. inside a float) must still give a working learner.
    rngs = spawn_rngs(0)
    task = GaitTask(rngs["robot"], rngs["features"])
    f = task.observe()
    for _ in range(20):
        a = learner.act(f)
        r, _ = task.step(a)
        f2 = task.observe()
        learner.learn(f, a, r, f2)
        f = f2


def _arrays_and_meta(path) -> tuple[dict, dict]:

    with np.load(path) as d:
        arrays = {k: d[k] for k in d.files}
    return arrays, json.loads(arrays.pop("meta").tobytes())


def meta_bytes(meta: object) -> np.ndarray:
    """A meta entry as checkpoints store it: the JSON text's bytes."""
    return np.frombuffer(json.dumps(meta).encode(), dtype=np.uint8)


def _write(path, arrays: dict, meta: dict) -> None:

    np.savez(path, meta=meta_bytes(meta), **arrays)


def _set(name: str, index, value):
    """A damage: ``arrays[name][index] = value``."""
    def damage(arrays: dict, meta: dict) -> None:
        arrays[name] = arrays[name].copy()
        arrays[name][index] = value
    return damage


def _drop(name: str):
    return lambda arrays, meta: arrays.pop(name)


def _reshape(name: str):
    return lambda arrays, meta: arrays.__setitem__(name, arrays[name][:-1])


def _meta(**change):
    return lambda arrays, meta: meta.update(change)


def _config(**change):
    return lambda arrays, meta: meta["config"].update(change)


#: (learner, damage, the words the refusal must contain): each check of the loader, one case.
DAMAGES = [
    ("pv", _drop("masks"), "array 'masks' missing"),
    ("pv", _drop("judged"), "array 'judged' missing"),
    ("pv", _reshape("score"), r"array 'score' has shape \(123, 64\), expected \(124, 64\)"),
    ("pv", _set("in_use", 3, False), "order-1 views are missing"),
    ("pv", _set("masks", (5, 5), False), "order-1 views are missing"),
    ("pv", _set("parents", (30, 0), 124), "component indices out of range"),
    ("pv", _set("parents", (30, 1), -2), "component indices out of range"),
    ("pv", _set("records", (3, 2, 0), np.inf), "statistics contain NaN or infinity"),
    ("pv", _set("records", (3, 2, 2), 0.5), r"confidence indices outside \[0, eta\]"),
    ("pv", _set("records", (3, 2, 2), -1.0), r"confidence indices outside \[0, eta\]"),
    ("pv", _set("records", (3, 2, 3), 0.5), "confidences disagree with their indices"),
    ("pv", _set("records", (3, 2, 1), -1.0), "negative error estimates"),
    ("pv", _set("records", (3, 2, 4), np.inf), "intervals disagree with q and e"),
    ("pv", _set("records", (3, 2, 4), -3.0), "intervals disagree with q and e"),
    ("pv", _set("records", (3, 2, 5), 7.0), "intervals disagree with q and e"),
    ("pv", _set("score", (3, 2), 0.5), "winner scores disagree with c and e"),
    ("pv", _set("records", (124, 0, 5), 0.0), "the missing-component record is damaged"),
    ("pv", _set("masks", 24, np.eye(24, dtype=bool)[0]), "duplicate views"),
    ("pv", _config(mu=-1), r"invalid PVConfig \{.*\}: mu must be an integer >= 1"),
    ("pv", _config(extra=1), r"PVConfig parameters \[.*'extra'.*\] do not match \['beta', .*\]"),
    ("pv", _meta(config=None), "PVConfig parameters missing"),
    ("pv", _meta(rng={"bit_generator": "MT19937"}), "unsupported bit generator 'MT19937'"),
    ("pr", _drop("wins"), "array 'wins' missing"),
    ("pr", _reshape("q"), rf"array 'q' has shape \({PRConfig().mu - 1},\), expected \({PRConfig().mu},\)"),
    ("pr", lambda a, m: [a.__setitem__(k, np.concatenate([a[k][:1], a[k][2:3], a[k][2:]]))
                         for k in ("view", "support", "care", "val")], "duplicate rules"),
    ("pr", _set("support", (0, 3), True), "the empty rule has a support"),
    ("pr", _set("support", 1, False), "a rule's support lacks a feature of its view"),
    ("pr", lambda a, m: a.__setitem__("uses", a["uses"].astype(np.float32)), "array 'uses' has dtype float32, expected float64"),
    ("pr", _set("in_use", 0, False), "the empty rule is missing"),
    ("pr", _set("view", (0, 3), True), "the empty rule is missing"),
    ("pr", _set("care", 0, 1), "the empty rule is missing"),
    ("pr", _set("val", 1, 64), "commands outside the legs"),
    ("pr", _set("care", 1, -1), "commands outside the legs"),
    ("pr", _set("created", 1, np.nan), "statistics contain NaN or infinity"),
    ("pr", _set("i", 1, 2.5), r"confidence indices outside \[0, eta\]"),
    ("pr", _set("e", 1, -0.5), "negative error estimates"),
    ("pr", _set("wins", 1, -1.0), "negative usefulness counts"),
    ("pr", _meta(n_actions=32), "n_actions is not 2\\^n_legs"),
    ("pr", _meta(erring=1.5), r"erring missing or outside \[0, 1\]"),
    ("pr", _meta(erring=-0.01), r"erring missing or outside \[0, 1\]"),
    ("pr", lambda a, m: m.pop("erring"), r"erring missing or outside \[0, 1\]"),
    ("pr", lambda a, m: m.update(settled_at=m["steps"] + 1), "settled_at missing or not a step of the run"),
    ("pr", _meta(settled_at=0), "settled_at missing or not a step of the run"),
    ("pr", _meta(settled_at=5.0), "settled_at missing or not a step of the run"),
    ("pr", lambda a, m: m.pop("settled_at"), "settled_at missing or not a step of the run"),
    ("pr", _meta(recent_reward=float("inf")), "recent_reward missing or not finite"),
    ("pr", lambda a, m: m.pop("recent_reward"), "recent_reward missing or not finite"),
    ("pr", _meta(retries=-1), "retries missing or negative"),
    ("pr", _meta(retries=1.0), "retries missing or negative"),
    ("pr", _meta(retries=1), "more retries than the run's steps allow"),  # retry_check 0: no renewal can happen
    ("pr", lambda a, m: m.update(retries=1, config={**m["config"], "credit_after": 0}),
     "more retries than the run's steps allow"),  # early enough, but retry_check 0 never renews
    ("pr", lambda a, m: m.update(retries=2, config={**m["config"], "credit_after": 0, "retry_check": 1}),
     "more retries than retry_limit"),
    ("pr", lambda a, m: m.update(retries=1, config={**m["config"], "retry_check": 1, "credit_after": m["steps"]}),
     "more retries than the run's steps allow"),  # the check would come one step after the checkpoint
    ("pr", lambda a, m: m.pop("credit_from"), "credit_from missing or not a step"),
    ("pr", _meta(credit_from=25000.0), "credit_from missing or not a step"),
    ("pr", _meta(credit_from=24999), "credit_from moved without a renewal"),
    ("pr", lambda a, m: m.update(retries=1, credit_from=m["steps"] + 10001,
                                 config={**m["config"], "credit_after": 0, "retry_check": 1}),
     "more retries than the run's steps allow"),  # a renewal's credit phase at most retry_turnover ahead
    ("pr", _meta(retry_erring=1.5), r"retry_erring missing or outside \[0, 1\]"),
    ("pr", lambda a, m: m.pop("retry_erring"), r"retry_erring missing or outside \[0, 1\]"),
    ("pr_replay", _drop("replay_reward"), "array 'replay_reward' missing"),
    ("pr_replay", _drop("replay_erred"), "array 'replay_erred' missing"),
    ("pr_replay", _reshape("replay_features"), r"array 'replay_features' has shape \(49, 24\), expected \(50, 24\)"),
    ("pr_replay", _set("replay_action", 3, 64), "remembered actions outside the actions"),
    ("pr_replay", _set("replay_action", 3, -1), "remembered actions outside the actions"),
    ("pr_replay", _set("replay_next_action", 3, -2), "remembered actions outside the actions"),
    ("pr_replay", _set("replay_reward", 3, np.nan), "remembered rewards contain NaN or infinity"),
    ("pr_replay", _config(replay_window=60), r"array 'replay_features' has shape \(50, 24\), expected \(60, 24\)"),
    ("pr_replay", lambda a, m: m.pop("transitions"), "transitions missing or more than the updates"),
    ("pr_replay", _meta(transitions=-1), "transitions missing or more than the updates"),
    ("pr_replay", _meta(transitions=True), "transitions missing or more than the updates"),
    ("pr_replay", lambda a, m: m.update(transitions=m["steps"] + 1), "transitions missing or more than the updates"),
    ("qlearning", _drop("values"), "Q table missing"),
    ("qlearning", _reshape("values"), "Q table has the wrong shape"),
    ("qlearning", _set("values", (0, 3), np.nan), "Q values contain NaN or infinity"),
    ("qlearning", lambda a, m: a.__setitem__("keys", np.repeat(a["keys"][:1], len(a["keys"]), axis=0)),
     "duplicate situations in the Q table"),
    ("handcoded", _meta(exploration=1.5), r"exploration 1.5 outside \[0, 1\]"),
]


@pytest.fixture(scope="module")
def good_checkpoints(tmp_path_factory) -> dict:
    """A checkpoint of each learner after 600 steps (seed 3), to damage; pr_replay: pr with a replay memory."""
    out = {}
    for name in ("pv", "pr", "qlearning", "handcoded", "pr_replay"):
        algorithm = name.partition("_")[0]
        kwargs = ({"handcoded_exploration": 0.2} if name == "handcoded" else
                  {"pr_config": PRConfig(replay=1, replay_window=50)} if name == "pr_replay" else {})
        learner = make_learner(algorithm, 0, spawn_rngs(3)["learner"], **kwargs)
        out[name] = save_checkpoint(run(algorithm, 3, 600, learner=learner).learner,
                                    tmp_path_factory.mktemp("good") / f"{name}.npz")
    return out


@pytest.mark.parametrize("algorithm, damage, message", DAMAGES,
                         ids=[f"{algorithm}-{k}" for k, (algorithm, _, _) in enumerate(DAMAGES)])
def test_each_kind_of_damage_is_refused_with_its_own_message(tmp_path, good_checkpoints, algorithm, damage, message):
    """One damage at a time to an otherwise good checkpoint: refused, naming the file and the problem."""
    arrays, meta = _arrays_and_meta(good_checkpoints[algorithm])
    damage(arrays, meta)
    _write(tmp_path / "bad.npz", arrays, meta)
    with pytest.raises(CheckpointError) as refused:
        load_checkpoint(tmp_path / "bad.npz")
    assert re.fullmatch(f"checkpoint {re.escape(str(tmp_path / 'bad.npz'))}: {message}", str(refused.value)), refused.value


@pytest.mark.parametrize("erring, settled_at", [(0.0, "first"), (1.0, "last"), (0.5, None)])
def test_the_edges_of_erring_and_settled_at_load(tmp_path, good_checkpoints, erring, settled_at):
    """erring anywhere in [0, 1], settled_at any step from the first to the checkpoint's, or None."""
    arrays, meta = _arrays_and_meta(good_checkpoints["pr"])
    settled_at = {"first": 1, "last": meta["steps"]}.get(settled_at, settled_at)
    meta.update(erring=erring, settled_at=settled_at)
    _write(tmp_path / "edge.npz", arrays, meta)
    loaded, _ = load_checkpoint(tmp_path / "edge.npz")
    assert (loaded.erring, loaded.settled_at) == (erring, settled_at)


def test_a_renewed_turnover_keeps_its_schedule_through_a_checkpoint(tmp_path):
    """Two renewals (checks at steps 150 and 300, the reward always below retry_below): the loaded
    learner's next credit phase starts where the saved one's would, at step 400."""
    config = PRConfig(credit_after=100, retry_check=50, retry_below=1000.0, retry_turnover=100, settle_window=20,
                      retry_limit=2, replay=0)  # one update a step: the schedule below is in steps
    learner = run("pr", 4, 320, learner=make_learner("pr", 0, spawn_rngs(4)["learner"], pr_config=config)).learner
    assert learner.retries == 2 and learner.credit_from == 400 and not learner._late()
    loaded, _ = load_checkpoint(save_checkpoint(learner, tmp_path / "renewed.npz"))
    assert (loaded.retries, loaded.recent_reward, loaded.credit_from) == (2, learner.recent_reward, 400)
    assert loaded.retry_erring == learner.retry_erring


def test_a_renewal_at_a_later_check_keeps_its_credit_phase_through_a_checkpoint(tmp_path):
    """With retry_trend a renewal can come at any check, so the credit phase's start is saved, not
    derived: a learner whose first check ramped and whose second renewed resumes in the turnover."""
    config = PRConfig(credit_after=100, retry_check=50, retry_below=1000.0, retry_turnover=100, retry_trend=True)
    learner = make_learner("pr", 0, spawn_rngs(4)["learner"], pr_config=config)
    for step, erring in [(100, 0.8), (150, 0.5), (200, 0.5)]:  # ramping at 150, stalled at 200
        learner.steps, learner.erring = step, erring
        learner._check_retry(0.0)
    assert (learner.retries, learner.credit_from) == (1, 300)
    loaded, _ = load_checkpoint(save_checkpoint(learner, tmp_path / "late_renewal.npz"))
    assert (loaded.retries, loaded.credit_from, loaded.retry_erring) == (1, 300, 0.5) and not loaded._late()


def test_a_settled_pr_learner_keeps_its_switch_through_a_checkpoint(tmp_path):
    learner = make_learner("pr", 0, spawn_rngs(4)["learner"], pr_config=PRConfig(settle_rate=0.9, settle_window=20))
    learner = run("pr", 4, 400, learner=learner).learner
    assert learner.settled_at is not None and 0.0 < learner.erring < 1.0
    loaded, _ = load_checkpoint(save_checkpoint(learner, tmp_path / "settled.npz"))
    assert (loaded.erring, loaded.settled_at) == (learner.erring, learner.settled_at)


def test_a_handcoded_checkpoint_keeps_its_exploration_and_random_state(tmp_path):
    rng = np.random.default_rng(5)
    rng.random(3)
    loaded, _ = load_checkpoint(save_checkpoint(make_learner("handcoded", 0, rng, handcoded_exploration=0.25),
                                                tmp_path / "h.npz"))
    assert loaded.exploration == 0.25 and loaded.rng.bit_generator.state == rng.bit_generator.state
    from pv_gait.core.learners import HandCodedGait

    plain, _ = load_checkpoint(save_checkpoint(HandCodedGait(), tmp_path / "p.npz"))
    assert plain.exploration == 0.0 and plain.rng is None


def test_set_aside_gives_up_clearly_when_every_name_is_taken(tmp_path, monkeypatch):
    from pathlib import Path

    path = tmp_path / "c.npz"
    path.write_bytes(b"x")
    monkeypatch.setattr(Path, "exists", lambda self: True)
    with pytest.raises(CheckpointError, match="too many rejected copies beside it"):
        set_aside(path)
    assert path.read_bytes() == b"x"


def test_save_makes_missing_directories_and_replaces_a_crash_s_leftover(tmp_path):
    learner = run("pv", 0, 200).learner
    path = tmp_path / "a" / "b" / "ckpt.npz"
    save_checkpoint(learner, path)
    (path.parent / "ckpt.npz.tmp").write_bytes(b"half a checkpoint")  # what a crash while saving leaves
    save_checkpoint(learner, path)
    assert sorted(p.name for p in path.parent.iterdir()) == ["ckpt.npz"]
    assert load_checkpoint(path)[0].steps == learner.steps
    from pv_gait.core.learners.base import GreedyPolicy

    with pytest.raises(TypeError, match="^cannot checkpoint a GreedyPolicy$"):
        save_checkpoint(GreedyPolicy(learner), tmp_path / "x.npz")


def refusal(path) -> str:
    with pytest.raises(CheckpointError) as error:
        load_checkpoint(path)
    return str(error.value)


def test_a_file_that_is_not_an_npz_archive_is_refused_with_the_readers_reason(tmp_path):
    path = tmp_path / "text.npz"
    path.write_bytes(b"hello, I am not a checkpoint")
    words = refusal(path)  # numpy's own reason follows the exception's name; its wording is numpy's
    assert words.startswith(f"checkpoint {path}: not a readable .npz file (ValueError: ") and words.endswith(")")
    assert "pickle" in words  # not a zip archive, so numpy took it for a pickle and refused to load one
    assert refusal(tmp_path / "none.npz") == f"checkpoint {tmp_path / 'none.npz'}: no such file"


@pytest.mark.parametrize(
    "entries, problem",
    [
        ({"weights": np.zeros(3)}, "no 'meta' entry (not a pv_gait checkpoint)"),
        ({"meta": meta_bytes(["format", "pv_gait-checkpoint"])}, "not a pv_gait checkpoint"),
        ({"meta": meta_bytes({"format": "something else", "version": 1})}, "not a pv_gait checkpoint"),
    ],
)
def test_an_archive_of_something_else_is_refused_in_words(tmp_path, entries, problem):
    path = tmp_path / "foreign.npz"
    np.savez(path, **entries)
    assert refusal(path) == f"checkpoint {path}: {problem}"


def test_a_handcoded_checkpoint_without_exploration_explores_not(tmp_path):
    path = save_checkpoint(make_learner("handcoded", 0, np.random.default_rng(0), handcoded_exploration=0.2),
                           tmp_path / "gait.npz")
    arrays, meta = _arrays_and_meta(path)
    assert meta.pop("exploration") == 0.2
    _write(path, arrays, meta)
    assert load_checkpoint(path)[0].exploration == 0.0


def test_exploration_at_its_edges_loads_and_a_missing_extra_is_empty(tmp_path):
    for exploration in (0.0, 1.0):
        learner = make_learner("handcoded", 0, np.random.default_rng(0), handcoded_exploration=exploration)
        path = save_checkpoint(learner, tmp_path / "gait.npz", extra={"seed": 3})
        assert load_checkpoint(path)[0].exploration == exploration and load_checkpoint(path)[1] == {"seed": 3}
    arrays, meta = _arrays_and_meta(path)
    del meta["extra"]
    _write(path, arrays, meta)
    assert load_checkpoint(path)[1] == {}
