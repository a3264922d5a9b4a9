"""``sr-mjx bench report``: the supplement's tables from a run directory's ``picks.jsonl``.

Writes ``report.md`` and one CSV per table: ``table2.csv`` (per pipeline and order: pick-and-place
and grasping success out of the picks), ``table34_<order>.csv`` (per object: count, S, PEF, PLF,
EF; SIM counts physics blow-ups, not a SceneReplica category), ``phases_<order>.csv`` (the
failures by type and phase), ``reasons.csv`` (sub-reasons), ``calibration.csv`` and
``calibration_bins.csv`` (the grasp database's predicted success of each executed offline grasp
against the observed lift, per object and per score bin), ``execution.csv`` (the executed picks'
measured diagnostics, medians per outcome), ``reliability.png`` (the reliability diagram) and
``outcomes_<order>.png`` (per-object stacked bars, matplotlib).
"""
from __future__ import annotations

import csv
import io
import statistics
from collections import Counter, defaultdict
from pathlib import Path

from ..common.charts import pyplot, save_figure
from ..common.errors import SrMjxError
from ..common.files import atomic_write_text
from ..common.jsonl import read_jsonl
from .run import parse_row
from .settings import read_run_settings
from .taxonomy import TYPES

PHASE_COLUMNS = (("PEF", "pre"), ("PEF", "during"), ("PLF", "pre"), ("PLF", "during"), ("EF", "post"))
ORDER_LABEL = {"nearest_first": "Near-to-far", "random": "Fixed random"}
# The supplement's Table 2, model-based rows, real Fetch, 100 picks per order: (near-to-far, fixed)
# as (pick-and-place, grasping) successes.
PUBLISHED_MODEL_BASED = {
    "PoseRBPF + GraspIt! + top-down": {"nearest_first": (58, 64), "random": (59, 59)},
    "PoseCNN + GraspIt! + top-down": {"nearest_first": (47, 48), "random": (40, 45)},
    "GDRNPP + GraspIt! + top-down": {"nearest_first": (66, 69), "random": (62, 64)},
}


# Table 2, model-free top-down only (method 8), published for the fixed random order only.
PUBLISHED_MODEL_FREE_TOPDOWN = {"MSMFormer + top-down": {"random": (56, 59)}}


def load_run(out: str | Path) -> tuple[dict, list[dict]]:
    """(run.json settings, the pick records) of a run directory that holds at least one pick."""
    out = Path(out)
    if not (out / "run.json").is_file():
        raise SrMjxError(f"{out} is not a benchmark run directory (no run.json); run `sr-mjx bench run --out {out}` first")
    rows = read_jsonl(out / "picks.jsonl", parse_row)
    if not rows:
        raise SrMjxError(f"{out}/picks.jsonl holds no picks yet; run the benchmark first")
    return read_run_settings(out), rows


def _csv(rows: list[list]) -> str:
    buf = io.StringIO()
    csv.writer(buf, lineterminator="\n").writerows(rows)
    return buf.getvalue()


def _md(rows: list[list]) -> str:
    """A Markdown table; a zero count past the second column is "-" as in the supplement's tables
    (a zero rate, area or bound stays a number)."""
    head, *body = rows
    dash = lambda i, v: i > 1 and type(v) is int and v == 0  # noqa: E731
    lines = ["| " + " | ".join(map(str, head)) + " |", "|" + "---|" * len(head)]
    lines += ["| " + " | ".join("-" if dash(i, v) else str(v) for i, v in enumerate(r)) + " |" for r in body]
    return "\n".join(lines)


def table2(rows: list[dict]) -> list[list]:
    by = defaultdict(list)
    for r in rows:
        by[(r["pipeline"], r["order"])].append(r)
    out = [["pipeline", "order", "picks", "pick_and_place_success", "grasping_success", "simulation_errors"]]
    for (p, o), rs in sorted(by.items()):
        n = len(rs)
        out.append([p, o, n, f"{sum(r['pick_place_success'] for r in rs)} / {n}", f"{sum(r['grasp_success'] for r in rs)} / {n}",
                    sum(r["type"] == "SIM" for r in rs)])
    return out


