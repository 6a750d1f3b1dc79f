#pragma once
/// @file
/// `backhoe-bench report DIR`: report.md, a self-contained report.html and one failure page per
/// OMPL experiment (scene, collision setting, hydraulics) of an experiment's result folder.
///
/// Where the runs come from, in this order: the trial folders (trials/<id>/, what `experiment`
/// writes; the logs, results.db and summary are rebuilt from them first), else results.db (a
/// committed folder whose per-trial folders are not committed; nothing is rewritten but the
/// report), else summary.json alone (rates and medians, no per-run values).
///
/// What it shows per experiment and planner: success rates with 95 % Wilson score intervals;
/// medians of planning time, cycle time, path length and fill factor with 95 % percentile-bootstrap
/// intervals whose resamples are seeded from ReportOptions::seed (logged in the report); paired
/// comparisons on the seeds both ran between the DMP planners (labels dmp, dgmp) and every other
/// planner: McNemar's exact test on success, Wilcoxon's signed-rank test on planning and cycle
/// times (bench/report/statistics.h). The figures are drawn by matplotlib through
/// bench/report/plots.py run with /usr/bin/python3 (Debian's python3-matplotlib), faceted by
/// experiment with one row per planner. The failure pages (failures/<experiment>.md and .html)
/// list every failed trial with its failure mode and a link to its failure meshes
/// (trials/<id>/failure/viewer.html) when they exist, else the commands that regenerate them.
/// Markdown becomes HTML through cmark-gfm (GitHub's tables extension); the Google Benchmark JSON
/// of results/local/micro/ (or DIR/micro/) is folded in when it exists.
#include <cstdint>
#include <iosfwd>
#include <string>

namespace backhoe {

struct ReportOptions {
  uint64_t seed = 1;        ///< seeds the bootstrap resamples; written into the report
  size_t resamples = 2000;  ///< bootstrap resamples per interval
};

/// Writes DIR/report.md, DIR/report.html, DIR/plots/*.png and DIR/failures/*; returns the exit
/// status (0 ok). Throws std::invalid_argument when DIR holds no finished trials, no results.db
/// and no summary.json, std::runtime_error when the plotting script fails (its output is in the
/// message) or a file cannot be read.
int run_report(const std::string& dir, std::ostream& out, const ReportOptions& options = {});

}  // namespace backhoe
