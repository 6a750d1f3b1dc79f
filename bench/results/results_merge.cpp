// `merge`: the finished trial folders of several result folders (shards) in one, then its results.
#include <filesystem>
#include <optional>
#include <stdexcept>

#include "bench/results/experiment_identity.h"
#include "bench/results/ompl_log.h"
#include "bench/results/results_writer.h"
#include "core/io/atomic_write.h"
#include "core/io/folder_lock.h"

namespace fs = std::filesystem;

namespace backhoe {

ResultsSummary merge_results(const std::string& out_dir, const std::vector<std::string>& inputs) {
  if (inputs.empty()) throw std::invalid_argument("merge: expected at least one input folder");
  const fs::path root(out_dir);
  // Every input (and a merged folder merged into again) must be the same experiment: its
  // identity (experiment_identity.h) is checked before anything is copied.
  std::optional<nlohmann::json> experiment;
  std::string experiment_from;
  const auto check_same = [&](const fs::path& folder, bool required) {
    const std::optional<nlohmann::json> e = read_experiment_json(folder);
    if (!e) {
      if (required) {
        throw std::invalid_argument("merge: " + folder.string() +
                                    " has no experiment.json, so its experiment cannot be checked");
      }
      return;
    }
    if (!experiment) {
      experiment = e;
      experiment_from = folder.string();
      return;
    }
    const std::vector<std::string> diff = experiment_differences(*experiment, *e);
    if (!diff.empty()) {
      throw std::invalid_argument("merge: " + folder.string() + " holds another experiment than " +
                                  experiment_from + ": " + join_differences(diff));
    }
  };
  for (const std::string& in : inputs) {
    if (!fs::is_directory(fs::path(in) / "trials")) {
      throw std::invalid_argument("merge: " + in + " is not a result folder (no trials/ in it)");
    }
    check_same(in, true);
  }
  if (fs::exists(root)) check_same(root, false);
  // The trials of every input (and of a folder merged into again) must agree on their
  // experiments' properties and planner names (group_ompl_experiments throws naming the two
  // trials and the property): checked before anything is copied, so a refused merge leaves the
  // output folder as it was.
  {
    std::vector<TrialRecord> all;
    if (fs::is_directory(root / "trials")) all = load_trial_records(out_dir);
    for (const std::string& in : inputs) {
      for (TrialRecord& r : load_trial_records(in)) all.push_back(std::move(r));
    }
    group_ompl_experiments(all, experiment.value_or(nlohmann::json::object()));
  }
  fs::create_directories(root);
  const FolderLock lock(root, "merge: result folder");
  fs::create_directories(root / "trials");
  if (experiment && !fs::is_regular_file(root / "experiment.json")) {
    nlohmann::json merged = *experiment;
    merged.erase("shard");  // the merged folder is the whole experiment, or part of it
    write_atomically(root / "experiment.json", merged.dump(2) + "\n");
  }
  for (const std::string& in : inputs) {
    for (const TrialRecord& r : load_trial_records(in)) {
      const fs::path dst = root / "trials" / fs::path(r.dir).filename();
      if (fs::is_regular_file(dst / "status.json")) {
        if (read_json_file(dst / "trial.json") != r.trial) {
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
