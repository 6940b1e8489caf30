// The fleet's test keys: scripts/fleet-keys (openssl), run from the copy embedded in the binary.
#include <sar/fleet/fleet.hpp>

#include <sar/geo/error.hpp>

#include <sys/wait.h>
#include <unistd.h>

#include <fstream>
#include <sstream>

namespace sar::fleet {

const char* fleet_keys_script();  // test_keys_script.cpp, generated

void make_test_keys(const std::filesystem::path& dir, int domain_id, const std::string& partition,
                    const std::vector<std::string>& vehicle_ids) {
  std::vector<std::string> args = {"/bin/bash", "-c", fleet_keys_script(), "fleet-keys", dir.string(),
                                   std::to_string(domain_id), partition};
  for (const auto& id : vehicle_ids) args.push_back(id);
  std::vector<char*> argv;
  for (auto& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  char log_name[] = "/tmp/sar-fleet-keys-XXXXXX";
  const int log = ::mkstemp(log_name);
  if (log < 0) throw RuntimeFault("fleet keys: no temporary file for the script's messages");
  const pid_t pid = ::fork();
  if (pid < 0) {
    ::close(log);
    throw RuntimeFault("fleet keys: fork failed");
  }
  if (pid == 0) {
    ::dup2(log, STDOUT_FILENO);
    ::dup2(log, STDERR_FILENO);
    ::execv(argv[0], argv.data());
    ::_exit(127);
  }
  int status = 0;
  ::waitpid(pid, &status, 0);
  ::close(log);
  std::stringstream messages;
  messages << std::ifstream(log_name).rdbuf();
  ::unlink(log_name);
  if (!WIFEXITED(status) || WEXITSTATUS(status) != 0)
    throw InputError("fleet keys (scripts/fleet-keys) for " + dir.string() + " failed: " + messages.str().substr(0, 400));
}

}  // namespace sar::fleet
