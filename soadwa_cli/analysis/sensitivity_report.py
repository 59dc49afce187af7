"""The sensitivity analysis as files: ``sensitivity.csv`` (one row per claim reading and
specification), ``sensitivity_classes.csv``, ``specifications.csv``, ``readings.csv`` (the
registry as run), a specification-curve figure per claim family and the report's section
"Every claim under every reading" (``sensitivity.md``)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from soadwa_cli.analysis.plot_style import _FONT, _pyplot, write_png
from soadwa_cli.analysis.sensitivity_effects import CLASS_DEPENDS, CLASS_FAILS, CLASS_HOLDS, FAILS, HOLDS, UNDECIDED

# claim families: one specification-curve figure each (by the claim's source in the article)
FAMILIES = {"table1": ("table1", "Table 1: improved A* against A* on random maps"),
            "table4": ("table4", "Table 4: the DWA ablation"),
            "table5": ("table5", "Table 5 and the abstract: SOA-DWA against A* and DWA"),
            "abstract": ("table5", "Table 5 and the abstract: SOA-DWA against A* and DWA"),
            "figure15": ("figure15", "Figure 15: SOA-DWA against the fusion stand-ins"),
            "section5.2": ("section5_2", "Section 5.2: significance")}
VERDICT_COLOR = {HOLDS: "tab:green", FAILS: "tab:red", UNDECIDED: "tab:gray"}
KIND_MARKER = {"default": "*", "one_at_a_time": "o", "factorial": "s"}


def readings_table(registry) -> pd.DataFrame:
    """The registry as run: one row per reading."""
    rows = []
    for d in registry.details:
        for r in d.readings:
            rows.append({"detail": d.id, "reading": r.id, "default": r.id == d.default, "section": d.section,
                         "article_says": d.says, "left_open": d.open, "why_default": d.why if r.id == d.default else "",
                         "changes": "; ".join(r.changed_keys()) or "(none: the default)",
                         "needs": r.needs or "", "available": r.available()})
    return pd.DataFrame(rows)


def spec_curve_figures(verdicts: pd.DataFrame, out: Path) -> list[Path]:
    """One figure per claim family: per claim, its effect and 95 % interval under every
    specification, sorted by effect, coloured by verdict, marked by kind, the article's value dashed."""
    plt = _pyplot()
    paths = []
    v = verdicts[verdicts["defensible"].astype(bool)]
    families: dict[str, list[str]] = {}
    titles = {}
    for claim, source in v.drop_duplicates("claim")[["claim", "source"]].itertuples(index=False):
        stem, title = FAMILIES.get(source, (source, source))
        families.setdefault(stem, []).append(claim)
        titles[stem] = title
    for stem, claims in families.items():
        ncols = min(4, len(claims))
        nrows = int(np.ceil(len(claims) / ncols))
        with plt.rc_context(_FONT):
            fig, axes = plt.subplots(nrows, ncols, figsize=(3.3 * ncols, 2.5 * nrows + 0.6), squeeze=False)
            for ax, claim in zip(axes.flat, claims):
                rows = v[v["claim"] == claim].sort_values("effect", na_position="first")
                x = np.arange(len(rows))
                eff, lo, hi = (rows[c].to_numpy(float) for c in ("effect", "ci_low", "ci_high"))
                has_ci = np.isfinite(lo) & np.isfinite(hi)
                ax.errorbar(x[has_ci], eff[has_ci], yerr=[eff[has_ci] - lo[has_ci], hi[has_ci] - eff[has_ci]],
                            fmt="none", ecolor="0.6", lw=0.8)
                for xi, row in zip(x, rows.itertuples(index=False)):
                    ax.scatter([xi], [row.effect], c=VERDICT_COLOR.get(row.verdict, "black"),
                               marker=KIND_MARKER.get(row.kind, "o"), s=60 if row.kind == "default" else 22,
                               edgecolors="black" if row.kind == "default" else "none", zorder=3)
                paper = rows["paper_value"].dropna()
                if len(paper):
                    ax.axhline(float(paper.iloc[0]), color="black", ls="--", lw=0.9)
                unit = rows["effect_unit"].iloc[0] if len(rows) else "%"
                ax.set_title(f"{claim}", fontsize=9)
                ax.set_ylabel(f"effect ({unit})")
                ax.set_xticks([])
                ax.set_xlabel(f"{len(rows)} specifications, sorted")
            for ax in list(axes.flat)[len(claims):]:
                ax.set_visible(False)
            handles = [plt.Line2D([], [], ls="none", marker="o", color=c, label=k) for k, c in VERDICT_COLOR.items()]
            handles += [plt.Line2D([], [], ls="none", marker=m, color="black", mfc="white", label=k.replace("_", " "))
                        for k, m in KIND_MARKER.items()]
            handles.append(plt.Line2D([], [], ls="--", color="black", label="the article's value"))
            fig.legend(handles=handles, loc="lower center", ncol=len(handles), frameon=False)
            fig.suptitle(titles[stem])
            fig.tight_layout(rect=(0, 0.9 / (2.5 * nrows + 0.6), 1, 1))  # room for the legend below
            path = out / f"spec_curve_{stem}.png"
            path.parent.mkdir(parents=True, exist_ok=True)
            write_png(fig, path)
            paths.append(path)
            plt.close(fig)
    return paths


