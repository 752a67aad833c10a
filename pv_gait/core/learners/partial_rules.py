"""The partial-rule learner of the sequel (Porta & Celaya 2005), as measured and completed for pv_gait.

A *partial rule* w = (v, c) pairs a partial view v (features that must all be
active) with a *partial command* c (a step/descend order for some of the legs).
It is *active* when its view is observed and it *agrees* with a joint action
when the action gives every leg of c the order c gives it. The empty rule (no
feature, no leg) is always active and agrees with every action; the paper's
partial views are the rules whose command names every leg.

Names, explained once (docs/algorithm.md, section "Partial rules"):

- q[w]    estimate of the discounted return of the actions w agrees with.
- e[w]    root of the running mean of (q[w] - target)^2 (``squared_error``; else of |q[w] - target|):
          how wrong w's prediction is.
- i[w]    confidence index (evidence): +1 when a target falls inside
          [q - 2e, q + 2e], -1 when outside (with ``proportional``: down by
          how many interval half-widths it misses by).
- c[w]    confidence beta * smoothstep(i / eta), in [0, beta] (pv's sigmoid-like table).
- m[w]    learning rate max(alpha, 1 - c): the seed paper's 1 - c, floored at alpha.
- r[w]    mean immediate reward of w's updates (with ``credit_vetoes`` or ``guard_early`` only).
- relevance c / (1 + e) (the seed paper's rho times c); the *winner* for an
          action is the most relevant competing rule that claims it.
- idle[w] times w competed since its last update (with ``forget`` only).
- support[w] the features present at every update of w; w competes only in
          situations that hold all of them (``tested_situations``).
- gamma   discount.  beta  top confidence.  eta  evidence for full confidence.
- delta   winner error |q - target| above which rules are generated.
- tau     rules generated per wrong prediction.   mu  maximum number of rules.

Steps, here, are updates: a step the robot took, or one of its recent transitions
learned again (``replay``, in the turnover phase). Every schedule below counts them.

Actions are integers whose bit j is leg j's order (1: step). Nothing here
enumerates the 2^legs actions: the action search walks the rules in relevance
order (its cost is stated in :meth:`PartialRuleLearner._best`).
"""

from __future__ import annotations

import math
from collections.abc import Collection
from dataclasses import dataclass

import numpy as np

from pv_gait.core.learners import partial_rules_kernels as kernels
from pv_gait.core.learners.base import check_config, check_action, check_features
from pv_gait.core.learners.partial_views import confidence_table


_NO_ACTIONS = np.zeros(0, dtype=np.int64)  # the actions _best excludes when told none (read, never written)


