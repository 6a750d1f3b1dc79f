#include "bench/experiment/experiment_runner.h"

#include <fcntl.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <sys/types.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <csignal>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <thread>

#include "bench/experiment/eta.h"
#include "bench/experiment/stage_timing.h"
#include "bench/results/experiment_identity.h"
#include "bench/results/results_writer.h"
#include "bench/trial/perturbation_json.h"
#include "core/io/atomic_write.h"
#include "core/io/folder_lock.h"

namespace fs = std::filesystem;

namespace backhoe {
namespace {

using json = nlohmann::json;

// The signal that interrupted the runner (SIGINT, SIGTERM), 0 while none has.
std::atomic<int> g_signal{0};
extern "C" void on_interrupt(int sig) { g_signal = sig; }

// The child's budget flags (none without a budget, so older experiments run as before).
void append_budget_args(const PlanningBudget& budget, std::vector<std::string>* args) {
  if (budget.checks > 0)
    args->insert(args->end(), {"--check-limit", std::to_string(budget.checks)});
  if (budget.cpu_s > 0.0)
    args->insert(args->end(), {"--cpu-time-limit", number_text(budget.cpu_s)});
}

std::vector<std::string> child_args(const ExperimentSpec& spec, const TrialSpec& t,
                                    const std::string& exe, const fs::path& dir,
                                    const std::string& slots_dir, const std::string& cache_dir) {
  std::vector<std::string> args = {exe,
                                   "run",
                                   "--scene",
                                   t.scene_file,
                                   "--planner",
                                   t.planner.name,
                                   "--seed",
                                   std::to_string(t.seed),
                                   "--out",
                                   dir.string(),
                                   "--time-limit",
                                   number_text(spec.time_limit_s),
                                   "--backend",
                                   to_text(t.collision.backend)};
  append_budget_args(spec.budget, &args);
  if (uses_map(t.collision.backend)) {
    args.insert(args.end(), {"--map-resolution", number_text(t.collision.map_resolution_m),
                             "--map-source", to_text(t.collision.map_source)});
    if (t.collision.scan_sweep_deg > 0.0) {
      args.insert(args.end(), {"--scan-sweep", number_text(t.collision.scan_sweep_deg),
                               "--scan-frames", std::to_string(t.collision.scan_frames)});
    }
    if (t.collision.goals == GoalSource::kPerceived) {
      args.insert(args.end(), {"--goals", to_text(t.collision.goals)});
    }
    if (t.collision.unknown != UnknownPolicy::kFree) {
      args.insert(args.end(), {"--unknown", to_text(t.collision.unknown)});
    }
    if (t.collision.in_loop_hz > 0.0) {
      args.insert(args.end(), {"--in-loop-hz", number_text(t.collision.in_loop_hz)});
      if (t.collision.monitor) args.push_back("--monitor");
    }
  }
  if (!spec.task.empty()) args.insert(args.end(), {"--task", spec.task});
  for (const auto& [k, v] : t.planner.params) args.insert(args.end(), {"--param", k + "=" + v});
  if (spec.perturbation.any()) {
    args.insert(args.end(), {"--perturbation", perturbation_to_json(spec.perturbation).dump()});
  }
  // The execution flags exist once the Bullet harness is in the build; only non-defaults are
  // passed so an experiment that does not ask for them runs either way.
  // Failed trials export their meshes (core/export); the slots folder bounds how many an
  // experiment writes, across its child processes.
  args.insert(args.end(), {"--failure-export-slots", slots_dir});
  // The trials of one scene content share its oracle voxel map (bench/trial/world_cache.h) in
  // the run folder.
  if (uses_map(t.collision.backend) && t.collision.map_source == MapSource::kOracle) {
    args.insert(args.end(), {"--world-cache", cache_dir});
  }
  if (t.hydraulics) args.push_back("--hydraulics");
  if (t.soil) args.push_back("--dig-pile");
  if (!spec.execute) args.push_back("--no-execute");
  return args;
}

void write_json_atomically(const fs::path& path, const json& j) {
  write_atomically(path, j.dump(2) + "\n");
}

std::string tail_of(const fs::path& file, size_t max_chars) {
  std::ifstream in(file, std::ios::binary);
  std::string s((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (s.size() > max_chars) s = "..." + s.substr(s.size() - max_chars);
  while (!s.empty() && (s.back() == '\n' || s.back() == '\r')) s.pop_back();
  return s;
}

struct Running {
  TrialSpec trial;
  pid_t pid = -1;
  std::chrono::steady_clock::time_point start;
  bool killed_for_time = false;
  json earlier_attempts = json::array();  ///< status.json of attempts ended by outside signals
};

pid_t launch(const ExperimentSpec& spec, const TrialSpec& t, const std::string& exe,
             const fs::path& dir) {
  const std::vector<std::string> args =
      child_args(spec, t, exe, dir, (dir.parent_path().parent_path() / "failure-slots").string(),
                 (dir.parent_path().parent_path() / "world-cache").string());
  std::vector<char*> argv;
  for (const std::string& a : args) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  const std::string log = (dir / "trial.log").string();
  const pid_t parent = getpid();
  const pid_t pid = fork();
  if (pid < 0) throw std::runtime_error("fork failed for trial " + t.id);
  if (pid == 0) {
    // Child: its own process group (a timeout kills everything it started), dies with the
    // runner, limits, output to the trial's log.
    setpgid(0, 0);
    prctl(PR_SET_PDEATHSIG, SIGKILL);
    if (getppid() != parent) _exit(127);
    signal(SIGINT, SIG_DFL);
    signal(SIGTERM, SIG_DFL);
#if !defined(__SANITIZE_ADDRESS__)
    // (AddressSanitizer reserves terabytes of address space, so RLIMIT_AS only applies in
    // uninstrumented builds.)
    if (spec.limits.memory_mb > 0.0) {
      const rlim_t bytes = static_cast<rlim_t>(spec.limits.memory_mb * 1024.0 * 1024.0);
      const rlimit as{bytes, bytes};
      setrlimit(RLIMIT_AS, &as);
    }
#endif
    const rlim_t cpu = static_cast<rlim_t>(std::ceil(spec.resolved_cpu_s()));
    const rlimit cpu_limit{cpu, cpu + 5};
    setrlimit(RLIMIT_CPU, &cpu_limit);
    const int fd = open(log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    if (fd >= 0) {
      dup2(fd, STDOUT_FILENO);
      dup2(fd, STDERR_FILENO);
      close(fd);
    }
    execv(argv[0], argv.data());
    _exit(127);
  }
  setpgid(pid, pid);
  return pid;
}

TrialOutcome outcome_of(int status, const rusage& usage, bool killed_for_time, double wall_s,
                        double cpu_limit_s, const fs::path& dir) {
  TrialOutcome o;
  const double cpu_s = static_cast<double>(usage.ru_utime.tv_sec + usage.ru_stime.tv_sec) +
                       1e-6 * static_cast<double>(usage.ru_utime.tv_usec + usage.ru_stime.tv_usec);
  o.wall_s = wall_s;
  o.cpu_s = cpu_s;
  o.max_rss_mb = static_cast<double>(usage.ru_maxrss) / 1024.0;
  const bool has_result = fs::is_regular_file(dir / "result.json");
  if (killed_for_time) {
    o.outcome = ProcessOutcome::kTimeout;
    o.signal = SIGKILL;
    o.message = "killed after the wall-clock limit";
  } else if (WIFSIGNALED(status)) {
    o.signal = WTERMSIG(status);
    // The kernel sends SIGKILL at the hard CPU limit (the soft one's SIGXCPU may be ignored).
    const bool cpu_limit = o.signal == SIGXCPU || (o.signal == SIGKILL && cpu_s >= cpu_limit_s);
    o.outcome = cpu_limit ? ProcessOutcome::kTimeout : ProcessOutcome::kCrashed;
    o.external_signal = !cpu_limit && is_external_signal(o.signal);
    o.message = std::string("terminated by signal ") + std::to_string(o.signal) + " (" +
                strsignal(o.signal) + ")" +
                (o.external_signal ? " from outside the trial; run again on resume" : "");
  } else {
    o.exit_code = WEXITSTATUS(status);
    if (o.exit_code == 0 && has_result) {
      o.outcome = ProcessOutcome::kOk;
    } else if (o.exit_code == 3) {
      o.outcome = ProcessOutcome::kOutOfMemory;
    } else if (o.exit_code == 2) {
      o.outcome = ProcessOutcome::kError;
    } else {
      o.outcome = ProcessOutcome::kCrashed;
    }
  }
  if (o.outcome != ProcessOutcome::kOk) {
    const std::string t = tail_of(dir / "trial.log", 600);
    o.message += (o.message.empty() ? "" : "; ") + t;
  }
  return o;
}

std::string duration_text(double s) {
  if (!std::isfinite(s) || s < 0) return "?";
  const int total = static_cast<int>(std::lround(s));
  std::ostringstream os;
  if (total >= 3600) os << total / 3600 << "h";
  if (total >= 60)
    os << std::setw(total >= 3600 ? 2 : 1) << std::setfill('0') << (total / 60) % 60 << "m";
  os << std::setw(total >= 60 ? 2 : 1) << std::setfill('0') << total % 60 << "s";
  return os.str();
}

// experiment.json: what the experiment is (its identity: `spec`, `spec_hash`), and when it
// first started (kept on resume).
json experiment_json(const ExperimentSpec& spec, size_t trials, const std::string& started_at,
                     const RunnerOptions& options) {
  const json identity = experiment_identity(spec);
  json j = {{"name", spec.name},
            {"started_at", started_at},
            {"description", spec.description},
            {"file", spec.source_path},
            {"trials", trials},
            {"time_limit_s", spec.time_limit_s},
            {"budget", {{"checks", spec.budget.checks}, {"cpu_s", spec.budget.cpu_s}}},
            {"wall_limit_s", spec.resolved_wall_s()},
            {"cpu_limit_s", spec.resolved_cpu_s()},
            {"memory_limit_mb", spec.limits.memory_mb},
            {"perturbation", perturbation_to_json(spec.perturbation)},
            {"spec", identity},
            {"spec_hash", spec_hash(identity)}};
  // A shard says which one it is (merge names the missing ones); a whole run and a merge do not.
  if (options.shard_n > 1) {
    j["shard"] = std::to_string(options.shard_k) + "/" + std::to_string(options.shard_n);
  }
  return j;
}

// The files and folders a runner writes into its result folder (what --restart removes; nothing
// else of the folder is touched).
const char* const kRunnerOutputs[] = {
    "trials",    "logs",        "results.db", "summary.md",    "summary.json", "experiment.json",
    "report.md", "report.html", "plots",      "failure-slots", "world-cache"};

// Refuses a folder that holds another experiment, naming what differs; returns the started_at
// to keep. A folder from before experiment identities is checked on the keys it has.
std::string check_identity(const fs::path& root, const json& now) {
  const std::optional<json> before = read_experiment_json(root);
  if (!before) {
    if (fs::is_directory(root / "trials") && !fs::is_empty(root / "trials")) {
      throw std::invalid_argument(
          "result folder " + root.string() +
          " has trials but no experiment.json, so what they ran cannot be checked; give another "
          "--out, or --restart to discard them");
    }
    return "";
  }
  const std::vector<std::string> diff = experiment_differences(*before, now);
  if (!diff.empty()) {
    throw std::invalid_argument(
        "result folder " + root.string() + " holds another experiment (" +
        (root / "experiment.json").string() + ", started " +
        before->value("started_at", std::string("?")) + ") than " + now.value("file", "") + ": " +
        join_differences(diff) +
        "; resuming would mix their results. Give another --out, or --restart to discard its "
        "trials and start over");
  }
  const auto it = before->find("started_at");
  return it != before->end() && it->is_string() ? it->get<std::string>() : "";
}

void write_experiment_json(const fs::path& root, const ExperimentSpec& spec, size_t trials,
                           std::string started_at, const RunnerOptions& options) {
  if (started_at.empty()) {
    const std::time_t now = std::time(nullptr);
    char buf[64];
    std::strftime(buf, sizeof(buf), "%Y-%m-%dT%H:%M:%S", std::gmtime(&now));
    started_at = buf;
  }
  write_json_atomically(root / "experiment.json",
                        experiment_json(spec, trials, started_at, options));
}

// trial.json: what the trial runs (the results writer groups and labels runs by it).
void write_trial_json(const fs::path& dir, const ExperimentSpec& spec, const TrialSpec& t) {
  json j = {{"index", t.index},
            {"id", t.id},
            {"experiment", spec.name},
            {"experiment_key", t.experiment_key},
            {"scene_file", t.scene_file},
            {"scene", t.scene_stem},
            {"planner", t.planner.name},
            {"planner_label", t.planner.label},
            {"params", t.planner.params},
            {"backend", to_text(t.collision.backend)},
            {"map_source", to_text(t.collision.map_source)},
            {"map_resolution_m", t.collision.map_resolution_m},
            {"scan_sweep_deg", t.collision.scan_sweep_deg},
            {"scan_frames", t.collision.scan_frames},
            {"goals", to_text(t.collision.goals)},
            {"hydraulics", t.hydraulics},
            {"dig", t.soil ? "soil" : "filled"},
            {"execute", spec.execute},
            {"seed", t.seed},
            {"time_limit_s", spec.time_limit_s},
            {"memory_limit_mb", spec.limits.memory_mb},
            {"wall_limit_s", spec.resolved_wall_s()},
            {"perturbation", perturbation_to_json(spec.perturbation)},
            {"args", child_args(spec, t, "backhoe-bench", "<trial folder>", "<slots folder>",
                                "<world cache folder>")}};
  if (t.collision.in_loop_hz > 0.0) {  // only where given
    j["in_loop_hz"] = t.collision.in_loop_hz;
    j["monitor"] = t.collision.monitor;
  }
  if (t.collision.unknown != UnknownPolicy::kFree) j["unknown"] = to_text(t.collision.unknown);
  write_json_atomically(dir / "trial.json", j);
}

void write_status_json(const fs::path& dir, const TrialOutcome& o, const json& earlier_attempts) {
  json j = {{"outcome", to_text(o.outcome)},
            {"exit_code", o.exit_code},
            {"signal", o.signal},
            {"wall_s", o.wall_s},
            {"cpu_s", o.cpu_s},
            {"max_rss_mb", o.max_rss_mb},
            {"message", o.message},
            {"external_signal", o.external_signal}};
  // Attempts ended from outside, oldest first: the first outcome stays on record.
  if (!earlier_attempts.empty()) j["earlier_attempts"] = earlier_attempts;
  write_json_atomically(dir / "status.json", j);
}

// Whether a trial folder's status.json says the trial finished (and is not to be run again),
// and the attempts to keep when it is run again.
// attempts.json keeps them while the trial runs again, so an interrupted retry loses none.
bool finished(const fs::path& dir, json* earlier_attempts) {
  const auto read = [](const fs::path& file) {
    std::ifstream in(file, std::ios::binary);
    return in ? json::parse(in, nullptr, false) : json();
  };
  const json kept = read(dir / "attempts.json");
  json earlier = kept.is_array() ? kept : json::array();
  *earlier_attempts = earlier;
  if (!fs::is_regular_file(dir / "status.json")) return false;
  json status = read(dir / "status.json");
  if (!status.is_object()) return false;  // unreadable: run it again
  if (!status.value("external_signal", false)) return true;
  status.erase("earlier_attempts");
  earlier.push_back(status);
  *earlier_attempts = earlier;
  return false;
}

// Trials still running when the experiment stops (interrupted): killed, and their trial.json
// removed so a resumed run starts them over.
void stop_unfinished(const std::vector<Running>& running, const fs::path& trials_dir) {
  std::error_code ec;
  for (const Running& r : running) {
    kill(-r.pid, SIGKILL);
    int status = 0;
    waitpid(r.pid, &status, 0);
    fs::remove(trials_dir / r.trial.id / "trial.json", ec);
  }
}

// The trials of this shard, counted without expanding them.
size_t trials_in_shard(const ExperimentSpec& spec, const RunnerOptions& options) {
  const size_t trial_count = spec.scene_files.size() * spec.collision.size() *
                             spec.hydraulics.size() * spec.dig.size() * spec.planners.size() *
                             spec.seeds.size();
  const size_t k0 = static_cast<size_t>(options.shard_k - 1);
  const size_t n = static_cast<size_t>(options.shard_n);
  return trial_count > k0 ? (trial_count - k0 + n - 1) / n : 0;
}

// Planning is bounded by phases x time limit per trial, shared among the jobs [s].
double planning_bound_s(const ExperimentSpec& spec, const RunnerOptions& options, size_t trials) {
  return static_cast<double>(trials) * 4.0 * spec.time_limit_s / static_cast<double>(options.jobs);
}

// Bad options, and a shard above kMaxTrialsUnforced without --force, before anything is built
// or run.
void check_options(const ExperimentSpec& spec, const RunnerOptions& options) {
  if (options.jobs < 1) {
    throw std::invalid_argument("--jobs " + std::to_string(options.jobs) + ": expected >= 1");
  }
  if (options.out_dir.empty()) throw std::invalid_argument("--out: expected a folder");
  const size_t here = trials_in_shard(spec, options);
  if (here > kMaxTrialsUnforced && !options.force) {
    throw std::invalid_argument(
        "experiment " + spec.name + ": " + std::to_string(here) +
        " trials here, estimated at up to " + duration_text(planning_bound_s(spec, options, here)) +
        " of planning (" + std::to_string(here) + " trials x 4 phases x " +
        number_text(spec.time_limit_s) + " s / " + std::to_string(options.jobs) +
        " jobs), above the cap of " + std::to_string(kMaxTrialsUnforced) +
        " trials; split it with --shard, or give --force to run it anyway");
  }
}

void create_folder(const fs::path& dir) {
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec || !fs::is_directory(dir)) {
    throw std::runtime_error("output folder " + dir.string() + " cannot be created");
  }
}

void warn_oversubscribed(const RunnerOptions& options, std::ostream& out) {
  const unsigned cores = std::thread::hardware_concurrency();
  if (cores > 0 && static_cast<unsigned>(options.jobs) > cores) {
    out << "warning: --jobs " << options.jobs << " is more than the " << cores
        << " cores of this machine; trials will share cores and their wall-clock limits may end "
           "them as timeouts\n";
  }
}

// The shard's trials that have not finished, in launch order, with the attempts of those that
// ended from outside and run again.
struct PendingTrials {
  std::vector<TrialSpec> trials;
  std::map<std::string, json> earlier;  ///< by trial id: attempts ended from outside
  size_t retried = 0;
};

PendingTrials pending_trials(const std::vector<TrialSpec>& mine, const fs::path& trials_dir,
                             const ExperimentSpec& spec) {
  PendingTrials p;
  for (const TrialSpec& t : mine) {
    json attempts = json::array();
    if (!finished(trials_dir / t.id, &attempts)) {
      p.trials.push_back(t);
      if (!attempts.empty()) {
        ++p.retried;
        p.earlier[t.id] = attempts;
      }
    }
  }
  p.trials = launch_order(std::move(p.trials), spec.seeds);  // bench/experiment/eta.h
  return p;
}

void print_plan(const ExperimentSpec& spec, const RunnerOptions& options, size_t all, size_t total,
                const PendingTrials& pending, std::ostream& out) {
  const size_t n = pending.trials.size();
  out << "experiment " << spec.name << ": " << all << " trials";
  if (options.shard_n > 1) out << ", shard " << options.shard_k << "/" << options.shard_n;
  out << " (" << total << " here), " << total - n << " already finished, running " << n << " with "
      << options.jobs << " job" << (options.jobs > 1 ? "s" : "") << " into " << options.out_dir
      << "\n";
  if (pending.retried) {
    out << pending.retried << " of them ended by a signal from outside the trial and run again "
        << "(their first outcome is kept in status.json's earlier_attempts)\n";
  }
  out << "estimate: at most " << duration_text(planning_bound_s(spec, options, n))
      << " of planning (" << n << " trials x 4 phases x " << number_text(spec.time_limit_s)
      << " s / " << options.jobs << " jobs); a trial is killed after "
      << number_text(spec.resolved_wall_s()) << " s\n";
  out.flush();
}

// SIGINT and SIGTERM set g_signal while it lives (the pool then stops); the old handlers come
// back after.
class InterruptHandlers {
 public:
  InterruptHandlers() {
    g_signal = 0;
    struct sigaction sa {};
    sa.sa_handler = on_interrupt;
    sigemptyset(&sa.sa_mask);
    sigaction(SIGINT, &sa, &old_int_);
    sigaction(SIGTERM, &sa, &old_term_);
  }
  ~InterruptHandlers() {
    sigaction(SIGINT, &old_int_, nullptr);
    sigaction(SIGTERM, &old_term_, nullptr);
  }
  InterruptHandlers(const InterruptHandlers&) = delete;
  InterruptHandlers& operator=(const InterruptHandlers&) = delete;

 private:
  struct sigaction old_int_ {};
  struct sigaction old_term_ {};
};

double seconds_since(std::chrono::steady_clock::time_point t) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count();
}

// The process pool: runs the pending trials `jobs` at a time, each a child process, and writes
// each one's status.json as it ends.
class TrialPool {
 public:
  TrialPool(const ExperimentSpec& spec, const RunnerOptions& options, fs::path trials_dir,
            PendingTrials pending, size_t total)
      : spec_(spec),
        options_(options),
        trials_dir_(std::move(trials_dir)),
        pending_(std::move(pending)),
        eta_(pending_.trials),
        total_(total),
        already_(total - pending_.trials.size()),
        bar_(options.progress_bar && isatty(STDERR_FILENO)) {}

  // Runs until every trial ended or a signal came (g_signal); then kills what still runs.
  void run(std::ostream& out) {
    t0_ = std::chrono::steady_clock::now();
    while (next_ < pending_.trials.size() || !running_.empty()) {
      if (g_signal) break;
      while (running_.size() < static_cast<size_t>(options_.jobs) &&
             next_ < pending_.trials.size()) {
        start(pending_.trials[next_++], out);
      }
      if (!reap(out)) std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    if (bar_) std::cerr << "\n";
    stop_unfinished(running_, trials_dir_);
  }

  size_t done() const { return done_; }
  size_t failures() const { return failures_; }
  double elapsed_s() const { return seconds_since(t0_); }

 private:
  void start(const TrialSpec& t, std::ostream& out) {
    std::error_code ec;
    const fs::path dir = trials_dir_ / t.id;
    fs::remove_all(dir, ec);  // a half-run trial from an interrupted run starts over
    fs::create_directories(dir);
    const auto it = pending_.earlier.find(t.id);
    if (it != pending_.earlier.end()) write_json_atomically(dir / "attempts.json", it->second);
    write_trial_json(dir, spec_, t);
    Running r{t, launch(spec_, t, options_.exe, dir), std::chrono::steady_clock::now()};
    if (it != pending_.earlier.end()) r.earlier_attempts = it->second;
    running_.push_back(std::move(r));
    draw("", out);
  }

  // Kills trials past the wall-clock limit and records those that ended; whether any did.
  bool reap(std::ostream& out) {
    bool any = false;
    for (size_t i = 0; i < running_.size();) {
      Running& r = running_[i];
      const double wall = seconds_since(r.start);
      if (!r.killed_for_time && wall > spec_.resolved_wall_s()) {
        kill(-r.pid, SIGKILL);
        r.killed_for_time = true;
      }
      int status = 0;
      rusage usage{};
      const pid_t w = wait4(r.pid, &status, WNOHANG, &usage);
      if (w != r.pid) {
        ++i;
        continue;
      }
      const fs::path dir = trials_dir_ / r.trial.id;
      kill(-r.pid, SIGKILL);  // anything the trial left running
      const TrialOutcome o =
          outcome_of(status, usage, r.killed_for_time, wall, spec_.resolved_cpu_s(), dir);
      write_status_json(dir, o, r.earlier_attempts);
      eta_.finished(r.trial, wall);
      ++done_;
      if (o.outcome != ProcessOutcome::kOk) ++failures_;
      draw(r.trial.id + ": " + to_text(o.outcome), out);
      running_.erase(running_.begin() + static_cast<long>(i));
      any = true;
    }
    return any;
  }

  void draw(const std::string& line, std::ostream& out) {
    std::vector<EtaEstimator::Running> in_flight;
    for (const Running& r : running_) in_flight.push_back({&r.trial, seconds_since(r.start)});
    const double left = eta_.left_s(elapsed_s(), in_flight);
    if (bar_) {
      const int width = 30;
      const int filled = total_ ? static_cast<int>(width * (already_ + done_) / total_) : width;
      std::cerr << "\r[" << std::string(filled, '#') << std::string(width - filled, '.') << "] "
                << already_ + done_ << "/" << total_ << " done, " << failures_ << " failed, "
                << running_.size() << " running, " << duration_text(left) << " left   "
                << std::flush;
    } else if (!line.empty()) {
      out << "[" << already_ + done_ << "/" << total_ << "] " << line << " (" << failures_
          << " failed so far, " << duration_text(left) << " left)\n"
          << std::flush;
    }
  }

  const ExperimentSpec& spec_;
  const RunnerOptions& options_;
  const fs::path trials_dir_;
  const PendingTrials pending_;
  EtaEstimator eta_;
  const size_t total_, already_;
  const bool bar_;
  std::chrono::steady_clock::time_point t0_;
  std::vector<Running> running_;
  size_t next_ = 0, done_ = 0, failures_ = 0;
};

}  // namespace

std::string to_text(ProcessOutcome outcome) {
  switch (outcome) {
    case ProcessOutcome::kOk:
      return "ok";
    case ProcessOutcome::kCrashed:
      return "crashed";
    case ProcessOutcome::kTimeout:
      return "timeout";
    case ProcessOutcome::kOutOfMemory:
      return "out_of_memory";
    case ProcessOutcome::kError:
      return "error";
  }
  return "?";
}

bool is_external_signal(int signal) {
  return signal == SIGKILL || signal == SIGTERM || signal == SIGINT || signal == SIGHUP ||
         signal == SIGQUIT || signal == SIGPIPE || signal == SIGUSR1 || signal == SIGUSR2;
}

int run_experiment(const ExperimentSpec& spec, const RunnerOptions& options, std::ostream& out) {
  check_options(spec, options);
  const fs::path root(options.out_dir);
  const fs::path trials_dir = root / "trials";
  create_folder(root);
  // One runner per folder: a second one would run every trial again and delete the first one's
  // trial folders in progress.
  const FolderLock lock(root, "result folder");
  if (options.restart) {
    std::error_code ec;
    for (const char* name : kRunnerOutputs) fs::remove_all(root / name, ec);
  }
  const std::vector<TrialSpec> all = expand_trials(spec);
  const std::vector<TrialSpec> mine = shard_trials(all, options.shard_k, options.shard_n);
  const std::string started_at =
      check_identity(root, experiment_json(spec, all.size(), "", options));
  warn_oversubscribed(options, out);
  create_folder(trials_dir);
  PendingTrials pending = pending_trials(mine, trials_dir, spec);
  write_experiment_json(root, spec, all.size(), started_at, options);
  print_plan(spec, options, all.size(), mine.size(), pending, out);

  int interrupted_by = 0;
  TrialPool pool(spec, options, trials_dir, std::move(pending), mine.size());
  {
    const InterruptHandlers handlers;
    pool.run(out);
    interrupted_by = g_signal;
  }
  const bool interrupted = interrupted_by != 0;
  // The world cache only saves the trials' CPU (a few MB per scene): gone once they are all run,
  // kept for a resumed run.
  if (!interrupted) {
    std::error_code ec;
    fs::remove_all(root / "world-cache", ec);
  }
  const double elapsed = pool.elapsed_s();
  const ResultsSummary summary = write_results(options.out_dir);
  out << (interrupted ? "interrupted" : "finished") << " after " << duration_text(elapsed) << ": "
      << pool.done() << " trials run now, " << pool.failures() << " did not end ok; "
      << summary.trials << " finished trials in " << root.string() << "\n"
      << summary.text << stage_timing_text(stage_timing(trials_dir));
  if (interrupted) {
    out << "resume with the same command; finished trials are kept\n";
    return interrupted_by == SIGTERM ? kExperimentSigterm : kExperimentSigint;
  }
  // Failures of the current run plus earlier ones, so a resumed run reports the same.
  return summary.not_ok ? kExperimentNotAllOk : kExperimentAllOk;
}

}  // namespace backhoe
