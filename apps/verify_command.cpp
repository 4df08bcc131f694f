// piezotune verify: does a gain table meet its spec on a model? For users' CI: exit 0
// when every requirement holds, 1 when any fails, 2 on bad input.
#include <cmath>
#include <iostream>

#include "command.hpp"
#include "piezotune/report/verify.hpp"

namespace piezotune::app {

namespace {

struct VerifyCommandOptions {
  std::string model, gains, spec;
  bool json = false, quiet = false, margins = false, sensitivity = false;
  int threads = 0;
};

int RunVerify(const VerifyCommandOptions& o) {
  const ModelFile model = ReadModelForCommand(o.model, "verify");
  const GainTable table = ReadGainTable(o.gains);
  TuningSpec spec = ReadSpecFile(o.spec);
  const std::string delay_source = ApplyModelDelay(spec, model, o.model);
  report::VerifyOptions options;
  options.threads = o.threads;
  options.margins = o.margins;
  options.sensitivity = o.sensitivity;
  options.progress = ProgressForCommand(o.quiet);
  report::VerifyResult result = report::VerifyGainTable(model, o.model, table, spec, options);
  if (const std::string note = OtherModelNote(table, o.gains, o.model); !note.empty())
    result.notes.push_back(note);
  if (!delay_source.empty()) result.notes.push_back("measurement delay " + delay_source);
  if (!table.complete)
    result.notes.push_back(o.gains + " is marked incomplete (an interrupted tune)");

  if (o.json) {
    nlohmann::json j = report::VerifyToJson(result);
    j["model"] = o.model;
    j["gains"] = o.gains;
    j["spec"] = o.spec;
    std::cout << j.dump(2) << "\n";
  } else {
    std::cout << report::VerifyTable(result);
    for (const auto& c : result.robustness) {
      std::cout << c.column << ": worst error at "
                << (c.worst_plant.empty() ? "- (no run: every plant needs more than U)"
                                          : c.worst_plant)
                << "; feasibility bound " << c.feasibility.value("worst_bound_V", 0.0)
                << " V worst (" << c.feasibility.value("worst_bound_plant", "") << ")";
      if (std::isfinite(c.velocity_estimate_rms_percent))
        std::cout << "; observer RMS error " << c.position_estimate_rms_percent
                  << " % of the amplitude (x1), " << c.velocity_estimate_rms_percent
                  << " % of the peak rate (x2 against the mean velocity)";
      const auto& infeasible = c.feasibility.at("infeasible_plants");
      if (!infeasible.empty())
        std::cout << "; " << infeasible.size() << " plants above U "
                  << (c.feasibility.value("policy", "") == "exclude" ? "excluded"
                                                                     : "included (and failing)");
      std::cout << "\n";
      for (const auto& p : infeasible) {
        std::cout << "  " << p.at("plant").get<std::string>() << ": needs ";
        if (p.contains("needs_V"))  // a range other than +-U: the voltages it needs, low and high
          std::cout << "[" << p.at("needs_V")[0] << ", " << p.at("needs_V")[1] << "] V\n";
        else
          std::cout << p.at("bound_V").get<double>() << " V\n";
      }
    }
  }
  for (const std::string& note : result.notes)
    std::cerr << "piezotune verify: note: " << note << "\n";
  const auto failures = result.failures();
  std::cerr << "piezotune verify: " << (result.all_pass ? "PASS" : "FAIL") << ": " << o.gains
            << " against " << o.spec << " on " << o.model << ", "
            << result.rows.size() - failures.size() << " of " << result.rows.size()
            << " rows pass (worst case over " << result.plants << " plant"
            << (result.plants == 1 ? "" : "s") << " x " << result.delays << " delay"
            << (result.delays == 1 ? "" : "s") << " x " << result.noise_seeds << " noise seed"
            << (result.noise_seeds == 1 ? "" : "s") << ", " << result.scenarios << " runs, "
            << FormatDuration(result.seconds) << ", "
            << (result.seconds > 0 ? 1e-6 * static_cast<double>(result.samples) / result.seconds
                                   : 0.0)
            << " M samples/s)";
  if (!failures.empty()) {
    std::cerr << "; failing:";
    for (std::size_t i = 0; i < failures.size(); ++i)
      std::cerr << (i ? "," : "") << " " << failures[i]->column << "/" << failures[i]->requirement;
  }
  std::cerr << "\n";
  return result.all_pass ? 0 : 1;
}

}  // namespace

void RegisterVerify(CLI::App& root, CommandTable& table) {
  auto options = std::make_shared<VerifyCommandOptions>();
  CLI::App* c = root.add_subcommand(
      "verify",
      "Check every gain-table column against the spec's requirements over its robust set "
      "(exit 0 pass, 1 fail, 2 bad input)");
  AddModelOption(*c, options->model);
  AddGainsOption(*c, options->gains);
  AddSpecOption(*c, options->spec, "spec.json with the requirements and the robust set");
  c->add_flag("--json", options->json, "Print the rows as JSON instead of a table");
  c->add_flag("--margins", options->margins,
              "Also find every column's delay, gain, uncertainty and noise margins "
              "(docs/robust-tuning.md#margins)");
  c->add_flag("--sensitivity", options->sensitivity,
              "Also measure every column's sensitivity S and complementary sensitivity T by "
              "stepped sines over the robust set (docs/robust-tuning.md#sensitivity)");
  AddThreadsOption(*c, options->threads);
  AddQuietOption(*c, options->quiet);
  table[c] = [options] { return RunVerify(*options); };
}

}  // namespace piezotune::app