@dataclass(frozen=True)
class PRConfig:
    """Parameters of the partial-rule learner (docs/algorithm.md, section "Partial rules", gives the
    reason and the measured effect of each choice)."""

    gamma: float = 0.95
    """Discount factor of the return that q estimates. 0.95, not the seed paper's 0.9: on the tuning
    seeds it ends in a tripod in more seeds and its greedy policy walks better (docs/algorithm.md,
    "The discount and the turnover phase")."""
    beta: float = 0.99
    """Top confidence."""
    eta: int = 14
    """Confidence index at which the confidence reaches beta (the seed paper's 10; 14 from the search)."""
    delta: float = 2.308851183550489
    """Winner prediction error |q_w - target| above which rules are generated. The value is the
    `pv-gait tune` search's (docs/results/compare/tuning.json): with the small mu below, a rule is
    generated at most steps and the pool turns over every few hundred steps, which forgets the
    confident early estimates that otherwise lock the learner out of the tripod (docs/algorithm.md,
    "The searched defaults")."""
    tau: int = 1
    """Maximum number of rules generated per wrong prediction (the seed paper's 3; 2 from the search).
    1 since session 44, with ``credit_per_slot`` 10: one join per erring step makes the search
    keep the tripod at shorter turnovers (tuning seeds, K = 0, 15,000 steps, no renewal: seeds off
    the tripod after the credit 0 against 4 at ``credit_per_slot`` 8, 2 against 8 at 7, 0 against
    1 at 9 and 10; 50,000 steps with the renewal at 10: 24.29, 20/20, 22.5 at 8,600 with no seed
    renewed, against 24.35 with three renewed; docs/algorithm.md, "One join per erring step and a
    turnover of 10 per slot (session 44)")."""
    mu: int = 1500
    """Maximum number of rules (ten values each: 15,000 values, within pv's 23,808; the search's
    1,500 walks more seeds than 2,380: eviction is what makes it forget)."""
    mu_features: int = 24
    """The number of features mu is sized for: with more, the pool grows in proportion, to
    ceil(mu * n_features / mu_features) slots, since each feature brings its one-feature rules
    (0, or as many features or fewer: mu). 24, the hexapod's features without irrelevant ones, keeps
    its slots per feature at K = 0 (1,500 / 24) with irrelevant features: 1,875 slots at K = 6,
    7,750 at K = 100 (docs/algorithm.md, "Many irrelevant features")."""
    protect: int = 250
    """Steps a generated rule is safe from eviction (time to gather evidence)."""
    horizon: float = 1000.0
    """Time constant (steps) of the decay of a rule's usefulness (its recent wins)."""
    horizon_growth: float = 0.0
    """Steps the horizon gains per step of the learner's age (horizon + horizon_growth * steps): a
    memory that lengthens as the values settle (0: a fixed horizon)."""
    leg_rules: bool = False
    """Also start with the empty-view rules that command a single leg (partial commands)."""
    claim_tried: bool = True
    """A rule claims, on a leg it leaves free, only the orders it has been updated with."""
    tested_situations: bool = True
    """A rule competes for actions only in situations holding every feature that was present at all
    of its updates (its *support*): it never vouches for a kind of situation it was not tested in."""
    pessimistic_views: bool = False
    """With ``tested_situations``, a rule whose q < 0 (it predicts a loss) competes wherever its
    view is active, not only where its support holds: generalising a loss wrongly costs an untried
    command, a gain wrongly a loop. Tried against the vetoes at K = 6, rate 0.9, on the reading that
    a vetoed command's rules keep supports holding the mostly-on irrelevant features; that reading
    was wrong. A vetoed command's target is -50 + gamma V(s), positive where the robot can walk, and
    the rules that know it compete but lose on relevance; measured on the tuning seeds: 22.86
    against 23.07 (docs/algorithm.md, "Still to do", the rate 0.9 bullet)."""
    support_on_hits: bool = False
    """The support narrows only with the situations where the update's target fell inside the rule's
    interval: a rule that mispredicts in a kind of situation does not come to compete there."""
    proportional: bool = False
    """On a miss, lower the confidence index by floor(|target - q| / 2e), at most eta, instead of by 1
    (the seed paper's future work: confidence moved in proportion to the error)."""
    squared_error: bool = True
    """e is the root of the running mean of the squared error (q - target)^2, at the same rate,
    instead of the running mean of |q - target| (False, the seed paper's): a rule that is nearly
    always right but errs by far in a few situations (an over-general rule) gets a wider interval
    and a lower relevance. On since session 26 (tuning seeds: rate 0.9 23.92 against 23.07, K = 100
    23.84 against 22.91; docs/algorithm.md, "The error as a root mean square")."""
    alpha: float = 0.0
    """Floor of the learning rate 1 - c (the sequel's rate separate from confidence; 0: none)."""
    credit_deciders: bool = True
    """A rule's usefulness counts the steps it decided the value of some action of the situation
    (it was the winner of at least one action), not only those it won the executed action: a rule
    that keeps the learner away from a vetoed command is then kept, not evicted for never winning.
    On by default after ``credit_after`` steps (docs/algorithm.md, "Keeping the rules that decide")."""
    credit_losses: bool = False
    """As ``credit_deciders``, but only for the deciding rules that predict a loss (q < 0, as a veto's
    return does): they guard against a command and are kept; the rules that merely rate a command
    low but positive still have to win executed commands to stay (the searched defaults' turnover
    forgets those, which is what they are for)."""
    credit_vetoes: bool = False
    """As ``credit_losses``, but the loss is read from the immediate rewards: the deciding rules whose
    mean reward r < 0 (in this task only a vetoed command's -50 is negative) are credited. A veto's
    return, -50 + gamma V, is positive once the values have grown, so q < 0 misses these rules. Adds
    r, one value per rule."""
    credit_correctors: bool = True
    """After ``credit_after`` steps, also count as used the tested rules that predicted the target
    better than the winner where the winner erred by more than delta: a specific rule that is right
    where an over-general confident one is wrong survives until it is confident enough to win (on by
    default: tuning seeds 100-115, 23.74 against 22.30; docs/algorithm.md, "Keeping the rules that
    would correct the winner")."""
    cover: int = 12
    """At most this many one-feature rules for the executed command are made per step, drawn at
    random among the active features that lack theirs (0: every one). With many irrelevant features
    the one-feature rules otherwise fill every slot that comes free, and the pool turns over before
    a rule grows confident. 12 is the number of features active in every situation of the hexapod
    without irrelevant ones (two per leg), so K = 0 is unchanged."""
    credit_after: int = 25000
    """Steps after which the credit modes above apply, at most (``credit_per_slot`` can make the phase
    shorter); until then only the executed action's winner counts (a fast turnover to find the gait
    first, then a memory of the vetoes that keeps it). With ``forget`` and ``squared_error``, 25,000
    on the tuning seeds brings the 22.5 crossing 5,000 steps earlier than 30,000 on every arm, each
    final within 0.1 of it; 20,000 loses a tripod seed at K = 100, 15,000 one at K = 6 and two at
    rate 0.9 (docs/algorithm.md, "The decision (session 27)"; the schedule itself: "Keeping the rules
    that decide")."""
    credit_per_slot: float = 10.0
    """With a value above 0 the turnover phase lasts this many updates per rule slot, at most
    ``credit_after``: the credit starts after min(credit_after, round(credit_per_slot x slots))
    updates (:attr:`PartialRuleLearner.turnover_steps`), so a pool that grows with the features
    (``mu_features``) turns over for as long per slot. 10 gave 15,000 updates at K = 0 (1,500
    slots), 18,750 at K = 6 and 25,000 at K = 100: on the tuning seeds the 22.5 crossing at K = 0
    came at 16,100 instead of 26,100, with every arm's final within 0.13 of the fixed 25,000's
    (docs/algorithm.md, "A turnover phase per rule slot"). With the replay (two updates a step)
    12 gives 18,000 updates at K = 0 (9,000 of the robot's steps) and 22,500 at K = 6; K = 100
    stays at 25,000. On the tuning seeds it walks every seed of every arm, where 10 left one
    off the tripod at K = 0 (docs/algorithm.md, "A longer turnover with the replay (session
    42)"). 11.75 (17,625 updates, 8,812 steps, at K = 0; 22,031 at K = 6), the default since
    session 43, brings the credit before robot step 9,000, which a 22.5 crossing by 10,000
    needs (it comes about 970 steps after the credit), and still walks every tuning seed of
    every arm; on the reported seeds it walks 17 of 20, where 12 walked 19 (docs/algorithm.md,
    "A turnover that ends before step 9,000 (session 43)"). 10 (15,000 updates, 7,500 steps, at
    K = 0; 18,750 at K = 6) with ``tau`` 1, the default since session 44: the middle of the range
    8-11.75 in which tau 1 left no tuning seed off the tripod, so that its neighbours 9 and 11
    pass too (docs/algorithm.md, "One join per erring step and a turnover of 10 per slot
    (session 44)").
    0: ``credit_after`` alone."""

    settle_rate: float = 0.0
    """Also start the credit modes above, before ``credit_after``, once the learner has settled: once
    the fraction of recent steps whose winner erred by more than delta (an exponential average over
    ``settle_window`` steps) falls below this (0: only ``credit_after``)."""
    settle_window: int = 1000
    """Time constant (steps) of that average of erring steps."""
    late_explore: float = 0.1
    """Once the turnover phase is over (``credit_after``, or settled), each guess is
    q + late_explore (guess - q): 1 keeps the seed paper's guess, 0 acts on the winners' q alone. The
    gait is found by then and the draws mostly cost reward (tuning seeds, 50,000 steps: 24.34 against
    23.51 with 1; docs/algorithm.md, "Exploring less once the gait is found")."""
    shrink_confident_only: bool = True
    """Apply ``late_explore`` only to winners with confidence c > 0: a winner with c = 0 (the empty
    rule, or a rule not yet updated) keeps the seed paper's full guess after the turnover phase too.
    Such a winner knows nothing of the actions it claims, so shrinking its draw towards its q (0 for
    the empty rule) only hides them: traced on tuning seed 101, a gait worth 19 whose tripod command
    only the empty rule valued. The default since session 35 (tuning seeds, 50,000 steps: K = 0
    24.49 against 24.37, 20 tripod seeds each, the crossing unchanged; K = 100 23.74 against 23.78;
    docs/algorithm.md, "The narrow shrink (session 34)")."""
    new_rule_credit: float = 0.0
    """The usefulness a rule starts with: its creation counts as this many uses, decaying from then
    on as wins do (0: a rule never used is evicted before every used one, however long ago). 0 by
    default: 0.1 lifts K = 100 on the tuning seeds (23.73 against 17.86, 20 tripod seeds against 9)
    but costs K = 6 (22.55 against 23.14; docs/algorithm.md, "A creation credit for new rules")."""
    guard_early: bool = False
    """Before ``credit_after`` as well, count as used the deciding rules whose mean reward r < 0 (the
    ``credit_vetoes`` test, from the first step): the rules that keep the learner from a vetoed
    command are kept through the turnover phase too. Adds r, one value per rule. Meant to go with
    ``new_rule_credit``, which otherwise evicts them first; off: with it, K = 6 keeps its first gait
    (tuning seeds: 20.31, 10 tripod seeds of 20; docs/algorithm.md, "Fading the rules that lock a
    command out")."""
    forget: int = 100
    """During the turnover phase (the first ``credit_after`` steps), a rule that competes this many
    times without being updated (its command not executed where it is active) loses one unit of its
    confidence index (0: never): a confident estimate made early, of a command no longer tried,
    fades instead of locking the command out, while the rules of situations seldom met keep theirs.
    Default 100 (session 24): it walks a tripod in every tuning seed at each irrelevant-feature arm
    (K = 100: 22.82 against 17.86 with 0) at 0.73 of the speed while the learner searches (a paired
    timing; it generates more rules then); the one K = 0 seed whose greedy policy it lost cycles on
    a no-op, which the loop guard's ``keep_no_ops`` bars (docs/algorithm.md, "Fading the rules that
    lock a command out")."""
    explore_from: float = 1.0
    """The fraction of the turnover phase (``credit_after`` steps) after which the guesses are shrunk
    by ``late_explore`` (or once settled): 1, at its end, with the credit; below 1, before the
    credit starts."""
    retry_check: int = 3000
    """A renewed turnover for a learner that has not found a gait: if, this many steps after a credit
    phase started, the learner's recent reward (an exponential average over ``settle_window`` steps)
    is below ``retry_below``, the turnover phase starts again for ``retry_turnover`` steps, then the
    credit again, with the same check (0: never). Acts on ``credit_after``'s schedule, not on
    ``settle_rate``'s. 3,000 with ``retry_restart`` since session 43, a safety net: on the tuning
    seeds no seed of any arm renews at the defaults (every arm's runs are the same as without),
    and at ``credit_per_slot`` 11 it brings seed 118 to the tripod (20/20 against 19/20;
    docs/algorithm.md, "A renewal that searches afresh (session 43)")."""
    retry_below: float = 20.0
    """The recent reward below which ``retry_check`` renews the turnover (the tripod's is about 24.5)."""
    retry_turnover: int = 0
    """Length (steps) of a renewed turnover phase (0: as long as the first one,
    :attr:`PartialRuleLearner.turnover_steps`; 10,000 until session 43)."""
    retry_restart: bool = True
    """A renewal also empties the rule pool but for the initial rules, so the renewed turnover
    searches afresh (the replay memory and the counters stay). Without it a renewal keeps the
    pool, and the confident rules of the gait it keeps keep it: on the tuning seeds seed 118 at
    ``credit_per_slot`` 11 renewed and kept a wrong gait (13.43), and with the pool emptied it
    walks the tripod (24.15; docs/algorithm.md, "A renewal that searches afresh (session 43)").
    On by default since session 43, with ``retry_check`` 3,000."""
    retry_trend: bool = False
    """Check the credit phase every ``retry_check`` steps, not only once, and leave to ramp a learner
    whose erring (the fraction of recent steps whose winner erred by more than delta) is still
    falling from ``retry_settled`` or above: a check then renews only if erring has not fallen since
    the previous check (the phase's start for the first), a gait that is not settling, or is below
    ``retry_settled``, a learner settled on the gait it has (docs/algorithm.md, "A renewed turnover
    that reads the trend (session 29)")."""
    retry_settled: float = 0.1
    """The erring below which ``retry_trend`` counts a learner as settled on its gait."""
    retry_limit: int = 1
    """At most this many renewals per run: the search is bounded, so a learner that ramps slowly
    (K = 100) keeps its gait after them (tuning seeds, K = 100: without a limit one seed renewed
    three times and spent its final tenth searching; docs/algorithm.md, "A renewed turnover for the
    seeds that stall (session 28)")."""
    replay: int = 1
    """During the turnover phase, after each step, re-learn this many transitions drawn uniformly
    from the last ``replay_window`` (the step's own included), each an update like the step's (0:
    none). The phase's length counts updates, so with 1 it ends after half as many of the robot's
    steps (with ``credit_per_slot`` 10: 7,500 of 15,000 at K = 0). The search for the gait is what
    costs the online reward (about -20 a step while it runs), and re-learning recent transitions
    finds the tripod in half the robot's steps: the default since session 41 (tuning seeds, 50,000
    steps: the 22.5 crossing at 8,600 instead of 16,100 at K = 0, 10,400 instead of 19,900 at K = 6,
    13,600 instead of 26,200 at K = 100; finals 24.08, 24.20, 23.88 against 24.49, 24.38, 23.74),
    where the same halved schedule without replay walks 2 tripod seeds of 20 (docs/algorithm.md, "A replay of recent transitions
    in the turnover phase (session 41)")."""
    replay_window: int = 1000
    """How many of the latest transitions ``replay`` draws from (its memory: five values each,
    the two situations, the two actions and the reward)."""
    replay_focus: float = 0.0
    """Probability that a replay draw comes from the remembered transitions whose latest update
    made the winner err by more than delta (the search's news), uniformly among them, when there
    are any; otherwise the draw is uniform over the window (0: always uniform, no extra draw). It
    costs one value more per remembered transition (the mark). Off: on the tuning seeds 0.5 with
    ``credit_per_slot`` 11 keeps every seed on the tripod at K = 0 with the 22.5 crossing at 9,300,
    but loses one at K = 6, rate 0.9 (23.65) and one at K = 100 (23.62; docs/algorithm.md, "A
    replay focused on erring transitions (session 42)")."""

    def __post_init__(self) -> None:
        check_config(self, {
            "gamma must be in [0, 1)": 0.0 <= self.gamma < 1.0,
            "beta must be in (0, 1)": 0.0 < self.beta < 1.0,
            "eta must be an integer >= 1": isinstance(self.eta, int) and self.eta >= 1,
            "delta must be >= 0": self.delta >= 0.0,
            "tau must be an integer >= 0": isinstance(self.tau, int) and self.tau >= 0,
            "mu must be an integer >= 1": isinstance(self.mu, int) and self.mu >= 1,
            "mu_features must be an integer >= 0": isinstance(self.mu_features, int) and self.mu_features >= 0,
            "protect must be an integer >= 0": isinstance(self.protect, int) and self.protect >= 0,
            "horizon must be > 0": self.horizon > 0,
            "horizon_growth must be >= 0": self.horizon_growth >= 0.0,
            "credit_after must be an integer >= 0": isinstance(self.credit_after, int) and self.credit_after >= 0,
            "credit_per_slot must be finite and >= 0": math.isfinite(self.credit_per_slot) and self.credit_per_slot >= 0.0,
            "cover must be an integer >= 0": isinstance(self.cover, int) and self.cover >= 0,
            "alpha must be in [0, 1]": 0.0 <= self.alpha <= 1.0,
            "settle_rate must be in [0, 1]": 0.0 <= self.settle_rate <= 1.0,
            "settle_window must be an integer >= 1": isinstance(self.settle_window, int) and self.settle_window >= 1,
            "retry_check must be an integer >= 0": isinstance(self.retry_check, int) and self.retry_check >= 0,
            "retry_below must be finite": math.isfinite(self.retry_below),
            "retry_turnover must be an integer >= 0": (isinstance(self.retry_turnover, int)
                                                       and self.retry_turnover >= 0),
            "retry_limit must be an integer >= 0": isinstance(self.retry_limit, int) and self.retry_limit >= 0,
            "retry_settled must be in [0, 1]": 0.0 <= self.retry_settled <= 1.0,
            "late_explore must be in [0, 1]": 0.0 <= self.late_explore <= 1.0,
            "explore_from must be in [0, 1]": 0.0 <= self.explore_from <= 1.0,
            "new_rule_credit must be >= 0": self.new_rule_credit >= 0.0,
            "forget must be an integer >= 0": isinstance(self.forget, int) and self.forget >= 0,
            "replay must be an integer >= 0": isinstance(self.replay, int) and self.replay >= 0,
            "replay_window must be an integer >= 1": isinstance(self.replay_window, int) and self.replay_window >= 1,
            "replay_focus must be in [0, 1]": 0.0 <= self.replay_focus <= 1.0,
        })


