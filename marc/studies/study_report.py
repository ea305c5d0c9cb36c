"""The report of an uncertainty study: spread, claims, Sobol' indices and inert keys.

From the study's table (:func:`marc.studies.study_run.study_table`):

* for every reported metric of every controller, and every ratio to the baseline, the median
  and the 5-95 % interval over the samples (:func:`marc.studies.statistics.summarize`;
  failed rows left out and counted);
* for every claim, the share of samples in which it holds, failed rows counting as
  failures, with its Clopper-Pearson interval, against the probability the claim states
  (:func:`~marc.studies.statistics.claim_probability`);
* with ``indices``, the first- and total-order Sobol' indices of every ratio, with their
  bootstrap confidence intervals (:func:`marc.studies.sensitivity.sobol_indices`);
* the most influential key of every ratio: the largest ST, or without indices the largest
  absolute Spearman rank correlation over the draws;
* the keys that move no metric (:func:`~marc.studies.statistics.inert_keys` on the probe
  points or Saltelli's design: relative change below 1e-9 of the metric's range), with the
  reason where marc knows it (:func:`marc.sweep.inert.inert_reason`).

Statistics are over the ``draw`` rows, or Saltelli's rows with ``indices`` (each of them is
a draw from the keys' distributions); the probe points serve the inert-key check alone.
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from scipy import stats

from marc.studies.sensitivity import morris_indices, sobol_indices
from marc.studies.statistics import claim_probability, inert_keys, summarize
from marc.studies.study_file import Claim, Study
from marc.studies.study_run import ratio_column
from marc.sweep.inert import inert_reason
from marc.studies.markdown import cell, code, failures_table
from marc.system.files import replacing

__all__ = ["study_report", "claim_values", "accepted_samples", "report_markdown",
           "write_report", "INERT_RTOL"]

INERT_RTOL = 1e-9
"""A key is inert when no metric changes by more than this share of its range."""


def _stat_rows(study: Study, table: pd.DataFrame) -> pd.DataFrame:
    return table[table["design"] == study.kind]


def _summary(values: pd.Series) -> dict[str, Any]:
    return summarize(values.astype(float).to_numpy())._asdict()


def claim_values(claim: Claim, rows: pd.DataFrame) -> pd.Series:
    """The value of a claim's metric in each sample (NaN where a term's row failed).

    Parameters
    ----------
    claim : Claim
        The claim.
    rows : pandas.DataFrame
        Rows of the study's table.

    Returns
    -------
    pandas.Series
        Indexed by ``sample``.
    """
    values = None
    for name, metric in claim.terms():
        mine = rows[rows["controller"] == name].set_index("sample")[metric].astype(float)
        mine = mine.where(rows[rows["controller"] == name].set_index("sample")["error"] == "")
        values = mine if values is None else values / mine
    return values.where(np.isfinite(values))


def _claim(claim: Claim, rows: pd.DataFrame) -> dict[str, Any]:
    values = claim_values(claim, rows)
    ok = [None if math.isnan(v) else bool((claim.min is None or v >= claim.min)
                                         and (claim.max is None or v <= claim.max))
          for v in values]
    p = claim_probability(ok)
    failed = pd.Series(False, index=values.index)
    for name, _ in claim.terms():
        mine = rows[rows["controller"] == name].set_index("sample")["error"] != ""
        failed = failed | mine.reindex(values.index, fill_value=True)
    bounds = " and ".join(b for b in (f">= {claim.min:g}" if claim.min is not None else "",
                                      f"<= {claim.max:g}" if claim.max is not None else "")
                          if b)
    return {"metric": claim.metric, "bounds": bounds, "why": claim.why,
            "probability": claim.probability, "estimate": p.estimate, "low": p.low,
            "high": p.high, "n_true": p.n_true, "n": p.n,
            "n_failed": int(sum(v is None for v in ok)),
            "n_no_value": int((values.isna() & ~failed).sum()),   # ran, metric not measured
            "holds": None if claim.probability is None else p.estimate >= claim.probability}


def _indices(study: Study, rows: pd.DataFrame, column: str, controller: str
             ) -> dict[str, Any]:
    y = rows[rows["controller"] == controller].sort_values("sample")[column]
    try:
        df = sobol_indices(study.problem, y.astype(float).to_numpy(), seed=study.file.seed)
    except ValueError as exc:
        return {"error": str(exc)}
    return {"table": df.to_dict(orient="records")}


def _screening(study: Study, rows: pd.DataFrame, column: str, controller: str
               ) -> dict[str, Any]:
    y = rows[rows["controller"] == controller].sort_values("sample")[column]
    try:
        df = morris_indices(study.problem, study.unit, y.astype(float).to_numpy(),
                            levels=study.file.levels, seed=study.file.seed)
    except ValueError as exc:
        return {"error": str(exc)}
    return {"table": df.to_dict(orient="records")}


def _influential(study: Study, rows: pd.DataFrame, column: str, controller: str,
                 indices: dict | None) -> str | None:
    """The key of largest ST, or of largest |Spearman rho| over the draws."""
    if indices and "table" in indices:
        column = "ST" if "ST" in indices["table"][0] else "mu_star"
        return max(indices["table"], key=lambda r: r[column])["parameter"]
    mine = rows[rows["controller"] == controller]
    best, score = None, -1.0
    for key in study.keys:
        if not pd.api.types.is_numeric_dtype(mine[key]):
            continue                                  # a choice of strings: no rank order
        x, y = mine[key].astype(float), mine[column].astype(float)
        ok = np.isfinite(x) & np.isfinite(y)
        if ok.sum() < 3 or np.ptp(x[ok]) == 0 or np.ptp(y[ok]) == 0:
            continue
        rho = abs(stats.spearmanr(x[ok], y[ok]).statistic)
        if rho > score:
            best, score = key, rho
    return best


def _inert(study: Study, table: pd.DataFrame) -> list[dict[str, str]]:
    """Keys that move no metric, with the reason marc knows (empty without a probe design)."""
    design = "probe" if study.kind == "draw" else study.kind
    rows = table[(table["design"] == design) & (table["error"] == "")]
    if rows.empty or not study.file.inert_check:     # inert_check: false asks for no check
        return []
    samples = study.design[study.design["design"] == design][["sample", *study.keys]]
    fixed = [k for k in study.keys if samples[k].nunique(dropna=False) <= 1]
    out = [{"key": k, "reason": "it takes one value in the whole design (a choice of one)"}
           for k in fixed]                            # no pair differs in it: the check cannot
    samples = samples.drop(columns=fixed)             # ask it, and must not stop on it
    metrics = rows[["sample", "controller", *study.metrics]]
    metrics = metrics.loc[:, metrics.notna().any()]
    if set(metrics.columns) <= {"sample", "controller"}:   # no metric has a value: no answer
        return out
    try:
        keys = inert_keys(samples, metrics, rtol=INERT_RTOL) if len(samples.columns) > 1 else []
    except ValueError:
        return out
    by_sample = {p.values["sample"]: p.scenario for p in study.sweep.points()}
    for key in keys:
        reasons = {inert_reason(by_sample[s], key) for s in samples["sample"]
                   if by_sample.get(s) is not None}
        reason = reasons.pop() if len(reasons) == 1 else ""
        out.append({"key": key, "reason": reason or "marc knows no reason; check that the "
                    "key reaches the simulation"})
    return out


def study_report(study: Study, table: pd.DataFrame) -> dict[str, Any]:
    """Every number of the study's report (see the module), JSON-ready.

    Parameters
    ----------
    study : Study
        The study.
    table : pandas.DataFrame
        Its table (:func:`marc.studies.study_run.study_table`).

    Returns
    -------
    dict
        ``name``, ``rows`` (counts), ``metrics`` and ``ratios`` (metric -> controller ->
        summary), ``claims``, ``indices`` (metric -> controller -> table or error),
        ``influential`` (metric -> controller -> key), ``inert``.
    """
    rows = _stat_rows(study, table)
    others = [c for c in study.controllers if c != study.baseline]
    report: dict[str, Any] = {
        "name": study.name, "baseline": study.baseline, "controllers": list(study.controllers),
        "keys": study.keys, "design": study.kind if study.kind != "draw" else study.file.sampler,
        "samples": int(rows["sample"].nunique()), "base_samples": study.file.samples,
        "rows": {"total": len(table), "failed": int((table["error"] != "").sum()),
                 "statistics": len(rows), "probe": int((table["design"] == "probe").sum())},
        "metrics": {}, "ratios": {}, "indices": {}, "screening": {},
        "influential": {}}
    failed = {c: set(rows[(rows["controller"] == c) & (rows["error"] != "")]["sample"])
              for c in study.controllers}             # a ratio fails with either term
    errors = {c: len(failed[c]) for c in study.controllers}
    ratio_errors = {c: len(failed[c] | failed[study.baseline]) for c in study.controllers}
    for m in study.metrics:
        report["metrics"][m] = {c: dict(_summary(rows[rows["controller"] == c][m]),
                                        n_error=errors[c]) for c in study.controllers}
        col = ratio_column(m)
        report["ratios"][m] = {c: dict(_summary(rows[rows["controller"] == c][col]),
                                       n_error=ratio_errors[c]) for c in others}
        report["indices"][m] = ({c: _indices(study, rows, col, c) for c in others}
                                if study.kind == "saltelli" else {})
        report["screening"][m] = ({c: _screening(study, rows, col, c) for c in others}
                                  if study.kind == "morris" else {})
        report["influential"][m] = {c: _influential(study, rows, col, c,
                                                    report["indices"][m].get(c)
                                                    or report["screening"][m].get(c))
                                    for c in others}
    report["claims"] = [_claim(c, rows) for c in study.claims]
    report["failures"] = _failures(table)
    report["inert"] = _inert(study, table)
    if study.file.accept:
        report["posterior"] = _posterior(study, rows, others)
    return report


def accepted_samples(study: Study, rows: pd.DataFrame) -> list[int]:
    """The samples that meet every condition of ``accept`` (failed rows do not).

    Parameters
    ----------
    study : Study
        The study.
    rows : pandas.DataFrame
        Its rows used for statistics.

    Returns
    -------
    list of int
        Their ``sample`` numbers, in order.
    """
    keep = pd.Series(True, index=sorted(rows["sample"].unique()))
    for c in study.file.accept:
        v = claim_values(c, rows).reindex(keep.index)
        keep &= v.notna() & (v >= (-np.inf if c.min is None else c.min)) \
            & (v <= (np.inf if c.max is None else c.max))
    return [int(s) for s in keep.index[keep.to_numpy()]]


def _representative(study: Study, rows: pd.DataFrame, kept: list[int]) -> dict | None:
    """The accepted sample nearest the accepted samples' median, in each key's quantile."""
    if not kept:
        return None
    design = study.design.set_index("sample").loc[kept, study.keys]
    ranks = design.rank(pct=True)                     # quantiles among the accepted
    distance = ((ranks - ranks.median()) ** 2).sum(axis=1)
    best = int(distance.idxmin())
    return {"sample": best, **{k: _plain(design.loc[best, k]) for k in study.keys}}


def _plain(v: Any) -> Any:
    return v.item() if isinstance(v, np.generic) else v


def _key_spread(prior: pd.Series, posterior: pd.Series) -> dict[str, Any]:
    """A key's spread before and after the conditions: a summary, or for a choice of
    strings or booleans the count of each value."""
    if pd.api.types.is_numeric_dtype(prior) and not pd.api.types.is_bool_dtype(prior):
        return {"prior": _summary(prior), "posterior": _summary(posterior)}
    return {"prior_counts": {str(k): int(v) for k, v in prior.value_counts().items()},
            "posterior_counts": {str(k): int(v) for k, v in posterior.value_counts().items()}}


def _posterior(study: Study, rows: pd.DataFrame, others: list[str]) -> dict[str, Any]:
    """The spread over the accepted samples: metrics, ratios, keys and claims."""
    kept = accepted_samples(study, rows)
    mine = rows[rows["sample"].isin(kept)]
    n = int(rows["sample"].nunique())
    base = mine[mine["controller"] == study.baseline]
    post: dict[str, Any] = {
        "conditions": [{"metric": c.metric, "min": c.min, "max": c.max, "why": c.why}
                       for c in study.file.accept],
        "accepted": len(kept), "of": n, "rate": len(kept) / n if n else math.nan,
        "metrics": {m: {c: _summary(mine[mine["controller"] == c][m])
                        for c in study.controllers} for m in study.metrics},
        "ratios": {m: {c: _summary(mine[mine["controller"] == c][ratio_column(m)])
                       for c in others} for m in study.metrics},
        "keys": {k: _key_spread(rows[rows["controller"] == study.baseline][k], base[k])
                 for k in study.keys},
        "claims": [_claim(c, mine) for c in study.claims] if kept else [],
        "representative": _representative(study, rows, kept)}
    return post


def _no_value(c: dict[str, Any]) -> str:
    """A claim's samples whose runs succeeded but measured no value of its metric."""
    n = c.get("n_no_value", 0)
    return f"; {n} without a value: the metric not measured there" if n else ""


