#include "bench/results_writer.h"

#include <sqlite3.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <limits>
#include <set>
#include <sstream>
#include <stdexcept>

#include "core/io/atomic_write.h"
#include "planners/planner.h"

namespace fs = std::filesystem;

namespace backhoe {
namespace {

using json = nlohmann::json;

json read_json(const fs::path& p) {
  std::ifstream in(p);
  if (!in) throw std::runtime_error("cannot read " + p.string());
  try {
    return json::parse(in);
  } catch (const json::exception& e) {
    throw std::runtime_error(p.string() + ": malformed JSON: " + e.what());
  }
}

std::optional<double> num(const json& j, const char* key) {
  if (!j.is_object()) return std::nullopt;
  const auto it = j.find(key);
  if (it == j.end() || it->is_null()) return std::nullopt;
  if (it->is_boolean()) return it->get<bool>() ? 1.0 : 0.0;
  if (!it->is_number()) return std::nullopt;
  const double v = it->get<double>();
  if (!std::isfinite(v)) return std::nullopt;
  return v;
}

int enum_index(const std::vector<std::string>& values, const std::string& v) {
  const auto it = std::find(values.begin(), values.end(), v);
  return it == values.end() ? -1 : static_cast<int>(it - values.begin());
}

// A value in the .log: OMPL writes doubles with enough digits to round-trip its statistics.
std::string log_value(const std::optional<double>& v, const std::string& type) {
  if (!v) return "";
  std::ostringstream os;
  if (type == "REAL") {
    os << std::setprecision(12) << *v;
  } else {
    os << static_cast<long long>(std::llround(*v));
  }
  return os.str();
}

// OMPL experiment properties become experiments columns named as ompl_benchmark_statistics.py
// names them: the words joined without a separator, '-' replaced by '_'.
std::string experiment_column(const std::string& name_without_type) {
  std::string out;
  for (const char c : name_without_type) {
    if (c == ' ') continue;
    out += c == '-' ? '_' : c;
  }
  return out;
}
// Run properties: the words joined by '_'.
std::string run_column(const std::string& name_with_type, std::string* type) {
  const auto sp = name_with_type.rfind(' ');
  *type = name_with_type.substr(sp + 1);
  std::string out = name_with_type.substr(0, sp);
  std::replace(out.begin(), out.end(), ' ', '_');
  return out;
}

struct OmplPlanner {
  std::string name;
  std::vector<std::pair<std::string, std::string>> common;  // sorted by name
  std::vector<std::map<std::string, RunValue>> runs;
  std::vector<std::string> trial_ids;
  std::set<std::string> property_names;  // "name TYPE", sorted as OMPL sorts them
};

struct OmplExperiment {
  std::string name;
  std::vector<std::array<std::string, 3>> properties;  // name, TYPE, value
  std::string setup;
  uint64_t seed = 0;
  double time_limit_s = 0.0;
  double memory_mb = 0.0;
  size_t run_count = 0;
  double total_s = 0.0;
  std::vector<OmplPlanner> planners;
};

std::string host_name() {
  char buf[256] = {0};
  if (gethostname(buf, sizeof(buf) - 1) != 0) return "UNKNOWN";
  std::string s(buf);
  return s.empty() ? "UNKNOWN" : s;
}

std::string cpu_info() {
  std::ifstream in("/proc/cpuinfo");
  std::string line, model;
  int cores = 0;
  while (std::getline(in, line)) {
    if (line.rfind("model name", 0) == 0) {
      ++cores;
      if (model.empty()) model = line.substr(line.find(':') + 2);
    }
  }
  return model + " (" + std::to_string(cores) + " logical cores)\n";
}

std::vector<OmplExperiment> group(const std::vector<TrialRecord>& records, const json& experiment) {
  std::vector<OmplExperiment> out;
  for (const TrialRecord& r : records) {
    const std::string key = r.trial.value("experiment_key", std::string("unknown"));
    auto e = std::find_if(out.begin(), out.end(), [&](const auto& x) { return x.name == key; });
    if (e == out.end()) {
      OmplExperiment x;
      x.name = key;
      const json& t = r.trial;
      x.properties = {
          {"experiment", "VARCHAR", t.value("experiment", std::string())},
          {"scene", "VARCHAR", t.value("scene", std::string())},
          {"collision backend", "VARCHAR", t.value("backend", std::string())},
          {"map source", "VARCHAR",
           t.value("backend", std::string()) == "exact" ? std::string("none")
                                                        : t.value("map_source", std::string())},
          {"map resolution", "REAL",
           log_value(t.value("backend", std::string()) == "exact"
                         ? 0.0
                         : t.value("map_resolution_m", 0.0),
                     "REAL")},
          {"hydraulics", "BOOLEAN", t.value("hydraulics", false) ? "1" : "0"},
          {"execute", "BOOLEAN", t.value("execute", true) ? "1" : "0"},
          {"time limit per phase", "REAL", log_value(t.value("time_limit_s", 0.0), "REAL")},
          {"perturbation", "VARCHAR", t.value("perturbation", json::object()).dump()},
      };
      x.seed = t.value("seed", uint64_t{0});
      x.time_limit_s = t.value("time_limit_s", 0.0) * 4.0;
      x.memory_mb = t.value("memory_limit_mb", 0.0);
      x.setup = "backhoe-bench experiment " + experiment.value("name", std::string()) + " (" +
                experiment.value("file", std::string()) + ")\nscene file " +
                t.value("scene_file", std::string()) +
                "\none run = one trial: the task's phases planned in sequence; times, graph "
                "states, collision checks and solution length summed over the phases; the time "
                "limit is per phase (the per-run limit above assumes 4 phases)\n";
      out.push_back(x);
      e = out.end() - 1;
    }
    e->seed = std::min(e->seed, r.trial.value("seed", uint64_t{0}));
    e->total_s += r.status.value("wall_s", 0.0);
    const std::string label = r.trial.value("planner_label", std::string("unknown"));
    auto p = std::find_if(e->planners.begin(), e->planners.end(),
                          [&](const auto& x) { return x.name == label; });
    if (p == e->planners.end()) {
      OmplPlanner x;
      x.name = label;
      x.common.emplace_back("planner", r.trial.value("planner", std::string()));
      e->planners.push_back(x);
      p = e->planners.end() - 1;
    }
    if (p->common.size() == 1 && r.result.is_object() && r.result.contains("planner")) {
      for (const auto& [k, v] : r.result["planner"]["params"].items()) {
        p->common.emplace_back(k, v.is_string() ? v.get<std::string>() : v.dump());
      }
      std::sort(p->common.begin(), p->common.end());
    }
    p->runs.push_back(run_properties(r));
    p->trial_ids.push_back(r.trial.value("id", std::string()));
    for (const auto& [k, v] : p->runs.back()) p->property_names.insert(k);
    e->run_count = std::max(e->run_count, p->runs.size());
  }
  return out;
}

std::string ompl_log(const OmplExperiment& e, const std::string& host, const std::string& date) {
  std::ostringstream out;
  out << "backhoe-bench version " << BACKHOE_VERSION << "\n";
  out << "Experiment " << e.name << "\n";
  out << e.properties.size() << " experiment properties\n";
  for (const auto& p : e.properties) out << p[0] << " " << p[1] << " = " << p[2] << "\n";
  out << "Running on " << host << "\n";
  out << "Starting at " << date << "\n";
  out << "<<<|\n" << e.setup << "|>>>\n";
  out << "<<<|\n" << cpu_info() << "|>>>\n";
  out << e.seed << " is the random seed\n";
  out << e.time_limit_s << " seconds per run\n";
  out << e.memory_mb << " MB per run\n";
  out << e.run_count << " runs per planner\n";
  out << e.total_s << " seconds spent to collect the data\n";
  out << "2 enum types\n";
  out << "status";
  for (const auto& v : status_enum_values()) out << "|" << v;
  out << "\nfailure_mode";
  for (const auto& v : failure_mode_enum_values()) out << "|" << v;
  out << "\n";
  out << e.planners.size() << " planners\n";
  for (const OmplPlanner& p : e.planners) {
    out << p.name << "\n";
    out << p.common.size() << " common properties\n";
    for (const auto& [k, v] : p.common) out << k << " = " << v << "\n";
    out << p.property_names.size() << " properties for each run\n";
    for (const auto& name : p.property_names) out << name << "\n";
    out << p.runs.size() << " runs\n";
    for (const auto& run : p.runs) {
      for (const auto& name : p.property_names) {
        const auto it = run.find(name);
        if (it != run.end()) out << log_value(it->second.value, it->second.type);
        out << "; ";
      }
      out << "\n";
    }
    out << ".\n";
  }
  return out.str();
}

class Db {
 public:
  explicit Db(const std::string& path) : path_(path) {
    if (sqlite3_open(path.c_str(), &db_) != SQLITE_OK) {
      throw std::runtime_error("cannot open database " + path + ": " + sqlite3_errmsg(db_));
    }
  }
  ~Db() { sqlite3_close(db_); }
  void exec(const std::string& sql) {
    char* err = nullptr;
    if (sqlite3_exec(db_, sql.c_str(), nullptr, nullptr, &err) != SQLITE_OK) {
      const std::string msg = err ? err : "?";
      sqlite3_free(err);
      throw std::runtime_error(path_ + ": " + msg + " in: " + sql.substr(0, 200));
    }
  }
  sqlite3_stmt* prepare(const std::string& sql) {
    sqlite3_stmt* s = nullptr;
    if (sqlite3_prepare_v2(db_, sql.c_str(), -1, &s, nullptr) != SQLITE_OK) {
      throw std::runtime_error(path_ + ": " + sqlite3_errmsg(db_) + " in: " + sql.substr(0, 200));
    }
    return s;
  }
  void step(sqlite3_stmt* s) {
    if (sqlite3_step(s) != SQLITE_DONE) {
      const std::string msg = sqlite3_errmsg(db_);
      sqlite3_finalize(s);
      throw std::runtime_error(path_ + ": " + msg);
    }
    sqlite3_finalize(s);
  }
  int64_t last_id() { return sqlite3_last_insert_rowid(db_); }

