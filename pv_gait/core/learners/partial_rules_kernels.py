"""The compiled hot path of the partial-rule learner (:mod:`pv_gait.core.learners.partial_rules`).

Each step of ``pr`` ranks some hundreds of rules twice and tests their claims against each other;
as numpy calls on arrays of the rule slots that cost some 600 us a step, most of it the overhead of
the calls, not the arithmetic (docs/benchmarks.md). These loops, compiled by numba, do the same
work in one call each. They compute exactly what the numpy expressions they replace computed (the
same IEEE operations in the same order, no fast-math, stable sorts with the same keys), so a run
is the same to the bit; ``test_partial_rules_kernels.py`` pins reward sums made before them. The
random draws stay in numpy. ``exp`` and ``pow`` are the C library's (:func:`decay`,
:func:`max_of_draws`), not numpy's: on a CPU with AVX-512 numpy takes SIMD loops of its own for
them, which differ from libm's in the last bit for some 5% of arguments (on AVX2 numpy calls
libm), and a run would then depend on the host it ran on.

Compiled functions are cached next to this file (``cache=True``) after their first call.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True)
def held(mask_bits: np.ndarray, in_use: np.ndarray, features: np.ndarray) -> np.ndarray:
    """Slots in use whose packed feature mask (a row of ``mask_bits``) lies inside the situation
    ``features`` (a boolean vector), as :func:`_holds` tests it."""
    inside = _holds(mask_bits, features)
    out = np.empty(in_use.size, dtype=np.int64)
    n = 0
    for s in range(in_use.size):
        out[n] = s
        n += in_use[s] & inside[s]
    return out[:n]


@njit(cache=True)
def _ranks_before(score_a: float, i_a: float, a: int, score_b: float, i_b: float, b: int) -> bool:
    """Whether slot ``a`` ranks before slot ``b``: a lower negated relevance, then more evidence
    (a higher i), then the lower slot (np.lexsort((slots, -i, neg_score)), a total order)."""
    return score_a < score_b or (score_a == score_b and (i_a > i_b or (i_a == i_b and a < b)))


_FEW = 64  # reorder sorts up to this many changed slots by insertion (k^2 / 4 comparisons on average)


@njit(cache=True)
def reorder(order: np.ndarray, in_use: np.ndarray, c_table: np.ndarray, i: np.ndarray, e: np.ndarray,
            order_score: np.ndarray, order_i: np.ndarray, order_e: np.ndarray, ordered: np.ndarray) -> np.ndarray:
    """Every rule in use in relevance order (as :func:`_ranks_before`), brought up to date from
    ``order``, the order last made: ``order_i`` and ``order_e`` hold the i and e each slot was placed
    with, ``order_score`` its negated relevance then, ``ordered`` whether it is in ``order`` (all
    updated in place). The slots whose i or e changed, or that came into use, are taken out, sorted
    and put back where they belong (a binary search each); those out of use are dropped. A step
    changes a few dozen rules of some hundreds, so this costs a pass over the slots instead of a
    sort of each situation's rules."""
    n = in_use.size
    moved = np.zeros(n, dtype=np.bool_)
    changed = np.empty(n, dtype=np.int64)
    k = 0
    for s in range(n):
        if in_use[s]:
            if not ordered[s] or i[s] != order_i[s] or e[s] != order_e[s]:
                moved[s] = True
                changed[k] = s
                k += 1
                order_i[s], order_e[s], ordered[s] = i[s], e[s], True
                order_score[s] = -(c_table[np.int64(i[s])] / (1.0 + e[s]))
        else:
            ordered[s] = False
    kept = np.empty(order.size, dtype=np.int64)
    m = 0
    for s in order:
        if ordered[s] and not moved[s]:
            kept[m] = s
            m += 1
    if k == 0 and m == order.size:
        return order
    # The changed slots (ascending) sorted by score, then i down, then slot: by insertion when they
    # are few, as nearly always (a median of 17 of 1,500 slots), else by two stable passes. The
    # order is total, so both give the same.
    changed = changed[:k]
    if k <= _FEW:
        for x in range(1, k):
            y = changed[x]
            j = x
            while j > 0 and _ranks_before(order_score[y], order_i[y], y, order_score[changed[j - 1]],
                                          order_i[changed[j - 1]], changed[j - 1]):
                changed[j] = changed[j - 1]
                j -= 1
            changed[j] = y
        sorted_changed = changed
    else:
        by_i = changed[np.argsort(-order_i[changed], kind="mergesort")]
        sorted_changed = by_i[np.argsort(order_score[by_i], kind="mergesort")]
    out = np.empty(m + k, dtype=np.int64)
    a = o = 0  # next kept slot to copy, next place in out
    for y in sorted_changed:
        lo, hi = a, m  # the first kept slot y ranks before, from a on (binary search)
        while lo < hi:
            mid = (lo + hi) // 2
            x = kept[mid]
            if _ranks_before(order_score[y], order_i[y], y, order_score[x], order_i[x], x):
                hi = mid
            else:
                lo = mid + 1
        out[o:o + lo - a] = kept[a:lo]
        o += lo - a
        a = lo
        out[o] = y
        o += 1
    out[o:] = kept[a:m]
    return out