def _failures(table: pd.DataFrame, most: int = 3) -> dict[str, dict[str, Any]]:
    """Per controller with failed rows: their count and the ``most`` commonest errors, each
    with its count and first sample (the error's first line, 200 characters at most)."""
    failed = table[table["error"] != ""]
    out = {}
    for c, mine in failed.groupby("controller", sort=False):
        first = mine["error"].map(lambda e: (e.splitlines() or [e])[0][:200])
        common = first.value_counts(sort=True).head(most)
        out[str(c)] = {"rows": len(mine), "errors": [
            {"error": e, "rows": int(n), "sample": int(mine["sample"][first == e].iloc[0])}
            for e, n in common.items()]}
    return out


def _ratio_band(ratio: dict[str, Any] | None, s: dict[str, Any]) -> str:
    """A ratio's band, or the baseline's own ratio: 1 where it has a value, else none."""
    return _band(ratio) if ratio else "1" if s["n_ok"] else "-"


def _band(s: dict[str, Any], digits: int = 3) -> str:
    if s["n_ok"] == 0:
        unmeasured = s["n_failed"] - s.get("n_error", 0)
        return (f"no value ({s['n_failed']} rows failed)" if s["n_failed"] and not unmeasured
                else f"no value (not measured in the {unmeasured} rows that ran"
                     + (f", {s['n_error']} failed)" if s.get("n_error") else ")")
                if s["n_failed"] else "no value (no samples)")
    text = f"{s['median']:.{digits}g} [{s['q05']:.{digits}g}, {s['q95']:.{digits}g}]"
    return text + (f" ({s['n_failed']} failed)" if s["n_failed"] else "")


