// The experiment runner end to end through the CLI: OMPL .log grammar (against a genuine OMPL
// 1.5 log in tests/data), the database in OMPL's schema, misbehaving planners recorded while the
// other trials complete, resume after a kill, shard + merge. Tiny experiments: the interpolation
// planner on tests/data/scenes/runner_tiny.yaml, two seeds, and the fake planners
// BACKHOE_TEST_PLANNERS=1 registers.
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <sqlite3.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "tests/support/run_command.h"

namespace fs = std::filesystem;
using ::testing::HasSubstr;
using json = nlohmann::json;

namespace {

const std::string kExe = BACKHOE_BENCH_EXE;
const std::string kData = BACKHOE_TEST_DATA_DIR;

struct CliRun {
  int status = -1;
  std::string output;
};

// Runs the CLI with the fake planners enabled; output is stdout + stderr.
CliRun cli(const std::string& args) {
  const backhoe::testing::CommandOutput out =
      backhoe::testing::run_backhoe_bench(args, "BACKHOE_TEST_PLANNERS=1 ");
  CliRun r;
  r.output = out.text;
  r.status = out.exit_code;
  return r;
}

fs::path temp_dir(const std::string& name) {
  const fs::path d = fs::temp_directory_path() /
                     ("backhoe_experiment_test_" + std::to_string(getpid()) + "_" + name);
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

fs::path write_experiment(const fs::path& dir, const std::string& name, const std::string& planners,
                          const std::string& extra = "", const std::string& seeds = "[1, 2]") {
  const fs::path file = dir / (name + ".yaml");
  std::ofstream(file) << "name: " << name << "\n"
                      << "scenes: [" << kData << "/scenes/runner_tiny.yaml]\n"
                      << "planners: " << planners << "\n"
                      << "seeds: " << seeds << "\n"
                      << "time_limit: 1\n"
                      << extra;
  return file;
}

// ---- a reader of OMPL's benchmark log, following ompl_benchmark_statistics.py line by line ----

struct LogPlanner {
  std::string name;
  std::vector<std::string> common;
  std::vector<std::string> properties;  // "name TYPE"
  std::vector<std::vector<std::string>> runs;
};
struct Log {
  std::string version_line;
  std::string experiment;
  std::vector<std::string> experiment_properties;
  std::vector<std::string> enums;
  std::vector<LogPlanner> planners;
};

std::vector<std::string> tokens(const std::string& line) {
  std::istringstream in(line);
  std::vector<std::string> out;
  std::string t;
  while (in >> t) out.push_back(t);
  return out;
}

// Throws std::runtime_error naming the line that breaks the grammar.
Log parse_log(const fs::path& file) {
  std::ifstream in(file);
  std::vector<std::string> lines;
  for (std::string l; std::getline(in, l);) lines.push_back(l);
  size_t i = 0;
  auto next = [&](const char* what) -> const std::string& {
    if (i >= lines.size()) throw std::runtime_error(std::string("end of file, expected ") + what);
    return lines[i++];
  };
  auto fail = [&](const std::string& what) {
    throw std::runtime_error(file.string() + ":" + std::to_string(i) + ": expected " + what +
                             ", got '" + (i ? lines[i - 1] : "") + "'");
  };
  Log log;
  if (tokens(lines.at(0)).size() >= 2 && tokens(lines[0])[1] == "version") {
    log.version_line = next("version");
  }
  auto t = tokens(next("Experiment"));
  if (t.size() < 2 || t[0] != "Experiment") fail("Experiment NAME");
  log.experiment = t.back();
  t = tokens(lines.at(i));
  if (t.size() >= 3 && t[t.size() - 2] == "experiment" && t.back() == "properties") {
    ++i;
    const int n = std::stoi(t[0]);
    for (int k = 0; k < n; ++k) {
      const std::string& l = next("experiment property");
      const auto eq = l.find(" = ");
      if (eq == std::string::npos || tokens(l.substr(0, eq)).size() < 2) {
        fail("'name TYPE = value'");
      }
      log.experiment_properties.push_back(l.substr(0, eq));
    }
  }
  if (tokens(next("Running on"))[0] != "Running") fail("Running on HOST");
  if (next("Starting at").rfind("Starting", 0) != 0) fail("Starting at DATE");
  if (next("<<<|").rfind("<<<|", 0) != 0) fail("<<<| (setup)");
  while (next("|>>>").rfind("|>>>", 0) != 0) {
  }
  if (lines.at(i).rfind("<<<|", 0) == 0) {
    ++i;
    while (next("|>>>").rfind("|>>>", 0) != 0) {
    }
  }
  auto ends = [&](const std::vector<std::string>& words) {
    const auto tk = tokens(next(words.back().c_str()));
    if (tk.size() < words.size() + 1) fail("... " + words.back());
    for (size_t k = 0; k < words.size(); ++k) {
      if (tk[tk.size() - words.size() + k] != words[k]) fail("... " + words.back());
    }
    std::stod(tk[0]);
  };
  ends({"is", "the", "random", "seed"});
  ends({"seconds", "per", "run"});
  ends({"MB", "per", "run"});
  t = tokens(lines.at(i));
  if (t.size() == 4 && t[1] == "runs" && t[3] == "planner") ++i;
  ends({"seconds", "spent", "to", "collect", "the", "data"});
  t = tokens(lines.at(i));
  if (t.size() >= 2 && t[t.size() - 2] == "enum") {
    ++i;
    for (int k = 0; k < std::stoi(t[0]); ++k) log.enums.push_back(next("enum"));
  }
  t = tokens(next("N planners"));
  if (t.size() != 2 || t[1] != "planners") fail("N planners");
  const int planners = std::stoi(t[0]);
  for (int p = 0; p < planners; ++p) {
    LogPlanner lp;
    lp.name = next("planner name");
    t = tokens(next("common properties"));
    if (t.size() != 3 || t[1] != "common") fail("N common properties");
    for (int k = 0; k < std::stoi(t[0]); ++k) lp.common.push_back(next("common property"));
    t = tokens(next("properties for each run"));
    if (t.size() != 5 || t[1] != "properties") fail("N properties for each run");
    for (int k = 0; k < std::stoi(t[0]); ++k) {
      const std::string& name = next("property");
      const auto tk = tokens(name);
      const std::set<std::string> types = {"REAL", "INTEGER", "BOOLEAN", "ENUM"};
      if (tk.size() < 2 || !types.count(tk.back())) fail("'name TYPE' with a known TYPE");
      lp.properties.push_back(name);
    }
    t = tokens(next("N runs"));
    if (t.size() != 2 || t[1] != "runs") fail("N runs");
    for (int r = 0; r < std::stoi(t[0]); ++r) {
      std::string l = next("run");
      std::vector<std::string> values;
      size_t pos = 0;
      for (size_t sep; (sep = l.find("; ", pos)) != std::string::npos; pos = sep + 2) {
        values.push_back(l.substr(pos, sep - pos));
      }
      if (pos != l.size() || values.size() != lp.properties.size()) {
        fail(std::to_string(lp.properties.size()) + " values each followed by '; '");
      }
      lp.runs.push_back(values);
    }
    const std::string& end = next(".");
    if (end != ".") {
      // Progress properties, as OMPL writes them for planners that report progress.
      t = tokens(end);
      if (t.size() < 5 || t[1] != "progress") fail(". or progress properties");
      for (int k = 0; k < std::stoi(t[0]); ++k) next("progress property");
      t = tokens(next("N runs"));
      for (int k = 0; k < std::stoi(t[0]); ++k) next("progress run");
      if (next(".") != ".") fail(".");
    }
    log.planners.push_back(lp);
  }
  if (i != lines.size()) fail("end of file");
  return log;
}

// ---- the database ----

struct Db {
  explicit Db(const fs::path& p) {
    EXPECT_EQ(sqlite3_open_v2(p.c_str(), &db, SQLITE_OPEN_READONLY, nullptr), SQLITE_OK);
  }
  ~Db() { sqlite3_close(db); }
  std::vector<std::vector<std::string>> query(const std::string& sql) {
    std::vector<std::vector<std::string>> rows;
    sqlite3_stmt* s = nullptr;
    if (sqlite3_prepare_v2(db, sql.c_str(), -1, &s, nullptr) != SQLITE_OK) {
      ADD_FAILURE() << sqlite3_errmsg(db) << " in " << sql;
      return rows;
    }
    while (sqlite3_step(s) == SQLITE_ROW) {
      std::vector<std::string> row;
      for (int c = 0; c < sqlite3_column_count(s); ++c) {
        const auto* text = sqlite3_column_text(s, c);
        row.push_back(text ? reinterpret_cast<const char*>(text) : "NULL");
      }
      rows.push_back(row);
    }
    sqlite3_finalize(s);
    return rows;
  }
  std::set<std::string> columns(const std::string& table) {
    std::set<std::string> out;
    for (const auto& row : query("PRAGMA table_info(" + table + ")")) out.insert(row[1]);
    return out;
  }
  sqlite3* db = nullptr;
};

// The rows that do not depend on timing, in trial order: what resume and merge must preserve.
std::vector<std::vector<std::string>> stable_rows(const fs::path& db_file) {
  Db db(db_file);
  return db.query(
      "SELECT e.name, p.name, p.settings, t.trial, r.trial_seed, r.solved, r.status, r.path_valid, "
      "r.graph_states, r.collision_checks, r.solution_length, r.solution_clearance, "
      "r.failure_mode FROM runs r JOIN runTrials t ON t.runid = r.id JOIN experiments e ON "
      "r.experimentid = e.id JOIN plannerConfigs p ON r.plannerid = p.id ORDER BY t.trial");
}

std::string outcome(const fs::path& out, const std::string& trial) {
  std::ifstream in(out / "trials" / trial / "status.json");
  return json::parse(in).value("outcome", "?");
}

// One uninterrupted run of a two-seed interpolation experiment, shared by the checks below
// (one test, so ctest's process per test does not repeat the run).
struct ExperimentTest {
  static void SetUpTestSuite() {
    dir_ = new fs::path(temp_dir("shared"));
    file_ = new fs::path(write_experiment(*dir_, "tiny", "[interpolation]"));
    const CliRun r = cli("experiment " + file_->string() + " --out " + (*dir_ / "full").string() +
                         " --jobs 2 --no-progress");
    ASSERT_EQ(r.status, 0) << r.output;
  }
  static void TearDownTestSuite() {
    fs::remove_all(*dir_);
    delete dir_;
    delete file_;
  }
  static void LogFollowsOmplGrammarWithEveryMetric();
  static void StatisticsScriptOfOmplReadsTheLog();
  static void DatabaseHasOmplSchema();
  static void ResumeAfterKillGivesTheSameDatabase();
  static void ShardThenMergeEqualsOneRun();
  static void ReportHasPlotsEmbedded();
  static fs::path* dir_;
  static fs::path* file_;
};
fs::path* ExperimentTest::dir_ = nullptr;
fs::path* ExperimentTest::file_ = nullptr;

TEST(LogGrammar, ReferenceLogOfOmplParses) {
  const Log ref = parse_log(fs::path(kData) / "ompl_reference.log");
  EXPECT_EQ(ref.experiment, "reference");
  EXPECT_EQ(ref.experiment_properties.size(), 2u);
  ASSERT_EQ(ref.planners.size(), 2u);
  EXPECT_EQ(ref.planners[0].name, "geometric_RRTConnect");
  EXPECT_EQ(ref.planners[0].runs.size(), 3u);
  EXPECT_THAT(ref.enums.at(0), HasSubstr("status|Unknown status|Invalid start"));
}

void ExperimentTest::LogFollowsOmplGrammarWithEveryMetric() {
  const fs::path log_file = *dir_ / "full" / "logs" / "runner_tiny_exact_ideal.log";
  ASSERT_TRUE(fs::is_regular_file(log_file));
  const Log log = parse_log(log_file);
  const Log ref = parse_log(fs::path(kData) / "ompl_reference.log");
  EXPECT_THAT(log.version_line, HasSubstr("backhoe-bench version"));
  EXPECT_EQ(log.experiment, "runner_tiny/exact/ideal");
  EXPECT_THAT(log.experiment_properties,
              ::testing::IsSupersetOf({"scene VARCHAR", "collision backend VARCHAR",
                                       "map source VARCHAR", "hydraulics BOOLEAN"}));
  // OMPL's status enum comes first with OMPL's wording.
  ASSERT_GE(log.enums.size(), 2u);
  EXPECT_EQ(log.enums[0].substr(0, 60), ref.enums[0].substr(0, 60));
  EXPECT_THAT(log.enums[1], HasSubstr("failure_mode|none|no plan|timeout|collision"));
  ASSERT_EQ(log.planners.size(), 1u);
  const LogPlanner& p = log.planners[0];
  EXPECT_EQ(p.name, "interpolation");
  EXPECT_EQ(p.runs.size(), 2u);
  for (const char* metric : {"time REAL",
                             "solved BOOLEAN",
                             "status ENUM",
                             "graph states INTEGER",
                             "solution length REAL",
                             "solution smoothness REAL",
                             "solution clearance REAL",
                             "collision checks INTEGER",
                             "perception time REAL",
                             "map iou REAL",
                             "max tilt violation REAL",
                             "tilt violation integral REAL",
                             "spill fraction REAL",
                             "delivered fraction REAL",
                             "tracking rms REAL",
                             "cycle time REAL",
                             "energy REAL",
                             "min clearance REAL",
                             "executed collision BOOLEAN",
                             "failure mode ENUM",
                             "carry time REAL",
                             "dig solved BOOLEAN",
                             "trial seed INTEGER"}) {
    EXPECT_THAT(p.properties, ::testing::Contains(metric));
  }
  // Properties sorted as OMPL sorts them.
  EXPECT_TRUE(std::is_sorted(p.properties.begin(), p.properties.end()));
  // The interpolation planner solves every phase of the default task.
  const auto solved = std::find(p.properties.begin(), p.properties.end(), "solved BOOLEAN");
  for (const auto& run : p.runs) EXPECT_EQ(run[solved - p.properties.begin()], "1");
}

void ExperimentTest::StatisticsScriptOfOmplReadsTheLog() {
  const char* candidates[] = {
      "/usr/share/ompl/ompl_benchmark_statistics.py", "/usr/bin/ompl_benchmark_statistics.py",
      "/usr/share/ompl/demos/ompl_benchmark_statistics.py", "/usr/bin/ompl_benchmark_statistics"};
  std::string script;
  for (const char* c : candidates) {
    if (fs::is_regular_file(c)) script = c;
  }
  if (script.empty()) {
    std::cout << "ompl_benchmark_statistics.py is not installed (Debian's ompl-demos): skipped\n";
    return;
  }
  const fs::path db = *dir_ / "from_script.db";
  const std::string cmd = "/usr/bin/python3 " + script + " " +
                          (*dir_ / "full" / "logs" / "runner_tiny_exact_ideal.log").string() +
                          " -d " + db.string() + " >/dev/null 2>&1";
  ASSERT_EQ(std::system(cmd.c_str()), 0);
  Db ours(*dir_ / "full" / "results.db"), theirs(db);
  for (const std::string& c : theirs.columns("runs")) {
    EXPECT_TRUE(ours.columns("runs").count(c)) << c;
  }
}

void ExperimentTest::DatabaseHasOmplSchema() {
  Db db(*dir_ / "full" / "results.db");
  std::set<std::string> tables;
  for (const auto& row : db.query("SELECT name FROM sqlite_master WHERE type='table'")) {
    tables.insert(row[0]);
  }
  EXPECT_THAT(tables, ::testing::IsSupersetOf(
                          {"experiments", "plannerConfigs", "enums", "runs", "progress"}));
  EXPECT_THAT(db.columns("experiments"),
              ::testing::IsSupersetOf({"id", "name", "totaltime", "timelimit", "memorylimit",
                                       "runcount", "version", "hostname", "cpuinfo", "date", "seed",
                                       "setup", "scene", "collisionbackend"}));
  EXPECT_THAT(db.columns("plannerConfigs"), ::testing::IsSupersetOf({"id", "name", "settings"}));
  EXPECT_THAT(db.columns("enums"), ::testing::IsSupersetOf({"name", "value", "description"}));
  EXPECT_THAT(db.columns("progress"), ::testing::IsSupersetOf({"runid", "time"}));
  EXPECT_THAT(db.columns("runs"),
              ::testing::IsSupersetOf({"id", "experimentid", "plannerid", "time", "solved",
                                       "status", "graph_states", "solution_length",
                                       "collision_checks", "spill_fraction", "failure_mode"}));
  EXPECT_THAT(db.columns("runTrials"), ::testing::IsSupersetOf({"runid", "trial"}));
  EXPECT_EQ(db.query("SELECT count(*) FROM runs")[0][0], "2");
  EXPECT_EQ(db.query("SELECT description FROM enums WHERE name='status' AND value=6")[0][0],
            "Exact solution");
  EXPECT_EQ(db.query("SELECT count(*) FROM runs WHERE status=6 AND solved=1")[0][0], "2");
  // The summary and the report exist too.
  EXPECT_TRUE(fs::is_regular_file(*dir_ / "full" / "summary.json"));
}

void ExperimentTest::ResumeAfterKillGivesTheSameDatabase() {
  const fs::path out = *dir_ / "resumed";
  // Start the run, kill the runner (SIGKILL) as soon as the first trial has finished.
  const pid_t pid = fork();
  if (pid == 0) {
    setenv("BACKHOE_TEST_PLANNERS", "1", 1);
    execl(kExe.c_str(), kExe.c_str(), "experiment", file_->c_str(), "--out", out.c_str(),
          "--no-progress", static_cast<char*>(nullptr));
    _exit(127);
  }
  const auto t0 = std::chrono::steady_clock::now();
  bool one_done = false;
  while (!one_done && std::chrono::steady_clock::now() - t0 < std::chrono::seconds(120)) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    if (fs::is_directory(out / "trials")) {
      for (const auto& e : fs::directory_iterator(out / "trials")) {
        if (fs::is_regular_file(e.path() / "status.json")) one_done = true;
      }
    }
  }
  kill(pid, SIGKILL);
  int status = 0;
  waitpid(pid, &status, 0);
  ASSERT_TRUE(one_done);
  const CliRun r =
      cli("experiment " + file_->string() + " --out " + out.string() + " --no-progress");
  ASSERT_EQ(r.status, 0) << r.output;
  EXPECT_THAT(r.output, HasSubstr("1 already finished"));
  EXPECT_EQ(stable_rows(out / "results.db"), stable_rows(*dir_ / "full" / "results.db"));
  // Running again does nothing and duplicates nothing.
  const CliRun again =
      cli("experiment " + file_->string() + " --out " + out.string() + " --no-progress");
  EXPECT_THAT(again.output, HasSubstr("2 already finished, running 0"));
  EXPECT_EQ(stable_rows(out / "results.db"), stable_rows(*dir_ / "full" / "results.db"));
}

void ExperimentTest::ShardThenMergeEqualsOneRun() {
  for (const char* k : {"1", "2"}) {
    const CliRun r = cli("experiment " + file_->string() + " --shard " + k + "/2 --out " +
                         (*dir_ / (std::string("shard") + k)).string() + " --no-progress");
    ASSERT_EQ(r.status, 0) << r.output;
    EXPECT_THAT(r.output, HasSubstr("(1 here)"));
  }
  const CliRun m = cli("merge --out " + (*dir_ / "merged").string() + " " +
                       (*dir_ / "shard1").string() + " " + (*dir_ / "shard2").string());
  ASSERT_EQ(m.status, 0) << m.output;
  EXPECT_EQ(stable_rows(*dir_ / "merged" / "results.db"),
            stable_rows(*dir_ / "full" / "results.db"));
  EXPECT_THAT(cli("experiment " + file_->string() + " --shard 3/2 --out /tmp/x").output,
              HasSubstr("--shard '3/2': expected K/N"));
}

void ExperimentTest::ReportHasPlotsEmbedded() {
  const CliRun r = cli("report " + (*dir_ / "full").string());
  ASSERT_EQ(r.status, 0) << r.output;
  std::ifstream in(*dir_ / "full" / "report.html");
  const std::string html((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  EXPECT_THAT(html, HasSubstr("data:image/png;base64,"));
  EXPECT_THAT(html, HasSubstr("Bucket angle over time"));
  EXPECT_TRUE(fs::is_regular_file(*dir_ / "full" / "report.md"));
  EXPECT_TRUE(fs::is_regular_file(*dir_ / "full" / "plots" / "time.png"));
  // One bucket-angle figure per experiment, drawn from the trial folders' trajectories, and a
  // failure page per experiment.
  const nlohmann::json plots =
      nlohmann::json::parse(std::ifstream(*dir_ / "full" / "plots" / "plots.json"));
  size_t buckets = 0;
  for (const auto& p : plots["plots"]) {
    const std::string file = p["file"].get<std::string>();
    if (file.rfind("bucket_angle_", 0) != 0) continue;
    ++buckets;
    EXPECT_TRUE(fs::is_regular_file(*dir_ / "full" / "plots" / file)) << file;
  }
  EXPECT_GE(buckets, 1u) << plots.dump();
  EXPECT_TRUE(fs::is_directory(*dir_ / "full" / "failures"));
  EXPECT_THAT(html, HasSubstr("href=\"failures/"));
}

TEST(Experiment, RunWritesOmplLogDatabaseReportAndResumesShardsMerges) {
  ExperimentTest::SetUpTestSuite();
  if (::testing::Test::HasFatalFailure()) return;
  {
    SCOPED_TRACE("LogFollowsOmplGrammarWithEveryMetric");
    ExperimentTest::LogFollowsOmplGrammarWithEveryMetric();
  }
  {
    SCOPED_TRACE("StatisticsScriptOfOmplReadsTheLog");
    ExperimentTest::StatisticsScriptOfOmplReadsTheLog();
  }
  {
    SCOPED_TRACE("DatabaseHasOmplSchema");
    ExperimentTest::DatabaseHasOmplSchema();
  }
  {
    SCOPED_TRACE("ResumeAfterKillGivesTheSameDatabase");
    ExperimentTest::ResumeAfterKillGivesTheSameDatabase();
  }
  {
    SCOPED_TRACE("ShardThenMergeEqualsOneRun");
    ExperimentTest::ShardThenMergeEqualsOneRun();
  }
  {
    SCOPED_TRACE("ReportHasPlotsEmbedded");
    ExperimentTest::ReportHasPlotsEmbedded();
  }
  ExperimentTest::TearDownTestSuite();
}

TEST(Experiment, CrashHangAndMemoryHogAreRecordedAndOthersComplete) {
  const fs::path dir = temp_dir("misbehaving");
  const fs::path file =
      write_experiment(dir, "bad", "[interpolation, test-crash, test-hang, test-memory]",
                       "limits: {wall_s: 12, memory_mb: 512}\n", "[1]");
  const CliRun r = cli("experiment " + file.string() + " --out " + (dir / "out").string() +
                       " --jobs 2 --no-progress");
  // Exit 1: every trial finished, three did not end ok (the documented status, issue 23).
  ASSERT_EQ(r.status, 1) << r.output;
  const fs::path out = dir / "out";
  for (const char* seed : {"s1"}) {
    const std::string prefix = "runner_tiny__exact__ideal__";
    EXPECT_EQ(outcome(out, prefix + "interpolation__" + seed), "ok");
    EXPECT_EQ(outcome(out, prefix + "test-crash__" + seed), "crashed");
    EXPECT_EQ(outcome(out, prefix + "test-hang__" + seed), "timeout");
#if !defined(__SANITIZE_ADDRESS__)
    EXPECT_EQ(outcome(out, prefix + "test-memory__" + seed), "out_of_memory");
#else
    EXPECT_EQ(outcome(out, prefix + "test-memory__" + seed), "timeout");
#endif
  }
  Db db(out / "results.db");
  EXPECT_EQ(db.query("SELECT count(*) FROM runs")[0][0], "4");
#if !defined(__SANITIZE_ADDRESS__)
  EXPECT_EQ(db.query("SELECT count(*) FROM runs WHERE status=7")[0][0], "2");  // Crash
  EXPECT_EQ(db.query("SELECT count(*) FROM runs WHERE status=4")[0][0], "1");  // Timeout
#else
  // Under AddressSanitizer the runner sets no RLIMIT_AS (the shadow memory needs terabytes of
  // address space): the memory hog runs into the wall-clock limit instead.
  EXPECT_EQ(db.query("SELECT count(*) FROM runs WHERE status=7")[0][0], "1");  // Crash
  EXPECT_EQ(db.query("SELECT count(*) FROM runs WHERE status=4")[0][0], "2");  // Timeout
#endif
  EXPECT_EQ(db.query("SELECT count(*) FROM runs WHERE solved=1")[0][0], "1");
  // A trial that never reached a stage records 0 / false there, never NULL: the crashed, hung
  // and out-of-memory trials too (ARCHITECTURE.md, "Metrics every trial records").
  EXPECT_EQ(db.query("SELECT count(*) FROM runs WHERE time IS NULL OR solution_length IS NULL OR "
                     "execution_success IS NULL OR tilt_violation_integral IS NULL OR "
                     "failure_mode IS NULL OR fill_factor IS NULL OR delivered_volume IS NULL OR "
                     "productivity IS NULL OR spill_fraction IS NULL")[0][0],
            "0");
  EXPECT_EQ(db.query("SELECT count(*) FROM runs WHERE solved=0 AND execution_success=0 AND "
                     "solution_length=0")[0][0],
            "3");
  // The process outcome decides the failure mode of a trial without a result: timeout (2) for
  // the hung one, no plan (1) for a crash.
  EXPECT_EQ(db.query("SELECT failure_mode FROM runs JOIN runTrials ON runid = id WHERE trial LIKE "
                     "'%test-hang%'")[0][0],
            "2");
  EXPECT_EQ(db.query("SELECT failure_mode FROM runs JOIN runTrials ON runid = id WHERE trial LIKE "
                     "'%test-crash%'")[0][0],
            "1");
  fs::remove_all(dir);
}

TEST(Experiment, BadFileNamesFileAndLine) {
  const fs::path dir = temp_dir("bad_input");
  const fs::path file = write_experiment(dir, "bad", "[interpolation, no-such-planner]");
  const CliRun r = cli("experiment " + file.string() + " --out " + (dir / "out").string());
  EXPECT_EQ(r.status, 2);
  EXPECT_THAT(r.output, HasSubstr(file.string() + ":3"));
  EXPECT_THAT(r.output, HasSubstr("unknown planner 'no-such-planner'"));
  EXPECT_FALSE(fs::exists(dir / "out" / "results.db"));
  const fs::path typo = write_experiment(dir, "typo", "[interpolation]", "time_limt: 2\n");
  EXPECT_THAT(cli("experiment " + typo.string()).output, HasSubstr("unknown key 'time_limt'"));
  // A map on the exact backend would be ignored: refused, naming the line.
  const fs::path map = write_experiment(dir, "map", "[interpolation]",
                                        "collision:\n  - {backend: exact, map: perceived}\n");
  const CliRun m = cli("experiment " + map.string() + " --out " + (dir / "map_out").string());
  EXPECT_EQ(m.status, 2);
  EXPECT_THAT(m.output, HasSubstr(map.string() + ":7"));
  EXPECT_THAT(m.output, HasSubstr("map 'perceived' with backend exact"));
  fs::remove_all(dir);
}

TEST(Experiment, DigIsAnAxisOfFilledAndSoilTrials) {
  const fs::path dir = temp_dir("dig_axis");
  const fs::path file = write_experiment(dir, "dig", "[interpolation]",
                                         "dig: [filled, soil]\nexecute: false\n", "[1]");
  const CliRun r =
      cli("experiment " + file.string() + " --out " + (dir / "out").string() + " --no-progress");
  ASSERT_EQ(r.status, 0) << r.output;
  std::map<std::string, json> trials;
  for (const auto& entry : fs::directory_iterator(dir / "out" / "trials")) {
    trials[entry.path().filename().string()] =
        json::parse(std::ifstream(entry.path() / "trial.json"));
  }
  ASSERT_EQ(trials.size(), 2u);
  const json& filled = trials.at("runner_tiny__exact__ideal__interpolation__s1");
  const json& soil = trials.at("runner_tiny__exact__ideal-soil__interpolation__s1");
  EXPECT_EQ(filled["dig"], "filled");
  EXPECT_EQ(soil["dig"], "soil");
  EXPECT_EQ(soil["experiment_key"], "runner_tiny/exact/ideal-soil");
  const auto has_flag = [](const json& t) {
    for (const auto& a : t["args"]) {
      if (a == "--dig-pile") return true;
    }
    return false;
  };
  EXPECT_FALSE(has_flag(filled));
  EXPECT_TRUE(has_flag(soil));
  const fs::path bad = write_experiment(dir, "bad_dig", "[interpolation]", "dig: [sand]\n");
  const CliRun b = cli("experiment " + bad.string() + " --out " + (dir / "bad").string());
  EXPECT_EQ(b.status, 2);
  EXPECT_THAT(b.output, HasSubstr(bad.string() + ":6"));
  EXPECT_THAT(b.output, HasSubstr("dig: 'sand', expected filled or soil"));
  fs::remove_all(dir);
}

}  // namespace
