// `backhoe-bench report DIR`: report.md and report.html of a result folder (bench/report).
#include <iostream>

#include "bench/cli/command.h"
#include "bench/report/report.h"

namespace backhoe::cli {
namespace {

class ReportCommand final : public Command {
 public:
  CLI::App* add(CLI::App& app) override {
    auto* cmd = app.add_subcommand("report", "Write report.md and report.html of a result folder");
    cmd->add_option("DIR", dir_,
                    "Result folder of `experiment` (or a committed one with "
                    "results.db or summary.json)")
        ->required();
    cmd->add_option("--seed", options_.seed,
                    "Seed of the bootstrap resamples (written into the report)")
        ->capture_default_str();
    cmd->add_option("--resamples", options_.resamples, "Bootstrap resamples per interval")
        ->capture_default_str()
        ->check(CLI::Range(size_t{100}, size_t{1000000}));
    return cmd;
  }
  int run() override { return run_report(dir_, std::cout, options_); }

 private:
  std::string dir_;
  ReportOptions options_;
};

}  // namespace

std::unique_ptr<Command> make_report_command() { return std::make_unique<ReportCommand>(); }

}  // namespace backhoe::cli
