// piezotune: identify, simulate, tune, verify and export for piezocantilever control.
#include <cstdio>
#include <exception>
#include <iostream>

#include "command.hpp"
#include "piezotune/io/input_error.hpp"

int main(int argc, char** argv) {
  CLI::App root{"piezotune: identification, simulation and gain tuning for piezoelectric "
                "cantilever actuators (super-twisting observer + bounded adaptive backstepping)"};
  root.require_subcommand(1);
  root.set_version_flag("--version", std::string(PIEZOTUNE_VERSION));
  piezotune::app::CommandTable table;
  piezotune::app::RegisterGenerate(root, table);
  piezotune::app::RegisterSimulate(root, table);
  piezotune::app::RegisterExport(root, table);
  piezotune::app::RegisterIdentify(root, table);
  piezotune::app::RegisterValidate(root, table);
  piezotune::app::RegisterReport(root, table);
  piezotune::app::RegisterVerify(root, table);
  piezotune::app::RegisterTune(root, table);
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
      std::cerr << "piezotune " << command->get_name() << ": error: " << e.what() << "\n";
      return 2;
    } catch (const std::invalid_argument& e) {
      std::cerr << "piezotune " << command->get_name() << ": error: " << e.what() << "\n";
      return 2;
    } catch (const std::exception& e) {
      std::cerr << "piezotune " << command->get_name() << ": internal error: " << e.what() << "\n";
      return 3;
    }
  }
  return 2;
}
