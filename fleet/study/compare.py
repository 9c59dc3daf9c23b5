"""Comparing a study's configurations KPI by KPI: which differences the replications can resolve.

For every pair of configurations and every chosen KPI:

- the two 95% intervals of the means, and whether they overlap (the coarse, conservative view);
- the paired t interval of the difference over replications (replication ``r`` of both
  configurations ran with the same seed: common random numbers, so the noise largely cancels in the
  difference); used when both configurations share at least two replications;
- the Welch interval of the difference (unpaired), for reference.

A pair is *separated* when the interval of the difference (paired when available, else Welch) lies
entirely on one side of zero.
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from dataclasses import dataclass

import pandas as pd

from fleet.study.stats import Interval, mean_ci, paired_difference_ci, welch_difference_ci


@dataclass(frozen=True)
class Comparison:
    """Configurations ``a`` and ``b`` on one KPI (differences are ``a - b``)."""

    kpi: str
    a: int
    b: int
    label_a: str
    label_b: str
    ci_a: Interval
    ci_b: Interval
    paired: Interval | None
    welch: Interval

    @property
    def overlap(self) -> bool:
        """Whether the two intervals of the means overlap."""
        return self.ci_a.overlaps(self.ci_b)

    @property
    def difference(self) -> Interval:
        """The interval the verdict uses: paired (CRN) when available, else Welch."""
        return self.paired if self.paired is not None else self.welch

    @property
    def separated(self) -> bool:
        """Whether the difference's interval excludes zero."""
        return self.difference.excludes_zero()


def compare_configurations(
    runs: pd.DataFrame, kpis: Sequence[str], confidence: float = 0.95
) -> list[Comparison]:
    """Every pair of configurations of a runs table (:mod:`fleet.study.results`) on each KPI."""
    missing = [k for k in kpis if k not in runs.columns]
    if missing:
        raise KeyError(f"no such KPI column: {', '.join(missing)}")
    labels = runs.groupby("configuration", sort=True)["label"].first()
    out: list[Comparison] = []
    for kpi in kpis:
        by_config = {
            int(str(c)): g.set_index("replication")[kpi].astype(float)
            for c, g in runs.groupby("configuration", sort=True)
        }
        for a, b in itertools.combinations(sorted(by_config), 2):
            sa, sb = by_config[a], by_config[b]
            common = sa.index.intersection(sb.index)
            paired = (
                paired_difference_ci(sa[common].to_numpy(), sb[common].to_numpy(), confidence)
                if len(common) >= 2
                else None
            )
            out.append(
                Comparison(
                    kpi=kpi,
                    a=a,
                    b=b,
                    label_a=str(labels[a]),
                    label_b=str(labels[b]),
                    ci_a=mean_ci(sa.to_numpy(), confidence),
                    ci_b=mean_ci(sb.to_numpy(), confidence),
                    paired=paired,
                    welch=welch_difference_ci(sa.to_numpy(), sb.to_numpy(), confidence),
                )
            )
    return out


def comparison_frame(comparisons: Sequence[Comparison]) -> pd.DataFrame:
    """One row per comparison: means, intervals, the difference's interval and the verdict."""
    rows = []
    for c in comparisons:
        d = c.difference
        rows.append(
            {
                "kpi": c.kpi,
                "a": c.label_a,
                "b": c.label_b,
                "mean_a": c.ci_a.mean,
                "half_width_a": c.ci_a.half_width,
                "mean_b": c.ci_b.mean,
                "half_width_b": c.ci_b.half_width,
                "intervals_overlap": c.overlap,
                "difference": d.mean,
                "diff_low": d.low,
                "diff_high": d.high,
                "method": "paired" if c.paired is not None else "welch",
                "separated": c.separated,
            }
        )
    return pd.DataFrame(rows)


def verdict(c: Comparison) -> str:
    """A one-line reading of a comparison, e.g. ``'A > B (3.1 ± 1.2 parts/h, paired)'``."""
    from fleet.kpi_registry import format_interval

    d = c.difference
    method = "paired" if c.paired is not None else "Welch"
    spread = f"{format_interval(c.kpi, d.mean, d.half_width)}, {method}"
    if not c.separated:
        return f"not separated ({spread})"
    sign = ">" if d.mean > 0 else "<"
    note = "" if not c.overlap else "; the intervals of the means overlap"
    return f"{c.label_a} {sign} {c.label_b} ({spread}{note})"