def report_markdown(report: dict[str, Any], figures: Sequence[str] = ()) -> str:
    """The report as Markdown (``report.md``).

    Parameters
    ----------
    report : dict
        :func:`study_report`.
    figures : sequence of str
        File names of the study's PNG figures beside ``report.md``, embedded at the end.

    Returns
    -------
    str
    """
    r = report
    over = ("over the points of the trajectories (a one-at-a-time grid, not a random sample: "
            "the quantiles describe the grid, not a probability)" if r["design"] == "morris"
            else "over the samples")
    what = (f"{r['base_samples']} base samples, {r['samples']} points"
            if r["design"] == "saltelli" else
            f"{r['base_samples']} trajectories, {r['samples']} points"
            if r["design"] == "morris" else f"{r['samples']} samples")
    lines = [f"# Study {r['name']}", "",
             f"{what} ({r['design']}) of {', '.join(r['keys'])}; "
             f"{r['rows']['total']} rows"
             + (f" ({r['rows']['probe']} of them at the probe points of the inert-key check)"
                if r["rows"].get("probe") else "")
             + f", {r['rows']['failed']} failed. Median [5 %, 95 %] "
             f"{over}; ratios to {r['baseline']} in the same sample.", ""]
    for m, per in r["metrics"].items():
        lines += [f"## {m}", "", "| controller | value | ratio to " + r["baseline"] + " |",
                  "|---|---|---|"]
        for c, s in per.items():
            ratio = r["ratios"][m].get(c)
            lines.append(f"| {cell(c)} | {_band(s)} | {_ratio_band(ratio, s)} |")
        lines.append("")
        if m.startswith("settled_") and any(s["n_ok"] == 0 and s["n_failed"] > s.get("n_error", 0)
                                            for s in per.values()):
            lines.append(f"- {m} is measured after the reference's first period: a run no "
                         "longer than it measures none (raise `duration` in `set`)")
        for c, key in r["influential"][m].items():
            if key:
                lines.append(f"- {c}/{r['baseline']}: most influential key `{key}`")
        lines += _screening_markdown(r, m)
        for c, ind in r["indices"][m].items():
            if "error" in ind:
                lines.append(f"- Sobol' indices of {c}: not computed ({ind['error']})")
                continue
            lines += ["", f"Sobol' indices of {c}/{r['baseline']} ({m}), 95 % intervals:",
                      "", "| key | S1 | ST |", "|---|---|---|"]
            lines += [f"| {code(t['parameter'])} | {t['S1']:.3f} ± {t['S1_conf']:.3f} | "
                      f"{t['ST']:.3f} ± {t['ST_conf']:.3f} |" for t in ind["table"]]
        lines.append("")
    if r["claims"]:
        lines += ["## Claims", "", "| claim | holds in | 95 % interval | asked | verdict |",
                  "|---|---|---|---|---|"]
        for c in r["claims"]:
            asked = "-" if c["probability"] is None else f">= {c['probability']:.0%}"
            verdict = {None: "-", True: "holds", False: "FAILS"}[c["holds"]]
            lines.append(f"| {cell(c['metric'])} {c['bounds']} | {c['estimate']:.1%} "
                         f"({c['n_true']}/{c['n']}{_no_value(c)}) | [{c['low']:.1%}, "
                         f"{c['high']:.1%}] | {asked} | {verdict} |")
        lines.append("")
    lines += failures_table(r.get("failures", {}))
    for w in r["inert"]:
        lines.append(f"- warning: `{w['key']}` moves no metric: {w['reason']}")
    if "posterior" in r:
        lines += [""] + _posterior_markdown(r)
    if figures:
        lines += ["", "## Figures", ""] + [f"![{Path(f).stem}]({f})" for f in figures]
    return "\n".join(lines).rstrip() + "\n"


