"""`scripts/speed_ab.py`: the in-process paired timing of a revision's `pr` against the working tree's.

What it must get right is that both sides are the learner they claim to be and run the same task:
the working tree against its own HEAD makes the same rewards step for step (the script compares
them), and a revision it cannot read is refused with the reason.
"""

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SCRIPT = ROOT / "scripts" / "speed_ab.py"


def speed_ab(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, str(SCRIPT), *args], capture_output=True, text=True, cwd=ROOT,
                          env=os.environ, timeout=300)


def learner_changed_since_head() -> bool:
    files = ["pv_gait/core/learners/partial_rules.py", "pv_gait/core/learners/partial_rules_kernels.py"]
    return subprocess.run(["git", "diff", "--quiet", "HEAD", "--", *files], cwd=ROOT).returncode != 0


def test_head_against_the_working_tree_runs_both_learners_in_lockstep_with_the_same_rewards() -> None:
    done = speed_ab("HEAD", "--steps", "1000", "--chunk", "250", "--seed", "3")
    assert done.returncode == 0, done.stderr
    line = done.stdout.strip().splitlines()[-1]
    assert re.search(r"1000 steps of seed 3 \(K = 0\) in 250-step chunks", line), line
    assert re.search(r"chunk ratio \d+\.\d{3} \(interquartile \d+\.\d{3}-\d+\.\d{3}\)", line), line
    # A fresh clone's working tree is HEAD; in a checkout with an edited learner the rewards may
    # differ, which the script must then say.
    assert line.endswith("rewards the same") or learner_changed_since_head() and line.endswith("rewards DIFFERENT"), line


def test_a_revision_with_another_learner_is_that_learner_and_makes_other_rewards() -> None:
    """The parent of 1d21f75, before the error became a root mean square (``squared_error``): its
    learner is loaded, not the working tree's, so seed 3's rewards differ within 1,000 steps."""
    rev = "1d21f75~1"
    if subprocess.run(["git", "cat-file", "-e", f"{rev}^{{commit}}"], cwd=ROOT).returncode:
        pytest.skip(f"{rev} is not in this clone's history")
    done = speed_ab(rev, "--steps", "1000", "--chunk", "250", "--seed", "3")
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip().endswith("rewards DIFFERENT"), done.stdout


def test_a_revision_that_does_not_exist_is_refused_with_the_reason() -> None:
    done = speed_ab("no-such-revision", "--steps", "1000")
    assert done.returncode != 0
    assert "cannot read pv_gait/core/learners/partial_rules.py at 'no-such-revision'" in done.stderr


def test_fewer_steps_than_two_chunks_is_refused() -> None:
    done = speed_ab("HEAD", "--steps", "400", "--chunk", "250")
    assert done.returncode == 2
    assert "--steps must hold at least two chunks" in done.stderr