@njit(cache=True)
def held_in_order(order: np.ndarray, mask_bits: np.ndarray, features: np.ndarray, also: np.ndarray) -> np.ndarray:
    """The slots of ``order`` whose packed mask (as :func:`held`) the situation holds, or that
    ``also`` marks, in that order, cut after the empty rule (slot 0, whose mask is empty): the
    ranking of a situation, in one pass over the order.

    The masks are tested first in slot order, then the order reads the answers: walking the order
    through the masks themselves jumps about memory (the order is a permutation of the slots), and
    took twice as long (docs/algorithm.md, "The compiled hot path")."""
    inside = _holds(mask_bits, features)
    out = np.empty(order.size, dtype=np.int64)
    n = 0
    for s in order:
        keep = inside[s] | also[s]
        out[n] = s  # written always, kept by the count: no branch on the rules that fail
        n += keep
        if s == 0 and keep:
            break
    return out[:n]


@njit(cache=True)
def _holds(mask_bits: np.ndarray, features: np.ndarray) -> np.ndarray:
    """For every slot, whether the situation ``features`` holds its packed mask (a row of
    ``mask_bits``): no mask bit outside the situation's, word by word, without branches."""
    situation_bits = pack(features)
    inside = np.empty(mask_bits.shape[0], dtype=np.bool_)
    for s in range(mask_bits.shape[0]):
        holds = True
        for w in range(situation_bits.size):
            holds &= (mask_bits[s, w] & ~situation_bits[w]) == 0
        inside[s] = holds
    return inside


