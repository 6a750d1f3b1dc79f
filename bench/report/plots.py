#!/usr/bin/python3
"""Plots of a backhoe-bench experiment report, drawn with matplotlib (Debian's python3-matplotlib).

Usage: /usr/bin/python3 plots.py DATA.json OUT_DIR
DATA.json is written by `backhoe-bench report`: per (experiment, planner) group the success counts
and the per-run values; the bucket angle series of one representative trial. Writes OUT_DIR/*.png
and OUT_DIR/plots.json listing the plots made and the ones skipped for lack of data.
"""
import json
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def label(group, several_experiments):
    if several_experiments:
        return group["planner"] + "\n" + group["experiment"]
    return group["planner"]


def save(fig, out_dir, name, title, made):
    fig.tight_layout()
    path = os.path.join(out_dir, name)
    fig.savefig(path, dpi=90)
    plt.close(fig)
    made.append({"file": name, "title": title})


def box_plot(groups, key, ylabel, title, name, out_dir, made, skipped, several, log=False):
    data = [(label(g, several), g[key]) for g in groups if g[key]]
    if not data:
        skipped.append(title + " (no values)")
        return
    fig, ax = plt.subplots(figsize=(max(6, 0.55 * len(data) + 2), 4.5))
    ax.boxplot([d[1] for d in data], sym="k+", whis=1.5)
    ax.set_xticks(range(1, len(data) + 1))
    ax.set_xticklabels([d[0] for d in data], rotation=60, ha="right", fontsize=7)
    if log:
        ax.set_yscale("log")
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.yaxis.grid(True, linestyle="-", color="lightgrey", alpha=0.5)
    save(fig, out_dir, name, title, made)


def main():
    if len(sys.argv) != 3:
        sys.exit("usage: plots.py DATA.json OUT_DIR")
    with open(sys.argv[1]) as f:
        data = json.load(f)
    out_dir = sys.argv[2]
    groups = data["groups"]
    several = len({g["experiment"] for g in groups}) > 1
    made, skipped = [], []

    # Success and execution success per planner (and experiment).
    labels = [label(g, several) for g in groups]
    x = range(len(groups))
    fig, ax = plt.subplots(figsize=(max(6, 0.55 * len(groups) + 2), 4.5))
    w = 0.28
    ax.bar([i - w for i in x], [100.0 * g["solved"] / g["runs"] for g in groups], w, label="solved")
    ax.bar([i for i in x], [100.0 * g["path_valid"] / g["runs"] for g in groups], w,
           label="path valid (exact scene)")
    executed = any(g["executed"] for g in groups)
    if executed:
        ax.bar([i + w for i in x], [100.0 * g["execution_success"] / g["runs"] for g in groups], w,
               label="executed ok (Bullet)")
    ax.set_xticks(list(x))
    ax.set_xticklabels(labels, rotation=60, ha="right", fontsize=7)
    ax.set_ylabel("% of trials")
    ax.set_ylim(0, 105)
    ax.legend(fontsize=8)
    ax.set_title("Success per planner")
    save(fig, out_dir, "success.png", "Success and execution success per planner", made)
    if not executed:
        skipped.append("execution success (no trial was executed in Bullet)")

    box_plot(groups, "times", "planning time, all phases [s]", "Planning time (solved trials)",
             "time.png", out_dir, made, skipped, several, log=True)
    box_plot(groups, "spill", "spill fraction", "Spill fraction (executed trials)", "spill.png",
             out_dir, made, skipped, several)
    box_plot(groups, "tilt_deg", "max tilt violation [deg]",
             "Maximum bucket tilt violation, executed", "tilt.png", out_dir, made, skipped, several)
    box_plot(groups, "planned_tilt_deg", "max band violation [deg]",
             "Maximum bucket-angle band violation of the planned path", "planned_tilt.png",
             out_dir, made, skipped, several)
    box_plot(groups, "cycle", "cycle time [s]", "Cycle time, executed", "cycle.png", out_dir,
             made, skipped, several)
    box_plot(groups, "planned_cycle", "cycle time [s]", "Cycle time of the planned trajectory",
             "planned_cycle.png", out_dir, made, skipped, several)

    bucket = data["bucket"]
    if bucket["series"]:
        fig, ax = plt.subplots(figsize=(9, 4.8))
        for s in bucket["series"]:
            style = "-" if s["kind"] == "planned" else "--"
            ax.plot(s["t"], s["psi_deg"], style, linewidth=1.2,
                    label=s["planner"] + ("" if s["kind"] == "planned" else " (executed)"))
        ax.set_xlabel("time [s]")
        ax.set_ylabel("bucket angle psi [deg]")
        ax.set_title("Bucket angle over time, " + bucket["title"])
        ax.grid(True, color="lightgrey", alpha=0.5)
        ax.legend(fontsize=7, ncol=2)
        save(fig, out_dir, "bucket_angle.png", "Bucket angle over time, " + bucket["title"], made)
    else:
        skipped.append("bucket angle over time (no solved trial with a trajectory)")

    with open(os.path.join(out_dir, "plots.json"), "w") as f:
        json.dump({"plots": made, "skipped": skipped}, f, indent=1)


if __name__ == "__main__":
    main()
