// piezotune: identify, simulate, tune, verify and export for piezocantilever control.
#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <exception>
#include <iostream>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "command.hpp"
#include "piezotune/error.hpp"
#include "piezotune/sim/cluster.hpp"

namespace {

// Levenshtein distance, for "did you mean" suggestions.
std::size_t Distance(const std::string& a, const std::string& b) {
  std::vector<std::size_t> row(b.size() + 1);
  for (std::size_t j = 0; j <= b.size(); ++j) row[j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i) {
    std::size_t diagonal = row[0];
    row[0] = i;
    for (std::size_t j = 1; j <= b.size(); ++j) {
      const std::size_t above = row[j];
      row[j] = std::min({row[j] + 1, row[j - 1] + 1, diagonal + (a[i - 1] == b[j - 1] ? 0 : 1)});
      diagonal = above;
    }
  }
  return row[b.size()];
}

std::string Nearest(const std::string& word, const std::vector<std::string>& choices) {
  std::string best;
  std::size_t best_distance = std::max<std::size_t>(3, word.size() / 3) + 1;
  for (const std::string& c : choices) {
    const std::size_t d = Distance(word, c);
    if (d < best_distance) {
      best_distance = d;
      best = c;
    }
  }
  return best;
}

// Names a mistyped command or option before CLI11 sees it, so that "identify --dat x"
// says that --dat is unknown (and suggests --data) instead of "--data is required".
// Returns the message, or "" if every word is known.
std::string UnknownWord(CLI::App& root, int argc, char** argv) {
  if (argc < 2 || argv[1][0] == '-') return "";
  const std::string name = argv[1];
  std::vector<std::string> commands;
  CLI::App* command = nullptr;
  for (CLI::App* sub : root.get_subcommands({})) {
    commands.push_back(sub->get_name());
    if (sub->get_name() == name) command = sub;
  }
  if (!command) {
    const std::string near = Nearest(name, commands);
    return "unknown command '" + name + "'" +
           (near.empty() ? "" : "; did you mean '" + near + "'?");
  }
  std::vector<std::string> options{"--help"};
  for (const CLI::Option* option : command->get_options({}))
    for (const std::string& long_name : option->get_lnames()) options.push_back("--" + long_name);
  for (int i = 2; i < argc; ++i) {
    const std::string word = argv[i];
    if (word == "--") break;
    if (word.size() < 3 || word.compare(0, 2, "--") != 0) continue;
    const std::string option = word.substr(0, word.find('='));
    if (std::find(options.begin(), options.end(), option) != options.end()) continue;
    const std::string near = Nearest(option, options);
    return "unknown option " + option + " for '" + name + "'" +
           (near.empty() ? "" : "; did you mean " + near + "?");
  }
  return "";
}

// In an MPI job only rank 0 prints: the other ranks' stdout and stderr go to /dev/null,
// and an error on one of them is written to the stderr it had (KeepErrorStream).
int g_error_fd = 2;

void KeepErrorStream() {
  if (piezotune::cluster::IsOutputRank()) return;
  g_error_fd = ::fcntl(2, F_DUPFD_CLOEXEC, 3);  // not inherited by gnuplot or chromium
  if (g_error_fd < 0) g_error_fd = 2;
  std::fflush(stdout);
  std::fflush(stderr);
  if (!std::freopen("/dev/null", "w", stdout) || !std::freopen("/dev/null", "w", stderr))
    g_error_fd = 2;
}

// An error ends the command with `code`. In an MPI job it ends every rank (the others may
// be waiting in a batch, which would hang): rank 0 says why and aborts the job; another
// rank waits 2 s first, so that an error every rank sees (a bad input file) is said
// once, by rank 0, whose abort ends the waiting ranks.
int Fail(int code, const std::string& message) {
  const std::string line = message + "\n";
  if (piezotune::cluster::Size() == 1) {
    std::cerr << line;
    return code;
  }
  std::cout.flush();
  if (!piezotune::cluster::IsOutputRank()) {
    std::this_thread::sleep_for(std::chrono::seconds(2));
    const std::string ranked = "(rank " + std::to_string(piezotune::cluster::Rank()) + ") " + line;
    if (::write(g_error_fd, ranked.data(), ranked.size()) < 0) {
    }
  } else {
    std::cerr << line << std::flush;
  }
  piezotune::cluster::Abort(code);
}

}  // namespace

int main(int argc, char** argv) {
  // MPI, when started by mpirun or srun (sim/cluster.hpp); else a one-rank world.
  std::optional<piezotune::cluster::Session> session;
  try {
    session.emplace(&argc, &argv);
  } catch (const std::exception& e) {
    std::cerr << "piezotune: error: " << e.what() << "\n";
    return 2;
  }
  KeepErrorStream();
  CLI::App root{
      "piezotune: identification, simulation and gain tuning for piezoelectric "
      "cantilever actuators (super-twisting observer + bounded adaptive backstepping)"};
  root.require_subcommand(1);
  root.set_version_flag("--version", std::string(PIEZOTUNE_VERSION));
  piezotune::app::CommandTable table;
  piezotune::app::RegisterGenerate(root, table);
  piezotune::app::RegisterSimulate(root, table);
  piezotune::app::RegisterExport(root, table);
  piezotune::app::RegisterIdentify(root, table);
  piezotune::app::RegisterValidate(root, table);
  piezotune::app::RegisterFrf(root, table);
  piezotune::app::RegisterReport(root, table);
  piezotune::app::RegisterVerify(root, table);
  piezotune::app::RegisterSpec(root, table);
  piezotune::app::RegisterTune(root, table);
  if (const std::string unknown = UnknownWord(root, argc, argv); !unknown.empty()) {
    std::cerr << "piezotune: error: " << unknown << " (see --help)\n";
    return 2;
  }
  try {
    root.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return root.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return root.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return root.exit(e);
  } catch (const CLI::ParseError& e) {
    std::cerr << "piezotune: error: " << e.what() << " (see --help)\n";
    return 2;
  }
  for (const auto& [command, run] : table) {
    if (!command->parsed()) continue;
    try {
      return run();
    } catch (const piezotune::InputError& e) {
      return Fail(
          2, "piezotune " + command->get_name() + ": error: " + piezotune::app::FlagMessage(e));
    } catch (const std::exception& e) {
      return Fail(3, "piezotune " + command->get_name() + ": internal error: " + e.what());
    }
  }
  return 2;
}