def pack_features(masks: np.ndarray) -> np.ndarray:
    """Boolean feature masks (..., n) as (..., ceil(n / 64)) words of 64 features, the padding bits 0
    (:func:`~pv_gait.core.learners.partial_rules_kernels.pack` of each mask)."""
    masks = np.asarray(masks, dtype=bool)
    words = kernels.pack_rows(masks.reshape(-1, masks.shape[-1]))
    return words.reshape(masks.shape[:-1] + words.shape[-1:])


def find_action(care: int, val: int, clauses: list[tuple[int, int]], default: int) -> int | None:
    """An action that agrees with command (care, val) and with none of ``clauses``, or None.

    A clause (r, v) is a command over legs r, none of which are in ``care``;
    the action must differ from v on at least one leg of r. Legs no clause
    names take their bit in ``default``, which is tried first as a whole.
    Otherwise, over the f free legs the clauses name, a clause covers
    2^(f - |r|) of the 2^f candidate actions; while the covered counts sum to
    less than 2^f, some action is uncovered; fixing a leg to its default
    value, or to the other one when the default's half sums to its size or
    more, keeps that true (the two halves' sums add up to the whole's, so one
    of them is below half): f steps of one pass over the clauses, no backtracking.
    Only when the sum reaches 2^f does a depth-first search decide.
    """
    r = np.array([clause[0] for clause in clauses], dtype=np.int64)
    v = np.array([clause[1] for clause in clauses], dtype=np.int64)
    action = kernels.find_action(care, val, r, v, default)  # compiled: the same integer logic
    return None if action < 0 else int(action)