def table34(rows: list[dict], order: str) -> list[list]:
    rs = [r for r in rows if r["order"] == order]
    objects = sorted({r["object"] for r in rs})
    out = [["object", "count", *TYPES]]
    for obj in objects + ["ALL"]:
        sel = [r for r in rs if obj == "ALL" or r["object"] == obj]
        c = Counter(r["type"] for r in sel)
        out.append([obj.replace("_", " ", 1) if obj != "ALL" else "ALL", len(sel), *(c[t] for t in TYPES)])
    return out


def phases(rows: list[dict], order: str) -> list[list]:
    rs = [r for r in rows if r["order"] == order]
    objects = sorted({r["object"] for r in rs})
    out = [["object", "count", *(f"{t} {p}" for t, p in PHASE_COLUMNS)]]
    for obj in objects + ["ALL"]:
        sel = [r for r in rs if obj == "ALL" or r["object"] == obj]
        c = Counter((r["type"], r["phase"]) for r in sel)
        out.append([obj.replace("_", " ", 1) if obj != "ALL" else "ALL", len(sel), *(c[tp] for tp in PHASE_COLUMNS)])
    return out


def reasons(rows: list[dict]) -> list[list]:
    c = Counter((r["order"], r["type"], r["phase"] or "", r["reason"]) for r in rows)
    return [["order", "type", "phase", "reason", "picks"]] + [[*k, v] for k, v in sorted(c.items())]


def _per_object(rs: list[dict]):
    """(object, its rows) for every object of ``rs`` in name order, then ("ALL", all rows)."""
    for obj in sorted({r["object"] for r in rs}):
        yield obj, [r for r in rs if r["object"] == obj]
    if rs:
        yield "ALL", rs


def _observed_lift(sel: list[dict]) -> tuple[float, float, float]:
    """(lift rate, Wilson 95 % lower, upper) of the rows' grasping successes."""
    from ..grasps.graspability import wilson_interval

    lifted = sum(bool(r["grasp_success"]) for r in sel)
    lo, hi = wilson_interval(lifted, len(sel), 0.95)
    return lifted / len(sel), float(lo), float(hi)


def calibration(rows: list[dict]) -> list[list]:
    """Executed offline grasps with a database prediction, per object: the mean prediction under the
    database's trial noise (5 mm, 3 deg), the mean unperturbed-trial prediction (the oracle's
    like-for-like prediction; empty for rows or sets without it), the observed lift rate and its
    Wilson 95 % interval (with a dozen picks an object's observed rate is uncertain by +-15
    points or more, so a prediction outside 10 points may still lie inside the interval)."""
    rs = [r for r in rows if r["predicted_success"] is not None and r["type"] != "SIM"]
    out = [["object", "executed", "predicted_mean", "predicted_exact_mean", "observed_lift_rate", "observed_lo95", "observed_hi95"]]
    for obj, sel in _per_object(rs):
        exact = [r.get("predicted_success_exact") for r in sel]
        exact_mean = "" if any(e is None for e in exact) else round(sum(exact) / len(sel), 3)
        rate, lo, hi = _observed_lift(sel)
        out.append([obj, len(sel), round(sum(r["predicted_success"] for r in sel) / len(sel), 3), exact_mean,
                    round(rate, 3), round(lo, 3), round(hi, 3)])
    return out


def calibration_verdicts(rows: list[dict], prediction: str, band: float = 0.10) -> list[list]:
    """Per object (and ALL): is the like-for-like prediction within ``band`` of the observed lift
    rate, judged with the observed rate's Wilson 95 % interval? ``prediction`` names the record
    field that is like for like: ``predicted_success_exact`` for oracle runs (the unperturbed trial),
    ``predicted_success`` for runs under the database's own noise. Verdict ``within`` when the whole
    interval lies inside prediction +- ``band``, ``outside`` when the whole interval lies beyond it,
    else ``undecided`` (too few picks to tell). Rows pooled from several runs are fine: each record
    carries its own prediction."""
    if prediction not in ("predicted_success", "predicted_success_exact"):
        raise SrMjxError(f"unknown prediction field {prediction!r}; use predicted_success or predicted_success_exact")
    rs = [r for r in rows if r.get(prediction) is not None and r["type"] != "SIM"]
    out = [["object", "executed", "predicted", "observed_lift_rate", "observed_lo95", "observed_hi95", "gap", "verdict"]]
    for obj, sel in _per_object(rs):
        pred = sum(r[prediction] for r in sel) / len(sel)
        rate, lo, hi = _observed_lift(sel)
        inside = pred - band <= lo and hi <= pred + band
        beyond = hi < pred - band or lo > pred + band
        out.append([obj, len(sel), round(pred, 3), round(rate, 3), round(lo, 3), round(hi, 3),
                    round(rate - pred, 3), "within" if inside else "outside" if beyond else "undecided"])
    return out