@njit(cache=True)
def pack(features: np.ndarray) -> np.ndarray:
    """A boolean feature vector as ceil(n / 64) words of 64 features, the padding bits 0: np.packbits's
    bytes (first feature in the top bit), zero-padded to whole words and seen as little-endian 64-bit
    words (the byte order of every platform numba runs on)."""
    words = np.zeros((features.size + 63) // 64, dtype=np.uint64)
    for f in range(features.size):
        if features[f]:
            words[f // 64] |= np.uint64(1) << np.uint64((f // 8 % 8) * 8 + 7 - f % 8)
    return words


@njit(cache=True)
def pack_rows(masks: np.ndarray) -> np.ndarray:
    """:func:`pack` of each row of a 2-D boolean array."""
    out = np.zeros((masks.shape[0], (masks.shape[1] + 63) // 64), dtype=np.uint64)
    for r in range(masks.shape[0]):
        out[r] = pack(masks[r])
    return out


@njit(cache=True)
def claims(ranked: np.ndarray, care: np.ndarray, val: np.ndarray, seen_step: np.ndarray,
           seen_descend: np.ndarray, all_legs: int, claim_tried: bool) -> tuple[np.ndarray, np.ndarray]:
    """(care, val) claimed by each ranked rule: its command, plus with ``claim_tried`` the one order
    it was updated with on each leg it leaves free; the empty rule claims every action."""
    n = ranked.size
    out_care = np.empty(n, dtype=np.int64)
    out_val = np.empty(n, dtype=np.int64)
    for k in range(n):
        s = ranked[k]
        c, v = care[s], val[s]
        if claim_tried:
            if s == 0:
                c, v = 0, 0
            else:
                free = ~c & all_legs
                only_step = free & seen_step[s] & ~seen_descend[s]
                only_descend = free & seen_descend[s] & ~seen_step[s]
                c, v = c | only_step | only_descend, v | only_step
        out_care[k], out_val[k] = c, v
    return out_care, out_val


@njit(cache=True)
def _table_slot(x: int, bits: int) -> int:
    """Fibonacci hashing: the top ``bits`` bits of x times 2^64 / golden ratio (wrapping int64 product)."""
    return (x * -7046029254386353131) >> (64 - bits) & ((1 << bits) - 1)


@njit(cache=True)
def undominated(care: np.ndarray, val: np.ndarray, all_legs: int) -> np.ndarray:
    """Indices (ascending) of the claims that no single earlier (more relevant) claim contains."""
    n = care.size
    keep = np.ones(n, dtype=np.bool_)
    # A full claim is one action: all but the first full claim of each are dominated. The firsts are
    # found with an open-addressing table of the claims seen: with numba's set instead, a call over
    # some 400 claims took 5.27 us instead of 4.11 (docs/algorithm.md, "Branches and a set").
    bits = 1
    while (1 << bits) < 2 * n:  # at most half full: short probe runs
        bits += 1
    first = np.full(1 << bits, -1, dtype=np.int64)  # a claim index per slot, -1 for none
    last = (1 << bits) - 1  # the table's last slot, and the mask that wraps a probe round to 0
    for k in range(n):
        if care[k] == all_legs:
            h = _table_slot(val[k], bits)
            while first[h] >= 0 and val[first[h]] != val[k]:
                h = (h + 1) & last
            if first[h] >= 0:
                keep[k] = False
            else:
                first[h] = k
    for p in range(n):
        cp = care[p]
        if cp == all_legs:
            continue
        vp = val[p]
        for k in range(p + 1, n):
            if keep[k] and (cp & ~care[k]) == 0 and ((vp ^ val[k]) & cp) == 0:
                keep[k] = False
    return np.flatnonzero(keep)


@njit(cache=True)
def next_candidate(order: np.ndarray, start: int, keep: np.ndarray, care: np.ndarray, val: np.ndarray,
                   avoid: np.ndarray, all_legs: int) -> tuple[int, int, np.ndarray, np.ndarray]:
    """Walk ``order`` (indices of undominated claims, best value first) from ``start``: the position
    of the first full claim whose action is not in ``avoid``, with no clauses; or of the first partial
    claim, with the clauses :func:`~pv_gait.core.learners.partial_rules.find_action` must avoid (the
    more relevant overlapping claims, then the avoided actions it claims); or -1 past the end."""
    none = np.empty(0, dtype=np.int64)
    for pos in range(start, order.size):
        k = order[pos]
        ck, vk = care[k], val[k]
        if ck == all_legs:
            excluded = False
            for x in avoid:
                if x == vk:
                    excluded = True
            if not excluded:
                return pos, 0, none, none
            continue
        r = np.empty(keep.size + avoid.size, dtype=np.int64)
        v = np.empty(keep.size + avoid.size, dtype=np.int64)
        m = 0
        for j in keep:
            if j >= k:
                break
            if not (val[j] ^ vk) & care[j] & ck:
                r[m], v[m] = care[j] & ~ck, val[j] & ~ck
                m += 1
        for x in avoid:
            if not (x ^ vk) & ck:
                r[m], v[m] = all_legs & ~ck, x & ~ck
                m += 1
        return pos, 1, r[:m], v[:m]
    return -1, 0, none, none


@njit(cache=True)
def agreeing(view_bits: np.ndarray, in_use: np.ndarray, features: np.ndarray, care: np.ndarray, val: np.ndarray,
             action: int) -> np.ndarray:
    """The active rules (:func:`held` by their views) whose command ``action`` carries out, the empty
    rule (slot 0) left out: one pass over the slots, each written and kept by a count (no branch to
    mispredict on the rules that fail)."""
    inside = _holds(view_bits, features)
    out = np.empty(in_use.size, dtype=np.int64)
    n = 0
    for s in range(1, in_use.size):
        out[n] = s
        n += in_use[s] & inside[s] & ((action ^ val[s]) & care[s] == 0)
    return out[:n]


@njit(cache=True)
def _may_go(s: int, used: bool, created: float, steps: int, n_initial: int, protect: int) -> bool:
    """Whether slot ``s`` holds a rule that may be evicted: in use (``used``), not initial, and at
    least ``protect`` steps old (``created``: its creation step). Scalars only: a kernel that passes
    arrays to another pays their reference counts at every call (13 times slower over 1,500 slots)."""
    return s >= n_initial and used and steps - created >= protect


@njit(cache=True)
def evictable(in_use: np.ndarray, created: np.ndarray, last_win: np.ndarray, steps: int, n_initial: int,
              protect: int) -> tuple[np.ndarray, np.ndarray]:
    """(slots, steps since their last win) of the rules that may be evicted (:func:`_may_go`)."""
    slots = np.empty(in_use.size, dtype=np.int64)
    age = np.empty(in_use.size)
    n = 0
    for s in range(in_use.size):
        if _may_go(s, in_use[s], created[s], steps, n_initial, protect):
            slots[n], age[n] = s, steps - last_win[s]
            n += 1
    return slots[:n], age[:n]


@njit(cache=True)
def decay(age: np.ndarray, horizon: float) -> np.ndarray:
    """exp(-age / horizon) for each age, by the C library's exp (as :func:`math.exp`; see above)."""
    out = np.empty(age.size)
    for k in range(age.size):
        out[k] = math.exp(-age[k] / horizon)
    return out


@njit(cache=True)
def max_of_draws(u: np.ndarray, sizes: np.ndarray) -> None:
    """Raise each column k of the uniform draws ``u`` (rows x rules) to 1 / sizes[k] in place where
    sizes[k] > 1: the largest of sizes[k] uniform draws (C library pow, as :func:`math.pow`)."""
    for k in range(sizes.size):
        if sizes[k] > 1.0:
            for row in range(u.shape[0]):
                u[row, k] = u[row, k] ** (1.0 / sizes[k])


@njit(cache=True)
def guesses(ranked: np.ndarray, u: np.ndarray, c_table: np.ndarray, i: np.ndarray, q: np.ndarray, e: np.ndarray,
            q_min: float, q_max: float) -> np.ndarray:
    """Each ranked rule's guess c (q + 2e (2 u0 - 1)) + (1 - c) (q_min + u1 (q_max - q_min)), with the
    noise 0 before any target is seen (q_min > q_max); ``u``: the two uniform draws per rule."""
    out = np.empty(ranked.size)
    for k in range(ranked.size):
        s = ranked[k]
        c = c_table[np.int64(i[s])]
        noise = q_min + u[1, k] * (q_max - q_min) if q_min <= q_max else 0.0
        out[k] = c * (q[s] + 2.0 * e[s] * (2.0 * u[0, k] - 1.0)) + (1.0 - c) * noise
    return out


@njit(cache=True)
def generation_order(agree: np.ndarray, q_old: np.ndarray, c_old: np.ndarray, target: float,
                     spread: float) -> np.ndarray:
    """The agreeing rules ``agree`` ranked for joining: by c |q - target| + (1 - c) spread up, with
    q and c before the update and spread = q_max - q_min; ties keep the order of ``agree``."""
    key = np.empty(agree.size)
    for k in range(agree.size):
        key[k] = c_old[k] * abs(q_old[k] - target) + (1.0 - c_old[k]) * spread
    return agree[np.argsort(key, kind="mergesort")]


@njit(cache=True)
def update(rules: np.ndarray, c_table: np.ndarray, q: np.ndarray, e: np.ndarray, i: np.ndarray, r: np.ndarray,
           uses: np.ndarray, seen_step: np.ndarray, seen_descend: np.ndarray, action: int, all_legs: int,
           target: float, reward: float, alpha: float, eta: int, proportional: bool,
           credit_vetoes: bool, squared_error: bool) -> np.ndarray:
    """The statistics update of ``rules`` in place (see PartialRuleLearner._update); returns the
    mask of the rules whose new interval [q - 2e, q + 2e] holds the target."""
    inside = np.empty(rules.size, dtype=np.bool_)
    for k in range(rules.size):
        s = rules[k]
        keep = min(1.0 - alpha, c_table[np.int64(i[s])])  # 1 - m, exactly c when alpha = 0
        error = q[s] - target  # the prediction's before this update
        if squared_error:  # e is the root of the running mean of the squared error
            e[s] = math.sqrt(keep * e[s] * e[s] + (1.0 - keep) * error * error)
        else:
            e[s] = keep * e[s] + (1.0 - keep) * abs(error)
        q[s] = keep * q[s] + (1.0 - keep) * target
        miss = abs(target - q[s])
        inside[k] = miss <= 2.0 * e[s]
        if inside[k]:
            i[s] = min(i[s] + 1.0, eta)
        else:
            drop = np.floor(min(miss / max(2.0 * e[s], 1e-300), eta)) if proportional else 1.0
            i[s] = max(i[s] - drop, 0.0)
        if credit_vetoes:
            r[s] = keep * r[s] + (1.0 - keep) * reward
        uses[s] += 1.0
        seen_step[s] |= action
        seen_descend[s] |= ~action & all_legs
    return inside


@njit(cache=True)
def narrow(rules: np.ndarray, support: np.ndarray, support_bits: np.ndarray, features: np.ndarray) -> None:
    """support[rules] &= features, in the boolean and the packed masks."""
    bits = pack(features)
    for s in rules:
        for f in range(features.size):
            support[s, f] &= features[f]
        for w in range(bits.size):
            support_bits[s, w] &= bits[w]


@njit(cache=True)
def claim_sizes(care: np.ndarray, n_legs: int) -> np.ndarray:
    """2^(legs left free) per claim, as exact doubles; the last (the empty rule's) is the actions
    that no other claim holds, bounded below by 2^legs minus the others' sizes and by 1."""
    sizes = np.empty(care.size)
    total = 0.0
    for k in range(care.size):
        free = n_legs
        c = care[k]
        while c:  # count the legs the claim names
            c &= c - 1
            free -= 1
        sizes[k] = np.float64(np.int64(1) << free)
        if k < care.size - 1:
            total += sizes[k]  # exact: a sum of powers of two below 2^53 does not round
    sizes[-1] = max(1.0, np.float64(np.int64(1) << n_legs) - total)
    return sizes


@njit(cache=True)
def first_claim(care: np.ndarray, val: np.ndarray, action: int) -> int:
    """Index of the first claim that holds ``action`` (-1 if none does)."""
    for k in range(care.size):
        if (action ^ val[k]) & care[k] == 0:
            return k
    return -1


@njit(cache=True)
def _legs_named(x: int) -> int:
    """How many legs (set bits) ``x`` names."""
    n = 0
    while x:
        x &= x - 1
        n += 1
    return n


@njit(cache=True)
def _power_of_two(k: int) -> float:
    """2^k as an exact double (k < 63)."""
    return np.float64(np.int64(1) << k)


@njit(cache=True)
def find_action(care: int, val: int, r: np.ndarray, v: np.ndarray, default: int) -> int:
    """An action that agrees with command (care, val) and with none of the clauses (r[k], v[k]), or -1:
    :func:`~pv_gait.core.learners.partial_rules.find_action`, whose docstring states the method, on
    the clauses as two arrays. The counts are sums of exact powers of two, added in clause order."""
    n = r.size
    bits = (val & care) | (default & ~care)
    escapes = True
    for k in range(n):
        if (bits & r[k]) == v[k]:
            escapes = False
            break
    if escapes:
        return bits
    span = 0
    for k in range(n):
        span |= r[k]
    legs = np.empty(63, dtype=np.int64)
    free = 0
    for j in range(63):
        if span >> j & 1:
            legs[free] = np.int64(1) << j
            free += 1
    n_legs = free
    covered = 0.0
    for k in range(n):
        covered += _power_of_two(free - _legs_named(r[k]))
    if covered < _power_of_two(free):
        # The counting walk: fix the legs one by one to a half whose covered count is below its size.
        rr, vv = r.copy(), v.copy()
        m = n
        fixed, bits = care, val & care
        for j in range(n_legs):
            leg = legs[j]
            free -= 1
            halves = np.zeros(2)
            for k in range(m):
                if rr[k] & leg:
                    halves[1 if vv[k] & leg else 0] += _power_of_two(free - _legs_named(rr[k] & ~leg))
                else:  # the leg is free in this clause: it covers as much of either half
                    half = _power_of_two(free - _legs_named(rr[k]))
                    halves[0] += half
                    halves[1] += half
            side = 1 if default & leg else 0
            if halves[side] >= _power_of_two(free):  # the default's half may be covered: take the other
                side = 1 - side
            if side:
                bits |= leg
            fixed |= leg
            kept = 0
            for k in range(m):  # the clauses this order does not meet, without the leg
                if not rr[k] & leg or (1 if vv[k] & leg else 0) == side:
                    rr[kept], vv[kept] = rr[k] & ~leg, vv[k] & ~leg
                    kept += 1
            m = kept
        return bits | (default & ~fixed)
    all_points = True
    for k in range(n):
        if r[k] != span:
            all_points = False
    if all_points:
        # Every clause is one point of the 2^f: among any n + 1 distinct candidates one is free.
        points = set()
        for k in range(n):
            points.add(v[k])
        if len(points) >= np.int64(1) << free:
            return -1
        base = (val & care) | (default & ~care & ~span)
        for c in range(len(points) + 1):
            spread = 0  # the bits of c placed on the legs
            for j in range(n_legs):
                if c >> j & 1:
                    spread |= legs[j]
            x = (default ^ spread) & span
            if x not in points:
                return base | x
    return _depth_first(legs[:n_legs], care, val & care, r, v, default)


@njit(cache=True)
def _depth_first(legs: np.ndarray, fixed: int, bits: int, r: np.ndarray, v: np.ndarray, default: int) -> int:
    """Depth-first over ``legs`` (default order first), or -1: a branch is cut as soon as a clause has
    all its legs set and equals its orders; the first branch with every clause set and unmet wins."""
    depth = legs.size
    fixed_at = np.empty(depth + 1, dtype=np.int64)
    bits_at = np.empty(depth + 1, dtype=np.int64)
    tried = np.zeros(depth + 1, dtype=np.int64)  # branches of each level taken: 0, 1 or 2
    fixed_at[0], bits_at[0] = fixed, bits
    d = 0
    entering = True
    while d >= 0:
        if entering:
            dead, open_clause = False, False
            for k in range(r.size):
                if r[k] & ~fixed_at[d]:
                    open_clause = True
                elif (bits_at[d] & r[k]) == v[k]:
                    dead = True
                    break
            if dead:
                d -= 1
                entering = False
                continue
            if not open_clause:
                return bits_at[d] | (default & ~fixed_at[d])
            tried[d] = 0
        if tried[d] == 2:
            d -= 1
            entering = False
            continue
        leg = legs[d]
        bit = default & leg if tried[d] == 0 else ~default & leg
        tried[d] += 1
        fixed_at[d + 1], bits_at[d + 1] = fixed_at[d] | leg, bits_at[d] | bit
        d += 1
        entering = True
    return -1


@njit(cache=True)
def best_action(values: np.ndarray, care: np.ndarray, val: np.ndarray, avoid: np.ndarray, all_legs: int,
                default: int) -> tuple[int, int]:
    """(action, index of its winner) maximising the winner's value over the actions not in ``avoid``,
    or (-1, -1): the search of :meth:`~pv_gait.core.learners.partial_rules.PartialRuleLearner._best`
    over the claims (``care``, ``val``) of the ranked rules and their ``values``. The undominated
    claims are walked in decreasing value (a stable sort: equal values in relevance order)."""
    keep = undominated(care, val, all_legs)
    order = keep[np.argsort(-values[keep], kind="mergesort")]
    pos = 0
    while True:
        pos, partial, r, v = next_candidate(order, pos, keep, care, val, avoid, all_legs)
        if pos < 0:
            return -1, -1
        k = order[pos]
        if not partial:
            return val[k], k
        action = find_action(care[k], val[k], r, v, default)
        if action >= 0:
            return action, k
        pos += 1


@njit(cache=True)
def first_unused(in_use: np.ndarray, created: np.ndarray, wins: np.ndarray, steps: int, n_initial: int,
                 protect: int) -> int:
    """The first evictable slot (as :func:`evictable` lists them) that has never been used (wins 0),
    provided every evictable slot before it has wins of at least 1; -1 otherwise. Such a slot is the
    one the usefulness decay would evict, with no ``exp`` computed: its usefulness is 0, every used
    one before it has at least exp(-age / horizon) > 0 (a use adds 1 to the decayed count; the caller
    checks that the decay cannot underflow), and the slots after it, whose wins are never negative
    (the learner adds to them, a checkpoint is refused otherwise), cannot go below 0, where the
    argmin keeps the first slot. So the scan stops at the answer instead of reading every slot."""
    for s in range(in_use.size):
        if wins[s] >= 1.0:  # a used rule, as nearly every slot is: tested first, it ends the slot's test
            continue
        if _may_go(s, in_use[s], created[s], steps, n_initial, protect):
            if wins[s] == 0.0:
                return s
            return -1  # fractional wins: the decay decides
    return -1


@njit(cache=True)
def fade(competing: np.ndarray, updated: np.ndarray, idle: np.ndarray, i: np.ndarray, forget: int) -> None:
    """One visit of a situation for the fading of PartialRuleLearner._fade, in place: the ``competing``
    rules count an idle visit, the ``updated`` ones restart from 0, and a rule at ``forget`` idle
    visits loses one unit of its confidence index and starts counting again."""
    for s in competing:
        idle[s] += 1.0
    for s in updated:
        idle[s] = 0.0
    for s in competing:
        if idle[s] >= forget:
            i[s] = max(i[s] - 1.0, 0.0)
            idle[s] = 0.0