 private:
  std::string path_;
  sqlite3* db_ = nullptr;
};

std::string quote(const std::string& column) { return "\"" + column + "\""; }

void write_database(const fs::path& path, const std::vector<OmplExperiment>& experiments,
                    const std::string& host, const std::string& date) {
  const fs::path tmp = path.parent_path() / ("." + path.filename().string() + ".tmp");
  fs::remove(tmp);
  // A write that fails part-way (a full disk) leaves neither the temporary database nor
  // sqlite's journal behind; `path` is only ever replaced by a complete database.
  struct RemoveUnlessRenamed {
    fs::path file;
    bool renamed = false;
    ~RemoveUnlessRenamed() {
      if (renamed) return;
      std::error_code ec;
      fs::remove(file, ec);
      fs::remove(file.string() + "-journal", ec);
    }
  } guard{tmp};
  {
    Db db(tmp.string());
    db.exec("PRAGMA foreign_keys = ON");
    db.exec("BEGIN");
    // OMPL's schema, as ompl_benchmark_statistics.py creates it.
    db.exec(
        "CREATE TABLE experiments (id INTEGER PRIMARY KEY AUTOINCREMENT, name VARCHAR(512), "
        "totaltime REAL, timelimit REAL, memorylimit REAL, runcount INTEGER, version "
        "VARCHAR(128), hostname VARCHAR(1024), cpuinfo TEXT, date DATETIME, seed VARCHAR(24), "
        "setup TEXT);"
        "CREATE TABLE plannerConfigs (id INTEGER PRIMARY KEY AUTOINCREMENT, name VARCHAR(512) "
        "NOT NULL, settings TEXT);"
        "CREATE TABLE enums (name VARCHAR(512), value INTEGER, description TEXT, PRIMARY KEY "
        "(name, value));"
        "CREATE TABLE runs (id INTEGER PRIMARY KEY AUTOINCREMENT, experimentid INTEGER, "
        "plannerid INTEGER, FOREIGN KEY (experimentid) REFERENCES experiments(id) ON DELETE "
        "CASCADE, FOREIGN KEY (plannerid) REFERENCES plannerConfigs(id) ON DELETE CASCADE);"
        "CREATE TABLE progress (runid INTEGER, time REAL, PRIMARY KEY (runid, time), FOREIGN "
        "KEY (runid) REFERENCES runs(id) ON DELETE CASCADE);");
    // Our column: which trial folder a run came from.
    db.exec("ALTER TABLE runs ADD trial TEXT");
    for (const auto& [name, values] :
         std::vector<std::pair<std::string, const std::vector<std::string>*>>{
             {"status", &status_enum_values()}, {"failure_mode", &failure_mode_enum_values()}}) {
      for (size_t i = 0; i < values->size(); ++i) {
        sqlite3_stmt* s = db.prepare("INSERT INTO enums VALUES (?,?,?)");
        sqlite3_bind_text(s, 1, name.c_str(), -1, SQLITE_TRANSIENT);
        sqlite3_bind_int(s, 2, static_cast<int>(i));
        sqlite3_bind_text(s, 3, (*values)[i].c_str(), -1, SQLITE_TRANSIENT);
        db.step(s);
      }
    }
    std::set<std::string> exp_columns, run_columns;
    for (const OmplExperiment& e : experiments) {
      std::vector<std::string> cols = {"name",     "totaltime", "timelimit", "memorylimit",
                                       "runcount", "version",   "hostname",  "cpuinfo",
                                       "date",     "seed",      "setup"};
      for (const auto& p : e.properties) {
        const std::string c = experiment_column(p[0]);
        if (exp_columns.insert(c).second)
          db.exec("ALTER TABLE experiments ADD " + quote(c) + " " + p[1]);
        cols.push_back(c);
      }
      std::string sql = "INSERT INTO experiments (";
      for (size_t i = 0; i < cols.size(); ++i) sql += (i ? "," : "") + quote(cols[i]);
      sql += ") VALUES (?";
      for (size_t i = 1; i < cols.size(); ++i) sql += ",?";
      sql += ")";
      sqlite3_stmt* s = db.prepare(sql);
      const std::string version = std::string("backhoe-bench ") + BACKHOE_VERSION;
      const std::string seed = std::to_string(e.seed);
      const std::string cpu = cpu_info();
      sqlite3_bind_text(s, 1, e.name.c_str(), -1, SQLITE_TRANSIENT);
      sqlite3_bind_double(s, 2, e.total_s);
      sqlite3_bind_double(s, 3, e.time_limit_s);
      sqlite3_bind_double(s, 4, e.memory_mb);
      sqlite3_bind_int64(s, 5, static_cast<int64_t>(e.run_count));
      sqlite3_bind_text(s, 6, version.c_str(), -1, SQLITE_TRANSIENT);
      sqlite3_bind_text(s, 7, host.c_str(), -1, SQLITE_TRANSIENT);
      sqlite3_bind_text(s, 8, cpu.c_str(), -1, SQLITE_TRANSIENT);
      sqlite3_bind_text(s, 9, date.c_str(), -1, SQLITE_TRANSIENT);
      sqlite3_bind_text(s, 10, seed.c_str(), -1, SQLITE_TRANSIENT);
      sqlite3_bind_text(s, 11, e.setup.c_str(), -1, SQLITE_TRANSIENT);
      for (size_t i = 0; i < e.properties.size(); ++i) {
        const auto& p = e.properties[i];
        const int at = static_cast<int>(12 + i);
        if (p[1] == "VARCHAR") {
          sqlite3_bind_text(s, at, p[2].c_str(), -1, SQLITE_TRANSIENT);
        } else {
          sqlite3_bind_double(s, at, std::stod(p[2]));
        }
      }
      db.step(s);
      const int64_t experiment_id = db.last_id();
      for (const OmplPlanner& p : e.planners) {
        // The settings text exactly as the statistics script builds it from the .log.
        std::string settings;
        for (const auto& [k, v] : p.common) settings += k + " = " + v + "\n;";
        int64_t planner_id = -1;
        {
          sqlite3_stmt* q =
              db.prepare("SELECT id FROM plannerConfigs WHERE (name=? AND settings=?)");
          sqlite3_bind_text(q, 1, p.name.c_str(), -1, SQLITE_TRANSIENT);
          sqlite3_bind_text(q, 2, settings.c_str(), -1, SQLITE_TRANSIENT);
          if (sqlite3_step(q) == SQLITE_ROW) planner_id = sqlite3_column_int64(q, 0);
          sqlite3_finalize(q);
        }
        if (planner_id < 0) {
          sqlite3_stmt* ins = db.prepare("INSERT INTO plannerConfigs VALUES (?,?,?)");
          sqlite3_bind_null(ins, 1);
          sqlite3_bind_text(ins, 2, p.name.c_str(), -1, SQLITE_TRANSIENT);
          sqlite3_bind_text(ins, 3, settings.c_str(), -1, SQLITE_TRANSIENT);
          db.step(ins);
          planner_id = db.last_id();
        }
        std::vector<std::string> names(p.property_names.begin(), p.property_names.end());
        std::vector<std::string> columns;
        for (const std::string& n : names) {
          std::string type;
          const std::string c = run_column(n, &type);
          if (run_columns.insert(c).second)
            db.exec("ALTER TABLE runs ADD " + quote(c) + " " + type);
          columns.push_back(c);
        }
        std::string sql_run = "INSERT INTO runs (experimentid, plannerid, trial";
        for (const auto& c : columns) sql_run += "," + quote(c);
        sql_run += ") VALUES (?,?,?";
        for (size_t i = 0; i < columns.size(); ++i) sql_run += ",?";
        sql_run += ")";
        for (size_t r = 0; r < p.runs.size(); ++r) {
          sqlite3_stmt* ins = db.prepare(sql_run);
          sqlite3_bind_int64(ins, 1, experiment_id);
          sqlite3_bind_int64(ins, 2, planner_id);
          sqlite3_bind_text(ins, 3, p.trial_ids[r].c_str(), -1, SQLITE_TRANSIENT);
          for (size_t i = 0; i < names.size(); ++i) {
            const int at = static_cast<int>(4 + i);
            const auto it = p.runs[r].find(names[i]);
            if (it == p.runs[r].end() || !it->second.value) {
              sqlite3_bind_null(ins, at);
            } else if (it->second.type == "REAL") {
              sqlite3_bind_double(ins, at, *it->second.value);
            } else {
              sqlite3_bind_int64(ins, at, std::llround(*it->second.value));
            }
          }
          db.step(ins);
        }
      }
    }
    db.exec("COMMIT");
  }
  fs::rename(tmp, path);
  guard.renamed = true;
}

double median(std::vector<double> v) {
  if (v.empty()) return std::numeric_limits<double>::quiet_NaN();
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}
double mean(const std::vector<double>& v) {
  if (v.empty()) return std::numeric_limits<double>::quiet_NaN();
  double s = 0;
  for (double x : v) s += x;
  return s / static_cast<double>(v.size());
}
std::string cell(double v, int digits, const char* suffix = "") {
  if (!std::isfinite(v)) return "-";
  std::ostringstream os;
  os << std::fixed << std::setprecision(digits) << v << suffix;
  return os.str();
}
json num_or_null(double v) { return std::isfinite(v) ? json(v) : json(nullptr); }

}  // namespace

const std::vector<std::string>& status_enum_values() {
  static const std::vector<std::string> values = [] {
    std::vector<std::string> v;
    for (int i = 0; i <= static_cast<int>(PlannerStatus::kNoSolution); ++i) {
      v.push_back(to_string(static_cast<PlannerStatus>(i)));
    }
    return v;
  }();
  return values;
}

const std::vector<std::string>& failure_mode_enum_values() {
  static const std::vector<std::string> values = {"none", "no plan", "timeout", "collision",
                                                  "tilt", "spill",   "tracking"};
  return values;
}

std::vector<TrialRecord> load_trial_records(const std::string& out_dir) {
  std::vector<TrialRecord> out;
  const fs::path trials = fs::path(out_dir) / "trials";
  if (!fs::is_directory(trials)) return out;
  for (const auto& entry : fs::directory_iterator(trials)) {
    if (!entry.is_directory()) continue;
    const fs::path d = entry.path();
    if (!fs::is_regular_file(d / "status.json") || !fs::is_regular_file(d / "trial.json")) {
      continue;
    }
    TrialRecord r;
    r.dir = d.string();
    r.trial = read_json(d / "trial.json");
    r.status = read_json(d / "status.json");
    if (fs::is_regular_file(d / "result.json") && r.status.value("outcome", "") == "ok") {
      r.result = read_json(d / "result.json");
    }
    out.push_back(std::move(r));
  }
  std::sort(out.begin(), out.end(), [](const TrialRecord& a, const TrialRecord& b) {
    const auto ia = a.trial.value("index", size_t{0}), ib = b.trial.value("index", size_t{0});
    if (ia != ib) return ia < ib;
    return a.trial.value("id", std::string()) < b.trial.value("id", std::string());
  });
  return out;
}

std::map<std::string, RunValue> run_properties(const TrialRecord& record) {
  std::map<std::string, RunValue> p;
  auto set = [&](const std::string& name, const std::string& type, std::optional<double> v) {
    p[name + " " + type] = RunValue{type, v};
  };
  const std::string outcome = record.status.value("outcome", std::string("crashed"));
  const json& r = record.result;
  const bool have = r.is_object();
  set("seed", "INTEGER", static_cast<double>(record.trial.value("seed", uint64_t{0})));
  set("memory", "REAL", num(record.status, "max_rss_mb"));
  set("wall time", "REAL", num(record.status, "wall_s"));
  // Trial-level status: the first phase that did not solve, or the process outcome.
  PlannerStatus status = PlannerStatus::kExactSolution;
  std::string failure;
  if (outcome == "timeout") {
    status = PlannerStatus::kTimeout;
    failure = "timeout";
  } else if (outcome == "crashed" || outcome == "out_of_memory") {
    status = PlannerStatus::kCrash;
  } else if (outcome == "error" || !have) {
    status = PlannerStatus::kAbort;
  }
  double time = 0, length = 0, smooth = 0, band = 0;
  double clearance = std::numeric_limits<double>::infinity();
  double graph = 0, checks = 0;
  if (have) {
    for (const json& ph : r.value("phases", json::array())) {
      const std::string name = ph.value("name", std::string("phase"));
      const std::string st = ph.value("status", std::string());
      if (st == "Not attempted") continue;
      const int idx = enum_index(status_enum_values(), st);
      if (status == PlannerStatus::kExactSolution && idx >= 0 &&
          idx != static_cast<int>(PlannerStatus::kExactSolution)) {
        status = static_cast<PlannerStatus>(idx);
      }
      const bool ok = idx == static_cast<int>(PlannerStatus::kExactSolution);
      time += num(ph, "planning_time_s").value_or(0.0);
      graph += num(ph, "graph_states").value_or(0.0);
      checks += num(ph, "collision_checks").value_or(0.0);
      set(name + " time", "REAL", num(ph, "planning_time_s"));
      set(name + " solved", "BOOLEAN", ok ? 1.0 : 0.0);
      set(name + " graph states", "INTEGER", num(ph, "graph_states"));
      set(name + " collision checks", "INTEGER", num(ph, "collision_checks"));
      if (ok) {
        length += num(ph, "path_length_rad").value_or(0.0);
        smooth += num(ph, "solution_smoothness").value_or(0.0);
        band = std::max(band, num(ph, "max_band_violation_rad").value_or(0.0));
        clearance = std::min(clearance, num(ph, "min_clearance_m").value_or(clearance));
        set(name + " solution length", "REAL", num(ph, "path_length_rad"));
        set(name + " solution clearance", "REAL", num(ph, "min_clearance_m"));
        set(name + " path valid", "BOOLEAN", num(ph, "collision_free"));
      }
      const json props = ph.value("properties", json::object());
      for (const auto& [k, v] : props.items()) {
        const auto sp = k.rfind(' ');
        if (sp == std::string::npos || !v.is_number()) continue;
        set(name + " " + k.substr(0, sp), k.substr(sp + 1), v.get<double>());
      }
    }
  }
  const bool solved = have && r.value("solved", false);
  set("time", "REAL", have ? std::optional<double>(time) : std::nullopt);
  set("solved", "BOOLEAN", solved ? 1.0 : 0.0);
  set("status", "ENUM", static_cast<double>(static_cast<int>(status)));
  set("graph states", "INTEGER", have ? std::optional<double>(graph) : std::nullopt);
  set("collision checks", "INTEGER", have ? std::optional<double>(checks) : std::nullopt);
  set("solution length", "REAL", solved ? std::optional<double>(length) : std::nullopt);
  set("solution smoothness", "REAL", solved ? std::optional<double>(smooth) : std::nullopt);
  set("solution clearance", "REAL",
      solved && std::isfinite(clearance) ? std::optional<double>(clearance) : std::nullopt);
  set("path valid", "BOOLEAN", have ? num(r, "path_valid") : std::optional<double>(0.0));
  set("planned cycle time", "REAL", solved ? num(r, "cycle_time_s") : std::nullopt);
  set("planned max tilt violation", "REAL", solved ? std::optional<double>(band) : std::nullopt);
  const json perception = have ? r.value("perception", json()) : json();
  set("perception time", "REAL", num(perception, "time_s"));
  set("map iou", "REAL", num(perception, "map_iou"));
  // Execution metrics, from the Bullet harness's "execution" object (NULL when absent).
  const json ex = have ? r.value("execution", json()) : json();
  set("spill fraction", "REAL", num(ex, "spill_fraction"));
  set("delivered fraction", "REAL", num(ex, "delivered_fraction"));
  set("fill factor", "REAL", num(ex, "fill_factor"));
  set("max tilt violation", "REAL", num(ex, "max_tilt_violation_rad"));
  set("tilt violation integral", "REAL", num(ex, "tilt_violation_integral"));
  set("tracking rms", "REAL", num(ex, "tracking_rms_rad"));
  set("cycle time", "REAL", num(ex, "cycle_time_s"));
  set("energy", "REAL", num(ex, "energy_J"));
  set("min clearance", "REAL", num(ex, "min_clearance_m"));
  set("executed collision", "BOOLEAN", num(ex, "executed_collision"));
  if (ex.is_object() && ex.contains("failure_mode") && ex["failure_mode"].is_string()) {
    failure = ex["failure_mode"].get<std::string>();
  } else if (failure.empty() && status != PlannerStatus::kExactSolution) {
    failure = status == PlannerStatus::kTimeout ? "timeout" : "no plan";
  } else if (failure.empty() && solved && !r.value("path_valid", false)) {
    failure = "collision";  // the planned path already hits the true scene
  }
  const int fm = failure.empty() ? -1 : enum_index(failure_mode_enum_values(), failure);
  set("failure mode", "ENUM", fm >= 0 ? std::optional<double>(fm) : std::nullopt);
  // NULL when the trial was not executed in Bullet (no plan, or the build or the experiment
  // without the harness); the summary counts it as not ok only in groups that were executed.
  set("execution success", "BOOLEAN",
      ex.is_object() && ex.contains("failure_mode")
          ? std::optional<double>(failure == "none" ? 1.0 : 0.0)
          : std::nullopt);
  if (have) {
    const json sampled = r.value("perturbation", json::object());
    for (const auto& [k, v] : sampled.items()) {
      if (v.is_number()) set(k, "REAL", v.get<double>());
    }
  }
  return p;
}

ResultsSummary write_results(const std::string& out_dir) {
  const fs::path root(out_dir);
  const std::vector<TrialRecord> records = load_trial_records(out_dir);
  json experiment = json::object();
  if (fs::is_regular_file(root / "experiment.json"))
    experiment = read_json(root / "experiment.json");
  const std::vector<OmplExperiment> experiments = group(records, experiment);
  const std::string host = host_name();
  const std::string date = experiment.value("started_at", std::string("unknown"));

  fs::create_directories(root / "logs");
  std::set<std::string> written;
  for (const OmplExperiment& e : experiments) {
    std::string file = e.name;
    std::replace(file.begin(), file.end(), '/', '_');
    write_atomically(root / "logs" / (file + ".log"), ompl_log(e, host, date));
    written.insert(file + ".log");
  }
  for (const auto& entry : fs::directory_iterator(root / "logs")) {
    if (entry.path().extension() == ".log" && !written.count(entry.path().filename().string())) {
      fs::remove(entry.path());
    }
  }
  try {
    write_database(root / "results.db", experiments, host, date);
  } catch (const std::exception& e) {
    throw std::runtime_error("cannot write " + (root / "results.db").string() + ": " + e.what());
  }

  ResultsSummary summary;
  summary.trials = records.size();
  json groups = json::array();
  std::ostringstream table;
  table << "| experiment | planner | runs | solved | path valid | executed ok | crashed/timeout | "
           "median time [s] | mean spill | mean max tilt [deg] | median cycle [s] |\n"
           "|---|---|---|---|---|---|---|---|---|---|---|\n";
  for (const OmplExperiment& e : experiments) {
    for (const OmplPlanner& p : e.planners) {
      std::vector<double> times, spill, tilt, cycle;
      double solved = 0, valid = 0, exec_ok = 0, exec_n = 0, bad = 0;
      for (const auto& run : p.runs) {
        auto get = [&](const char* k) -> std::optional<double> {
          const auto it = run.find(k);
          return it == run.end() ? std::nullopt : it->second.value;
        };
        solved += get("solved BOOLEAN").value_or(0);
        valid += get("solved BOOLEAN").value_or(0) * get("path valid BOOLEAN").value_or(0);
        if (const auto v = get("execution success BOOLEAN")) {
          exec_ok += *v;
          exec_n += 1;
        }
        const int st = static_cast<int>(get("status ENUM").value_or(0));
        const auto wall = get("time REAL");
        if (!wall) bad += 1;
        (void)st;
        if (get("solved BOOLEAN").value_or(0) > 0 && wall) times.push_back(*wall);
        if (const auto v = get("spill fraction REAL")) spill.push_back(*v);
        if (const auto v = get("max tilt violation REAL")) tilt.push_back(*v * 180.0 / M_PI);
        if (const auto v = get("cycle time REAL")) cycle.push_back(*v);
      }
      const double n = static_cast<double>(p.runs.size());
      json g = {{"experiment", e.name},
                {"planner", p.name},
                {"runs", p.runs.size()},
                {"solved_rate", solved / n},
                {"path_valid_rate", valid / n},
                {"execution_success_rate", exec_n ? json(exec_ok / n) : json(nullptr)},
                {"executed_runs", exec_n},
                {"crashed_or_timeout", bad},
                {"median_time_s", num_or_null(median(times))},
                {"mean_spill_fraction", num_or_null(mean(spill))},
                {"mean_max_tilt_violation_deg", num_or_null(mean(tilt))},
                {"median_cycle_time_s", num_or_null(median(cycle))}};
      groups.push_back(g);
      table << "| " << e.name << " | " << p.name << " | " << p.runs.size() << " | "
            << cell(100.0 * solved / n, 0, "%") << " | " << cell(100.0 * valid / n, 0, "%") << " | "
            << (exec_n ? cell(100.0 * exec_ok / n, 0, "%") : std::string("-")) << " | " << bad
            << " | " << cell(median(times), 4) << " | " << cell(mean(spill), 3) << " | "
            << cell(mean(tilt), 2) << " | " << cell(median(cycle), 2) << " |\n";
    }
  }
  for (const TrialRecord& r : records) {
    if (r.status.value("outcome", std::string()) != "ok") ++summary.not_ok;
  }
  json s = {{"experiment", experiment},
            {"trials", records.size()},
            {"not_ok", summary.not_ok},
            {"groups", groups},
            {"logs", json(std::vector<std::string>(written.begin(), written.end()))},
            {"database", "results.db"}};
  write_atomically(root / "summary.json", s.dump(2) + "\n");
  summary.text = table.str();
  write_atomically(root / "summary.md", summary.text);
  return summary;
}

ResultsSummary merge_results(const std::string& out_dir, const std::vector<std::string>& inputs) {
  if (inputs.empty()) throw std::invalid_argument("merge: expected at least one input folder");
  const fs::path root(out_dir);
  fs::create_directories(root / "trials");
  bool have_experiment = fs::is_regular_file(root / "experiment.json");
  for (const std::string& in : inputs) {
    const fs::path src(in);
    if (!fs::is_directory(src / "trials")) {
      throw std::invalid_argument("merge: " + in + " is not a result folder (no trials/ in it)");
    }
    if (!have_experiment && fs::is_regular_file(src / "experiment.json")) {
      fs::copy_file(src / "experiment.json", root / "experiment.json",
                    fs::copy_options::overwrite_existing);
      have_experiment = true;
    }
    for (const TrialRecord& r : load_trial_records(in)) {
      const fs::path dst = root / "trials" / fs::path(r.dir).filename();
      if (fs::is_regular_file(dst / "status.json")) {
        if (read_json(dst / "trial.json") != r.trial) {
          throw std::runtime_error("merge: trial " + dst.filename().string() + " in " + in +
                                   " differs from the one already merged (same id, other "
                                   "settings)");
        }
        continue;
      }
      const fs::path tmp = root / "trials" / ("." + dst.filename().string() + ".tmp");
      fs::remove_all(tmp);
      fs::copy(r.dir, tmp, fs::copy_options::recursive);
      fs::remove_all(dst);
      fs::rename(tmp, dst);
    }
  }
  return write_results(out_dir);
}

}  // namespace backhoe
