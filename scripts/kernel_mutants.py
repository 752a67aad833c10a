"""Hand-made mutants of the compiled kernels of `pr`, each run against the tests of the learner.

Usage: ``python scripts/kernel_mutants.py [NAME]`` from the checkout (about half an hour on 2
cores; with NAME only the mutants whose name contains it, e.g. ``first_unused``). mutmut (`make
mutate`) leaves decorated functions alone, and every kernel is decorated with numba's ``njit``,
so this script mutates them instead: each mutant below replaces one piece of
``pv_gait/core/learners/partial_rules_kernels.py``, the tests of the learner run against it (a
failing test kills it), and the file is put back. A mutant listed with a reason is known to be
equivalent (no test can kill it); the exit status is 1 when a mutant without a reason survives or
when a mutant no longer applies (the kernel it names changed: update the list).
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

KERNELS = Path("pv_gait/core/learners/partial_rules_kernels.py")
TESTS = ["test/test_partial_rules_kernels.py", "test/test_partial_rules.py", "test/test_action_search.py",
         "test/test_partial_rule_choice.py", "test/test_partial_rule_support.py", "test/test_partial_rule_statistics.py",
         "test/test_partial_rule_pool.py"]

#: (name, text replaced, replacement, reason it is equivalent or "").
MUTANTS: list[tuple[str, str, str, str]] = [
    ("held: in_use ignored", "        n += in_use[s] & inside[s]\n", "        n += inside[s]\n", ""),
    ("_holds: mask bits not negated", "holds &= (mask_bits[s, w] & ~situation_bits[w]) == 0",
     "holds &= (mask_bits[s, w] & situation_bits[w]) == 0", ""),
    ("_holds: only the first word tested", "        for w in range(situation_bits.size):\n            holds &=",
     "        for w in range(1):\n            holds &=", ""),
    ("reorder: relevance with 0.5 + e", "order_score[s] = -(c_table[np.int64(i[s])] / (1.0 + e[s]))",
     "order_score[s] = -(c_table[np.int64(i[s])] / (0.5 + e[s]))", ""),
    ("ranks_before: ties by slot down", "(i_a == i_b and a < b)", "(i_a == i_b and a > b)", ""),
    ("ranks_before: ties by i up", "(i_a > i_b or", "(i_a < i_b or", ""),
    ("reorder: a change of e missed", "if not ordered[s] or i[s] != order_i[s] or e[s] != order_e[s]:",
     "if not ordered[s] or i[s] != order_i[s]:", ""),
    ("reorder: a change of i missed", "if not ordered[s] or i[s] != order_i[s] or e[s] != order_e[s]:",
     "if not ordered[s] or e[s] != order_e[s]:", ""),
    ("reorder: rules out of use kept", "        else:\n            ordered[s] = False\n", "        else:\n            pass\n", ""),
    ("reorder: the search one place short", "                hi = mid\n", "                hi = mid - 1 if mid > lo else mid\n", ""),
    ("reorder: the kept rules after the last change dropped", "    out[o:] = kept[a:m]\n    return out",
     "    return out", ""),
    ("reorder: removals alone ignored", "    if k == 0 and m == order.size:", "    if k == 0:", ""),
    ("reorder: the changed rules' ties not by i", 'by_i = changed[np.argsort(-order_i[changed], kind="mergesort")]',
     "by_i = changed", ""),
    ("reorder: the insertion stops before the first place", "            while j > 0 and _ranks_before",
     "            while j > 1 and _ranks_before", ""),
    ("reorder: the insertion compares with the slot it moves", "order_score[changed[j - 1]],\n",
     "order_score[changed[j]],\n", ""),
    ("held_in_order: the marked rules left out", "        keep = inside[s] | also[s]", "        keep = inside[s]", ""),
    ("held_in_order: not cut after the empty rule", "        if s == 0 and keep:\n            break",
     "        if False:\n            break", ""),
    ("pack: word index", "words[f // 64] |=", "words[f // 65] |=", ""),
    ("pack: bit order within a byte", "(f // 8 % 8) * 8 + 7 - f % 8", "(f // 8 % 8) * 8 + f % 8", ""),
    ("claims: the empty rule as any rule", "            if s == 0:\n                c, v = 0, 0",
     "            if s == -1:\n                c, v = 0, 0",
     "equivalent: the empty rule is never updated (agreeing leaves it out), so it has no tried orders to claim"),
    ("claims: a step order claimed though also descended", "only_step = free & seen_step[s] & ~seen_descend[s]",
     "only_step = free & seen_step[s]", ""),
    ("claims: the step orders left out of val", "c, v = c | only_step | only_descend, v | only_step",
     "c, v = c | only_step | only_descend, v", ""),
    ("undominated: duplicates of full claims kept", "            if first[h] >= 0:\n                keep[k] = False",
     "            if False:\n                keep[k] = False", ""),
    ("undominated: a collision taken for a duplicate", "while first[h] >= 0 and val[first[h]] != val[k]:",
     "while False:", ""),
    ("undominated: full claims also as dominators", "        if cp == all_legs:\n            continue",
     "        if cp == all_legs:\n            pass",
     "equivalent: a full claim contains only an equal full claim, which the table already marked"),
    ("undominated: orders compared on the wrong legs", "((vp ^ val[k]) & cp) == 0", "((vp ^ val[k]) & care[k]) == 0", ""),
    ("next_candidate: exclusions ignored", "            if not excluded:\n                return pos, 0, none, none",
     "            if True:\n                return pos, 0, none, none", ""),
    ("next_candidate: the candidate among its own clauses", "            if j >= k:\n                break",
     "            if j > k:\n                break", ""),
    ("next_candidate: no clauses for excluded actions", "            if not (x ^ vk) & ck:\n                r[m], v[m] = all_legs & ~ck, x & ~ck",
     "            if False:\n                r[m], v[m] = all_legs & ~ck, x & ~ck", ""),
    ("agreeing: the empty rule kept", "    for s in range(1, in_use.size):\n        out[n] = s",
     "    for s in range(0, in_use.size):\n        out[n] = s", ""),
    ("agreeing: in_use ignored", "n += in_use[s] & inside[s] &", "n += inside[s] &", ""),
    ("agreeing: the command not checked", "n += in_use[s] & inside[s] & ((action ^ val[s]) & care[s] == 0)",
     "n += in_use[s] & inside[s]", ""),
    ("_may_go: protected one step longer", "steps - created >= protect", "steps - created > protect", ""),
    ("_may_go: initial rules evictable", "return s >= n_initial and", "return s >= 0 and", ""),
    ("guesses: noise without q_min", "noise = q_min + u[1, k] * (q_max - q_min)", "noise = u[1, k] * (q_max - q_min)", ""),
    ("guesses: interval of e, not 2e", "out[k] = c * (q[s] + 2.0 * e[s]", "out[k] = c * (q[s] + 1.0 * e[s]", ""),
    ("generation_order: ties reversed", 'return agree[np.argsort(key, kind="mergesort")]',
     'return agree[np.argsort(-key, kind="mergesort")[::-1]]', ""),
    ("generation_order: the spread term dropped", " + (1.0 - c_old[k]) * spread\n", "\n", ""),
    ("generation_order: the error signed", "abs(q_old[k] - target)", "(q_old[k] - target)", ""),
    ("update: e from the new q", "        error = q[s] - target", "        error = keep * q[s] + (1.0 - keep) * target - target", ""),
    ("update: squared error without the root", "e[s] = math.sqrt(keep * e[s] * e[s] + (1.0 - keep) * error * error)",
     "e[s] = keep * e[s] * e[s] + (1.0 - keep) * error * error", ""),
    ("update: squared error as the mean |error|", "        if squared_error:", "        if False:", ""),
    ("update: the interval's edge outside", "inside[k] = miss <= 2.0 * e[s]", "inside[k] = miss < 2.0 * e[s]", ""),
    ("update: i not capped at eta", "i[s] = min(i[s] + 1.0, eta)", "i[s] = i[s] + 1.0", ""),
    ("update: proportional drop not floored",
     "drop = np.floor(min(miss / max(2.0 * e[s], 1e-300), eta)) if proportional else 1.0",
     "drop = min(miss / max(2.0 * e[s], 1e-300), eta) if proportional else 1.0", ""),
    ("update: r not learned", "            r[s] = keep * r[s] + (1.0 - keep) * reward", "            r[s] = r[s]", ""),
    ("update: descend orders as steps", "seen_descend[s] |= ~action & all_legs", "seen_descend[s] |= action", ""),
    ("narrow: packed support not narrowed", "            support_bits[s, w] &= bits[w]", "            support_bits[s, w] |= 0", ""),
    ("narrow: boolean support not narrowed", "            support[s, f] &= features[f]", "            support[s, f] |= False", ""),
    ("claim_sizes: the empty rule's not the rest", "    sizes[-1] = max(1.0, np.float64(np.int64(1) << n_legs) - total)",
     "    sizes[-1] = max(1.0, sizes[-1])", ""),
    ("first_claim: legs not masked", "if (action ^ val[k]) & care[k] == 0:", "if (action ^ val[k]) == 0:", ""),
    ("find_action: the walk also at a full count", "    if covered < _power_of_two(free):", "    if covered <= _power_of_two(free):", ""),
    ("find_action: a clause counted in the wrong half", "halves[1 if vv[k] & leg else 0] +=", "halves[0 if vv[k] & leg else 1] +=", ""),
    ("find_action: the default's half kept when covered", "            if halves[side] >= _power_of_two(free):",
     "            if halves[side] > 2.0 * _power_of_two(free):", ""),
    ("find_action: met clauses kept", "if not rr[k] & leg or (1 if vv[k] & leg else 0) == side:",
     "if True:", ""),
    ("find_action: the fixed leg left in the clauses", "rr[kept], vv[kept] = rr[k] & ~leg, vv[k] & ~leg",
     "rr[kept], vv[kept] = rr[k], vv[k]", ""),
    ("find_action: one point too few to give up", "if len(points) >= np.int64(1) << free:",
     "if len(points) >= (np.int64(1) << free) - 1:", ""),
    ("find_action: candidates spread on the wrong legs", "                if c >> j & 1:", "                if c >> (j + 1) & 1:", ""),
    ("find_action: legs no clause names not from the default", "        return bits | (default & ~fixed)\n    all_points",
     "        return bits\n    all_points", ""),
    ("depth first: a matched clause does not cut", "                elif (bits_at[d] & r[k]) == v[k]:",
     "                elif (bits_at[d] & r[k]) == v[k] and False:", ""),
    ("depth first: the other order never tried", "        if tried[d] == 2:", "        if tried[d] == 1:", ""),
    ("best_action: the lowest value first", 'order = keep[np.argsort(-values[keep], kind="mergesort")]',
     'order = keep[np.argsort(values[keep], kind="mergesort")]', ""),
    ("best_action: equal values in any order", 'order = keep[np.argsort(-values[keep], kind="mergesort")]',
     'order = keep[np.argsort(-values[keep], kind="quicksort")[::-1]]', ""),
    ("best_action: a candidate skipped after a covered one", "            return action, k\n        pos += 1",
     "            return action, k\n        pos += 2", ""),
    ("first_unused: a used slot taken", "            if wins[s] == 0.0:\n                return s",
     "            if wins[s] <= 1.0:\n                return s", ""),
    ("first_unused: fractional wins not declined", "            return -1  # fractional wins",
     "            continue  # fractional wins", ""),
    ("first_unused: a count of exactly 1 declined", "        if wins[s] >= 1.0:", "        if wins[s] > 1.0:", ""),
    ("fade: the forget-th idle visit not enough", "        if idle[s] >= forget:", "        if idle[s] > forget:", ""),
    ("fade: an update does not restart the count", "    for s in updated:\n        idle[s] = 0.0",
     "    for s in updated:\n        idle[s] = idle[s]", ""),
    ("fade: the count not restarted after a fade", "            i[s] = max(i[s] - 1.0, 0.0)\n            idle[s] = 0.0",
     "            i[s] = max(i[s] - 1.0, 0.0)", ""),
    ("fade: i below 0", "            i[s] = max(i[s] - 1.0, 0.0)", "            i[s] = i[s] - 1.0", ""),
]


def main(argv: list[str]) -> int:
    chosen = [m for m in MUTANTS if not argv or argv[0] in m[0]]
    if not chosen:
        print(f"no mutant's name contains {argv[0]!r}")
        return 2
    source = KERNELS.read_text()
    failures = 0
    try:
        for name, old, new, reason in chosen:
            if source.count(old) != 1:
                print(f"does not apply ({source.count(old)} matches): {name}")
                failures += 1
                continue
            KERNELS.write_text(source.replace(old, new))
            run = subprocess.run([sys.executable, "-m", "pytest", "-q", "-x", "-p", "no:cacheprovider", *TESTS],
                                 capture_output=True, text=True)
            killed = run.returncode != 0
            failures += not killed and not reason
            verdict = "killed" if killed else ("equivalent" if reason else "SURVIVED")
            print(f"{verdict:10s} {name}" + (f" ({reason})" if reason and not killed else ""), flush=True)
    finally:
        KERNELS.write_text(source)
    print(f"{len(chosen)} mutants; unexplained survivors or stale entries: {failures}")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
