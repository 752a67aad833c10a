"""The words of load_checkpoint's refusals for files that are no checkpoint (each message whole), and
what a checkpoint may leave out."""

from __future__ import annotations

import json

import numpy as np
import pytest
from test_persistence import _arrays_and_meta, _write

from pv_gait.core.learners import make_learner
from pv_gait.core.persistence import CheckpointError, load_checkpoint, save_checkpoint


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


def meta_bytes(meta: object) -> np.ndarray:
    return np.frombuffer(json.dumps(meta).encode(), dtype=np.uint8)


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