SCORE_BINS = (0.0, 0.2, 0.4, 0.6, 0.8, 1.0001)


def calibration_bins(rows: list[dict]) -> list[list]:
    """Executed offline grasps binned by the database's predicted success: count, mean predicted,
    observed lift rate (the reliability diagram's points)."""
    rs = [r for r in rows if r["predicted_success"] is not None and r["type"] != "SIM"]
    out = [["predicted_bin", "executed", "predicted_mean", "observed_lift_rate"]]
    for lo, hi in zip(SCORE_BINS[:-1], SCORE_BINS[1:]):
        sel = [r for r in rs if lo <= r["predicted_success"] < hi]
        if sel:
            out.append([f"{lo:.1f}-{min(hi, 1.0):.1f}", len(sel), round(sum(r["predicted_success"] for r in sel) / len(sel), 3),
                        round(sum(r["grasp_success"] for r in sel) / len(sel), 3)])
    return out


def execution_table(rows: list[dict]) -> list[list]:
    """Executed picks' measured diagnostics (``diagnostics``) per outcome type and reason: medians
    of the hand's tracking error at the grasp, the fingers' normal force on the target at the close
    and the end of the lift, and the target's slip in the hand during the lift; the share of picks
    closing with both fingers on the target. Rows written before the diagnostics count nowhere."""
    by = defaultdict(list)
    for r in rows:
        if r.get("execution"):
            by[(r["type"], r["reason"])].append(r["execution"])

    def med(es, k, scale=1.0):
        return round(statistics.median(e[k] for e in es if e[k] is not None) * scale, 2)

    out = [["type", "reason", "executed", "grasp_error_mm", "grasp_error_deg", "both_fingers_at_close", "close_force_n",
            "lift_slip_mm", "lift_force_n"]]
    for (typ, reason), es in sorted(by.items()):
        lifted = [e for e in es if e["lift_slip_m"] is not None]
        out.append([typ, reason, len(es), med(es, "grasp_position_error_m", 1e3), med(es, "grasp_rotation_error_deg"),
                    round(sum(all(e["close_touching"]) for e in es) / len(es), 2), med(es, "close_force_n"),
                    med(lifted, "lift_slip_m", 1e3) if lifted else "", med(lifted, "lift_force_n") if lifted else ""])
    return out


def reliability_png(rows: list[dict], path: Path) -> Path:
    """Reliability diagram: observed lift rate against the database's predicted success."""
    plt = pyplot()

    bins = calibration_bins(rows)[1:]
    fig, ax = plt.subplots(figsize=(4.6, 4.4), dpi=110)
    ax.plot([0, 1], [0, 1], color="0.6", ls="--", lw=1, label="calibrated")
    if bins:
        ax.plot([b[2] for b in bins], [b[3] for b in bins], "o-", color="C0", label="executed grasps")
        for b in bins:
            ax.annotate(str(b[1]), (b[2], b[3]), textcoords="offset points", xytext=(4, -10), fontsize=7)
    ax.set_xlim(0, 1)
    ax.set_ylim(0, 1.02)
    ax.set_xlabel("database: predicted success")
    ax.set_ylabel("whole robot: observed lift rate")
    ax.set_title("Grasp database vs execution", fontsize=10)
    ax.legend(loc="upper left", fontsize=8)
    fig.tight_layout()
    return save_figure(fig, path)


