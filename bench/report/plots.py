#!/usr/bin/python3
"""Figures of a backhoe-bench experiment report, drawn with matplotlib (Debian's python3-matplotlib).

Usage: /usr/bin/python3 plots.py DATA.json OUT_DIR
DATA.json is written by `backhoe-bench report` (bench/report/report.cpp): per OMPL experiment and
planner the success counts with their 95 % Wilson intervals and the per-run values of each metric
with its median and 95 % bootstrap interval (the statistics are computed there, not here); the
bucket angle series of one representative trial per experiment. Every figure is faceted by
experiment (one panel per scene / collision setting, at most three side by side) with one row per
planner, drawn at the report's page width (11 in at 100 dpi = 1100 px) so its labels stay legible.
Writes OUT_DIR/*.png and OUT_DIR/plots.json listing the figures made and the ones skipped.
"""
import json
import math
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib import ticker  # noqa: E402

WIDTH_IN = 11.0
DPI = 100
plt.rcParams.update({"font.size": 10, "axes.titlesize": 11, "axes.labelsize": 10,
                     "xtick.labelsize": 9.5, "ytick.labelsize": 10, "legend.fontsize": 10})


def save(fig, out_dir, name, title, caption, made):
    path = os.path.join(out_dir, name)
    fig.savefig(path, dpi=DPI)
    plt.close(fig)
    made.append({"file": name, "title": title, "caption": caption})


def facets(experiments, legend_rows=0):
    """A figure with one panel per experiment; rows of planners, top to bottom in run order."""
    n = len(experiments)
    ncols = min(3, n)
    nrows = math.ceil(n / ncols)
    planners = max(len(e["groups"]) for e in experiments)
    row_in = 0.32 * planners + 0.9
    legend_in = 0.45 * legend_rows
    fig, axes = plt.subplots(nrows, ncols, figsize=(WIDTH_IN, row_in * nrows + legend_in + 0.2),
                             squeeze=False)
    same = len({tuple(g["planner"] for g in e["groups"]) for e in experiments}) == 1
    for i, ax in enumerate(axes.flat):
        if i >= n:
            ax.set_visible(False)
            continue
        e = experiments[i]
        ys = list(range(len(e["groups"])))
        ax.set_yticks(ys)
        ax.set_ylim(len(ys) - 0.5, -0.5)
        if same and i % ncols:
            ax.set_yticklabels([])
        else:
            ax.set_yticklabels([g["planner"] for g in e["groups"]])
        ax.set_title(e["key"])
        ax.xaxis.grid(True, color="lightgrey", linewidth=0.6)
        ax.set_axisbelow(True)
    bottom = (legend_in + 0.1) / (row_in * nrows + legend_in + 0.2)
    fig.tight_layout(rect=(0, bottom, 1, 1))
    return fig, axes.flat


def success_figure(data, out_dir, made):
    exps = data["experiments"]
    kinds = [("solved", "solved", "o", "tab:blue"), ("path_valid", "path valid (exact scene)", "s",
                                                      "tab:green")]
    if data["executed"]:
        kinds.append(("execution_ok", "executed ok (Bullet)", "D", "tab:red"))
    fig, axes = facets(exps, legend_rows=1)
    offsets = [0.25 * (j - (len(kinds) - 1) / 2) for j in range(len(kinds))]
    for e, ax in zip(exps, axes):
        for j, (key, label, marker, colour) in enumerate(kinds):
            for y, g in enumerate(e["groups"]):
                r = g[key]
                if not r["n"]:
                    continue
                p = 100.0 * r["k"] / r["n"]
                lo, hi = 100.0 * r["ci"][0], 100.0 * r["ci"][1]
                ax.errorbar([p], [y + offsets[j]], xerr=[[p - lo], [hi - p]], fmt=marker,
                            color=colour, markersize=5, capsize=2, linewidth=1.2,
                            label=label if y == 0 else None)
        ax.set_xlim(-3, 103)
        ax.set_xlabel("% of runs (95 % Wilson interval)")
    handles, labels = next(iter(axes_list(fig))).get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=len(kinds), frameon=False)
    save(fig, out_dir, "success.png", "Success rates per planner",
         "Markers: the rate of all runs; bars: its 95 % Wilson score interval.", made)


def axes_list(fig):
    return [ax for ax in fig.axes if ax.get_visible()]


def metric_figure(data, key, xlabel, title, name, out_dir, made, skipped, log=False):
    exps = [e for e in data["experiments"]
            if any(key in g["metrics"] for g in e["groups"])]
    if not exps:
        skipped.append(title + " (no values)")
        return
    fig, axes = facets(exps, legend_rows=1)
    any_values = False
    for e, ax in zip(exps, axes):
        for y, g in enumerate(e["groups"]):
            m = g["metrics"].get(key)
            if not m:
                continue
            vals = m["values"]
            if vals:
                any_values = True
                # A deterministic spread (golden-ratio sequence) so equal values stay visible.
                jitter = [y + 0.36 * (((i * 0.618034) % 1.0) - 0.5) for i in range(len(vals))]
                ax.plot(vals, jitter, ".", color="grey", alpha=0.45, markersize=4,
                        label="runs" if y == 0 else None)
            med = m["median"]
            if m["ci"]:
                lo, hi = m["ci"]
                ax.plot([lo, hi], [y, y], "-", color="black", linewidth=2.2,
                        label="95 % bootstrap interval" if y == 0 else None)
            ax.plot([med], [y], "D", color="tab:orange", markeredgecolor="black", markersize=6,
                    label="median" if y == 0 else None)
        if log:
            ax.set_xscale("log")
            # Labelled ticks at 1, 2, 5 of each decade (1, 3 over a wide range): a log axis spanning
            # one decade would otherwise show a single label.
            lo, hi = ax.get_xlim()
            subs = (1.0, 2.0, 5.0) if math.log10(hi / lo) < 2.5 else (1.0, 3.0)
            ax.xaxis.set_major_locator(ticker.LogLocator(base=10, subs=subs))
            ax.xaxis.set_major_formatter(ticker.FormatStrFormatter("%g"))
            ax.xaxis.set_minor_formatter(ticker.NullFormatter())
        ax.set_xlabel(xlabel)
    figure_legend(fig)
    caption = ("Dots: the runs; diamond: the median; bar: its 95 % percentile-bootstrap interval."
               if any_values else "The median only (this folder holds no per-run values).")
    save(fig, out_dir, name, title, caption, made)