def _class_counts(classes: pd.DataFrame) -> dict[str, int]:
    return {c: int((classes["class"] == c).sum()) for c in (CLASS_HOLDS, CLASS_FAILS, CLASS_DEPENDS)}


def sensitivity_section(result, registry, figures: list[str],
                        guide_link: str = 'docs/guide.md, "Every claim under every reading"') -> list[str]:
    """The markdown section "Every claim under every reading" (`figures`: paths relative to the report)."""
    c = result.counts
    classes = result.classes
    counts = _class_counts(classes)
    specs = result.specifications
    broken = specs[~specs["defensible"].astype(bool)]
    statements = result.verdicts.drop_duplicates("claim").set_index("claim")["statement"]
    default = result.verdicts[result.verdicts["kind"] == "default"].set_index("claim")["verdict"]
    lines = ["## Every claim under every reading", "",
             "The article leaves details open (below, with the section that leaves each open). Every claim "
             "reading was decided again, by the reproduction's own rules, under each alternative reading of "
             "each detail alone, and under every combination of the readings of the details that changed the "
             f"most verdicts ({', '.join(result.factorial) or 'none changed any'}). A specification is "
             f"*defensible* when {registry.criterion_text}; one that fails this criterion, fixed in advance, "
             "breaks navigation and gives no verdict.", "",
             f"Of {len(classes)} claim readings: **{counts[CLASS_HOLDS]} hold under every reading**, "
             f"**{counts[CLASS_FAILS]} fail under every reading** (they do not hold or cannot be decided under "
             f"any), and **{counts[CLASS_DEPENDS]} depend on a detail**.", "",
             f"Cost: {len(specs)} specifications ({int((specs['kind'] == 'one_at_a_time').sum())} one at a time, "
             f"{int((specs['kind'] == 'factorial').sum())} factorial), {c.trials_run} trials run and "
             f"{c.trials_reused} reused from a specification that had run them, in {c.configs_run} runs, "
             f"{result.wall_time_s:.0f} s.", ""]
    if result.skipped:
        lines += [f"Left out (a missing package): {', '.join(result.skipped)}.", ""]
    lines += ["| claim | statement | default verdict | class | deciding details |", "|---|---|---|---|---|"]
    for row in classes.to_dict("records"):
        claim = row["claim"]
        lines.append(f"| {claim} | {statements.get(claim, '')} | {default.get(claim, '')} | {row['class']} | "
                     f"{row['deciding_details'].replace(' ', ', ') or '-'} |")
    lines += ["", "### The details and their readings", "",
              "| detail | section | left open | readings (default first) | claims a reading changes |",
              "|---|---|---|---|---|"]
    for d in registry.details:
        readings = ", ".join([f"**{d.default}**", *(r.id for r in d.alternatives)])
        changes = (result.flips.get(d.id, "not run") if d.alternatives else "no alternative")
        lines.append(f"| `{d.id}` | {d.section} | {d.open} | {readings} | {changes} |")
    lines += ["", f"The default of each detail and why: `readings.csv`; the method: the user guide ({guide_link}).", ""]
    if len(broken):
        lines += ["### Specifications that break navigation", "", "| specification | why |", "|---|---|"]
        lines += [f"| {r.specification} | {r.not_defensible_because} |" for r in broken.itertuples(index=False)]
        lines.append("")
    lines += ["### Specification curves", "",
              "Per claim, its effect (change in percent; for a claim that no non-smooth point remains, the "
              "algorithm's mean count) with its 95 % interval (delta method) under every defensible "
              "specification, sorted; green holds, red does not hold, grey undecided; a star is the default, "
              "circles one detail read otherwise, squares a factorial combination; dashed, the article's value.", ""]
    lines += [f"![specification curve]({f})" for f in figures]
    lines.append("")
    return lines


def write_outputs(stage: Path, result, registry) -> list[Path]:
    """Write the tables, figures and ``sensitivity.md`` into `stage`; returns the figures."""
    from soadwa_cli.fileio import atomic_write_csv, atomic_write_text

    atomic_write_csv(stage / "sensitivity.csv", result.verdicts)
    atomic_write_csv(stage / "sensitivity_classes.csv", result.classes)
    atomic_write_csv(stage / "specifications.csv", result.specifications)
    atomic_write_csv(stage / "readings.csv", readings_table(registry))
    rows = result.counts.rows
    atomic_write_csv(stage / "trials.csv", pd.concat(rows, ignore_index=True) if rows else pd.DataFrame())
    figures = spec_curve_figures(result.verdicts, stage / "figures")
    rel = [p.relative_to(stage).as_posix() for p in figures]
    text = "\n".join(["# Every claim under every reading", "", *sensitivity_section(result, registry, rel)[2:]])
    atomic_write_text(stage / "sensitivity.md", text)
    return figures
