"""``sr-mjx bench poses DIR``: how good the run's perception was. Every estimate the benchmark made
(each pick perceives every object still on the table) from ``picks.jsonl``: ADD and ADD-S
accuracy-threshold curves up to 0.1 m with their areas (a miss counts as an infinite error and
stays in the denominator), per object and overall; the share within 2 cm ADD-S (the taxonomy's threshold: an error of exactly 2 cm is correct); a rotation-error
histogram in 10 deg bins. Writes ``poses.md``, ``poses.csv``, ``pose_curves.png``.
"""
from __future__ import annotations

from collections import defaultdict
from pathlib import Path

import numpy as np

from ..common.charts import pyplot, save_figure
from ..common.errors import SrMjxError
from ..common.files import atomic_write_text
from ..perception.curves import MAX_THRESHOLD, accuracy_curve, auc, rotation_histogram
from .report import _csv, _md, load_run


def estimates_by_object(rows: list[dict]) -> dict[str, list[dict]]:
    """object id -> every estimate of it in the run (missed ones included)."""
    out: dict[str, list[dict]] = defaultdict(list)
    for r in rows:
        for oid, m in r["estimates"].items():
            if m["missed"] or m.get("add_m") is not None:  # model-free runs see objects but estimate no pose
                out[oid].append(m)
    return dict(sorted(out.items()))


def estimate_errors(ms: list[dict], key: str) -> list[float]:
    """Each estimate's ``key`` error (m), a miss as infinity (it stays in the curves' denominator)."""
    return [np.inf if m["missed"] else float(m[key]) for m in ms]


def pose_table(by_object: dict[str, list[dict]]) -> list[list]:
    out = [["object", "estimates", "missed", "AUC ADD", "AUC ADD-S", "ADD-S <= 2 cm", "median rotation deg"]]
    everything = [m for ms in by_object.values() for m in ms]
    for name, ms in [*by_object.items(), ("ALL", everything)]:
        rot = [m["rotation_deg"] for m in ms if not m["missed"]]
        out.append([name, len(ms), sum(m["missed"] for m in ms), round(auc(estimate_errors(ms, "add_m")), 4), round(auc(estimate_errors(ms, "add_s_m")), 4),
                    round(float(np.mean(np.asarray(estimate_errors(ms, "add_s_m")) <= 0.02)), 4), round(float(np.median(rot)), 2) if rot else None])
    return out


def curves_png(by_object: dict[str, list[dict]], path: Path, title: str) -> Path:
    plt = pyplot()

    everything = [m for ms in by_object.values() for m in ms]
    fig, axes = plt.subplots(1, 3, figsize=(14, 4.2), dpi=110)
    for ax, key, label in ((axes[0], "add_m", "ADD"), (axes[1], "add_s_m", "ADD-S")):
        for ms in by_object.values():
            t, a = accuracy_curve(estimate_errors(ms, key))
            ax.plot(t * 100, a, color="0.75", lw=0.8)
        t, a = accuracy_curve(estimate_errors(everything, key))
        ax.plot(t * 100, a, color="C0", lw=2.0, label=f"all objects (AUC {auc(estimate_errors(everything, key)):.3f})")
        ax.set_xlabel(f"{label} threshold (cm)")
        ax.set_ylabel("accuracy")
        ax.set_xlim(0, MAX_THRESHOLD * 100)
        ax.set_ylim(0, 1.02)
        ax.set_title(f"{label} accuracy-threshold (grey: per object)")
        ax.legend(loc="lower right", fontsize=8)
    edges, counts = rotation_histogram([m["rotation_deg"] for m in everything if not m["missed"]])
    axes[2].bar(edges[:-1], counts, width=np.diff(edges), align="edge", color="C1", edgecolor="white")
    axes[2].set_xlabel("rotation error (deg)")
    axes[2].set_ylabel("estimates")
    axes[2].set_xlim(0, 180)
    axes[2].set_title("rotation error")
    fig.suptitle(title)
    fig.tight_layout()
    return save_figure(fig, path)


def write_pose_report(out: str | Path) -> dict:
    """Write ``poses.md``, ``poses.csv`` and ``pose_curves.png`` into the run directory."""
    out = Path(out)
    settings, rows = load_run(out)
    by_object = estimates_by_object(rows)
    if not any(not m["missed"] for ms in by_object.values() for m in ms):
        why = ("ADD / ADD-S curves need a model-based run (model-free pipelines see objects but estimate no pose)"
               if settings["pipeline"]["grasps"] != "model_based" else "every estimate of the run missed its object")
        raise SrMjxError(f"{str(out)!r} holds no pose estimate (pipeline {settings['pipeline']['name']!r}, {len(rows)} picks): {why}")
    table = pose_table(by_object)
    name = settings["pipeline"]["name"]
    md = [f"# Pose estimates: {out}", "", f"Pipeline `{name}`, perception {settings['pipeline']['perception']}; every estimate of "
          f"every object on the table at each pick; misses count as infinite error.", "", _md(table), "", "![pose curves](pose_curves.png)", ""]
    paths = {"poses.md": str(atomic_write_text(out / "poses.md", "\n".join(md))), "poses.csv": str(atomic_write_text(out / "poses.csv", _csv(table))),
             "pose_curves.png": str(curves_png(by_object, out / "pose_curves.png", f"{name}: {len(rows)} picks"))}
    return {"out": str(out), "estimates": table[-1][1], "table": table[1:], "files": paths}