def figure_legend(fig):
    """One legend below the panels, each label once (the panels share their artists' labels)."""
    handles = {}
    for ax in axes_list(fig):
        for h, lab in zip(*ax.get_legend_handles_labels()):
            handles.setdefault(lab, h)
    fig.legend(list(handles.values()), list(handles.keys()), loc="lower center",
               ncol=len(handles), frameon=False)


def bucket_figure(bucket, out_dir, made, skipped):
    if not bucket["series"]:
        skipped.append(bucket["title"] + " (no solved run with a trajectory file)")
        return
    planners = []
    for s in bucket["series"]:
        if s["planner"] not in planners:
            planners.append(s["planner"])
    ncols = min(4, len(planners))
    nrows = math.ceil(len(planners) / ncols)
    fig, axes = plt.subplots(nrows, ncols, figsize=(WIDTH_IN, 2.1 * nrows + 0.8), squeeze=False,
                             sharex=True, sharey=True)
    for i, ax in enumerate(axes.flat):
        if i >= len(planners):
            ax.set_visible(False)
            continue
        p = planners[i]
        for s in bucket["series"]:
            if s["planner"] != p:
                continue
            planned = s["kind"] == "planned"
            ax.plot(s["t"], s["psi_deg"], "-" if planned else "--", linewidth=1.3,
                    color="tab:blue" if planned else "tab:red",
                    label="planned" if planned else "executed")
        ax.set_title(p)
        ax.grid(True, color="lightgrey", linewidth=0.6)
        if i % ncols == 0:
            ax.set_ylabel("psi [deg]")
        if i // ncols == nrows - 1 or i + ncols >= len(planners):
            ax.set_xlabel("time [s]")
            ax.xaxis.set_tick_params(labelbottom=True)
    figure_legend(fig)
    fig.tight_layout(rect=(0, 0.5 / (2.1 * nrows + 0.8), 1, 1))
    save(fig, out_dir, bucket["file"], bucket["title"],
         "One panel per planner: the bucket angle of the planned trajectory (solid) and of the "
         "executed one in Bullet (dashed), on the seed solved by the most planners.", made)


def main():
    if len(sys.argv) != 3:
        sys.exit("usage: plots.py DATA.json OUT_DIR")
    with open(sys.argv[1]) as f:
        data = json.load(f)
    out_dir = sys.argv[2]
    made, skipped = [], []
    if not data["experiments"]:
        skipped.append("every figure (no runs)")
    else:
        success_figure(data, out_dir, made)
        metric_figure(data, "time", "planning time, all phases [s] (log scale)",
                      "Planning time (solved runs)", "time.png", out_dir, made, skipped, log=True)
        if data["executed"]:
            metric_figure(data, "cycle", "cycle time [s]", "Cycle time, executed in Bullet",
                          "cycle.png", out_dir, made, skipped)
        else:
            skipped.append("executed cycle time (no run was executed in Bullet)")
        metric_figure(data, "planned_cycle", "cycle time [s]",
                      "Cycle time of the planned trajectory", "planned_cycle.png", out_dir, made,
                      skipped)
        metric_figure(data, "length", "path length in joint space [rad]",
                      "Path length (solved runs)", "length.png", out_dir, made, skipped)
        if data["dug"]:
            metric_figure(data, "fill", "fill factor (scooped / bucket volume)",
                          "Fill factor (executed runs of digging experiments)", "fill.png",
                          out_dir, made, skipped)
        if data["executed"]:
            metric_figure(data, "spill", "spill fraction",
                          "Spill fraction, executed in Bullet", "spill.png", out_dir, made,
                          skipped)
            metric_figure(data, "tilt", "max tilt violation [deg]",
                          "Maximum bucket tilt violation, executed", "tilt.png", out_dir, made,
                          skipped)
        metric_figure(data, "planned_tilt", "max band violation [deg]",
                      "Maximum bucket-angle band violation of the planned path",
                      "planned_tilt.png", out_dir, made, skipped)
    if not data["trajectories"]:
        skipped.append("bucket angle over time (the per-trial trajectory files are not in this "
                       "folder)")
    for bucket in data["bucket"]:
        bucket_figure(bucket, out_dir, made, skipped)

    with open(os.path.join(out_dir, "plots.json"), "w") as f:
        json.dump({"plots": made, "skipped": skipped}, f, indent=1)


if __name__ == "__main__":
    main()
