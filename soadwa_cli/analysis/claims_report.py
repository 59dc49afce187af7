"""The report's "Claims": how many of the article's claims hold with the article's method and with
soadwa's, every claim's verdicts with the successes they rest on, and what was measured for those
that do not hold or cannot be decided (the verdicts are :mod:`soadwa_cli.analysis.claims`')."""

from __future__ import annotations

import pandas as pd

from soadwa_cli.analysis.claims import TIE_RULE
from soadwa_cli.analysis.differences import claim_cause
from soadwa_cli.analysis.metric_units import NEAR_ZERO_RULE
from soadwa_cli.analysis.paper import name_stand_ins
from soadwa_cli.analysis.report_format import _counted, _fmt, _missing, _verdict, claim_change


def _tally(claims: pd.DataFrame, prefix: str = "") -> tuple[int, int, int]:
    holds = claims[f"{prefix}direction_holds"]
    held = int((holds == True).sum())  # noqa: E712  (None: not decidable)
    notheld = int((holds == False).sum())  # noqa: E712
    return held, notheld, len(claims) - held - notheld


def _why(claim: str) -> str:
    cause = claim_cause(claim)
    return f"[{cause}](#{cause})" if cause else ""


def claims_section(claims: pd.DataFrame) -> list[str]:
    """The report's "Claims" and its list of the claims that do not hold or cannot be decided with
    the article's method (the rows of ``claims.csv``)."""
    a_held, a_not, a_undecided = _tally(claims)
    s_rows = claims[claims["soadwa_our_algorithm"].map(lambda v: isinstance(v, str))]
    s_held, s_not, s_undecided = _tally(s_rows, "soadwa_")
    lines = ["## Claims", "",
             f"With the article's method, of {len(claims)} claim readings the direction holds for {a_held}, does not "
             f"hold for {a_not} and cannot be decided for {a_undecided} (no data, a significance-only claim, or a "
             f"planning-time tie). "
             f"With soadwa's method, of the {len(s_rows)} claims it bears on: holds {s_held}, does not hold "
             f"{s_not}, undecided {s_undecided}. c31 is read twice: on travel time (the time to reach the goal) "
             "and on planning time (`c31-planning`). A claim is *weak* when the algorithm or a baseline succeeds "
             "in under half of the trials of a scenario it rests on; its success is that of its worst scenario "
             "(successes/trials, Wilson 95 % interval).", "",
             f"**The tie rule** (one rule, for every claim and either method): {TIE_RULE}. Load alone moves a "
             "CPU-time change that much (`soadwa_cli/analysis/claims.py`). **Near zero:** "
             f"{NEAR_ZERO_RULE}. A claim's change is the mean over its (scenario, baseline) pairs; *why* links "
             "a claim that differs from the article to its cause (\"Where and why we differ\").", "",
             "| claim | statement | paper | ours | holds | significant | success (alg / base) | weak | "
             "soadwa | holds | significant | why | note |", "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for c in claims.itertuples(index=False):
        success = (f"{_counted(getattr(c, 'algorithm_success', None), c.algorithm_success_rate)} / "
                   f"{_counted(getattr(c, 'baseline_success', None), c.baseline_success_rate)}")
        sig = {True: "yes", False: "no"}.get(c.significant, "n/a")
        s_sig = {True: "yes", False: "no"}.get(c.soadwa_significant, "n/a")
        paper_v = "n/a" if _missing(c.paper_change_pct) else f"{c.paper_change_pct:+.1f} %"
        lines.append(f"| {c.claim} | {name_stand_ins(str(c.statement))} | {paper_v} | {claim_change(c)} | "
                     f"{_verdict(c.direction_holds)} | {sig} | {success} | {'weak' if c.weak else ''} | "
                     f"{claim_change(c, 'soadwa_')} | {_verdict(c.soadwa_direction_holds)} | {s_sig} | {_why(c.claim)} | "
                     f"{c.note} |")
    lines += ["", "### Claims that do not hold or cannot be decided (article method)", ""]
    for c in claims.itertuples(index=False):
        if c.direction_holds is not True and c.metric != "all":
            measured = "; ".join(part for part in (c.note, c.evidence) if isinstance(part, str) and part)
            plus = ""
            if isinstance(c.soadwa_our_algorithm, str):
                plus = (f" With soadwa's method ({c.soadwa_our_algorithm}): "
                        f"{ {True: 'holds', False: 'does not hold'}.get(c.soadwa_direction_holds, 'undecided') }, "
                        f"{claim_change(c, 'soadwa_')}.")
            paper_pct = ("the article gives the direction only, no percentage" if _missing(c.paper_change_pct)
                         else f"against the article's {_fmt(c.paper_change_pct, 1)} %")
            why = f" Why: {_why(c.claim)}." if claim_cause(c.claim) else ""
            lines.append(f"- **{c.claim}** ({name_stand_ins(str(c.statement))}): ours {claim_change(c)}, {paper_pct}. "
                         f"Measured: {measured or 'no data'}.{plus}{why}")
    lines.append("")
    return lines