class PartialRuleLearner:
    """Reinforcement learner over partial rules (partial view, partial command), winner takes all.

    Args:
        n_features: number of binary features (24 + K for the hexapod).
        n_legs: number of legs (actuators); actions are the integers in [0, 2^n_legs).
        rng: source of every random draw (guesses, free legs).
        config: algorithm parameters.
    """

    def __init__(self, n_features: int, n_legs: int, rng: np.random.Generator, config: PRConfig = PRConfig()) -> None:
        if not isinstance(rng, np.random.Generator):
            raise TypeError("rng must be a numpy.random.Generator")
        if n_features < 1 or not 1 <= n_legs <= 62:
            raise ValueError("n_features must be positive and n_legs in [1, 62]")
        n_initial = 1 + (2 * n_legs if config.leg_rules else 0)
        mu = self.capacity = config.mu  # rule slots
        if 0 < config.mu_features < n_features:
            mu = self.capacity = -(-config.mu * n_features // config.mu_features)  # rounded up, exactly
        if mu < n_initial + n_features:
            raise ValueError(f"mu = {mu} cannot hold the initial rules and one situation's; "
                             f"use mu >= {n_initial + n_features}")
        self.n_features, self.n_legs, self.rng, self.config = n_features, n_legs, rng, config
        self.n_actions = 1 << n_legs
        self._all_legs = self.n_actions - 1
        self._c_table = confidence_table(config.beta, config.eta)
        self.view = np.zeros((mu, n_features), dtype=bool)
        self.support = np.ones((mu, n_features), dtype=bool)  # features present at every update so far
        self.care = np.zeros(mu, dtype=np.int64)  # legs the command names (bit j: leg j)
        self.val = np.zeros(mu, dtype=np.int64)  # their orders (bit j set: step)
        self.in_use = np.zeros(mu, dtype=bool)
        self.q, self.e, self.i, self.uses, self.r = (np.zeros(mu) for _ in range(5))
        self.seen_step = np.zeros(mu, dtype=np.int64)  # legs updated with a step order
        self.seen_descend = np.zeros(mu, dtype=np.int64)  # legs updated with a descend order
        self.wins = np.zeros(mu)  # usefulness: decayed count of wins (after credit_after also decisions, corrections)
        self.last_win = np.zeros(mu)
        self.created = np.zeros(mu)
        self.idle = np.zeros(mu)  # times competed since the last update (or the last fade)
        # The latest transitions, for ``replay`` (no rows without it): row k % window holds the k-th.
        window = config.replay_window if config.replay else 0
        self.replay_features = np.zeros((window, n_features), dtype=bool)
        self.replay_next = np.zeros((window, n_features), dtype=bool)
        self.replay_action = np.zeros(window, dtype=np.int64)
        self.replay_next_action = np.full(window, -1, dtype=np.int64)  # -1: bootstrap on the best action
        self.replay_reward = np.zeros(window)
        self.replay_erred = np.zeros(window, dtype=bool)  # the row's latest update erred (replay_focus)
        self.transitions = 0  # transitions the learner was given (replays not counted)
        self._rebuild_index()  # the packed masks and the rule keys (none yet)
        self._version = 0  # bumped whenever a rule or its statistics change (invalidates _cache)
        self._cache: tuple[int, bytes, tuple] = (-1, b"", ())
        self.q_min, self.q_max = math.inf, -math.inf  # range of the targets seen
        self.erring = 1.0  # recent fraction of steps whose winner erred by more than delta
        self.settled_at: int | None = None  # step at which erring first fell below settle_rate
        self.recent_reward = 0.0  # exponential average of the rewards learned from (retry_below)
        self.steps = 0
        self.rules_generated = 0
        self.rules_removed = 0
        self.retries = 0  # renewed turnover phases (retry_check)
        self.turnover_steps = config.credit_after  # the first turnover phase's length
        if config.credit_per_slot > 0.0:
            self.turnover_steps = min(config.credit_after, round(config.credit_per_slot * mu))
        self.renewal_steps = config.retry_turnover or self.turnover_steps  # a renewed turnover's length
        self.credit_from = self.turnover_steps  # the step at which the current (or the next) credit phase starts
        self.retry_erring = 1.0  # erring at the previous check of the credit phase (or at its start)
        self._untested_bits = pack_features(np.ones(n_features, dtype=bool))  # a new rule's support, packed
        # (Initialize) the empty rule in slot 0: it never learns and stands for "nothing known"
        # (q = 0, c = 0), the value of an unconfident view in the seed paper.
        no_view = np.zeros(n_features, dtype=bool)
        self._add(no_view, 0, 0)
        if config.leg_rules:
            for leg in range(n_legs):
                for order in (0, 1):
                    self._add(no_view, 1 << leg, order << leg)
        self._n_initial = n_initial
        self.rules_generated = 0
        # The one-feature views and their keys, made once: every step looks up one per active feature.
        self._one_hot = np.eye(n_features, dtype=bool)
        self._one_hot_keys = [self._key(v, 0, 0)[0] for v in self._one_hot]
        self._one_hot_bits = pack_features(self._one_hot)

    # -- bookkeeping -------------------------------------------------------
    @property
    def n_rules(self) -> int:
        """Number of rules in use, the empty rule included."""
        return int(self.in_use.sum())

    @property
    def values_stored(self) -> int:
        """Ten learned numbers per rule slot (q, e, i, uses, the two seen-orders masks, the support
        mask, wins, last win, creation step): 10 * mu, mu the slots (:attr:`capacity`); one more per
        slot with ``credit_vetoes`` or ``guard_early`` (r), and one with ``forget`` (idle). As in the
        paper's accounting for views, the rules' features and commands are not counted. With
        ``replay``, five values per remembered transition (the two situations' masks, as the support
        mask, the two actions and the reward), six with ``replay_focus`` (its mark)."""
        per_transition = 5 + int(self.config.replay_focus > 0)
        return ((10 + int(self._tracks_reward) + int(self.config.forget > 0)) * self.capacity
                + per_transition * len(self.replay_action))

    @property
    def _tracks_reward(self) -> bool:
        """Whether r is learned (``credit_vetoes`` or ``guard_early`` reads it)."""
        return self.config.credit_vetoes or self.config.guard_early

    def rule(self, slot: int) -> tuple[tuple[int, ...], dict[int, bool]]:
        """(feature indices, {leg: steps?}) of the rule in ``slot``."""
        care, val = int(self.care[slot]), int(self.val[slot])
        legs = {j: bool(val >> j & 1) for j in range(self.n_legs) if care >> j & 1}
        return tuple(int(k) for k in np.flatnonzero(self.view[slot])), legs

    @staticmethod
    def _key(view: np.ndarray, care: int, val: int) -> tuple[int, int, int]:
        """The rule's identity: (its view's features as the bits of an integer, care, val). The
        integers make the key of a joined rule the bitwise or of its parents' (:meth:`_generate`)."""
        return int.from_bytes(np.packbits(view).tobytes(), "big"), int(care), int(val)

    def _rebuild_index(self) -> None:
        """Derive from the rule arrays (at the start, and after a checkpoint load) the masks packed 64
        features to a word (a situation holds a mask when no mask bit falls outside the situation's:
        a few word operations per rule instead of one per feature) and the rule keys."""
        self._view_bits, self._support_bits = pack_features(self.view), pack_features(self.support)
        self._slot_keys: list[tuple[int, int, int] | None] = [  # slot -> rule key
            self._key(self.view[s], self.care[s], self.val[s]) if self.in_use[s] else None for s in range(self.capacity)]
        self._keys: dict[tuple[int, int, int], int] = {key: s for s, key in enumerate(self._slot_keys) if key is not None}
        # Every rule in use in relevance order, with the score, i and e each was placed by
        # (kernels.reorder brings it up to date at each ranking): empty, so the first ranking
        # orders every rule. Derived state: checkpoints do not keep it.
        self._order = np.zeros(0, dtype=np.int64)
        self._order_score, self._order_i, self._order_e = (np.zeros(self.capacity) for _ in range(3))
        self._ordered = np.zeros(self.capacity, dtype=bool)
        self._nobody = np.zeros(self.capacity, dtype=bool)  # held_in_order's also: rules compete by their masks alone

    def _add(self, view: np.ndarray, care: int, val: int, key: "tuple[int, int, int] | None" = None,
             bits: "np.ndarray | None" = None) -> int | None:
        """Put rule (view, command) in a free slot; None if it exists or no slot is free. ``key``
        and ``bits`` (the view packed, as :func:`pack_features`): the rule's :meth:`_key` and packed
        view, if the caller has them."""
        key = self._key(view, care, val) if key is None else key
        if key in self._keys:
            return None
        if len(self._keys) < self.capacity:
            slot = int(np.argmin(self.in_use))  # the first free slot
        else:  # every slot holds a rule: the one evicted is the only free slot
            slot = self._evict()
            if slot < 0:
                return None
        self.view[slot], self._view_bits[slot] = view, kernels.pack(view) if bits is None else bits
        # Untested: the support holds every feature (no situation has them all) until the first update.
        # The empty rule's is empty: it stands for "nothing known" in every situation.
        self.support[slot] = slot != 0
        self._support_bits[slot] = self._untested_bits if slot else 0
        self.care[slot], self.val[slot] = care, val
        self.in_use[slot] = True
        self.q[slot] = self.e[slot] = self.i[slot] = self.uses[slot] = self.r[slot] = self.idle[slot] = 0.0
        self.wins[slot] = self.config.new_rule_credit
        self.seen_step[slot] = self.seen_descend[slot] = 0
        self.last_win[slot] = self.created[slot] = self.steps
        self._keys[key], self._slot_keys[slot] = slot, key
        self._version += 1
        self.rules_generated += 1
        return slot

    def _evict(self) -> int:
        """Remove the least useful rule past its protection (never an initial one); its slot, or -1
        if none can go."""
        # A rule never used has usefulness 0, the least there is: no decay to compute while the decay
        # of a used one cannot underflow to 0 (exp(-700) is a normal double; ages are below steps).
        slot, horizon = -1, self._horizon()
        if self.steps < 700.0 * horizon:
            slot = kernels.first_unused(self.in_use, self.created, self.wins, self.steps, self._n_initial,
                                        self.config.protect)
        if slot < 0:
            slots, age = kernels.evictable(self.in_use, self.created, self.last_win, self.steps, self._n_initial,
                                           self.config.protect)
            if slots.size == 0:
                return -1
            useful = self.wins[slots] * kernels.decay(age, horizon)
            slot = int(slots[np.argmin(useful)])
        del self._keys[self._slot_keys[slot]]
        self._slot_keys[slot] = None
        self.in_use[slot] = False  # its view and masks: _add, the only caller, overwrites them
        self._version += 1
        self.rules_removed += 1
        return slot

    def _horizon(self) -> float:
        """Today's time constant of the usefulness decay."""
        return self.config.horizon + self.config.horizon_growth * self.steps

    # -- the rules of a situation ----------------------------------------------
    def active(self, features: np.ndarray) -> np.ndarray:
        """Slots of the active rules: those whose view's features are all present."""
        return self._held(self._view_bits, features)

    def _held(self, mask_bits: np.ndarray, features: np.ndarray) -> np.ndarray:
        """Slots in use whose feature mask (a row of ``mask_bits``, packed) the situation holds entirely."""
        return kernels.held(mask_bits, self.in_use, features)

    def confidence(self, slots: np.ndarray) -> np.ndarray:
        """c = min(beta, f(i)) of the rules in ``slots`` (the seed paper's function)."""
        return self._c_table[self.i[slots].astype(np.int64)]

    def claims(self, slots: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(care, val) of the actions each rule claims: its command, plus, with ``claim_tried``,
        the one order it was updated with on each leg it leaves free. The empty rule claims all."""
        return kernels.claims(np.asarray(slots, dtype=np.int64), self.care, self.val, self.seen_step,
                              self.seen_descend, self._all_legs, self.config.claim_tried)

    def competing(self, features: np.ndarray) -> np.ndarray:
        """Slots of the rules that compete in a situation: the active ones, and with
        ``tested_situations`` only those whose support the situation holds (the support contains the
        view, so such a rule is active)."""
        if not self.config.tested_situations:
            return self._held(self._view_bits, features)
        tested = self._held(self._support_bits, features)
        if not self.config.pessimistic_views:
            return tested
        return np.union1d(tested, self._pessimistic(features))

    def _pessimistic(self, features: np.ndarray) -> np.ndarray:
        """Active rules whose q < 0: with ``pessimistic_views`` they compete untested too."""
        active = self.active(features)
        return active[self.q[active] < 0.0]

    def ranking(self, features: np.ndarray) -> np.ndarray:
        """Competing rules in relevance order down to the empty rule (those after it claim nothing).

        Relevance is the seed paper's rho * c = c / (1 + e); ties go to the rule with more
        evidence, then to the older slot, so that among unconfident rules the empty one wins.
        """
        return self._situation(check_features(features, self.n_features))[0]

    def _situation(self, features: np.ndarray) -> tuple[np.ndarray, tuple[np.ndarray, np.ndarray]]:
        """(ranking, its claims) of a situation; kept until a rule changes, because acting on a
        situation and learning from it next rank the same rules."""
        key = features.tobytes()
        version, cached_key, cached = self._cache
        if version == self._version and cached_key == key:
            return cached
        self._order = kernels.reorder(self._order, self.in_use, self._c_table, self.i, self.e, self._order_score,
                                      self._order_i, self._order_e, self._ordered)
        # The competing rules (as competing()) in relevance order, in one pass over the order.
        also = self._nobody
        if self.config.tested_situations and self.config.pessimistic_views:
            also = np.zeros(self.capacity, dtype=bool)
            also[self._pessimistic(features)] = True
        bits = self._support_bits if self.config.tested_situations else self._view_bits
        ranked = kernels.held_in_order(self._order, bits, features, also)
        out = (ranked, self.claims(ranked))
        self._cache = (self._version, key, out)
        return out

    def _undominated(self, care: np.ndarray, val: np.ndarray) -> np.ndarray:
        """Indices (ascending) of the ranked rules whose claim no single more relevant rule's claim contains.

        A rule that names every leg claims one action: it wins it exactly when it is not
        dominated (a single action is in a union of cubes only if it is in one of them).
        Cost: O(rules * partial rules); rules naming every leg are compared by value (a hash table).
        """
        return kernels.undominated(care, val, self._all_legs)

    def _best(self, ranked: np.ndarray, values: np.ndarray, claims: tuple[np.ndarray, np.ndarray],
              exclude: "Collection[int]" = ()) -> tuple[int, int]:
        """(action, winner slot) maximising the winner's value over the actions not in ``exclude``;
        ``values[k]`` is ranked[k]'s and ``claims`` their :meth:`claims`.

        Only rules no single more relevant rule dominates can win. Among them, in
        decreasing value, the first that wins an action gives it: a rule naming
        every leg wins its action; a partial one is checked by :func:`find_action`
        against the more relevant claims it overlaps. Cost: O(rules * partial
        rules) for the dominance test, plus one clause pass per partial candidate
        tried; the depth-first fallback is bounded by 2^(legs the candidate leaves free).
        """
        default = int(self.rng.integers(self.n_actions))  # orders of the legs no rule fixes
        avoid = np.array([int(x) for x in exclude], dtype=np.int64) if len(exclude) else _NO_ACTIONS
        action, k = kernels.best_action(values, claims[0], claims[1], avoid, self._all_legs, default)
        if k >= 0:
            return int(action), int(ranked[k])
        raise ValueError(f"every action is excluded ({len(avoid)} of {self.n_actions})")

    def _claim_sizes(self, care: np.ndarray) -> np.ndarray:
        """How many actions each ranked rule claims (``care``: the legs of the claims): 2^(legs it
        leaves free); for the empty rule (last), the actions no other ranked rule claims, bounded
        below by 2^legs minus their claims."""
        return kernels.claim_sizes(care, self.n_legs)

    # -- acting --------------------------------------------------------------
    def act(self, features: np.ndarray) -> int:
        """The action whose winner's guess is highest.

        The guess of a rule is the seed paper's guess of one action,
        c (q + U(-2e, 2e)) + (1 - c) U(q_min, q_max), taken as the largest over
        the n actions the rule claims (the maximum of n uniform draws is
        u^(1/n)): with one draw per action, as in the seed paper, untried
        actions, which only the empty rule claims, are tried in proportion to
        their number.
        """
        ranked, claims = self._situation(check_features(features, self.n_features))
        sizes = self._claim_sizes(claims[0])
        u = self.rng.random((2, ranked.size))
        # Nearly every claim is one action, whose u^(1/1) is u itself (pow(x, 1) is exact): raise the others only.
        kernels.max_of_draws(u, sizes)
        guess = kernels.guesses(ranked, u, self._c_table, self.i, self.q, self.e, self.q_min, self.q_max)
        if self.config.late_explore < 1.0 and self._late(self.config.explore_from):
            q = self.q[ranked]
            shrink = self.config.late_explore
            if self.config.shrink_confident_only:
                shrink = np.where(self.confidence(ranked) > 0.0, shrink, 1.0)
            guess = q + shrink * (guess - q)
        return self._best(ranked, guess, claims)[0]

    def greedy(self, features: np.ndarray, exclude: "Collection[int]" = ()) -> int:
        """The action whose winner predicts the highest q (no exploration draw), among those not in
        ``exclude``: the deployable policy. The orders of the legs no rule fixes are still drawn from
        the learner's generator, as in :meth:`act`, so a call between ``act`` and ``learn`` changes
        the rest of a training run."""
        ranked, claims = self._situation(check_features(features, self.n_features))
        return self._best(ranked, self.q[ranked], claims, exclude)[0]

    def winner(self, features: np.ndarray, action: int) -> int:
        """Slot of the winner rule for ``action``: the most relevant active rule that claims it."""
        ranked, (care, val) = self._situation(check_features(features, self.n_features))
        return int(ranked[kernels.first_claim(care, val, action)])  # the empty rule claims every action

    def value(self, features: np.ndarray) -> float:
        """max over actions of the winner's q."""
        ranked, claims = self._situation(check_features(features, self.n_features))
        return float(self.q[self._best(ranked, self.q[ranked], claims)[1]])

    # -- learning ------------------------------------------------------------
    def learn(self, features: np.ndarray, action: int, reward: float, next_features: np.ndarray,
              next_action: int | None = None) -> None:
        """Update the rules that agree with the executed action, then generate where the winner erred.

        With ``next_action`` the target bootstraps on that action's winner
        (learning from a recording) instead of the best action's. With
        ``replay``, the transition is remembered and, in the turnover phase,
        ``replay`` remembered ones (drawn from the learner's generator) are
        learned again after it.
        """
        features = check_features(features, self.n_features)
        next_features = check_features(next_features, self.n_features)
        a = check_action(action, self.n_actions)
        if not math.isfinite(reward):
            raise ValueError(f"reward must be finite, got {reward!r}")
        if next_action is not None:
            next_action = check_action(next_action, self.n_actions)
        erred = self._learn(features, a, float(reward), next_features, next_action)
        self.transitions += 1
        if self.config.replay:
            self._remember(features, a, float(reward), next_features, next_action, erred)
            if not self._late():
                for _ in range(self.config.replay):
                    k = self._drawn()
                    self.replay_erred[k] = self._learn(*self._recalled(k))

    def _remember(self, features: np.ndarray, a: int, reward: float, next_features: np.ndarray,
                  next_action: "int | None", erred: bool) -> None:
        """Keep a transition for the replay, in place of the oldest once the window is full."""
        k = (self.transitions - 1) % len(self.replay_action)
        self.replay_features[k], self.replay_next[k] = features, next_features
        self.replay_action[k], self.replay_reward[k] = a, reward
        self.replay_next_action[k] = -1 if next_action is None else next_action
        self.replay_erred[k] = erred

    def _drawn(self) -> int:
        """The row of the replay memory to learn again: with probability ``replay_focus`` one whose
        latest update erred (when any), else any row filled so far."""
        filled = min(self.transitions, len(self.replay_action))
        if self.config.replay_focus:
            erring = np.flatnonzero(self.replay_erred[:filled])
            if len(erring) and self.rng.random() < self.config.replay_focus:
                return int(erring[self.rng.integers(len(erring))])
        return int(self.rng.integers(filled))

    def _recalled(self, k: int) -> tuple[np.ndarray, int, float, np.ndarray, "int | None"]:
        """The transition in row ``k`` of the replay memory, as :meth:`_learn` takes it."""
        following = int(self.replay_next_action[k])
        return (self.replay_features[k], int(self.replay_action[k]), float(self.replay_reward[k]), self.replay_next[k],
                None if following < 0 else following)

    def _learn(self, features: np.ndarray, a: int, reward: float, next_features: np.ndarray,
               next_action: "int | None") -> bool:
        """One update from a checked transition (a step's, or a replayed one); whether its winner erred."""
        cfg = self.config
        w = self.winner(features, a)
        late = self._late()
        fading = cfg.forget > 0 and not late
        guard_early = cfg.guard_early and not late
        credit_deciders = (cfg.credit_deciders or cfg.credit_losses or cfg.credit_vetoes) and late or guard_early
        if fading or credit_deciders:  # the competing rules (w among them), read before the updates change them
            ranked, (care, val) = self._situation(features)
        if credit_deciders:  # every winner of an action of this situation
            deciders = ranked[self._undominated(care, val)]
            if not (cfg.credit_deciders and late):  # w is among them: no more relevant rule's claim holds its action
                loss = self.r[deciders] if cfg.credit_vetoes or guard_early else self.q[deciders]
                deciders = deciders[(loss < 0.0) | (deciders == w)]
        if next_action is None:
            bootstrap = self.value(next_features)
        else:
            bootstrap = float(self.q[self.winner(next_features, next_action)])
        target = reward + cfg.gamma * bootstrap
        self.q_min, self.q_max = min(self.q_min, target), max(self.q_max, target)
        error = abs(self.q[w] - target)
        erred = error > cfg.delta  # the winner's prediction failed: generate, credit its correctors
        self.steps += 1
        self.erring += (float(erred) - self.erring) / cfg.settle_window
        if self.settled_at is None and self.erring < cfg.settle_rate:
            self.settled_at = self.steps
        if cfg.retry_check:
            self._check_retry(float(reward))
        if credit_deciders:
            self._credit(deciders)
        else:  # math.exp, as the reported runs were made
            self.wins[w] = self.wins[w] * math.exp(-(self.steps - self.last_win[w]) / self._horizon()) + 1.0
            self.last_win[w] = self.steps

        # (Rules of the executed command) every active feature gets its rule for command a.
        covered = features.nonzero()[0].tolist()  # np.flatnonzero is 1.3 us slower a call (its ravel)
        if cfg.cover:
            missing = [f for f in covered if (self._one_hot_keys[f], self._all_legs, a) not in self._keys]
            if cfg.cover < len(missing):  # no draw otherwise: runs that can cover every feature stay the same
                covered = sorted(self.rng.choice(missing, cfg.cover, replace=False).tolist())
        for f in covered:
            key = (self._one_hot_keys[f], self._all_legs, a)
            if key not in self._keys:
                self._add(self._one_hot[f], self._all_legs, a, key, self._one_hot_bits[f])
        agree = kernels.agreeing(self._view_bits, self.in_use, features, self.care, self.val, a)  # active ones
        q_old, c_old = self.q[agree].copy(), self.confidence(agree)
        if cfg.credit_correctors and late and erred:
            # The tested rules that predicted this target better than the erring winner (strictly:
            # not the winner itself), the rules that would correct it once confident, are kept
            # while they gather the evidence.
            self._credit(agree[(np.abs(q_old - target) < error) & (self.uses[agree] > 0)])
        self._update(agree, features, a, target, float(reward))
        if erred and cfg.tau:
            self._generate(agree, q_old, c_old, target)
        if fading:
            self._fade(ranked, agree)
        return erred

    def _fade(self, competing: np.ndarray, updated: np.ndarray) -> None:
        """Count a visit without an update for the ``competing`` rules not among the ``updated``
        ones (whose count restarts); at ``forget`` such visits a rule loses one unit of evidence."""
        kernels.fade(competing, updated, self.idle, self.i, self.config.forget)
        self._version += 1

    def _check_retry(self, reward: float) -> None:
        """Start the turnover phase again if, ``retry_check`` steps into a credit phase, the recent
        reward is still below ``retry_below`` (the gait the credit keeps is not one worth keeping);
        with ``retry_trend`` at every ``retry_check`` steps of it, unless erring is still falling."""
        cfg = self.config
        self.recent_reward += (reward - self.recent_reward) / cfg.settle_window
        since = self.steps - self.credit_from
        if since == 0:  # the phase's start: the first check's reference
            self.retry_erring = self.erring
        if (self.retries >= cfg.retry_limit or since <= 0 or since % cfg.retry_check
                or (since > cfg.retry_check and not cfg.retry_trend)):
            return
        ramping = cfg.retry_trend and cfg.retry_settled <= self.erring < self.retry_erring
        self.retry_erring = self.erring
        if self.recent_reward < cfg.retry_below and not ramping:
            self.retries += 1
            self.credit_from = self.steps + self.renewal_steps
            if cfg.retry_restart:
                self._restart()

    def _restart(self) -> None:
        """Empty the rule pool but for the initial rules (``retry_restart``): the renewed turnover
        starts its search from the empty rule, as the first one did. As :meth:`_evict`, it frees
        the slots only: :meth:`_add` sets every array of a slot it fills."""
        n = self._n_initial
        self.rules_removed += int(self.in_use[n:].sum())
        self.in_use[n:] = False
        self._rebuild_index()  # the keys of the rules in use, and the relevance order afresh
        self._version += 1

    @property
    def _postponed(self) -> int:
        """Steps by which the renewed turnovers moved the credit on."""
        return self.credit_from - self.turnover_steps

    def _late(self, fraction: float = 1.0) -> bool:
        """Whether the turnover phase is over: :attr:`turnover_steps` learned (or that ``fraction`` of
        them), moved on by the renewed turnovers, or settled (``settle_rate``)."""
        start = fraction * self.turnover_steps + self._postponed
        return self.steps >= start or self.settled_at is not None

    def _credit(self, rules: np.ndarray) -> None:
        """Count this step as a use of ``rules``: their decayed usefulness gains 1, once per step
        (with ``leg_rules`` a rule can both decide an action and correct the winner)."""
        rules = rules[self.last_win[rules] < self.steps]
        decay = kernels.decay(self.steps - self.last_win[rules], self._horizon())
        self.wins[rules] = self.wins[rules] * decay + 1.0
        self.last_win[rules] = self.steps

    def _update(self, rules: np.ndarray, features: np.ndarray, a: int, target: float, reward: float) -> None:
        """The seed paper's statistics update (Algorithm 3) on ``rules``, active in the situation
        ``features``: rate m = max(alpha, 1 - c); the confidence index moves +1 (up to eta) when the
        target falls in [q - 2e, q + 2e], else down by 1 (or in proportion to the miss); the support
        keeps only the features this situation has; with ``credit_vetoes`` or ``guard_early`` r follows the reward at
        q's rate."""
        cfg = self.config
        inside = kernels.update(rules, self._c_table, self.q, self.e, self.i, self.r, self.uses, self.seen_step,
                                self.seen_descend, a, self._all_legs, target, reward, cfg.alpha, cfg.eta,
                                cfg.proportional, self._tracks_reward, cfg.squared_error)
        self._tested_in(rules[inside] if cfg.support_on_hits else rules, features)  # bumps _version

    def _tested_in(self, rules: np.ndarray, features: np.ndarray) -> None:
        """Narrow the support of ``rules`` to the features of a situation they were updated in."""
        kernels.narrow(np.asarray(rules, dtype=np.int64), self.support, self._support_bits, features)
        self._version += 1

    def _generate(self, agree: np.ndarray, q_old: np.ndarray, c_old: np.ndarray, target: float) -> None:
        """Join pairs of agreeing rules, best-ranked first (the seed paper's order: by
        c |q - target| + (1 - c)(q_max - q_min) before the update), views and commands united;
        both agree with the executed action, so the union is consistent."""
        rank = kernels.generation_order(agree, q_old, c_old, target, self.q_max - self.q_min).tolist()
        created = 0
        for hi in range(1, len(rank)):
            for lo in range(hi):
                if created == self.config.tau:
                    return
                r1, r2 = rank[lo], rank[hi]
                # The joined rule's key, made without its view. (A slot an earlier _add of this loop
                # evicted holds the rule that _add put there: it fills the slot it evicts.)
                (v1, c1, o1), (v2, c2, o2) = self._slot_keys[r1], self._slot_keys[r2]
                key = (v1 | v2, c1 | c2, o1 | o2)
                if key in self._keys:
                    continue
                view, bits = self.view[r1] | self.view[r2], self._view_bits[r1] | self._view_bits[r2]
                if self._add(view, key[1], key[2], key, bits) is not None:
                    created += 1
