// The `stagvio` command.
#include <CLI/CLI.hpp>
#include <exception>
#include <iostream>

#include "cli_util.hpp"
#include "commands.hpp"
#include "stagvio/core/status.hpp"
#include "stagvio/version.hpp"

int main(int argc, char** argv) {
  CLI::App app{"stagvio: visual-inertial odometry for dynamic scenes (STAG-VIO)"};
  app.set_version_flag("--version", std::string("stagvio ") + stagvio::kVersionString);
  app.require_subcommand(1);
  int exit_code = 0;
  stagvio::cli::registerDemoCommand(app, &exit_code);
  stagvio::cli::registerSimCommand(app, &exit_code);
  stagvio::cli::registerEvalCommand(app, &exit_code);
  stagvio::cli::registerRunCommand(app, &exit_code);
  stagvio::cli::registerDetectCommand(app, &exit_code);
  stagvio::cli::registerPromptsCommand(app, &exit_code);
  stagvio::cli::registerConfigCommand(app, &exit_code);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  } catch (const stagvio::cli::Interrupted& e) {
    std::cerr << "stagvio: " << e.what() << ": stopped; its partial outputs were removed, earlier results are kept\n";
    return 128 + e.signal();  // the shell's convention for a signal
  } catch (const stagvio::Error& e) {
    std::cerr << "stagvio: error: " << e.what() << '\n';
    return 1;
  } catch (const std::exception& e) {
    std::cerr << "stagvio: unexpected error: " << e.what() << '\n';
    return 2;
  }
  return exit_code;
}
