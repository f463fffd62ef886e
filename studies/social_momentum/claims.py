"""The claims of thesis section 5.3.1.3, checked against a study's results.

Each claim is tested with the thesis' own significance levels where it gives one; a claim the
run cannot test (a planner or a size missing) is reported as not tested, never as reproduced.
"""

from __future__ import annotations

from studies.social_momentum.protocol import THESIS_LOWER_BOUND
from studies.social_momentum.records import Claim, StudyResults
from studies.social_momentum.formatting import fmt, fmt_p_eq

__all__ = ["evaluate_claims"]


def evaluate_claims(results: StudyResults) -> list[Claim]:
    """Which claims of section 5.3.1.3 the measured results reproduce.

    Reads the summaries, t-tests and Lower Bounds of ``results`` (not its ``claims``).

    Returns:
        One :class:`~.records.Claim` per claim: ``reproduced`` is ``True``/``False``, or
        ``None`` when the run lacks the planners or sizes to test it; ``detail`` gives the
        numbers.
    """
    labels = results.labels
    sizes = sorted(results.sizes)
    claims: list[Claim] = []

    def add(claim: str, verdicts: list[tuple[bool, str]]) -> None:
        if not verdicts:
            claims.append(Claim(claim=claim, reproduced=None,
                                detail="not tested: planners or sizes missing from this run"))
            return
        claims.append(Claim(claim=claim, reproduced=all(ok for ok, _ in verdicts),
                            detail="; ".join(text for _, text in verdicts)))

    def tested(metric: str, n: int, pair: str, want_sign: int | None,
               significant: bool, level: float) -> tuple[bool, str] | None:
        row = results.find_test(metric, n, pair)
        if row is None or row.t is None or row.p is None:
            return None if row is None else (False, f"n={n}: t, p undefined")
        t, p = row.t, row.p
        sign_ok = want_sign is None or (t * want_sign > 0)
        ok = (sign_ok and p < level) if significant else (p >= level)
        return ok, f"n={n}: t={t:.3f}, p{fmt_p_eq(p)}"

    have = {"SM", "SF", "ORCA"} <= set(labels)
    big = [n for n in sizes if n >= 4]
    for other in ("SF", "ORCA"):
        verdicts = [v for n in big for v in [tested("complexity", n, f"SM-{other}", -1, True,
                                                      0.001)] if v] if have else []
        add(f"SM has a lower complexity index than {other}, p < 0.001, for every n >= 4",
            verdicts)
    if have and 3 in sizes:
        v1 = tested("complexity", 3, "SM-SF", -1, True, 0.05)
        v2 = tested("complexity", 3, "SM-ORCA", None, False, 0.05)
        add("n = 3: SM's complexity is significantly lower than SF's (thesis p = 0.013) but "
            "not than ORCA's (thesis p = 0.553)", [v for v in (v1, v2) if v])
    else:
        add("n = 3: SM's complexity is significantly lower than SF's but not than ORCA's", [])
    if have:
        verdicts = []
        for n in sizes:
            means = {p: results.mean("path_irregularity", p, n) for p in labels}
            lowest = min(means, key=lambda p: means[p])
            verdicts.append((lowest == "ORCA", f"n={n}: lowest {lowest} ({means[lowest]:.3f})"))
        add("ORCA has the lowest mean path irregularity for every n", verdicts)
        verdicts = []
        for n in sizes:
            means = {p: results.mean("path_irregularity", p, n) for p in labels}
            highest = max(means, key=lambda p: means[p])
            verdicts.append((highest == "SF", f"n={n}: highest {highest} ({means[highest]:.3f})"))
        add("SF has the highest mean path irregularity for every n", verdicts)
        verdicts = [v for n in sizes for v in [tested("path_irregularity", n, "SM-SF", -1, True,
                                                        0.001)] if v]
        add("SM's path irregularity is lower than SF's, p < 0.001, for every n", verdicts)
        verdicts = [v for n in sizes if n != 6 for v in
                    [tested("path_irregularity", n, "SM-ORCA", 1, True, 0.001)] if v]
        if 6 in sizes:
            v6 = tested("path_irregularity", 6, "SM-ORCA", None, False, 0.05)
            if v6:
                verdicts.append(v6)
        add("SM's path irregularity is higher than ORCA's, p < 0.001, for n = 3, 4, 5, and not "
            "significantly different for n = 6 (thesis p = 0.879)", verdicts)
    else:
        for text in ("ORCA has the lowest mean path irregularity for every n",
                     "SF has the highest mean path irregularity for every n"):
            add(text, [])
    bound = {n: results.lower_bounds[n].mean for n in sizes}
    add(f"The Lower Bound is {THESIS_LOWER_BOUND:.3f} for every n",
        [(bound[n] is not None and abs(bound[n] - THESIS_LOWER_BOUND) < 5e-4,
          f"n={n}: {fmt(bound[n])}") for n in sizes])
    verdicts = []
    for n in sizes:
        best = min(results.mean("complexity", p, n) for p in labels)
        value = bound[n]
        verdicts.append((value is not None and value < best,
                         f"n={n}: bound {fmt(value)} vs best planner {best:.3f}"))
    add("The Lower Bound is below every planner's mean complexity for every n", verdicts)
    if len(sizes) > 1:
        for group, text in ((["SF", "ORCA"], "SF's and ORCA's mean complexity rises with n"),
                            (labels, "Every planner's mean path irregularity rises with n")):
            metric = "complexity" if "complexity" in text else "path_irregularity"
            verdicts = []
            for p in group:
                if p not in labels:
                    continue
                series = [results.mean(metric, p, n) for n in sizes]
                rising = all(b > a for a, b in zip(series, series[1:]))
                verdicts.append((rising, f"{p}: " + ", ".join(f"{v:.3f}" for v in series)))
            add(text, verdicts)
    return claims
