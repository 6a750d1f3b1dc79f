#include "bench/report/report.h"

#include <cmark-gfm-core-extensions.h>
#include <cmark-gfm.h>
#include <fmt/format.h>
#include <sqlite3.h>
#include <sys/wait.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <ostream>
#include <set>
#include <stdexcept>

#include "bench/report/statistics.h"
#include "bench/results/results_writer.h"
#include "core/control/trajectory.h"
#include "core/io/atomic_write.h"
#include "core/io/text.h"
#include "core/robot/backhoe.h"

namespace fs = std::filesystem;

namespace backhoe {
namespace {

using json = nlohmann::json;

// ---------------------------------------------------------------------------------------------
// The runs, from whichever source the folder has.

// One run (trial) as the report reads it: from a trial folder or a results.db row.
struct ReportRun {
  std::string experiment, scene, planner, trial_id;
  uint64_t seed = 0;
  bool solved = false, path_valid = false, executed = false, execution_ok = false;
  std::string failure, status;           // failure mode and planner status texts
  std::map<std::string, double> values;  // run properties by name without their OMPL TYPE
  std::optional<TrialRecord> record;     // the trial folder, when the folder has one
  double value(const std::string& key) const {
    const auto it = values.find(key);
    return it == values.end() ? 0.0 : it->second;
  }
};

std::string enum_text(const std::vector<std::string>& names, double v) {
  const long i = std::lround(v);
  return i >= 0 && static_cast<size_t>(i) < names.size() ? names[static_cast<size_t>(i)]
                                                         : fmt::format("{}", i);
}

std::vector<ReportRun> runs_from_trials(const std::vector<TrialRecord>& records) {
  std::vector<ReportRun> runs;
  for (const TrialRecord& r : records) {
    ReportRun run;
    run.experiment = r.trial.value("experiment_key", std::string());
    run.scene = r.trial.value("scene", run.experiment.substr(0, run.experiment.find('/')));
    run.planner = r.trial.value("planner_label", std::string());
    run.trial_id = r.trial.value("id", fs::path(r.dir).filename().string());
    run.seed = r.trial.value("seed", uint64_t{0});
    for (const auto& [k, v] : run_properties(r)) {
      if (v.value) run.values[k.substr(0, k.rfind(' '))] = *v.value;
    }
    run.solved = run.value("solved") > 0;
    run.path_valid = run.solved && run.value("path valid") > 0;
    run.executed = r.result && r.result->execution.has_value();
    run.execution_ok = run.executed && run.value("execution success") > 0;
    run.failure = enum_text(failure_mode_enum_values(), run.value("failure mode"));
    run.status = enum_text(status_enum_values(), run.value("status"));
    run.record = r;
    runs.push_back(std::move(run));
  }
  return runs;
}

// A results.db of OMPL's benchmark schema (bench/results/results_db.h), read-only.
class Database {
 public:
  explicit Database(const fs::path& file) : file_(file.string()) {
    if (sqlite3_open_v2(file_.c_str(), &db_, SQLITE_OPEN_READONLY, nullptr) != SQLITE_OK) {
      const std::string msg = db_ ? sqlite3_errmsg(db_) : "out of memory";
      sqlite3_close(db_);
      throw std::runtime_error("report: cannot open " + file_ + ": " + msg);
    }
  }
  ~Database() { sqlite3_close(db_); }
  Database(const Database&) = delete;
  Database& operator=(const Database&) = delete;

  // Every row of `sql`, as column name -> text (NULL as absent).
  std::vector<std::map<std::string, std::string>> rows(const std::string& sql) const {
    sqlite3_stmt* s = nullptr;
    if (sqlite3_prepare_v2(db_, sql.c_str(), -1, &s, nullptr) != SQLITE_OK) {
      throw std::runtime_error("report: " + file_ + ": " + sqlite3_errmsg(db_) + " in " + sql);
    }
    std::vector<std::map<std::string, std::string>> out;
    while (sqlite3_step(s) == SQLITE_ROW) {
      std::map<std::string, std::string> row;
      for (int c = 0; c < sqlite3_column_count(s); ++c) {
        if (sqlite3_column_type(s, c) == SQLITE_NULL) continue;
        row[sqlite3_column_name(s, c)] = reinterpret_cast<const char*>(sqlite3_column_text(s, c));
      }
      out.push_back(std::move(row));
    }
    sqlite3_finalize(s);
    return out;
  }
  bool has_column(const std::string& table, const std::string& column) const {
    for (const auto& row : rows("PRAGMA table_info(" + table + ")")) {
      if (row.count("name") && row.at("name") == column) return true;
    }
    return false;
  }