def bar_chart(rows: list[dict], order: str, path: Path) -> Path:
    """Per-object stacked bars of the outcome types for one order (matplotlib, PNG)."""
    plt = pyplot()

    t = table34(rows, order)[1:-1]
    names = [r[0] for r in t]
    colours = {"S": "#3a9d5d", "PEF": "#d9a400", "PLF": "#c8553d", "EF": "#5a6fb0", "SIM": "#888888"}
    fig, ax = plt.subplots(figsize=(10, 4.2), dpi=110)
    bottom = [0] * len(t)
    for k, typ in enumerate(TYPES):
        vals = [r[2 + k] for r in t]
        if any(vals):
            ax.bar(names, vals, bottom=bottom, color=colours[typ], label=typ)
            bottom = [b + v for b, v in zip(bottom, vals)]
    ax.set_ylabel("picks")
    ax.set_title(f"Outcomes per object, order {ORDER_LABEL.get(order, order)} ({sum(r[1] for r in t)} picks)", pad=24)
    ax.set_ylim(0, max(bottom, default=0) + 1)
    ax.legend(ncol=5, loc="lower center", bbox_to_anchor=(0.5, 1.08), fontsize=8, frameon=False)
    ax.tick_params(axis="x", labelrotation=60, labelsize=8)
    fig.tight_layout()
    return save_figure(fig, path)


def write_report(out: str | Path) -> dict:
    """Write every table (Markdown + CSV) and PNG into the run directory; returns their paths."""
    out = Path(out)
    settings, rows = load_run(out)
    files = {}
    orders = [o for o in ("nearest_first", "random") if any(r["order"] == o for r in rows)]
    t2 = table2(rows)
    md = [f"# Benchmark report: {out}", "",
          f"Scenes `{settings['scenes']}`, pipeline `{settings['pipeline']['name']}` ({settings['pipeline']['description']}), "
          f"orders {', '.join(settings['orders'])}, seeds {settings['seeds']}, backend {settings['backend']}, "
          f"reset between picks: {settings['reset_between_picks']}, perception threshold {settings['threshold_m']} m ADD-S.", "",
          "## Table 2: success out of the picks", "", _md(t2), ""]
    files["table2.csv"] = _csv(t2)
    published = PUBLISHED_MODEL_BASED if settings["pipeline"]["grasps"] == "model_based" else PUBLISHED_MODEL_FREE_TOPDOWN
    if published:
        pub = [["real Fetch (supplement Table 2)", "order", "picks", "pick_and_place_success", "grasping_success"]]
        for name, by_order in published.items():
            for o in orders:
                if o in by_order:
                    pp, gs = by_order[o]
                    pub.append([name, o, 100, f"{pp} / 100", f"{gs} / 100"])
        md += ["Published real-robot numbers of the corresponding pipelines, for comparison (real perception, real robot, "
               "the published 20 scenes; not a simulation):", "", _md(pub), ""]
    for o in orders:
        t = table34(rows, o)
        ph = phases(rows, o)
        files[f"table34_{o}.csv"], files[f"phases_{o}.csv"] = _csv(t), _csv(ph)
        md += [f"## Tables 3-4, order {ORDER_LABEL.get(o, o)}", "", _md(t), "", "By phase:", "", _md(ph), "",
               f"![outcomes {o}](outcomes_{o}.png)", ""]
    rs, cal, bins, ex = reasons(rows), calibration(rows), calibration_bins(rows), execution_table(rows)
    files["reasons.csv"], files["calibration.csv"], files["calibration_bins.csv"] = _csv(rs), _csv(cal), _csv(bins)
    files["execution.csv"] = _csv(ex)
    md += ["## Sub-reasons", "", _md(rs), "", "## Grasp database vs execution", "",
           "Offline grasps executed on objects resting in a stable pose: the database's trial success of that grasp in "
           "that stable pose under its 5 mm / 3 deg pose noise (predicted_mean) and in its unperturbed trial "
           "(predicted_exact_mean, the like-for-like prediction for oracle perception) against the observed lift rate and "
           "its Wilson 95 % interval.", "", _md(cal), "", "By predicted success:", "", _md(bins), "",
           "![reliability](reliability.png)", "", "## Execution diagnostics", "",
           ("Executed picks, medians per outcome: the hand's tracking error at the grasp (against the planned grasp "
            "configuration), the fingers' normal force on the target at the close and after the lift, the target's slip "
            "in the hand during the lift."), "", _md(ex) if len(ex) > 1 else "No executed pick records diagnostics.", ""]
    files["report.md"] = "\n".join(md)
    paths = {name: str(atomic_write_text(out / name, text)) for name, text in files.items()}
    for o in orders:
        paths[f"outcomes_{o}.png"] = str(bar_chart(rows, o, out / f"outcomes_{o}.png"))
    paths["reliability.png"] = str(reliability_png(rows, out / "reliability.png"))
    return {"out": str(out), "picks": len(rows), "files": paths, "table2": t2[1:]}
