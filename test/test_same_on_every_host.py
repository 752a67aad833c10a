"""A run does not depend on the SIMD loops numpy picks for the host's CPU.

On a CPU with AVX-512, numpy 2 computes float64 exp and pow with SIMD loops of its own that differ
from the C library's in the last bit for some 5% of arguments; on AVX2 it calls the C library. The
learners take exp and pow from the C library (docs/algorithm.md, "Runs the same on every host"), so
the same seed gives the same learner, to the bit, whichever loops numpy may use. The test runs the
learners again in a child process in which numpy may not use its AVX-512 loops
(``NPY_DISABLE_CPU_FEATURES``) and compares their whole state, as a checkpoint holds it. On a host
without AVX-512 both processes take the same path and the test checks only that the run is
reproducible.
"""

import hashlib
import json
import os
import subprocess
import sys

import numpy as np

from pv_gait.core.learners.partial_rules import PRConfig
from pv_gait.core.persistence import learner_state
from pv_gait.core.runner import run

# (algorithm, seed, steps, pr_config): the confidence table's differing entries act on both
# learners' defaults; the small pr pool evicts and credits from the start, so the usefulness decay
# acts too, and with rules over partial commands a max-of-draws guess.
RUNS = (("pr", 6, 1500, PRConfig()), ("pv", 0, 1500, PRConfig()), ("pr", 6, 1500, PRConfig(mu=150, credit_after=0)),
        ("pr", 7, 1500, PRConfig(mu=150, credit_after=0, leg_rules=True)))
NO_AVX512 = "X86_V4 AVX512_ICL AVX512_SPR AVX512_SKX"


def state_digest(algorithm: str, seed: int, steps: int, pr_config: PRConfig) -> str:
    """sha256 of the learner's whole state after the run, as a checkpoint holds it
    (:func:`~pv_gait.core.persistence.learner_state`: its scalars, generator and arrays)."""
    meta, arrays = learner_state(run(algorithm, seed, steps, pr_config=pr_config).learner)
    digest = hashlib.sha256(json.dumps(meta, sort_keys=True).encode())  # floats by repr: to the bit
    for name in sorted(arrays):
        digest.update(name.encode() + np.ascontiguousarray(arrays[name]).tobytes())
    return digest.hexdigest()


def test_learner_state_is_the_same_to_the_bit_without_numpys_avx512_loops() -> None:
    here = [state_digest(*args) for args in RUNS]
    code = ("import sys; sys.path[:0] = [sys.argv[1]]; from test_same_on_every_host import RUNS, state_digest; "
            "print(*(state_digest(*args) for args in RUNS))")
    env = dict(os.environ, NPY_DISABLE_CPU_FEATURES=NO_AVX512)
    child = subprocess.run([sys.executable, "-c", code, os.path.dirname(__file__)], env=env, capture_output=True,
                           text=True, timeout=300, check=True)
    assert child.stdout.split() == here