 private:
  std::string file_;
  sqlite3* db_ = nullptr;
};

double number_of(const std::string& text, const std::string& where) {
  try {
    size_t used = 0;
    const double v = std::stod(text, &used);
    if (used == text.size()) return v;
  } catch (const std::exception&) {
  }
  throw std::runtime_error("report: " + where + ": expected a number, got '" + text + "'");
}

// The runs of results.db: one per runs row, named by the experiment and the planner config. A
// run counts as executed when it has a cycle time > 0 (older databases leave the execution
// columns NULL for runs never executed, newer ones 0).
std::vector<ReportRun> runs_from_database(const fs::path& file) {
  const Database db(file);
  std::map<std::string, std::map<long, std::string>> enums;
  for (const auto& row : db.rows("SELECT name, value, description FROM enums")) {
    enums[row.at("name")][std::stol(row.at("value"))] = row.at("description");
  }
  const bool has_scene = db.has_column("experiments", "scene");
  // The trial folder of a run: table runTrials since the Planner Arena fix, a runs column before.
  const bool run_trials = !db.rows(
                                 "SELECT name FROM sqlite_master WHERE type = 'table' AND "
                                 "name = 'runTrials'")
                               .empty();
  const std::string sql =
      std::string("SELECT e.name AS \"#experiment\", ") +
      (has_scene ? "e.scene AS \"#scene\", " : "") + (run_trials ? "t.trial AS \"#trial\", " : "") +
      "p.name AS \"#planner\", r.* FROM runs r JOIN experiments e ON r.experimentid = e.id "
      "JOIN plannerConfigs p ON r.plannerid = p.id " +
      (run_trials ? "LEFT JOIN runTrials t ON t.runid = r.id " : "") + "ORDER BY r.id";
  std::vector<ReportRun> runs;
  for (const auto& row : db.rows(sql)) {
    ReportRun run;
    run.experiment = row.at("#experiment");
    run.scene =
        row.count("#scene") ? row.at("#scene") : run.experiment.substr(0, run.experiment.find('/'));
    run.planner = row.at("#planner");
    run.trial_id = row.count("#trial")  ? row.at("#trial")
                   : row.count("trial") ? row.at("trial")
                                        : "run " + row.at("id");
    const std::string where = file.string() + " runs id " + row.at("id");
    for (const auto& [column, text] : row) {
      if (column[0] == '#' || column == "trial" || column == "id" || column == "experimentid" ||
          column == "plannerid") {
        continue;
      }
      std::string key = column;
      std::replace(key.begin(), key.end(), '_', ' ');
      run.values[key] = number_of(text, where + " column " + column);
    }
    // "trial seed" in databases since the Planner Arena fix, "seed" before it.
    run.seed = static_cast<uint64_t>(run.values.count("trial seed") ? run.value("trial seed")
                                                                    : run.value("seed"));
    run.solved = run.value("solved") > 0;
    run.path_valid = run.solved && run.value("path valid") > 0;
    run.executed = run.value("cycle time") > 0;
    run.execution_ok = run.executed && run.value("execution success") > 0;
    const auto text = [&](const char* e, const char* key) {
      const long v = std::lround(run.value(key));
      const auto& names = enums[e];
      return names.count(v) ? names.at(v) : fmt::format("{}", v);
    };
    run.failure = text("failure_mode", "failure mode");
    run.status = text("status", "status");
    runs.push_back(std::move(run));
  }
  return runs;
}

// ---------------------------------------------------------------------------------------------
// Per (experiment, planner) statistics.

struct Rate {
  size_t k = 0, n = 0;
  Interval ci;
};
Rate rate(size_t k, size_t n) { return {k, n, n ? wilson_interval(k, n) : Interval{}}; }

struct Median {
  std::vector<double> values;  // empty when only the median is known (summary.json)
  std::optional<double> median;
  std::optional<Interval> ci;
};

uint64_t mix_seed(uint64_t seed, const std::string& key) {
  uint64_t h = 1469598103934665603ull;  // FNV-1a of the key, then splitmix64 with the seed
  for (const unsigned char c : key) h = (h ^ c) * 1099511628211ull;
  uint64_t z = seed ^ h;
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
  return z ^ (z >> 31);
}

Median median_of(std::vector<double> values, const ReportOptions& o, const std::string& key) {
  Median m;
  if (values.empty()) return m;
  m.median = median(values);
  m.ci = bootstrap_median_interval(values, mix_seed(o.seed, key), o.resamples);
  m.values = std::move(values);
  return m;
}

// The metrics with medians: key, run property, heading, unit, which runs they are taken of.
enum class Of { kSolved, kExecuted, kDug };
struct MetricSpec {
  const char* key;
  const char* property;
  const char* heading;
  Of of;
  double scale;
};
const std::vector<MetricSpec>& metric_specs() {
  static const std::vector<MetricSpec> specs = {
      {"time", "time", "planning time [s]", Of::kSolved, 1.0},
      {"cycle", "cycle time", "cycle time, executed [s]", Of::kExecuted, 1.0},
      {"planned_cycle", "planned cycle time", "cycle time, planned [s]", Of::kSolved, 1.0},
      {"length", "solution length", "path length [rad]", Of::kSolved, 1.0},
      {"fill", "fill factor", "fill factor", Of::kDug, 1.0},
      {"spill", "spill fraction", "spill fraction, executed", Of::kExecuted, 1.0},
      {"tilt", "max tilt violation", "max tilt violation, executed [deg]", Of::kExecuted,
       180.0 / M_PI},
      {"planned_tilt", "planned max tilt violation", "max band violation, planned [deg]",
       Of::kSolved, 180.0 / M_PI},
  };
  return specs;
}

struct Group {
  std::string experiment, planner;
  size_t runs = 0;
  Rate solved, path_valid, execution_ok;
  std::map<std::string, Median> metrics;
};

struct Experiment {
  std::string key, scene;
  bool executed = false;  // some run of it was executed in Bullet
  bool dug = false;       // some executed run of it scooped soil (fill factor > 0)
  std::vector<Group> groups;
  std::vector<const ReportRun*> runs;
};

// A run's success: executed ok where the experiment executes, else solved with a valid path.
bool success(const Experiment& e, const ReportRun& r) {
  return e.executed ? r.execution_ok : r.path_valid;
}

std::vector<Experiment> experiments_of(const std::vector<ReportRun>& runs, const ReportOptions& o) {
  std::vector<Experiment> out;
  std::map<std::string, size_t> index;
  for (const ReportRun& r : runs) {
    if (!index.count(r.experiment)) {
      index[r.experiment] = out.size();
      out.push_back({r.experiment, r.scene, false, false, {}, {}});
    }
    Experiment& e = out[index[r.experiment]];
    e.runs.push_back(&r);
    e.executed = e.executed || r.executed;
    e.dug = e.dug || (r.executed && r.value("fill factor") > 0);
  }
  for (Experiment& e : out) {
    std::vector<std::string> planners;
    for (const ReportRun* r : e.runs) {
      if (std::find(planners.begin(), planners.end(), r->planner) == planners.end()) {
        planners.push_back(r->planner);
      }
    }
    for (const std::string& p : planners) {
      Group g{e.key, p, 0, {}, {}, {}, {}};
      size_t solved = 0, valid = 0, ok = 0;
      std::map<std::string, std::vector<double>> values;
      for (const ReportRun* r : e.runs) {
        if (r->planner != p) continue;
        ++g.runs;
        solved += r->solved;
        valid += r->path_valid;
        ok += r->execution_ok;
        for (const MetricSpec& m : metric_specs()) {
          const bool take = m.of == Of::kSolved     ? r->solved
                            : m.of == Of::kExecuted ? r->executed
                                                    : (e.dug && r->executed);
          if (take && r->values.count(m.property)) {
            values[m.key].push_back(r->value(m.property) * m.scale);
          }
        }
      }
      g.solved = rate(solved, g.runs);
      g.path_valid = rate(valid, g.runs);
      g.execution_ok = rate(ok, g.runs);
      for (const MetricSpec& m : metric_specs()) {
        g.metrics[m.key] = median_of(values[m.key], o, e.key + "|" + p + "|" + m.key);
      }
      e.groups.push_back(std::move(g));
    }
  }
  return out;
}

// Only the summary's groups: rates from the counts, medians without their values.
std::vector<Experiment> experiments_from_summary(const std::vector<GroupSummary>& groups) {
  std::vector<Experiment> out;
  std::map<std::string, size_t> index;
  for (const GroupSummary& s : groups) {
    if (!index.count(s.experiment)) {
      index[s.experiment] = out.size();
      out.push_back(
          {s.experiment, s.experiment.substr(0, s.experiment.find('/')), false, false, {}, {}});
    }
    Experiment& e = out[index[s.experiment]];
    e.executed = e.executed || s.executed_runs > 0;
    e.dug = e.dug || s.dig_runs > 0;
    Group g{s.experiment, s.planner, s.runs, {}, {}, {}, {}};
    const auto count = [&](double r) {
      return static_cast<size_t>(std::lround(r * static_cast<double>(s.runs)));
    };
    g.solved = rate(count(s.solved_rate), s.runs);
    g.path_valid = rate(count(s.path_valid_rate), s.runs);
    g.execution_ok = rate(count(s.execution_success_rate.value_or(0.0)), s.runs);
    g.metrics["time"].median = s.median_time_s;
    g.metrics["cycle"].median = s.median_cycle_time_s;
    e.groups.push_back(std::move(g));
  }
  return out;
}

// ---------------------------------------------------------------------------------------------
// Paired comparisons.

bool is_dmp(const std::string& planner) { return planner == "dmp" || planner == "dgmp"; }

struct Paired {
  std::string a, b;
  size_t pairs = 0, success_a = 0, success_b = 0, only_a = 0, only_b = 0;
  double mcnemar_p = 1.0;
  size_t time_pairs = 0, cycle_pairs = 0;
  std::optional<double> time_diff, cycle_diff;  // median of the paired differences a - b
  std::optional<WilcoxonResult> time, cycle;
};

std::vector<Paired> paired_comparisons(const Experiment& e) {
  std::map<std::string, std::map<uint64_t, const ReportRun*>> by_planner;
  for (const ReportRun* r : e.runs) by_planner[r->planner][r->seed] = r;
  std::vector<std::string> dmps, planners;
  for (const Group& g : e.groups) {
    planners.push_back(g.planner);
    if (is_dmp(g.planner)) dmps.push_back(g.planner);
  }
  std::vector<Paired> out;
  const auto order = [&](const std::string& p) {
    return std::find(planners.begin(), planners.end(), p) - planners.begin();
  };
  for (const std::string& a : dmps) {
    for (const std::string& b : planners) {
      // Two DMP planners are compared once, the one run first as "DMP".
      if (b == a || (is_dmp(b) && order(b) < order(a))) continue;
      Paired p;
      p.a = a;
      p.b = b;
      std::vector<double> ta, tb, ca, cb;
      for (const auto& [seed, ra] : by_planner[a]) {
        const auto it = by_planner[b].find(seed);
        if (it == by_planner[b].end()) continue;
        const ReportRun* rb = it->second;
        ++p.pairs;
        const bool sa = success(e, *ra), sb = success(e, *rb);
        p.success_a += sa;
        p.success_b += sb;
        p.only_a += sa && !sb;
        p.only_b += sb && !sa;
        if (ra->solved && rb->solved) {
          ta.push_back(ra->value("time"));
          tb.push_back(rb->value("time"));
        }
        if (ra->executed && rb->executed) {
          ca.push_back(ra->value("cycle time"));
          cb.push_back(rb->value("cycle time"));
        }
      }
      if (p.pairs == 0) continue;
      p.mcnemar_p = mcnemar_exact_p(p.only_a, p.only_b);
      const auto diff = [](const std::vector<double>& x, const std::vector<double>& y) {
        std::vector<double> d;
        for (size_t i = 0; i < x.size(); ++i) d.push_back(x[i] - y[i]);
        return median(d);
      };
      p.time_pairs = ta.size();
      if (!ta.empty()) {
        p.time = wilcoxon_signed_rank(ta, tb);
        p.time_diff = diff(ta, tb);
      }
      p.cycle_pairs = ca.size();
      if (!ca.empty()) {
        p.cycle = wilcoxon_signed_rank(ca, cb);
        p.cycle_diff = diff(ca, cb);
      }
      out.push_back(std::move(p));
    }
  }
  return out;
}

// ---------------------------------------------------------------------------------------------
// Text.

// Free text in Markdown: the characters GFM would read as markup (table pipes included). An
// underscore inside a word (truck_loading__exact) cannot open emphasis in GFM, so names stay
// readable in report.md; no text written here starts a line with '#'.
std::string md_text(const std::string& s) {
  std::string out;
  for (const char c : s) {
    if (std::string("\\`*[]<>|").find(c) != std::string::npos) out += '\\';
    out += c;
  }
  return out;
}

// A number to about three significant digits, plain for large values.
std::string num(double v) {
  if (std::abs(v) >= 100.0) return fmt::format("{:.0f}", v);
  if (v == 0.0) return "0";
  return fmt::format("{:.3g}", v);
}

// A value and its interval break, if the column is narrow, only before the bracket: the spaces
// inside either are no-break spaces (U+00A0), which report.md shows as spaces.
constexpr const char* kNbsp = "\u00a0";

std::string rate_text(const Rate& r) {
  if (r.n == 0) return "-";
  return fmt::format("{:.0f}{}% [{:.0f},{}{:.0f}]", 100.0 * static_cast<double>(r.k) / r.n, kNbsp,
                     100.0 * r.ci.lo, kNbsp, 100.0 * r.ci.hi);
}

std::string median_text(const Median& m) {
  if (!m.median) return "-";
  if (!m.ci) return num(*m.median);
  return fmt::format("{} [{},{}{}]", num(*m.median), num(m.ci->lo), kNbsp, num(m.ci->hi));
}

std::string p_text(double p) { return p < 1e-4 ? fmt::format("{:.1e}", p) : num(p); }

std::string slug(const std::string& key) {
  std::string s = key;
  for (char& c : s) {
    if (!std::isalnum(static_cast<unsigned char>(c)) && c != '-' && c != '.') c = '_';
  }
  return s;
}

std::string run_command(const std::string& cmd, int* status) {
  std::string output;
  FILE* pipe = popen((cmd + " 2>&1").c_str(), "r");
  if (!pipe) throw std::runtime_error("cannot run " + cmd);
  char buf[4096];
  size_t n = 0;
  while ((n = fread(buf, 1, sizeof(buf), pipe)) > 0) output.append(buf, n);
  const int rc = pclose(pipe);
  *status = WIFEXITED(rc) ? WEXITSTATUS(rc) : 128;
  return output;
}

std::string shell_quote(const std::string& s) {
  std::string out = "'";
  for (const char c : s) out += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return out + "'";
}

// Google Benchmark JSON files as one markdown table each.
std::string micro_tables(const fs::path& micro_dir) {
  if (!fs::is_directory(micro_dir)) return "";
  std::vector<fs::path> files;
  for (const auto& e : fs::directory_iterator(micro_dir)) {
    if (e.path().extension() == ".json") files.push_back(e.path());
  }
  std::sort(files.begin(), files.end());
  std::string md;
  for (const fs::path& f : files) {
    const json j = json::parse(read_text(f), nullptr, false);
    if (j.is_discarded() || !j.contains("benchmarks")) continue;
    md += fmt::format("\n### {}\n\n", md_text(f.stem().string()));
    if (j.contains("context")) {
      const json& c = j["context"];
      md += fmt::format("run {} on {}, {} CPUs at {} MHz\n\n",
                        md_text(c.value("date", std::string("?"))),
                        md_text(c.value("host_name", std::string("?"))), c.value("num_cpus", 0),
                        c.value("mhz_per_cpu", 0));
    }
    md += "| benchmark | real time | cpu time | unit | iterations |\n|---|---|---|---|---|\n";
    for (const json& b : j["benchmarks"]) {
      const std::string agg = b.value("aggregate_name", std::string());
      if (!agg.empty() && agg != "median") continue;  // with repetitions: the median row only
      md += fmt::format("| {} | {:.3f} | {:.3f} | {} | {} |\n",
                        md_text(b.value("name", std::string())), b.value("real_time", 0.0),
                        b.value("cpu_time", 0.0), b.value("time_unit", std::string()),
                        b.value("iterations", 0));
    }
  }
  return md;
}

// What the soil table shows (summary.h's GroupSummary).
constexpr const char* kSoilCaption =
    "Per executed run, averaged over the group: the fill factor of the runs that dug the soil "
    "of the dig site (scooped / bucket volume; runs that start filled have none), the bulk soil "
    "delivered into the truck per cycle, the productivity (delivered volume per hour of cycle "
    "time), the spill fraction and the spilled volume per cycle.";

// Markdown to HTML through cmark-gfm with its table extension. Images whose file exists under
// `base` are embedded as data URIs (the page stands alone); relative links to .md pages point
// to their .html twins.
std::string markdown_to_html(const std::string& md, const fs::path& base,
                             const std::string& title) {
  cmark_gfm_core_extensions_ensure_registered();
  std::unique_ptr<cmark_parser, void (*)(cmark_parser*)> parser(cmark_parser_new(CMARK_OPT_DEFAULT),
                                                                cmark_parser_free);
  cmark_syntax_extension* table = cmark_find_syntax_extension("table");
  if (!table) throw std::runtime_error("report: cmark-gfm has no table extension");
  cmark_parser_attach_syntax_extension(parser.get(), table);
  cmark_parser_feed(parser.get(), md.data(), md.size());
  std::unique_ptr<cmark_node, void (*)(cmark_node*)> doc(cmark_parser_finish(parser.get()),
                                                         cmark_node_free);
  std::vector<std::pair<cmark_node*, std::string>> urls;
  cmark_iter* it = cmark_iter_new(doc.get());
  for (cmark_event_type ev; (ev = cmark_iter_next(it)) != CMARK_EVENT_DONE;) {
    cmark_node* node = cmark_iter_get_node(it);
    if (ev != CMARK_EVENT_ENTER) continue;
    const auto type = cmark_node_get_type(node);
    if (type != CMARK_NODE_IMAGE && type != CMARK_NODE_LINK) continue;
    const std::string url = cmark_node_get_url(node) ? cmark_node_get_url(node) : "";
    if (url.find("://") != std::string::npos || url.empty()) continue;
    if (type == CMARK_NODE_IMAGE && fs::is_regular_file(base / url)) {
      urls.emplace_back(node, "data:image/png;base64," + base64_encode(read_text(base / url)));
    } else if (type == CMARK_NODE_LINK && url.size() > 3 && url.substr(url.size() - 3) == ".md") {
      urls.emplace_back(node, url.substr(0, url.size() - 3) + ".html");
    }
  }
  cmark_iter_free(it);
  for (const auto& [node, url] : urls) cmark_node_set_url(node, url.c_str());
  char* body = cmark_render_html(doc.get(), CMARK_OPT_DEFAULT,
                                 cmark_parser_get_syntax_extensions(parser.get()));
  const std::string html(body);
  free(body);
  return "<!DOCTYPE html>\n<html><head><meta charset=\"utf-8\"><title>" + html_escape(title) +
         "</title>\n<style>body{font-family:sans-serif;max-width:1100px;margin:auto;"
         "padding:0 12px;font-size:15px;line-height:1.4}table{border-collapse:collapse;"
         "margin:8px 0;display:block;overflow-x:auto}td,th{border:1px solid #bbb;padding:3px 7px;"
         "font-size:14px}"
         "th{background:#f2f2f2}code{font-size:13px;background:#f6f6f6}td "
         "code{word-break:break-all}img{max-width:100%}"
         "</style></head><body>\n" +
         html + "</body></html>\n";
}

// ---------------------------------------------------------------------------------------------
// Plots.

// Up to `max_points` samples of the bucket angle psi [deg] over time from a trajectory CSV
// (planned trajectory.csv or executed.csv), through the robot model's forward kinematics.
json bucket_series(const Backhoe& robot, const fs::path& csv, size_t max_points) {
  const Trajectory traj = Trajectory::read_csv(csv.string());
  json t = json::array(), psi = json::array();
  const size_t n = static_cast<size_t>(traj.size());
  const size_t step = std::max<size_t>(1, n / max_points);
  for (size_t i = 0; i < n; i += step) {
    const Eigen::Vector4d q = traj.ys().row(static_cast<Eigen::Index>(i)).transpose();
    t.push_back(traj.ts()(static_cast<Eigen::Index>(i)));
    psi.push_back(robot.task_pose(q).psi * 180.0 / M_PI);
  }
  return {{"t", t}, {"psi_deg", psi}};
}

// Per experiment, the representative trial (the lowest seed solved by the most planners) and
// every planner's planned (and executed) bucket angle on it; only trial folders have these.
json bucket_plot(const Experiment& e) {
  std::map<uint64_t, int> solved_by_seed;
  for (const ReportRun* r : e.runs) solved_by_seed[r->seed] += r->solved ? 1 : 0;
  uint64_t rep_seed = solved_by_seed.begin()->first;
  int best = -1;
  for (const auto& [seed, n] : solved_by_seed) {
    if (n > best) {
      best = n;
      rep_seed = seed;
    }
  }
  json bucket = {{"experiment", e.key},
                 {"file", "bucket_angle_" + slug(e.key) + ".png"},
                 {"title", fmt::format("Bucket angle over time, {}, seed {}", e.key, rep_seed)},
                 {"series", json::array()}};
  std::optional<Backhoe> robot;
  for (const ReportRun* r : e.runs) {
    if (r->seed != rep_seed || !r->record || !r->record->result) continue;
    if (!robot) robot = Backhoe::from_urdf_file(r->record->result->robot_file);
    for (const auto& [file, kind] :
         {std::pair<const char*, const char*>{"trajectory.csv", "planned"},
          {"executed.csv", "executed"}}) {
      const fs::path csv = fs::path(r->record->dir) / file;
      if (!fs::is_regular_file(csv)) continue;
      json s = bucket_series(*robot, csv, 400);
      s["planner"] = r->planner;
      s["kind"] = kind;
      bucket["series"].push_back(s);
    }
  }
  return bucket;
}

json interval_json(const Interval& i) { return json::array({i.lo, i.hi}); }

json plot_data(const std::vector<Experiment>& experiments, bool trajectories) {
  json exps = json::array(), buckets = json::array();
  bool executed = false, dug = false;
  for (const Experiment& e : experiments) {
    executed = executed || e.executed;
    dug = dug || e.dug;
    json groups = json::array();
    for (const Group& g : e.groups) {
      json metrics = json::object();
      for (const auto& [k, m] : g.metrics) {
        if (!m.median) continue;
        metrics[k] = {{"values", m.values},
                      {"median", *m.median},
                      {"ci", m.ci ? interval_json(*m.ci) : json(nullptr)}};
      }
      const auto r = [](const Rate& x) {
        return json{{"k", x.k}, {"n", x.n}, {"ci", interval_json(x.ci)}};
      };
      groups.push_back({{"planner", g.planner},
                        {"runs", g.runs},
                        {"solved", r(g.solved)},
                        {"path_valid", r(g.path_valid)},
                        {"execution_ok", r(g.execution_ok)},
                        {"metrics", metrics}});
    }
    exps.push_back({{"key", e.key}, {"executed", e.executed}, {"groups", groups}});
    if (trajectories) buckets.push_back(bucket_plot(e));
  }
  return {{"experiments", exps},
          {"executed", executed},
          {"dug", dug},
          {"trajectories", trajectories},
          {"bucket", buckets}};
}

// Runs bench/report/plots.py on plots/data.json; returns its plots.json.
json make_plots(const fs::path& dir, const json& data) {
  const fs::path plots = dir / "plots";
  fs::create_directories(plots);
  // Plots of an earlier report (other names, or an experiment no longer there) would linger.
  for (const auto& f : fs::directory_iterator(plots)) {
    if (f.path().extension() == ".png") fs::remove(f.path());
  }
  write_atomically(plots / "data.json", data.dump() + "\n");
  // $BACKHOE_REPORT_SCRIPT, else the installed script beside the binary
  // (<prefix>/share/backhoe-bench/report from <prefix>/bin), else the source tree's.
  std::string script = BACKHOE_REPORT_SCRIPT;
  {
    std::error_code ec;
    const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
    const fs::path installed = exe.parent_path() / BACKHOE_REPORT_INSTALL_REL / "plots.py";
    if (!ec && fs::is_regular_file(installed, ec)) script = installed.string();
  }
  if (const char* env = std::getenv("BACKHOE_REPORT_SCRIPT")) script = env;
  int status = 0;
  const std::string log = run_command("/usr/bin/python3 " + shell_quote(script) + " " +
                                          shell_quote((plots / "data.json").string()) + " " +
                                          shell_quote(plots.string()),
                                      &status);
  if (status != 0) {
    throw std::runtime_error("report: the plotting script " + script + " failed (exit " +
                             std::to_string(status) + "):\n" + log);
  }
  return json::parse(read_text(plots / "plots.json"));
}

// ---------------------------------------------------------------------------------------------
// Pages.

const Median& metric(const Group& g, const std::string& key) {
  static const Median kNone;
  const auto it = g.metrics.find(key);
  return it == g.metrics.end() ? kNone : it->second;
}

std::string group_table(const Experiment& e) {
  std::string md = fmt::format(
      "| planner | runs | solved | path valid | {}median planning time "
      "[s] | median cycle time [s] | median path length [rad] |{}\n",
      e.executed ? "executed ok | " : "", e.dug ? " median fill |" : "");
  md += fmt::format("|---|---|---|---|{}---|---|---|{}\n", e.executed ? "---|" : "",
                    e.dug ? "---|" : "");
  for (const Group& g : e.groups) {
    const Median& cycle = metric(g, e.executed ? "cycle" : "planned_cycle");
    md += fmt::format("| {} | {} | {} | {} | {}{} | {} | {} |{}\n", md_text(g.planner), g.runs,
                      rate_text(g.solved), rate_text(g.path_valid),
                      e.executed ? rate_text(g.execution_ok) + " | " : "",
                      median_text(metric(g, "time")), median_text(cycle),
                      median_text(metric(g, "length")),
                      e.dug ? " " + median_text(metric(g, "fill")) + " |" : "");
  }
  return md;
}

// The paired difference of success rates, DMP - baseline, in percentage points with Newcombe's
// 95 % interval: "+78 [34, 94]".
std::string rate_difference_text(const Paired& p) {
  const size_t both = p.success_a - p.only_a;
  const size_t neither = p.pairs - p.success_a - p.only_b;
  const Interval ci = paired_difference_interval(both, p.only_a, p.only_b, neither);
  const double d = (static_cast<double>(p.success_a) - static_cast<double>(p.success_b)) /
                   static_cast<double>(p.pairs);
  const auto pp = [](double v) { return static_cast<long>(std::lround(100.0 * v)); };
  return fmt::format("{:+d} [{}, {}]", pp(d), pp(ci.lo), pp(ci.hi));
}

std::string paired_table(const Experiment& e, const std::vector<Paired>& paired) {
  std::string md = fmt::format(
      "| DMP | baseline | pairs | {} DMP / baseline | only DMP / only baseline | difference "
      "[pp] | McNemar p | time pairs | median time DMP - baseline [s] | Wilcoxon p (time) | r "
      "(time) | cycle pairs | median cycle DMP - baseline [s] | Wilcoxon p (cycle) | r (cycle) "
      "|\n|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n",
      e.executed ? "executed ok" : "path valid");
  const auto test = [](const std::optional<WilcoxonResult>& w) {
    if (!w) return std::string("-");
    if (w->n == 0) return std::string("1 (no differences)");
    return p_text(w->p) + (w->exact ? " (exact)" : " (normal)");
  };
  const auto effect = [](const std::optional<WilcoxonResult>& w) {
    return w && w->n > 0 ? fmt::format("{:+.2f}", w->rank_biserial) : std::string("-");
  };
  for (const Paired& p : paired) {
    md += fmt::format(
        "| {} | {} | {} | {} / {} | {} / {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} |\n",
        md_text(p.a), md_text(p.b), p.pairs, p.success_a, p.success_b, p.only_a, p.only_b,
        rate_difference_text(p), p_text(p.mcnemar_p), p.time_pairs,
        p.time_diff ? num(*p.time_diff) : "-", test(p.time), effect(p.time), p.cycle_pairs,
        p.cycle_diff ? num(*p.cycle_diff) : "-", test(p.cycle), effect(p.cycle));
  }
  return md;
}

// What the failure pages tell a reader to run when a trial's folder is not there.
struct Regenerate {
  std::string experiment_file, local_dir;
};

// failures/<experiment>.md: every failed run of the experiment. Returns its failed count.
size_t write_failure_page(const fs::path& dir, const Experiment& e, const Regenerate& regen,
                          const std::string& source) {
  std::string md =
      fmt::format("# Failures: {}\n\n[back to the report](../report.md)\n\n", md_text(e.key));
  md += fmt::format("A run fails when it {}. {}\n\n",
                    e.executed ? "was not executed in Bullet with failure mode none"
                               : "did not plan every phase with a path that passed the dense check",
                    source);
  std::map<std::string, std::map<std::string, size_t>> modes;
  std::vector<const ReportRun*> failed, listed;
  // A successful run whose failure meshes the trial exported anyway (run's export verdict: a
  // planned path outside the bucket band, spill over the threshold) is listed too, with the
  // export's reason.
  std::map<const ReportRun*, std::string> flagged;
  for (const ReportRun* r : e.runs) {
    const fs::path manifest = dir / "trials" / r->trial_id / "failure" / "manifest.json";
    if (success(e, *r)) {
      if (!fs::is_regular_file(manifest)) continue;
      const json m = json::parse(read_text(manifest), nullptr, false);
      flagged[r] = m.is_object() ? m.value("reason", std::string("flagged")) : "flagged";
      listed.push_back(r);
      continue;
    }
    failed.push_back(r);
    listed.push_back(r);
    ++modes[r->planner][r->failure];
  }
  md += fmt::format("{} of {} runs failed.{}\n\n", failed.size(), e.runs.size(),
                    flagged.empty() ? ""
                                    : fmt::format(" {} more succeeded but were flagged by the "
                                                  "failure export (its reason is listed).",
                                                  flagged.size()));
  if (!listed.empty()) {
    md += "| planner | runs | failed | failure modes |\n|---|---|---|---|\n";
    for (const Group& g : e.groups) {
      std::string text;
      size_t n = 0;
      for (const auto& [mode, count] : modes[g.planner]) {
        text += fmt::format("{}{} {}", text.empty() ? "" : ", ", md_text(mode), count);
        n += count;
      }
      md += fmt::format("| {} | {} | {} | {} |\n", md_text(g.planner), g.runs, n,
                        text.empty() ? "-" : text);
    }
    bool any_missing = false;
    std::string rows;
    for (const ReportRun* r : listed) {
      const fs::path viewer = dir / "trials" / r->trial_id / "failure" / "viewer.html";
      std::string where;
      if (fs::is_regular_file(viewer)) {
        where = fmt::format("[viewer](../trials/{}/failure/viewer.html)", r->trial_id);
      } else {
        any_missing = true;
        where = fmt::format("`backhoe-bench export --trial {}/trials/{}`", regen.local_dir,
                            r->trial_id);
      }
      const auto f = flagged.find(r);
      rows += fmt::format(
          "| {} | {} | {} | {} | {} | {} |\n", md_text(r->trial_id), md_text(r->planner), r->seed,
          f == flagged.end() ? md_text(r->failure) : "none; flagged: " + md_text(f->second),
          md_text(r->status), where);
    }
    if (any_missing) {
      md += fmt::format(
          "\nWhere a trial's failure meshes are not in this folder, the last column is the "
          "command that exports them (a 3D viewer page, `failure/viewer.html`, in the trial "
          "folder) after the experiment has been run again locally; same seeds, same results:\n\n"
          "    backhoe-bench experiment {} --out {}\n\n",
          regen.experiment_file, regen.local_dir);
    }
    md +=
        "\n| trial | planner | seed | failure mode | planner status | failure meshes |\n"
        "|---|---|---|---|---|---|\n" +
        rows;
  }
  const fs::path pages = dir / "failures";
  fs::create_directories(pages);
  const std::string name = slug(e.key);
  write_atomically(pages / (name + ".md"), md);
  write_atomically(pages / (name + ".html"),
                   markdown_to_html(md, pages, "backhoe-bench failures " + e.key));
  return failed.size();
}

// What a report is built from: the trial folders, else results.db, else summary.json alone.
struct ReportInputs {
  std::vector<ReportRun> runs;
  std::vector<GroupSummary> summary_groups;
  size_t not_ok = 0;
  std::string source;  ///< the sentence that says which
  bool from_trials = false;
};

ReportInputs load_report_inputs(const std::string& dir_text) {
  const fs::path dir(dir_text);
  const std::vector<TrialRecord> records = load_trial_records(dir_text);
  ReportInputs in;
  if (!records.empty()) {
    const ResultsSummary summary = write_results(dir_text);
    in.summary_groups = summary.groups;
    in.not_ok = summary.not_ok;
    in.runs = runs_from_trials(records);
    in.from_trials = true;
    in.source = "Built from the trial folders (`trials/`).";
  } else if (fs::is_regular_file(dir / "results.db")) {
    in.runs = runs_from_database(dir / "results.db");
    if (fs::is_regular_file(dir / "summary.json")) {
      in.summary_groups = read_summary_groups((dir / "summary.json").string());
    }
    for (const GroupSummary& g : in.summary_groups) in.not_ok += g.crashed_or_timeout;
    in.source =
        "Built from `results.db`: the per-trial folders (trajectories, failure meshes) are not "
        "in this folder.";
  } else if (fs::is_regular_file(dir / "summary.json")) {
    in.summary_groups = read_summary_groups((dir / "summary.json").string());
    in.source =
        "Built from `summary.json` alone: this folder holds no per-run values (no `trials/`, no "
        "`results.db`), so the medians have no intervals, there are no paired comparisons and "
        "no failure lists.";
  } else {
    throw std::invalid_argument(
        "report " + dir_text +
        ": no finished trials (expected trials/<id>/status.json; run `backhoe-bench experiment` "
        "first), no results.db and no summary.json");
  }
  if (!in.from_trials && in.runs.empty() && in.summary_groups.empty()) {
    throw std::invalid_argument("report " + dir_text + ": results.db holds no runs");
  }
  return in;
}

// The title, what the report was built from and how to read it.
std::string report_header(const fs::path& dir, const json& experiment,
                          const std::vector<Experiment>& experiments, const ReportInputs& in,
                          const ReportOptions& options) {
  const std::string name = experiment.value("name", std::string("?"));
  const std::string file = experiment.value("file", std::string("?"));
  size_t total_runs = 0;
  bool executed = false;
  for (const Experiment& e : experiments) {
    executed = executed || e.executed;
    for (const Group& g : e.groups) total_runs += g.runs;
  }
  std::string md = fmt::format("# Experiment {}\n\n{}\n\n", md_text(name),
                               md_text(experiment.value("description", std::string())));
  std::string files;
  for (const auto& [f, what] : {std::pair<const char*, const char*>{"logs", "OMPL logs in `logs/`"},
                                {"results.db", "Planner Arena database `results.db`"},
                                {"summary.json", "`summary.json`"}}) {
    if (fs::exists(dir / f)) files += (files.empty() ? " " : ", ") + std::string(what);
  }
  md += fmt::format(
      "{} runs of `{}` in {} experiment{} ({} crashed, timed out or failed to run). {}{}\n\n",
      total_runs, file, experiments.size(), experiments.size() == 1 ? "" : "s", in.not_ok,
      in.source, files.empty() ? "" : files + ".");
  md += fmt::format(
      "**How to read it.** Rates are of all runs of a planner, with 95 % Wilson score intervals "
      "in brackets. Medians are of the runs that got there (planning time and path length of the "
      "solved runs, cycle time of the executed ones) with 95 % percentile-bootstrap intervals "
      "({} resamples, seeded from report seed {}: the same data give the same report). Paired "
      "comparisons use the seeds both planners ran: McNemar's exact test on success, Wilcoxon's "
      "signed-rank test on the planning and cycle times of the pairs where both got there (exact "
      "up to 50 pairs without ties or zero differences, else the normal approximation with tie "
      "and continuity corrections). Effect sizes: the difference of the success rates, DMP - "
      "baseline in percentage points, with Newcombe's 95 % interval for paired proportions "
      "(method 10); r, the matched-pairs rank-biserial correlation of the time differences "
      "(+1: the DMP's is longer in every pair, -1: shorter in every pair). p-values are two-sided "
      "and not corrected for the number of comparisons.\n\n",
      options.resamples, options.seed);
  if (!executed) {
    md +=
        "No run has an execution record (the Bullet harness was not part of these runs), so "
        "spill, executed tilt and cycle time are absent; the planned path's tilt and duration "
        "are shown instead.\n\n";
  }
  return md;
}

// One section per experiment: its table, its paired comparisons and its failure page (written
// beside the report; pages of an earlier report are removed first). Counts the pages.
std::string experiment_sections(const fs::path& dir, const std::vector<Experiment>& experiments,
                                const Regenerate& regen, const ReportInputs& in,
                                size_t* failure_pages) {
  if (fs::is_directory(dir / "failures")) {
    for (const auto& f : fs::directory_iterator(dir / "failures")) {
      const std::string ext = f.path().extension().string();
      if (ext == ".md" || ext == ".html") fs::remove(f.path());
    }
  }
  std::string md = "## Per experiment\n\n";
  const bool per_run = !in.runs.empty();
  for (const Experiment& e : experiments) {
    md += fmt::format("### {}\n\n", md_text(e.key)) + group_table(e) + "\n";
    if (!per_run) continue;
    const std::vector<Paired> paired = paired_comparisons(e);
    if (paired.empty()) {
      md +=
          "No paired comparison: the experiment has no dmp or dgmp run beside another "
          "planner on the same seed.\n\n";
    } else {
      md += fmt::format(
                "Paired on the same seeds ({}: every DMP planner against every other "
                "planner; a negative difference means the DMP is faster or shorter):\n\n",
                e.executed ? "success is executed ok" : "success is a valid planned path") +
            paired_table(e, paired) + "\n";
    }
    const size_t failed = write_failure_page(dir, e, regen, in.source);
    ++*failure_pages;
    md += fmt::format(
        "Failures: {} of {} runs, [listed with their failure modes](failures/{}.md)."
        "\n\n",
        failed, e.runs.size(), slug(e.key));
  }
  return md;
}

// The figures plots.py made, then the runner's summary tables and any micro benchmarks.
std::string figures_and_tables(const fs::path& dir, const json& made,
                               const std::vector<GroupSummary>& summary_groups) {
  std::string md = "## Figures\n\n";
  for (const json& p : made["plots"]) {
    const std::string title = p["title"].get<std::string>();
    md += fmt::format("### {}\n\n", md_text(title));
    if (p.contains("caption")) md += md_text(p["caption"].get<std::string>()) + "\n\n";
    md += fmt::format("![{}](plots/{})\n\n", md_text(title), p["file"].get<std::string>());
  }
  for (const json& s : made.value("skipped", json::array())) {
    md += "- not plotted: " + md_text(s.get<std::string>()) + "\n";
  }
  if (!summary_groups.empty()) {
    md +=
        "\n## The runner's summary tables\n\nsolved: every phase planned; path valid: and the "
        "joined path passed the dense check on the exact scene; executed ok: executed in "
        "Bullet with failure mode none. Times are the summed planning time of the solved "
        "trials.\n\n" +
        summary_table(summary_groups) + "\n### Soil moved\n\n" + kSoilCaption + "\n\n" +
        soil_table(summary_groups);
  }
  std::string micro = micro_tables(dir / "micro");
  if (micro.empty()) micro = micro_tables(dir.parent_path() / "micro");
  if (!micro.empty()) md += "\n## Micro benchmarks (Google Benchmark)\n" + micro;
  return md;
}

}  // namespace

int run_report(const std::string& dir_text, std::ostream& out, const ReportOptions& options) {
  const fs::path dir(dir_text);
  const ReportInputs in = load_report_inputs(dir_text);
  const std::vector<Experiment> experiments = in.runs.empty()
                                                  ? experiments_from_summary(in.summary_groups)
                                                  : experiments_of(in.runs, options);
  json experiment = json::object();
  if (fs::is_regular_file(dir / "summary.json")) {
    experiment = read_json_file(dir / "summary.json").value("experiment", json::object());
  }
  const std::string name = experiment.value("name", std::string("?"));
  const Regenerate regen{experiment.value("file", std::string("?")), "results/local/" + slug(name)};

  size_t failure_pages = 0;
  std::string md = report_header(dir, experiment, experiments, in, options);
  md += experiment_sections(dir, experiments, regen, in, &failure_pages);
  const json made = make_plots(dir, plot_data(experiments, in.from_trials));
  md += figures_and_tables(dir, made, in.summary_groups);

  write_atomically(dir / "report.md", md);
  write_atomically(dir / "report.html", markdown_to_html(md, dir, "backhoe-bench report " + name));
  out << "report: " << (dir / "report.md").string() << " and " << (dir / "report.html").string()
      << " (" << made["plots"].size() << " figures, " << failure_pages << " failure pages)\n";
  return 0;
}

}  // namespace backhoe
