#include "stardag/cli.hpp"

#include <mpi.h>

#include <CLI/CLI.hpp>
#include <filesystem>
#include <iostream>

#include "stardag/config.hpp"
#include "stardag/engine.hpp"
#include "stardag/error.hpp"
#include "stardag/ics.hpp"
#include "stardag/io/snapshot_writer.hpp"
#include "stardag/stop_signals.hpp"

namespace stardag {
namespace {

std::string version_text() {
  return fmt::format("stardag {} (git {})", STARDAG_VERSION, STARDAG_GIT_COMMIT);
}

std::string generators_help() {
  std::string text = "Problems and their parameters (--set NAME=VALUE):\n";
  for (const GeneratorSpec& g : generator_schema()) {
    text += fmt::format("  {:<9} {}\n", g.name, g.doc);
    for (const KeySpec& k : g.parameters)
      text += fmt::format("      {:<22} {} (default {})\n", k.path, k.doc,
                          k.default_value.empty() ? k.derived : k.default_value);
  }
  return text;
}

// `stardag ic PROBLEM --set n=32 -o file.hdf5`: the generator's parameters are the config's
// ics.* keys, so they are validated exactly as in a run config.
void write_ics(const std::string& problem, const std::vector<std::string>& sets,
               const std::string& output) {
  if (!find_generator(problem)) {
    std::string names;
    for (const GeneratorSpec& g : generator_schema())
      names += (names.empty() ? "" : ", ") + std::string(g.name);
    fail("unknown problem '{}': choose one of {}", problem, names);
  }
  std::vector<std::string> overrides;
  for (const std::string& s : sets) overrides.push_back(s.find('.') < s.find('=') ? s : "ics." + s);
  Config config = Config::from_yaml(fmt::format("ics: {{generator: {}}}", problem),
                                    "stardag ic " + problem, overrides);
  resolve_generator_defaults(config);
  Snapshot snapshot = generate_ics(config);
  std::filesystem::path path(output);
  if (path.has_parent_path()) std::filesystem::create_directories(path.parent_path());
  io::SnapshotOptions options;
  options.parameters = config.resolved_flat();
  // The file holds the gas as generated; a run from it displaces it (ics.symmetry_breaking),
  // which it would not do for a file that says its gas was displaced already.
  options.parameters["ics.symmetry_breaking"] = "0";
  io::write_snapshot(output, snapshot, options);
  int rank = 0;
  MPI_Comm_rank(MPI_COMM_WORLD, &rank);
  if (rank == 0)
    fmt::print("stardag: wrote {} particles of problem '{}' to {}\n", snapshot.particles.total(),
               problem, output);
}

}  // namespace

int command_line(int argc, char** argv, std::string& error) {
  CLI::App app{"stardag: cosmological tree/SPH simulations as task graphs", "stardag"};
  app.set_version_flag("--version", version_text());
  app.require_subcommand(1);

  RunOptions run_options;
  CLI::App* run_cmd = app.add_subcommand("run", "run a simulation from a YAML config");
  run_cmd->add_option("config", run_options.config_path, "YAML configuration file")->required();
  run_cmd
      ->add_option("--threads", run_options.threads,
                   "worker threads per rank (default: the cores available)")
      ->check(CLI::Validator(
          [](std::string& value) -> std::string {
            if (value.empty() || value.find_first_not_of("0123456789") != std::string::npos ||
                std::stoll(value) < 1 || std::stoll(value) > 1 << 16)
              return "must be a whole number of threads >= 1, got '" + value + "'";
            return "";
          },
          "N >= 1"));
  run_cmd->add_option("--set", run_options.overrides,
                      "override a config key, SECTION.KEY=VALUE (repeatable)");
  run_cmd->add_flag("--restart", run_options.restart, "continue from the latest restart files");
  run_cmd->add_flag("--overwrite", run_options.overwrite,
                    "replace an earlier run's files in output.directory (output.overwrite)");

  std::string problem, ic_output;
  std::vector<std::string> ic_sets;
  CLI::App* ic_cmd = app.add_subcommand("ic", "write built-in initial conditions");
  ic_cmd->add_option("problem", problem, "uniform, sod, sedov, evrard, gresho or plummer")
      ->required();
  ic_cmd->add_option("--set", ic_sets, "problem parameter NAME=VALUE (repeatable)");
  ic_cmd->add_option("-o,--output", ic_output, "output HDF5 file")->required();
  ic_cmd->footer(generators_help());

  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    error = fmt::format("stardag: error: {} (see stardag --help)", e.what());
    return 2;
  }

  try {
    if (*run_cmd) run(run_options);
    if (*ic_cmd) write_ics(problem, ic_sets, ic_output);
  } catch (const Error& e) {
    error = fmt::format("stardag: error: {}", e.what());
    return 1;
  } catch (const Stopped& e) {
    error = e.what();
    return 128 + e.signal();
  }
  return 0;
}

}  // namespace stardag
