#pragma once
#include <string>

namespace stardag {

// The command line of the contract: `stardag run`, `stardag ic`, --help, --version. Returns
// the process exit code; a stardag::Error becomes the line "stardag: error: ..." in `error`,
// which main() prints once (under MPI, once for all ranks).
int command_line(int argc, char** argv, std::string& error);

}  // namespace stardag
