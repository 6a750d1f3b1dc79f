#include "bench/results/results_db.h"

#include <sqlite3.h>

#include <algorithm>
#include <cmath>
#include <set>
#include <stdexcept>

namespace fs = std::filesystem;

namespace backhoe {
namespace {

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

// OMPL's schema, as ompl_benchmark_statistics.py creates it, and the enums.
void create_schema(Db* db) {
  db->exec(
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
  // Ours: which trial folder a run came from, in a table of its own (Planner Arena offers every
  // runs column after the first three as a numeric attribute to plot).
  db->exec(
      "CREATE TABLE runTrials (runid INTEGER PRIMARY KEY, trial TEXT NOT NULL, FOREIGN KEY "
      "(runid) REFERENCES runs(id) ON DELETE CASCADE)");
  for (const auto& [name, values] :
       std::vector<std::pair<std::string, const std::vector<std::string>*>>{
           {"status", &status_enum_values()}, {"failure_mode", &failure_mode_enum_values()}}) {
    for (size_t i = 0; i < values->size(); ++i) {
      sqlite3_stmt* s = db->prepare("INSERT INTO enums VALUES (?,?,?)");
      sqlite3_bind_text(s, 1, name.c_str(), -1, SQLITE_TRANSIENT);
      sqlite3_bind_int(s, 2, static_cast<int>(i));
      sqlite3_bind_text(s, 3, (*values)[i].c_str(), -1, SQLITE_TRANSIENT);
      db->step(s);
    }
  }
}

// One experiments row (its properties as columns, added on first use); returns its id.
int64_t insert_experiment(Db* db, const OmplLogExperiment& e, const std::string& host,
                          const std::string& date, std::set<std::string>* exp_columns) {
  std::vector<std::string> cols = {"name",     "totaltime", "timelimit", "memorylimit",
                                   "runcount", "version",   "hostname",  "cpuinfo",
                                   "date",     "seed",      "setup"};
  for (const auto& p : e.properties) {
    const std::string c = experiment_column(p[0]);
    if (exp_columns->insert(c).second) {
      db->exec("ALTER TABLE experiments ADD " + quote(c) + " " + p[1]);
    }
    cols.push_back(c);
  }
  std::string sql = "INSERT INTO experiments (";
  for (size_t i = 0; i < cols.size(); ++i) sql += (i ? "," : "") + quote(cols[i]);
  sql += ") VALUES (?";
  for (size_t i = 1; i < cols.size(); ++i) sql += ",?";
  sql += ")";
  sqlite3_stmt* s = db->prepare(sql);
  const std::string version = "backhoe-bench " + e.version;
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
  db->step(s);
  return db->last_id();
}

// The plannerConfigs row of `p` (one per name and settings, shared across experiments).
int64_t planner_config_id(Db* db, const OmplLogPlanner& p) {
  // The settings text exactly as the statistics script builds it from the .log.
  std::string settings;
  for (const auto& [k, v] : p.common) settings += k + " = " + v + "\n;";
  sqlite3_stmt* q = db->prepare("SELECT id FROM plannerConfigs WHERE (name=? AND settings=?)");
  sqlite3_bind_text(q, 1, p.name.c_str(), -1, SQLITE_TRANSIENT);
  sqlite3_bind_text(q, 2, settings.c_str(), -1, SQLITE_TRANSIENT);
  const bool found = sqlite3_step(q) == SQLITE_ROW;
  const int64_t id = found ? sqlite3_column_int64(q, 0) : -1;
  sqlite3_finalize(q);
  if (found) return id;
  sqlite3_stmt* ins = db->prepare("INSERT INTO plannerConfigs VALUES (?,?,?)");
  sqlite3_bind_null(ins, 1);
  sqlite3_bind_text(ins, 2, p.name.c_str(), -1, SQLITE_TRANSIENT);
  sqlite3_bind_text(ins, 3, settings.c_str(), -1, SQLITE_TRANSIENT);
  db->step(ins);
  return db->last_id();
}

// The runs of one planner in one experiment (their properties as columns, added on first use).
void insert_runs(Db* db, int64_t experiment_id, int64_t planner_id, const OmplLogPlanner& p,
                 std::set<std::string>* run_columns) {
  std::vector<std::string> names(p.property_names.begin(), p.property_names.end());
  std::vector<std::string> columns, types;
  for (const std::string& n : names) {
    std::string type;
    const std::string c = run_column(n, &type);
    if (run_columns->insert(c).second) db->exec("ALTER TABLE runs ADD " + quote(c) + " " + type);
    columns.push_back(c);
    types.push_back(type);
  }
  std::string sql_run = "INSERT INTO runs (experimentid, plannerid";
  for (const auto& c : columns) sql_run += "," + quote(c);
  sql_run += ") VALUES (?,?";
  for (size_t i = 0; i < columns.size(); ++i) sql_run += ",?";
  sql_run += ")";
  for (size_t r = 0; r < p.runs.size(); ++r) {
    sqlite3_stmt* ins = db->prepare(sql_run);
    sqlite3_bind_int64(ins, 1, experiment_id);
    sqlite3_bind_int64(ins, 2, planner_id);
    for (size_t i = 0; i < names.size(); ++i) {
      const int at = static_cast<int>(3 + i);
      const auto it = p.runs[r].find(names[i]);
      // A property another run of the planner has: 0, as for a stage never reached.
      const double v = it == p.runs[r].end() ? 0.0 : it->second.value.value_or(0.0);
      if (types[i] == "REAL") {
        sqlite3_bind_double(ins, at, v);
      } else {
        sqlite3_bind_int64(ins, at, std::llround(v));
      }
    }
    db->step(ins);
    sqlite3_stmt* trial = db->prepare("INSERT INTO runTrials VALUES (?,?)");
    sqlite3_bind_int64(trial, 1, db->last_id());
    sqlite3_bind_text(trial, 2, p.trial_ids[r].c_str(), -1, SQLITE_TRANSIENT);
    db->step(trial);
  }
}

}  // namespace

void write_results_database(const fs::path& path, const std::vector<OmplLogExperiment>& experiments,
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
    create_schema(&db);
    std::set<std::string> exp_columns, run_columns;
    for (const OmplLogExperiment& e : experiments) {
      const int64_t experiment_id = insert_experiment(&db, e, host, date, &exp_columns);
      for (const OmplLogPlanner& p : e.planners) {
        insert_runs(&db, experiment_id, planner_config_id(&db, p), p, &run_columns);
      }
    }
    db.exec("COMMIT");
  }
  fs::rename(tmp, path);
  guard.renamed = true;
}

}  // namespace backhoe