def _screening_markdown(r: dict[str, Any], m: str) -> list[str]:
    lines = []
    for c, ind in r.get("screening", {}).get(m, {}).items():
        if "error" in ind:
            lines.append(f"- Morris screening of {c}: not computed ({ind['error']})")
            continue
        lines += ["", f"Morris screening of {c}/{r['baseline']} ({m}), mu_star with its 95 % "
                      f"interval; sigma: interactions or non-linearity:", "",
                  "| key | mu_star | sigma |", "|---|---|---|"]
        lines += [f"| {code(t['parameter'])} | {t['mu_star']:.3g} ± {t['mu_star_conf']:.2g} | "
                  f"{t['sigma']:.3g} |"
                  for t in sorted(ind["table"], key=lambda t: -t["mu_star"])]
    return lines


def _posterior_markdown(r: dict[str, Any]) -> list[str]:
    p = r["posterior"]
    lines = ["## Accepted samples (posterior)", "",
             f"{p['accepted']} of {p['of']} samples ({p['rate']:.1%}) meet every condition:",
             ""]
    lines += [f"- {c['metric']} in [{'-inf' if c['min'] is None else format(c['min'], 'g')}, "
              f"{'inf' if c['max'] is None else format(c['max'], 'g')}]"
              + (f" ({c['why']})" if c["why"] else "") for c in p["conditions"]]
    for m, per in p["metrics"].items():
        lines += ["", f"{m} over the accepted samples:", "",
                  f"| controller | value | ratio to {r['baseline']} |", "|---|---|---|"]
        for c, s in per.items():
            ratio = p["ratios"][m].get(c)
            lines.append(f"| {cell(c)} | {_band(s)} | {_ratio_band(ratio, s)} |")
    lines += ["", "Keys, prior and posterior:", "", "| key | prior | posterior |",
              "|---|---|---|"]
    lines += [f"| {code(k)} | {_band(v['prior'])} | {_band(v['posterior'])} |" if "prior" in v
              else f"| {code(k)} | {v['prior_counts']} | {v['posterior_counts']} |"
              for k, v in p["keys"].items()]
    if p["claims"]:
        lines += ["", "| claim over the accepted samples | holds in | 95 % interval |",
                  "|---|---|---|"]
        lines += [f"| {cell(c['metric'])} {c['bounds']} | {c['estimate']:.1%} ({c['n_true']}/"
                  f"{c['n']}) | [{c['low']:.1%}, {c['high']:.1%}] |" for c in p["claims"]]
    if p["representative"]:
        rep = dict(p["representative"])
        lines += ["", f"Representative accepted sample (nearest the posterior median of every "
                      f"key): sample {rep.pop('sample')}, "
                  + ", ".join(f"`{k}` = {v:.4g}" if isinstance(v, float) else f"`{k}` = {v}"
                              for k, v in rep.items())]
    return lines


def write_report(report: dict[str, Any], out: Path, figures: Sequence[str] = ()) -> list[Path]:
    """Write ``report.json`` and ``report.md`` into the study folder.

    Parameters
    ----------
    report : dict
        :func:`study_report`.
    out : Path
        The study folder.
    figures : sequence of str
        File names of the PNG figures already in ``out``, which ``report.md`` embeds.

    Returns
    -------
    list of Path
    """
    paths = [out / "report.json", out / "report.md"]

    def plain(v: Any) -> Any:
        if isinstance(v, float) and not math.isfinite(v):
            return None
        return v.item() if isinstance(v, np.generic) else v

    def clean(node: Any) -> Any:
        if isinstance(node, dict):
            return {k: clean(v) for k, v in node.items()}
        if isinstance(node, (list, tuple)):
            return [clean(v) for v in node]
        return plain(node)

    for path, text in zip(paths, (json.dumps(clean(report), indent=2) + "\n",
                                  report_markdown(report, figures))):
        with replacing(path) as tmp:                  # a failure keeps the earlier report
            Path(tmp).write_text(text, encoding="utf-8")
    return paths
