// The binaries' common end: parse, run, and the error vocabulary as exit codes.
#include <sar/executive/commands.hpp>
#include <sar/geo/error.hpp>

#include <cmath>
#include <cstdlib>
#include <iostream>

namespace sar::executive {

CLI::Validator finite_number() {
  return CLI::Validator(
      [](std::string& text) {
        char* end = nullptr;
        const double v = std::strtod(text.c_str(), &end);
        if (end == text.c_str() || *end != '\0') return "'" + shown_in_message(text) + "' is not a number";
        if (!std::isfinite(v)) return "'" + shown_in_message(text) + "' is not a finite number";
        return std::string();
      },
      "FINITE");
}

int run_command_line(CLI::App& app, Action& action, int argc, char** argv) {
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : 2;
  }
  const std::string program = argc > 0 ? std::filesystem::path(argv[0]).filename().string() : "sar";
  try {
    return action ? action() : 0;
  } catch (const InputError& e) {
    std::cerr << program << ": error: " << e.what() << "\n";
    return 2;
  } catch (const std::filesystem::filesystem_error& e) {
    // A path the user gave that cannot be walked (a link loop, no permission): bad input.
    std::cerr << program << ": error: " << e.path1().string() << ": " << e.code().message() << "\n";
    return 2;
  } catch (const std::exception& e) {
    std::cerr << program << ": failed: " << e.what() << "\n";
    return 1;
  }
}

}  // namespace sar::executive
