#pragma once

// The bench programs' flags: `--name value` pairs read in a loop over argv.
#include <cstdio>
#include <cstdlib>
#include <string>

namespace pallet::bench {

// The value after the flag at argv[*i] (advancing *i); exits with status 2 when there is none.
inline std::string FlagValue(int argc, char** argv, int* i) {
  if (*i + 1 >= argc) {
    std::fprintf(stderr, "%s needs a value\n", argv[*i]);
    std::exit(2);
  }
  return argv[++*i];
}

}  // namespace pallet::bench
